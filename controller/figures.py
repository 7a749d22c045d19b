"""Figures of a simulation run as PNG files (matplotlib, no display needed).

* ``gait_cycle.png`` — the paper's Fig. 4: joint angles and joint moments of every complete
  gait cycle against the controller's reference and the human data, and the ground
  reaction forces of each foot, over the gait cycle (% from right heel strike).
* ``push_response.png`` — the paper's Fig. 5: joint-angle errors from the data, pelvis tilt
  and forward speed over time, the push shaded.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ..model import GeneratedModel  # noqa: E402
from .reference import FourierGait  # noqa: E402


def _foot_forces(model: GeneratedModel, run: dict, side: str):
    rows = [i for i, pt in enumerate(model.manifest["points"])
            if pt["radius"] is not None and pt["name"].endswith(f"_{side}")]
    return (run["f"][[3 * i for i in rows]].sum(axis=0),
            run["f"][[3 * i + 1 for i in rows]].sum(axis=0))


def gait_cycle_figure(path: Path, model: GeneratedModel, run: dict, data: FourierGait,
                      tracked: FourierGait):
    t, x = run["t"], run["x"]
    period = data.period
    cycles = int(np.floor((t[-1] + (t[1] - t[0])) / period + 1e-9)) if len(t) > 1 else 0
    phase = np.linspace(0, period, 200)
    joints = model.actuated
    fig, axes = plt.subplots(3, len(joints), figsize=(3.0 * len(joints), 8.5), squeeze=False)
    data_angles = np.rad2deg(data.select(joints).sample(phase))
    ref_angles = np.rad2deg(tracked.select(joints).sample(phase))
    for k in range(max(cycles, 1)):
        inside = (t >= k * period) & (t < (k + 1) * period)
        percent = 100 * (t[inside] - k * period) / period
        for j, name in enumerate(joints):
            label = "simulation" if k == 0 else None
            axes[0, j].plot(percent, np.rad2deg(x[model.actuated_index[j], inside]), "C0",
                            lw=0.8, alpha=0.7, label=label)
            axes[1, j].plot(percent, run["tau"][j, inside], "C0", lw=0.8, alpha=0.7)
        for col, side in enumerate(("r", "l")):
            fx, fy = _foot_forces(model, run, side)
            axes[2, col].plot(percent, fy[inside], "C0", lw=0.8, alpha=0.7,
                              label="vertical" if k == 0 else None)
            axes[2, col].plot(percent, fx[inside], "C3", lw=0.8, alpha=0.7,
                              label="horizontal" if k == 0 else None)
    for j, name in enumerate(joints):
        axes[0, j].plot(100 * phase / period, ref_angles[j], "k--", lw=1.2, label="reference")
        axes[0, j].plot(100 * phase / period, data_angles[j], "C1", lw=1.2, label="data")
        axes[0, j].set_title(name)
        axes[1, j].set_xlabel("gait cycle (%)")
    axes[0, 0].set_ylabel("angle (deg)")
    axes[1, 0].set_ylabel("joint moment (N m)")
    axes[0, 0].legend(fontsize=7)
    for col, side in enumerate(("r", "l")):
        axes[2, col].set_title(f"ground reaction force, {'right' if side == 'r' else 'left'}")
        axes[2, col].set_xlabel("gait cycle (%)")
    axes[2, 0].set_ylabel("force (N)")
    axes[2, 0].legend(fontsize=7)
    for ax in axes[2, 2:]:
        ax.axis("off")
    fig.suptitle(f"{cycles} complete gait cycle(s) from right heel strike")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def push_response_figure(path: Path, model: GeneratedModel, run: dict, data: FourierGait,
                         push):
    t, x = run["t"], run["x"]
    n = model.n_coordinates
    joints = model.actuated
    errors = np.rad2deg(x[model.actuated_index] - data.select(joints).sample(t))
    base = model.manifest["base"]
    tilt = np.rad2deg(x[model.coordinates.index(base["rotation"])])
    speed = x[n + model.coordinates.index(base["x"])]
    fig, axes = plt.subplots(3, 1, figsize=(9, 8), sharex=True)
    for j, name in enumerate(joints):
        axes[0].plot(t, errors[j], lw=0.8, label=name)
    axes[0].set_ylabel("angle - data (deg)")
    axes[0].legend(fontsize=7, ncol=3)
    axes[1].plot(t, tilt, "k", lw=0.9)
    axes[1].set_ylabel("pelvis tilt (deg)")
    axes[2].plot(t, speed, "k", lw=0.9)
    axes[2].set_ylabel("pelvis forward speed (m/s)")
    axes[2].set_xlabel("time (s)")
    for ax in axes:
        ax.axvspan(push.start, push.start + push.duration, color="C3", alpha=0.2)
    fate = "fell at %.2f s" % run["fall_time"] if run["fall_time"] is not None else "walked"
    axes[0].set_title(f"push of {push.force:g} N from {push.start:g} s for "
                      f"{push.duration:g} s: {fate}")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def draw_run_figures(folder: Path, model: GeneratedModel, run: dict, data: FourierGait,
                     tracked: FourierGait, push=None):
    """Every figure of a run into ``folder``; the push response only with a push."""
    folder = Path(folder)
    gait_cycle_figure(folder / "gait_cycle.png", model, run, data, tracked)
    if push is not None and push.force != 0:
        push_response_figure(folder / "push_response.png", model, run, data, push)
