"""What halving the integrator's step changes, judged by what a user of the results sees.

The criterion that sets each mode's shipped step (:data:`~.simulation.DEFAULT_STEPS`): a
controller's runs of 6 gait cycles, unpushed and under the paper's ±150 N trunk push at
1.5 s, against the same runs at half the step, keep

* each joint's RMSE against the data within :data:`RMSE_LIMIT` (deg);
* a fall's time within :data:`FALL_LIMIT` (s);
* a walking run's final pelvis x within :data:`PELVIS_X_LIMIT` (m);

and every case of the default push sweep (:data:`~.robustness.SWEEP_AMPLITUDES` ×
:data:`~.robustness.SWEEP_ONSETS`, forward and backward) keeps its survival, except a case
whose push sits at its threshold: one whose pushes 5 N weaker and 5 N stronger (the sweep's
bisection resolution) differ in survival at both steps. Such a case flips under any change
of the run, however small, so its outcome is not the integrator's to keep.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .defaults import PUSH_DURATION
from .results import metrics
from .robustness import (
    PAPER_ONSET,
    RESOLUTION,
    SWEEP_AMPLITUDES,
    SWEEP_ONSETS,
    SweepSetup,
    run_context,
    run_push,
    run_pushes,
)
from .simulation import DEFAULT_STEPS, Push

RMSE_LIMIT = 0.01  # deg, a joint's RMSE against the data
FALL_LIMIT = 5e-3  # s, a fall's time
PELVIS_X_LIMIT = 2e-3  # m, a walking run's final pelvis x
CRITERION_PUSHES = (0.0, 150.0, -150.0)  # N at the paper's onset (1.5 s): the three runs
CYCLES = 6


@dataclass(frozen=True)
class RunChange:
    """One run at the step and at half of it: the push (N, at 1.5 s), the fall times (s,
    None if it walked), the largest change of a joint's RMSE against the data (deg) and of
    the final pelvis x (m; None unless both walked)."""

    force: float
    fall_time: float | None
    fall_time_half: float | None
    rmse_change: float
    pelvis_x_change: float | None

    @property
    def fall_change(self) -> float | None:
        """s; None if neither fell, inf if only one did."""
        if self.fall_time is None and self.fall_time_half is None:
            return None
        if self.fall_time is None or self.fall_time_half is None:
            return float("inf")
        return abs(self.fall_time - self.fall_time_half)

    @property
    def meets(self) -> bool:
        return (
            self.rmse_change <= RMSE_LIMIT
            and (self.fall_change is None or self.fall_change <= FALL_LIMIT)
            and (self.pelvis_x_change is None or self.pelvis_x_change <= PELVIS_X_LIMIT)
        )


@dataclass(frozen=True)
class StepHalving:
    """The criterion's figures for one controller file, mode and step (s): the three runs,
    the sweep's cases whose survival differs at half the step ((force N signed, onset s)),
    and those of them at their threshold (module docstring)."""

    params: str
    mode: str
    step: float
    runs: tuple[RunChange, ...]
    sweep_cases: int
    flips: tuple[tuple[float, float], ...]
    threshold_flips: tuple[tuple[float, float], ...]

    @property
    def meets(self) -> bool:
        return all(run.meets for run in self.runs) and set(self.flips) == set(self.threshold_flips)


def _run_figures(setup: SweepSetup, force: float):
    """(fall time s or None, each joint's RMSE against the data deg, final pelvis x m) of
    one criterion run."""
    w = run_context(setup)
    model = w["model"]
    run = (
        w["nominal"]
        if force == 0
        else w["loop"].run(
            w["x0"],
            w["duration"],
            w["c"],
            w["reference"],
            model.default_parameters,
            Push(force, PAPER_ONSET, PUSH_DURATION),
        )
    )
    rmse = metrics(model, run, w["data"], w["reference"], w["duration"])["rmse_deg"]
    return run["fall_time"], np.array(list(rmse.values())), run["x"][model.forward_index, -1]


def at_threshold(setups, force: float, onset: float) -> bool:
    """Whether the pushes RESOLUTION weaker and stronger than ``force`` (same direction and
    onset) differ in survival at every one of ``setups``' steps."""
    sign, size = np.sign(force), abs(force)
    return all(
        run_push(s, sign * max(size - RESOLUTION, 0.0), onset)["fell"]
        != run_push(s, sign * (size + RESOLUTION), onset)["fell"]
        for s in setups
    )


def step_halving(
    params: str, mode: str, step: float | None = None, sweep: bool = True
) -> StepHalving:
    """The criterion's figures for the controller file ``params`` in ``mode`` at ``step``
    (s; default the mode's shipped step) against half of it; ``sweep`` False leaves out the
    push sweep (no flips counted)."""
    step = DEFAULT_STEPS[mode] if step is None else step
    setups = [SweepSetup(params, mode, CYCLES, step=h) for h in (step, step / 2)]
    runs = []
    for force in CRITERION_PUSHES:
        (fall, rmse, x_end), (fall_half, rmse_half, x_end_half) = (
            _run_figures(s, force) for s in setups
        )
        walked = fall is None and fall_half is None
        runs.append(
            RunChange(
                force,
                fall,
                fall_half,
                float(np.max(np.abs(rmse - rmse_half))),
                abs(x_end - x_end_half) if walked else None,
            )
        )
    cases = (
        [
            (sign * size, onset)
            for size in SWEEP_AMPLITUDES
            if size > 0
            for onset in SWEEP_ONSETS
            for sign in (1.0, -1.0)
        ]
        if sweep
        else []
    )
    outcomes = [[run["fell"] for run in run_pushes(s, cases)] for s in setups]
    flips = tuple(case for case, *fell in zip(cases, *outcomes) if len(set(fell)) > 1)
    threshold = tuple(case for case in flips if at_threshold(setups, *case))
    return StepHalving(params, mode, step, tuple(runs), len(cases), flips, threshold)
