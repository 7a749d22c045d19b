"""Which unexpected steps in the ground a gait survives, with no re-optimization.

The step's edge lies under the middle of the right foot at the middle of its stance in
cycle STEP_CYCLE of the level-ground run (:func:`mid_stance_position`), so that the stance
foot meets it in mid-stance: a step down takes the ground from under its toes, a step up
lifts them. A run survives a step if it walks its cycles without falling
(:class:`~.robustness.SweepSetup`'s length; the fall criteria of
:class:`~.simulation.ClosedLoop`). The largest step up and down that it survives with
every lower probe are found from below: the step doubles from FIRST_PROBE to its first
fall, then a bisection to STEP_RESOLUTION (:func:`largest_step`). Each probe compiles a closed loop
for its ground (:mod:`.ground`; the ground is part of the compiled function), about 15 s
with held torques and 4 s continuous.
"""

from __future__ import annotations

from concurrent.futures import Executor
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from ..legs import SIDES, foot_spheres
from ..result_files import read_typed, write_typed
from .body import body_weight, foot_forces
from .contact_pattern import STANCE_LOAD
from .ground import LEVEL, MAX_RISE, Step
from .robustness import SweepSetup, bisect_between, run_context

STEP_CYCLE = 2  # the cycle (from 0) in whose right-foot mid-stance the edge lies
STEP_RESOLUTION = 0.0025  # m, the bisection's
FIRST_PROBE = 0.005  # m, the first step height tried
STEP_CHECKS = (-0.02, 0.01)  # m: the step down and the step up every report tries
MIN_CYCLES = STEP_CYCLE + 2  # a run meets the step in cycle STEP_CYCLE and walks a cycle past


class StepSurvivalError(ValueError):
    """The steps cannot be placed: the level-ground run falls before it reaches them."""


def mid_stance_position(setup: SweepSetup) -> float:
    """x (m) of the middle of the right foot's contact spheres at the middle of its first
    stance (vertical load over STANCE_LOAD) that begins after STEP_CYCLE − 0.5 cycles (in
    cycle STEP_CYCLE for a gait whose cycle starts at right heel strike), in ``setup``'s
    run on level ground."""
    context = run_context(replace(setup, ground=LEVEL))  # the edge's place on level ground
    model, run = context["model"], context["nominal"]
    t = run["t"]
    loaded = foot_forces(model, run, "r")[1] > STANCE_LOAD
    begin = STEP_CYCLE * context["reference"].period
    starts = np.flatnonzero(loaded[1:] & ~loaded[:-1]) + 1
    starts = starts[t[starts] >= begin - 0.5 * context["reference"].period]
    if not len(starts):
        fell = run["fall_time"]
        raise StepSurvivalError(
            f"{setup.params}: no right stance in cycle {STEP_CYCLE} of the level-ground run"
            + (f": it falls at {fell:.2f} s" if fell is not None else "")
        )
    start = starts[0]
    stop = start + int(np.argmin(loaded[start:])) if not loaded[start:].all() else len(t) - 1
    middle = (start + stop) // 2
    n = model.n_coordinates
    x = run["x"][:, middle]
    positions = np.array(model["points"](x[:n], x[n:], model.default_parameters)[0])
    _, spheres = foot_spheres(model, "r")
    return float(positions[0, spheres].mean())


def survives_step(setup: SweepSetup, rise: float, at: float) -> bool:
    """Whether ``setup``'s run walks over a step of ``rise`` m (+ up) at ``at`` m."""
    return run_context(replace(setup, ground=Step(rise, at)))["nominal"]["fall_time"] is None


def peak_vertical_grf(setup: SweepSetup, rise: float, at: float) -> float:
    """The largest vertical force on either foot (body weights) in the run over that step,
    up to its fall if it falls."""
    context = run_context(replace(setup, ground=Step(rise, at)))
    model, run = context["model"], context["nominal"]
    return float(max(foot_forces(model, run, side)[1].max() for side in SIDES) / body_weight(model))


def largest_step(
    setup: SweepSetup, direction: float, at: float, resolution: float = STEP_RESOLUTION
) -> float:
    """The highest step (m; ``direction`` +1 up, −1 down) at ``at`` that the run survives
    with every lower probe: the step grows from FIRST_PROBE, doubling, to its first fall
    (or MAX_RISE), then a bisection between the last height walked over and that one.
    Survival is not monotone in the height (a gait can fall at 2 cm down and walk over
    20 cm), so the answer is the first threshold from below, not the largest height that
    holds."""

    def fails(rise):
        return not survives_step(setup, direction * rise, at)

    low, size = 0.0, FIRST_PROBE
    while size < MAX_RISE and not fails(size):
        low, size = size, 2 * size
    if size >= MAX_RISE:
        size = MAX_RISE
        if not fails(size):
            return size
    return bisect_between(fails, low, size, resolution)


@dataclass(frozen=True)
class StepSurvival:
    """One controller mode's answer: the edge's position (m), whether it walks over each of
    STEP_CHECKS (rise m → bool), the peak vertical GRF of each of those runs (rise m → body
    weights) and the largest step up and down it survives (m)."""

    mode: str
    at: float
    checks: dict[float, bool]
    peak_grf_bw: dict[float, float]
    largest_up: float
    largest_down: float

    def as_dict(self) -> dict:
        return {
            "mode": self.mode,
            "edge_position_m": self.at,
            "walks_over": {f"{rise:+g} m": walked for rise, walked in self.checks.items()},
            "peak_vertical_grf_bw": {
                f"{rise:+g} m": peak for rise, peak in self.peak_grf_bw.items()
            },
            "largest_step_up_m": self.largest_up,
            "largest_step_down_m": self.largest_down,
        }

    def describe(self) -> str:
        checks = ", ".join(
            f"{'walks over' if walked else 'falls at'} {rise * 100:+g} cm "
            f"(peak GRF {self.peak_grf_bw[rise]:.1f} BW)"
            for rise, walked in self.checks.items()
        )
        return (
            f"{self.mode}: edge at {self.at:.3f} m; {checks}; largest step up "
            f"{self.largest_up * 100:.2f} cm, down {self.largest_down * 100:.2f} cm"
        )


def step_survival(
    setup: SweepSetup, executor: Executor | None = None, resolution: float = STEP_RESOLUTION
) -> StepSurvival:
    """The steps of STEP_CHECKS and the largest steps up and down for ``setup``, the edge at
    its :func:`mid_stance_position`; the two bisections on ``executor`` if given (any
    concurrent.futures executor), else one after the other."""
    at = mid_stance_position(setup)
    checks = {rise: survives_step(setup, rise, at) for rise in STEP_CHECKS}
    peaks = {rise: peak_vertical_grf(setup, rise, at) for rise in STEP_CHECKS}
    if executor is None:
        up, down = (largest_step(setup, sign, at, resolution) for sign in (1.0, -1.0))
    else:
        up, down = (
            future.result()
            for future in [
                executor.submit(largest_step, setup, sign, at, resolution) for sign in (1.0, -1.0)
            ]
        )
    return StepSurvival(setup.mode, at, checks, peaks, up, down)


def write_steps(
    folder: Path, controller_file: Path, cycles: float, modes: dict[str, dict], provenance: dict
) -> None:
    """``steps.json`` (a typed result file, kind "steps") in ``folder``: each mode's
    :meth:`StepSurvival.as_dict` (with its wall time), the controller file, the run's
    cycles and the provenance."""
    write_typed(
        Path(folder) / "steps.json",
        "steps",
        {
            "controller_file": str(controller_file),
            "cycles": cycles,
            "modes": modes,
            "provenance": provenance,
        },
    )


def read_steps(folder: Path) -> dict:
    """The figures :func:`write_steps` wrote into ``folder``
    (:class:`~biogait.result_files.ResultFileError` if its steps.json holds others)."""
    return read_typed(Path(folder) / "steps.json", "steps")
