"""Metrics and result files of a simulation run, written atomically (a temporary folder
renamed into place: a failed run never leaves a half-written or NaN result)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..model import GeneratedModel
from ..result_files import read_typed, write_typed
from .body import body_weight, foot_forces
from .reference import FourierGait


def recovery_time(t, signals, bands, push_end: float):
    """Seconds after the push ends until every signal (tilt, speed, ...) is back inside its
    band (lo, hi) for good; None if they are still outside at the end of the run."""
    outside = np.zeros_like(t, dtype=bool)
    for signal, (lo, hi) in zip(signals, bands):
        outside |= (signal < lo) | (signal > hi)
    last_out = np.nonzero(outside & (t >= push_end))[0]
    if not len(last_out):
        return 0.0
    if last_out[-1] == len(t) - 1:
        return None
    return float(t[last_out[-1] + 1] - push_end)


def tilt_and_speed(model: GeneratedModel, x):
    """Pelvis tilt (deg) and forward pelvis speed (m/s) along the states ``x`` (2n × m)."""
    return np.rad2deg(x[model.tilt_index]), x[model.n_coordinates + model.forward_index]


def nominal_bands(model: GeneratedModel, nominal: dict, period: float, margin: float = 0.1):
    """Bands of pelvis tilt (deg) and forward speed (m/s) of the unpushed run after its
    first gait cycle (all of it if it is no longer than a cycle): its range widened by
    ``margin`` of the width on each side."""
    keep = nominal["t"] >= period
    if not keep.any():
        keep[:] = True
    bands = []
    for signal in tilt_and_speed(model, nominal["x"][:, keep]):
        lo, hi = signal.min(), signal.max()
        bands.append((lo - margin * (hi - lo), hi + margin * (hi - lo)))
    return bands


def metrics(
    model: GeneratedModel,
    run: dict,
    data: FourierGait,
    tracked: FourierGait,
    duration: float,
    push=None,
    nominal: dict | None = None,
) -> dict:
    """Gait metrics of a run (angles in degrees, speeds m/s, forces N). With a ``push``
    (force, start, duration) and the ``nominal`` run without it, also the recovery time:
    seconds from the push's end until pelvis tilt and speed are back for good in the
    bands the nominal run keeps to (:func:`nominal_bands`)."""
    n = model.n_coordinates
    t, x = run["t"], run["x"]
    joints = model.actuated
    a = model.actuated_index
    angles = x[a]
    data_angles = data.select(joints).sample(t)
    ref_angles = tracked.select(joints).sample(t)
    rmse = np.sqrt(np.mean((angles - data_angles) ** 2, axis=1))
    rmse_ref = np.sqrt(np.mean((angles - ref_angles) ** 2, axis=1))
    tilt = np.rad2deg(x[model.tilt_index])
    tx = x[model.forward_index]
    tau, qd = run["tau"], x[n:][a]
    power = np.sum(np.abs(tau * qd), axis=0)
    work = float(np.sum(power) * (t[1] - t[0])) if len(t) > 1 else 0.0
    distance = float(tx[-1] - tx[0]) if len(t) else 0.0
    weight = body_weight(model)
    peak_grf = {}
    for side in ("r", "l"):
        fx, fy = foot_forces(model, run, side)
        peak_grf[side] = {"vertical": float(fy.max()), "horizontal": float(np.abs(fx).max())}
    elapsed = float(t[-1] - t[0]) if len(t) > 1 else 0.0
    recovery = None
    if push is not None and push.force != 0 and run["fall_time"] is None and nominal:
        recovery = recovery_time(
            t,
            tilt_and_speed(model, x),
            nominal_bands(model, nominal, data.period),
            push.start + push.duration,
        )
    return {
        "status": "fell" if run["fall_time"] is not None else "walked",
        "fall_time": run["fall_time"],
        "simulated_time": float(t[-1] + (t[1] - t[0])) if len(t) > 1 else 0.0,
        "requested_time": duration,
        "rmse_deg": dict(zip(joints, np.rad2deg(rmse).round(4).tolist())),
        "rmse_ref_deg": dict(zip(joints, np.rad2deg(rmse_ref).round(4).tolist())),
        "mean_speed": distance / elapsed if elapsed else 0.0,
        "pelvis_tilt_deg": {
            "mean": float(tilt.mean()),
            "min": float(tilt.min()),
            "max": float(tilt.max()),
        },
        "mechanical_work": work,
        "cost_of_transport": work / (weight * distance) if distance > 0 else None,
        "peak_grf": peak_grf,
        "recovery_time": recovery,
    }


def coordinate_unit(model: GeneratedModel, coordinate: str) -> str:
    """SI unit of a coordinate: m for the base translations, rad for every angle."""
    return (
        "m" if coordinate in (model.manifest["base"]["x"], model.manifest["base"]["y"]) else "rad"
    )


def trajectory_columns(model: GeneratedModel) -> list[str]:
    """The header of trajectory.csv and solution.csv, each column ``name [unit]``: time,
    q, q̇ (``_speed``), joint torques, the wrench (fx, fy in the ground frame, mz) at every
    point, P_u and the four phase weights."""
    units = {c: coordinate_unit(model, c) for c in model.coordinates}
    return (
        ["time [s]"]
        + [f"{c} [{units[c]}]" for c in model.coordinates]
        + [f"{c}_speed [{units[c]}/s]" for c in model.coordinates]
        + [f"tau_{j} [N m]" for j in model.actuated]
        + [
            f"{pt}_{axis} [{'N m' if axis == 'mz' else 'N'}]"
            for pt in model.point_names
            for axis in ("fx", "fy", "mz")
        ]
        + ["P_u [rad/s^2]"]
        + [f"phase_{p} [1]" for p in ("ES", "MS", "TS", "S")]
    )


def column_name(header: str) -> str:
    """A trajectory column's name without its unit: 'time [s]' -> 'time'."""
    return header.split(" [", 1)[0]


def trajectory_table(t, x, tau, f, P_u, phase) -> np.ndarray:
    """The rows of a trajectory, one per time, in the columns of :func:`trajectory_columns`."""
    return np.vstack([np.asarray(t)[None, :], x, tau, f, P_u, phase]).T


def write_trajectory_csv(path: Path, model: GeneratedModel, t, x, tau, f, P_u, phase):
    """One row per time, the columns of :func:`trajectory_columns` (SI units, angles in
    rad; motion.mot has degrees, as OpenSim expects)."""
    np.savetxt(
        path,
        trajectory_table(t, x, tau, f, P_u, phase),
        fmt="%.10g",
        delimiter=",",
        header=",".join(trajectory_columns(model)),
        comments="",
    )


TRAJECTORY = "trajectory.npz"  # a run folder's full trajectory
METRICS = "metrics.json"  # a run folder's figures, a "simulation" result file


def write_trajectory_npz(path: Path, model: GeneratedModel, t, x, tau, f, P_u, phase):
    """The table of :func:`write_trajectory_csv` as numpy's .npz, uncompressed: ``data``
    (rows × columns, float64) and ``columns`` (the headers, ``name [unit]``). Read it with
    ``z = numpy.load(path)``, or into pandas with ``pandas.DataFrame(z["data"],
    columns=z["columns"])``."""
    with open(path, "wb") as handle:
        np.savez(
            handle,
            data=trajectory_table(t, x, tau, f, P_u, phase),
            columns=np.array(trajectory_columns(model)),
        )


def read_trajectory(path: Path) -> dict[str, np.ndarray]:
    """{column name without its unit: values} of a trajectory written by
    :func:`write_trajectory_npz`."""
    with np.load(path) as stored:
        data, columns = stored["data"], stored["columns"]
    return {column_name(str(name)): data[:, i] for i, name in enumerate(columns)}


def write_motion(path: Path, model: GeneratedModel, run: dict):
    """The coordinates in OpenSim's motion-file format (.mot): angles in degrees,
    translations in metres, one row per control update."""
    translations = (model.manifest["base"]["x"], model.manifest["base"]["y"])
    n = model.n_coordinates
    columns = np.array(run["x"][:n])
    for i, name in enumerate(model.coordinates):
        if name not in translations:
            columns[i] = np.rad2deg(columns[i])
    lines = [
        path.stem,
        "version=1",
        f"nRows={len(run['t'])}",
        f"nColumns={n + 1}",
        "inDegrees=yes",
        "endheader",
        "\t".join(["time"] + list(model.coordinates)),
    ]
    lines += [
        "\t".join(f"{v:.8g}" for v in row) for row in np.vstack([run["t"][None, :], columns]).T
    ]
    path.write_text("\n".join(lines) + "\n")


def write_results(
    folder: Path, summary: dict, model: GeneratedModel, run: dict, figures=None, csv: bool = False
):
    """Write ``metrics.json``, ``trajectory.npz`` (and ``trajectory.csv`` if ``csv``),
    ``motion.mot`` and the PNGs that ``figures(folder)`` draws into the existing ``folder``
    (a :class:`~biogait.atomic.ResultFolder`'s scratch, which makes the whole atomic)."""
    folder = Path(folder)
    values = [run["x"], run["tau"], run["f"], run["P_u"], run["phase"]]
    if not all(np.isfinite(v).all() for v in values):
        raise ValueError("the run produced non-finite values; nothing written")
    write_typed(folder / METRICS, "simulation", summary)
    write_trajectory_npz(folder / TRAJECTORY, model, run["t"], *values)
    if csv:
        write_trajectory_csv(folder / "trajectory.csv", model, run["t"], *values)
    write_motion(folder / "motion.mot", model, run)
    if figures is not None:
        figures(folder)


def read_simulation_metrics(folder: Path) -> dict:
    """The figures :func:`write_results` wrote into the run folder ``folder``
    (:class:`~biogait.result_files.ResultFileError` if its metrics.json is not those)."""
    return read_typed(Path(folder) / METRICS, "simulation")
