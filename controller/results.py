"""Metrics and result files of a simulation run, written atomically (a temporary folder
renamed into place: a failed run never leaves a half-written or NaN result)."""

from __future__ import annotations

import csv
import json
import shutil
import tempfile
from pathlib import Path

import numpy as np

from ..atomic import replace_directory
from ..model import GeneratedModel
from .reference import FourierGait


def metrics(model: GeneratedModel, run: dict, data: FourierGait, tracked: FourierGait,
            duration: float) -> dict:
    """Gait metrics of a run (angles in degrees, speeds m/s, forces N)."""
    n = model.n_coordinates
    t, x = run["t"], run["x"]
    joints = model.actuated
    a = model.actuated_index
    angles = x[a]
    data_angles = np.array([data.select(joints).evaluate(ti)[0] for ti in t]).T
    ref_angles = np.array([tracked.select(joints).evaluate(ti)[0] for ti in t]).T
    rmse = np.sqrt(np.mean((angles - data_angles) ** 2, axis=1))
    rmse_ref = np.sqrt(np.mean((angles - ref_angles) ** 2, axis=1))
    base = model.manifest["base"]
    tilt = np.rad2deg(x[model.coordinates.index(base["rotation"])])
    tx = x[model.coordinates.index(base["x"])]
    tau, qd = run["tau"], x[n:][a]
    power = np.sum(np.abs(tau * qd), axis=0)
    work = float(np.sum(power) * (t[1] - t[0])) if len(t) > 1 else 0.0
    distance = float(tx[-1] - tx[0]) if len(t) else 0.0
    total_mass = sum(model.default_parameters[i] for i, name in
                     enumerate(model.parameter_names) if name.endswith(".mass"))
    peak_grf = {}
    for side in ("r", "l"):
        rows = [i for i, pt in enumerate(model.manifest["points"])
                if pt["radius"] is not None and pt["name"].endswith(f"_{side}")]
        fx = run["f"][[3 * i for i in rows]].sum(axis=0)
        fy = run["f"][[3 * i + 1 for i in rows]].sum(axis=0)
        peak_grf[side] = {"vertical": float(fy.max()), "horizontal": float(np.abs(fx).max())}
    elapsed = float(t[-1] - t[0]) if len(t) > 1 else 0.0
    return {
        "status": "fell" if run["fall_time"] is not None else "walked",
        "fall_time": run["fall_time"],
        "simulated_time": float(t[-1] + (t[1] - t[0])) if len(t) > 1 else 0.0,
        "requested_time": duration,
        "rmse_deg": dict(zip(joints, np.rad2deg(rmse).round(4).tolist())),
        "rmse_ref_deg": dict(zip(joints, np.rad2deg(rmse_ref).round(4).tolist())),
        "mean_speed": distance / elapsed if elapsed else 0.0,
        "pelvis_tilt_deg": {"mean": float(tilt.mean()), "min": float(tilt.min()),
                            "max": float(tilt.max())},
        "mechanical_work": work,
        "cost_of_transport": work / (total_mass * 9.81 * distance) if distance > 0 else None,
        "peak_grf": peak_grf,
    }


def write_results(out: Path, summary: dict, model: GeneratedModel, run: dict):
    """Write ``out/metrics.json`` and ``out/trajectory.csv`` atomically."""
    out = Path(out)
    values = [run["x"], run["tau"], run["f"], run["P_u"], run["phase"]]
    if not all(np.isfinite(v).all() for v in values):
        raise ValueError("the run produced non-finite values; nothing written")
    out.parent.mkdir(parents=True, exist_ok=True)
    scratch = Path(tempfile.mkdtemp(prefix=f".{out.name}.", dir=out.parent))
    try:
        (scratch / "metrics.json").write_text(json.dumps(summary, indent=2) + "\n")
        header = (["time"] + list(model.coordinates) + [f"{c}_speed" for c in model.coordinates]
                  + [f"tau_{j}" for j in model.actuated]
                  + [f"{pt}_{axis}" for pt in model.point_names for axis in ("fx", "fy", "mz")]
                  + ["P_u", "phase_ES", "phase_MS", "phase_TS", "phase_S"])
        table = np.vstack([run["t"][None, :], *values]).T
        with open(scratch / "trajectory.csv", "w", newline="") as handle:
            writer = csv.writer(handle)
            writer.writerow(header)
            writer.writerows(np.round(table, 9).tolist())
        replace_directory(scratch, out)
    finally:
        shutil.rmtree(scratch, ignore_errors=True)
