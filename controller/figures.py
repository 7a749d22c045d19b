"""Figures of a simulation run as PNG files (matplotlib, no display needed).

* ``gait_cycle.png`` — the paper's Fig. 4: joint angles (deg), joint moments (N m/kg) and
  the ground reaction forces of each foot (body weights), over the gait cycle (% from right
  heel strike), as the mean ± one standard deviation of the run's complete unpushed
  cycles, with the controller's reference and the human data (and the typical human
  vertical force over the data's stance); a pushed cycle is drawn apart, dashed; the
  pelvis tilt (deg) in the last panel.
* ``push_response.png`` — the paper's Fig. 5: joint-angle errors from the data, pelvis tilt
  and forward speed over time; the push shaded, the recovery time marked.

Every figure's title names the controller and the mode (``label``).
"""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure  # no pyplot: no backend to choose, no global state

from ..model import GeneratedModel
from .body import body_mass, body_weight, foot_forces
from .contact_pattern import human_pattern, human_vertical_grf_band
from .reference import FourierGait

PERCENT = np.linspace(0, 100, 101)  # % of the gait cycle, the figures' abscissa


def complete_cycles(t: np.ndarray, period: float) -> int:
    """How many whole gait cycles the samples at times ``t`` (s) cover."""
    return int(np.floor((t[-1] + (t[1] - t[0])) / period + 1e-9)) if len(t) > 1 else 0


def _cycles(t: np.ndarray, signal: np.ndarray, period: float, pushed) -> tuple:
    """``signal`` over each complete cycle, resampled at PERCENT: (unpushed cycles ×
    101, pushed cycles × 101). ``pushed(k)`` says whether cycle k holds the push. A run
    shorter than a cycle gives its partial first cycle (NaN after its end)."""
    count = complete_cycles(t, period)
    kept, apart = [], []
    for k in range(max(count, 1)):
        inside = (t >= k * period) & (t < (k + 1) * period)
        if inside.sum() < 2:
            continue
        cycle = np.interp(
            PERCENT, 100 * (t[inside] - k * period) / period, signal[inside], right=np.nan
        )
        (apart if pushed(k) else kept).append(cycle)
    return np.array(kept).reshape(-1, len(PERCENT)), np.array(apart).reshape(-1, len(PERCENT))


def _band(ax, kept: np.ndarray, apart: np.ndarray, color: str, label: str):
    """Mean ± SD of the kept cycles, and each pushed cycle dashed."""
    if len(kept):
        with warnings.catch_warnings():  # past a partial cycle's end every value is NaN
            warnings.simplefilter("ignore", RuntimeWarning)
            mean, spread = np.nanmean(kept, axis=0), np.nanstd(kept, axis=0)
        ax.plot(
            PERCENT,
            mean,
            color=color,
            lw=1.2,
            label=f"{label} (mean ± SD of {len(kept)})" if len(kept) > 1 else label,
        )
        ax.fill_between(PERCENT, mean - spread, mean + spread, color=color, alpha=0.25, lw=0)
    for i, cycle in enumerate(apart):
        ax.plot(
            PERCENT,
            cycle,
            color=color,
            lw=0.9,
            ls="--",
            label=f"{label}, pushed cycle" if i == 0 else None,
        )


def gait_cycle_figure(
    path: Path,
    model: GeneratedModel,
    run: dict,
    data: FourierGait,
    tracked: FourierGait,
    label: str,
    push=None,
):
    """Fig. 4 of the run (module docstring); ``label`` names the controller and mode."""
    t, x = run["t"], run["x"]
    period = data.period

    def pushed(k: int) -> bool:
        return (
            push is not None
            and push.force != 0
            and push.start < (k + 1) * period
            and push.start + push.duration > k * period
        )

    joints = model.actuated
    mass, weight = body_mass(model), body_weight(model)
    phase = PERCENT / 100 * period
    data_angles = np.rad2deg(data.select(joints).sample(phase))
    ref_angles = np.rad2deg(tracked.select(joints).sample(phase))
    fig = Figure(figsize=(3.0 * len(joints), 9.0))
    grid = fig.add_gridspec(3, 2 * len(joints))
    count = complete_cycles(t, period)
    for j, name in enumerate(joints):
        angle = fig.add_subplot(grid[0, 2 * j : 2 * j + 2])
        kept, apart = _cycles(t, np.rad2deg(x[model.actuated_index[j]]), period, pushed)
        _band(angle, kept, apart, "C0", "simulation")
        angle.plot(PERCENT, ref_angles[j], "k--", lw=1.0, label="reference")
        angle.plot(PERCENT, data_angles[j], "C1", lw=1.2, label="human data")
        angle.set(title=name, xlabel="gait cycle (%)", ylabel="angle (deg)")
        moment = fig.add_subplot(grid[1, 2 * j : 2 * j + 2])
        _band(moment, *_cycles(t, run["tau"][j] / mass, period, pushed), "C0", "simulation")
        moment.set(xlabel="gait cycle (%)", ylabel="joint moment (N m/kg)")
        if j == 0:
            angle.legend(fontsize=6)
    third = len(joints) * 2 // 3
    human = human_pattern(model, data)
    for col, side in enumerate(("r", "l")):
        ax = fig.add_subplot(grid[2, col * third : (col + 1) * third])
        fx, fy = foot_forces(model, run, side)
        _band(ax, *_cycles(t, fy / weight, period, pushed), "C0", "vertical")
        _band(ax, *_cycles(t, fx / weight, period, pushed), "C3", "horizontal")
        strike, toe_off = human.stance_interval(side)
        stance = np.mod(PERCENT / 100 - strike, 1.0) / (toe_off - strike)
        low, high = human_vertical_grf_band(stance)
        ax.fill_between(
            PERCENT,
            low,
            high,
            color="0.5",
            alpha=0.35,
            lw=0,
            label="typical human vertical (its stance from the data's events)",
        )
        ax.set(
            title=f"ground reaction force, {'right' if side == 'r' else 'left'} foot",
            xlabel="gait cycle (%)",
            ylabel="force (body weights)",
        )
        ax.legend(fontsize=6)
    tilt_axis = fig.add_subplot(grid[2, 2 * third :])
    tilt = np.rad2deg(x[model.tilt_index])
    _band(tilt_axis, *_cycles(t, tilt, period, pushed), "C2", "pelvis tilt")
    tilt_axis.set(title="pelvis tilt", xlabel="gait cycle (%)", ylabel="tilt (deg)")
    shown = (
        f"{count} complete gait cycle(s)"
        if count
        else f"the first {100 * (t[-1] - t[0]) / period:.0f} % of a gait cycle (the run is shorter)"
    )
    fig.suptitle(f"{label}: {shown} from right heel strike; body mass {mass:.1f} kg")
    # fixed margins: tight_layout measured every tick label and took as long as drawing
    fig.subplots_adjust(left=0.045, right=0.99, bottom=0.06, top=0.93, wspace=1.1, hspace=0.42)
    fig.savefig(path, dpi=110)


def push_response_figure(
    path: Path,
    model: GeneratedModel,
    run: dict,
    data: FourierGait,
    push,
    label: str,
    recovery: float | None = None,
):
    """Fig. 5 of a pushed run: ``recovery`` (s after the push ends), if any, is marked."""
    t, x = run["t"], run["x"]
    n = model.n_coordinates
    joints = model.actuated
    errors = np.rad2deg(x[model.actuated_index] - data.select(joints).sample(t))
    tilt = np.rad2deg(x[model.tilt_index])
    speed = x[n + model.forward_index]
    fig = Figure(figsize=(9, 9))
    axes = fig.subplots(3, 1)
    for j, name in enumerate(joints):
        axes[0].plot(t, errors[j], lw=0.8, label=name)
    axes[0].set_ylabel("joint angle − data (deg)")
    axes[0].legend(fontsize=7, ncol=3)
    axes[1].plot(t, tilt, "k", lw=0.9)
    axes[1].set_ylabel("pelvis tilt (deg)")
    axes[2].plot(t, speed, "k", lw=0.9)
    axes[2].set_ylabel("pelvis forward speed (m/s)")
    end = push.start + push.duration
    for ax in axes:
        ax.set_xlabel("time (s)")
        ax.set_xlim(t[0], t[-1])
        ax.axvspan(
            push.start,
            end,
            color="C3",
            alpha=0.2,
            label=f"push {push.force:+g} N" if ax is axes[1] else None,
        )
        if recovery is not None:
            ax.axvline(
                end + recovery,
                color="C2",
                lw=1.2,
                ls="--",
                label=f"recovered, {recovery:.2f} s after the push" if ax is axes[1] else None,
            )
    axes[1].legend(fontsize=7)
    fate = (
        f"fell at {run['fall_time']:.2f} s"
        if run["fall_time"] is not None
        else "walked, "
        + (
            f"recovered {recovery:.2f} s after the push"
            if recovery is not None
            else "not back in the unpushed bands by the end"
        )
    )
    axes[0].set_title(
        f"{label}\npush of {push.force:+g} N from {push.start:g} s for {push.duration:g} s; {fate}"
    )
    fig.subplots_adjust(left=0.09, right=0.98, bottom=0.06, top=0.93, hspace=0.3)
    fig.savefig(path, dpi=110)


def draw_run_figures(
    folder: Path,
    model: GeneratedModel,
    run: dict,
    data: FourierGait,
    tracked: FourierGait,
    label: str,
    push=None,
    recovery: float | None = None,
):
    """Every figure of a run into ``folder``; the push response only with a push.
    ``label`` names the controller and the mode in every title."""
    folder = Path(folder)
    gait_cycle_figure(folder / "gait_cycle.png", model, run, data, tracked, label, push)
    if push is not None and push.force != 0:
        push_response_figure(folder / "push_response.png", model, run, data, push, label, recovery)
