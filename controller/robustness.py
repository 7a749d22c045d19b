"""Push sweeps: which pushes a controller survives, run on any concurrent.futures executor.

Each run simulates ``cycles`` gait cycles with one horizontal push (amplitude N, onset s,
duration 0.2 s, forward + or backward −) and reports whether it fell, the recovery time
of tilt and speed (against the unpushed run's bands), the peak tilt deviation from the
unpushed run and the joint-angle RMSE from the data. For each onset and direction the
largest survivable push is found by bisection to ``resolution`` N. Every run is a pure
function of its inputs, so the results do not depend on the executor or the order.
"""

from __future__ import annotations

from concurrent.futures import Executor
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..anthropometry import Subject, subject_model
from ..model_spec import load_from
from ..workers import process_pool
from .batch_loop import LANES
from .defaults import PUSH_DURATION, PUSH_START
from .footfalls import footfalls, pendulum_frequency
from .ground import GroundModel
from .parameters import load_controller
from .reference import model_gait
from .results import metrics
from .simulation import (
    ClosedLoop,
    Push,
    for_subject,
    lift_onto,
    start_ground,
    tracked_reference_and_start,
)

PAPER_PUSHES, PAPER_ONSET = (30.0, 150.0, 300.0), PUSH_START  # N, s: the paper's Fig. 5
MAX_PUSH = 1000.0  # N, the bisection's upper end
RESOLUTION = 5.0  # N, the bisection's resolution
# The default sweep (`biogait robustness`): push sizes (N, each forward and backward) and
# onsets (s: the second gait cycle of the shipped gaits in steps of 1/8)
SWEEP_AMPLITUDES = (0.0, 30.0, 60.0, 90.0, 120.0, 150.0, 200.0, 250.0, 300.0)
SWEEP_ONSETS = (1.12, 1.26, 1.4, 1.5, 1.68, 1.82, 1.96, 2.1)
FOOTFALLS_SHOWN = 4  # heel strikes after a push's onset in the sweep's account


@dataclass(frozen=True)
class SweepSetup:
    """What every run shares: the controller file, mode, length, ground (the start state
    lifted onto it; by default the ground the start state stands on), subject (by default
    the shipped model's; the start state settled for another), integrator step (s; by
    default the mode's) and model (a name or model file, :func:`~biogait.model_spec.load_from`;
    by default the default model)."""

    params: str
    mode: str = "held"
    cycles: float = 6.0
    ground: GroundModel | None = None
    subject: Subject | None = None
    step: float | None = None
    model: str | None = None


_CONTEXTS: dict[SweepSetup, dict] = {}


def run_context(setup: SweepSetup) -> dict:
    """The model, loop, controller, reference, start and unpushed run of ``setup``, built
    once per process (and kept for every setup the process has seen)."""
    if setup not in _CONTEXTS:
        model = subject_model(load_from(setup.model), setup.subject)
        controller = load_controller(setup.params, model)
        reference, x0, start_from = tracked_reference_and_start(model, controller)
        x0 = for_subject(model, controller, start_from, x0, setup.subject)
        made_for = start_ground(controller, start_from)
        ground = setup.ground or made_for
        x0 = lift_onto(model, x0, ground, made_for)
        loop = ClosedLoop(model, step=setup.step, mode=setup.mode, ground=ground)
        duration = setup.cycles * reference.period
        nominal = loop.run(x0, duration, controller.vector(), reference, model.default_parameters)
        _CONTEXTS[setup] = dict(
            model=model,
            loop=loop,
            c=controller.vector(),
            reference=reference,
            x0=x0,
            duration=duration,
            nominal=nominal,
            data=model_gait(model),
        )
    return _CONTEXTS[setup]


def run_push(setup: SweepSetup, force: float, onset: float) -> dict:
    """One pushed run's outcome (force N signed, onset s)."""
    return run_pushes(setup, [(force, onset)])[0]


def run_pushes(setup: SweepSetup, cases) -> list[dict]:
    """The outcome of each pushed run of ``cases`` ((force N signed, onset s) each)."""
    w = run_context(setup)
    pushes = [Push(force, onset, PUSH_DURATION) for force, onset in cases]
    return [_outcome(w, run, push) for run, push in zip(pushed_runs(setup, pushes), pushes)]


def pushed_runs(setup: SweepSetup, pushes: list[Push]) -> list[dict]:
    """``setup``'s run under each of ``pushes``: one alone, more in lockstep batches
    (:meth:`~.simulation.ClosedLoop.run_batch`)."""
    w = run_context(setup)
    common = (w["duration"], w["c"], w["reference"], w["model"].default_parameters)
    if len(pushes) == 1:
        return [w["loop"].run(w["x0"], *common, pushes[0])]
    return w["loop"].run_batch([w["x0"]] * len(pushes), *common, pushes)


def _outcome(w: dict, run: dict, push: Push) -> dict:
    """A pushed run's figures, against the unpushed run of its context ``w``."""
    model = w["model"]
    summary = metrics(model, run, w["data"], w["reference"], w["duration"], push, w["nominal"])
    tilt = model.tilt_index
    steps = run["x"].shape[1]
    deviation = np.abs(run["x"][tilt] - w["nominal"]["x"][tilt, :steps])
    return {
        "force": push.force,
        "onset": push.start,
        "fell": run["fall_time"] is not None,
        "fall_time": run["fall_time"],
        "simulated_seconds": run["t"].size * w["loop"].control_period,
        "recovery_time": summary["recovery_time"],
        "peak_tilt_deviation_deg": float(np.rad2deg(deviation.max())),
        "mean_tilt_deg": summary["pelvis_tilt_deg"]["mean"],
        "mean_speed": summary["mean_speed"],
        "rmse_deg": float(np.mean(list(summary["rmse_deg"].values()))),
    }


def paper_push_runs(setup: SweepSetup, signs) -> dict[float, dict]:
    """The runs under the paper's pushes (PAPER_PUSHES at PAPER_ONSET), forward (Fig. 5's)
    and each way of ``signs``, by signed force (N), in lockstep."""
    forces = list(dict.fromkeys([*PAPER_PUSHES, *(s * f for s in signs for f in PAPER_PUSHES)]))
    runs = pushed_runs(setup, [Push(force, PAPER_ONSET, PUSH_DURATION) for force in forces])
    return dict(zip(forces, runs))


def time_histories(setup: SweepSetup, runs: dict[float, dict]) -> list[dict]:
    """Time, pelvis tilt (deg), forward speed (m/s) and mean absolute joint-angle error
    from the data (deg) of the paper's forward pushes (Fig. 5) among ``runs``
    (:func:`paper_push_runs`)."""
    w = run_context(setup)
    model = w["model"]
    tilt = model.tilt_index
    speed = model.n_coordinates + model.forward_index
    histories = []
    for force in PAPER_PUSHES:
        run = runs[force]
        data = w["data"].select(model.actuated).sample(run["t"])
        error = np.rad2deg(np.abs(run["x"][model.actuated_index] - data)).mean(axis=0)
        histories.append(
            {
                "force": force,
                "t": run["t"],
                "tilt": np.rad2deg(run["x"][tilt]),
                "speed": run["x"][speed],
                "error": error,
                "fall_time": run["fall_time"],
            }
        )
    return histories


def largest_survivable(setup: SweepSetup, pairs, resolution: float = RESOLUTION) -> list[float]:
    """For each (onset s, direction ±1) of ``pairs``, the largest push (N, magnitude) of that
    direction and onset the gait survives: MAX_PUSH if it survives that, else the last size
    that held in a bisection between 0 and MAX_PUSH to ``resolution`` (:func:`bisect_between`),
    the pairs' probes run in lockstep batches. Bisection assumes survival is monotone in the
    force, and it is not always: the shipped robust controller survives −150 N at 1.5 s in
    held mode, and this reports 105 N. Read it as a threshold below which the probes held."""
    pairs = list(pairs)

    def fell(sizes: dict) -> dict:  # pair index → size probed  ⟶  pair index → fell
        cases = [(pairs[i][1] * size, pairs[i][0]) for i, size in sizes.items()]
        return dict(zip(sizes, (run["fell"] for run in run_pushes(setup, cases))))

    first = fell(dict.fromkeys(range(len(pairs)), MAX_PUSH))
    low = {i: 0.0 for i in first if first[i]}
    high = dict.fromkeys(low, MAX_PUSH)
    while open_pairs := [i for i in low if high[i] - low[i] > resolution]:
        middles = {i: 0.5 * (low[i] + high[i]) for i in open_pairs}
        for i, failed in fell(middles).items():
            (high if failed else low)[i] = middles[i]
    return [low.get(i, MAX_PUSH) for i in range(len(pairs))]


def bisect_between(fails, low: float, high: float, resolution: float) -> float:
    """Bisection to ``resolution`` between a size ``low`` that held and ``high`` that
    failed: the last size that held."""
    while high - low > resolution:
        middle = 0.5 * (low + high)
        if fails(middle):
            high = middle
        else:
            low = middle
    return low


def stability_measures(setup: SweepSetup, onsets) -> dict:
    """The controller's periodic orbit (Newton from its start state, continuous mode), its
    largest Floquet multiplier and the gait sensitivity norm of a push at each onset's
    phase in the cycle (see :mod:`.stability`); the latter two None and empty when no
    orbit is found. The Floquet multiplier is per orbit period (k cycles)."""
    from .stability import PushSensitivity, gait_sensitivity_norm, periodic_orbit

    w = run_context(setup)
    model, c, reference = w["model"], w["c"], w["reference"]
    orbit = periodic_orbit(model, w["x0"], c, reference)
    if orbit is None:
        return {
            "orbit_found": False,
            "largest_floquet_multiplier": None,
            "gait_sensitivity_norm": [],
        }
    sensitivity = PushSensitivity(model, reference)
    norms = [
        gait_sensitivity_norm(sensitivity, orbit, c, onset % reference.period, PUSH_DURATION).norm
        for onset in onsets
    ]
    return {
        "orbit_found": True,
        "orbit_cycles": orbit.cycles,
        "orbit_newton_iterations": orbit.iterations,
        "orbit_residual": orbit.residual,
        "orbit_stable": orbit.stable,
        "largest_floquet_multiplier": float(np.abs(orbit.multipliers[0])),
        "largest_multiplier_per_cycle": orbit.largest_per_cycle,
        "gait_sensitivity_norm": [
            {"onset": o, "norm_per_newton": g} for o, g in zip(onsets, norms)
        ],
    }


def _ranks(values) -> np.ndarray:
    """Ranks from 1, ties sharing their mean rank."""
    values = np.asarray(values, dtype=float)
    order = np.argsort(values, kind="stable")
    ranks = np.empty(len(values))
    ranks[order] = np.arange(1, len(values) + 1)
    for v in np.unique(values):
        ranks[values == v] = ranks[values == v].mean()
    return ranks


def spearman(x, y) -> float | None:
    """Spearman's rank correlation of x and y (None when either is constant)."""
    rx, ry = _ranks(x), _ranks(y)
    if np.ptp(rx) == 0 or np.ptp(ry) == 0:
        return None
    return float(np.corrcoef(rx, ry)[0, 1])


def which_tracks_survivable(measures: dict, survivable: list[dict]) -> dict:
    """Per direction, how well each stability measure ranks the onsets by the largest
    push survived: Spearman's ρ of the survivable push with −GSN (a smaller norm should
    survive more) and with −max |λ| (one value for the whole gait: it cannot rank onsets,
    ρ is None)."""
    norm = {g["onset"]: g["norm_per_newton"] for g in measures["gait_sensitivity_norm"]}
    result = {}
    for direction in sorted({s["direction"] for s in survivable}):
        rows = [s for s in survivable if s["direction"] == direction]
        pushes = [s["largest_survivable_push"] for s in rows]
        result[direction] = {
            "spearman_gait_sensitivity_norm": spearman([-norm[s["onset"]] for s in rows], pushes),
            "spearman_floquet": spearman(
                [-measures["largest_floquet_multiplier"]] * len(rows), pushes
            ),
        }
    return result


class SchedulerError(ValueError):
    """No Dask scheduler answers at the address given."""


def dask_executor(address: str, timeout: float = 10.0):
    """A concurrent.futures executor on the Dask cluster at ``address`` (a context manager
    that closes the client)."""
    from contextlib import contextmanager

    from distributed import Client

    @contextmanager
    def executor():
        try:
            client = Client(address, timeout=timeout)
        except (OSError, TimeoutError) as err:
            raise SchedulerError(
                f"--scheduler = {address!r}: no Dask scheduler answers ({type(err).__name__})"
            ) from None
        try:
            yield client.get_executor()
        finally:
            client.close()

    return executor()


def paper_push_footfalls(setup: SweepSetup, runs: dict[float, dict], signs) -> dict:
    """Where the paper's pushes each way of ``signs`` put the feet (their ``runs``,
    :func:`paper_push_runs`), beside the unpushed run: ω0 (1/s) and per run its force (N,
    signed; 0 unpushed), fall time (s, None) and its first FOOTFALLS_SHOWN heel strikes from
    the onset (:mod:`.footfalls`)."""
    w = run_context(setup)
    model = w["model"]
    omega0 = pendulum_frequency(model, w["nominal"], w["reference"].period)
    forces = [sign * force for sign in signs for force in PAPER_PUSHES]
    return {
        "omega0": omega0,
        "runs": [
            {
                "force": force,
                "fall_time": run["fall_time"],
                "footfalls": [
                    f.as_dict()
                    for f in footfalls(model, run, omega0, PAPER_ONSET)[:FOOTFALLS_SHOWN]
                ],
            }
            for force, run in zip([0.0, *forces], [w["nominal"], *(runs[f] for f in forces)])
        ],
    }


def sweep(
    setup: SweepSetup,
    amplitudes,
    onsets,
    directions,
    executor: Executor | None = None,
    resolution: float = RESOLUTION,
) -> tuple[list[dict], list[dict]]:
    """Every (amplitude, onset, direction) run, and the bisection per (onset, direction)."""
    own = executor is None
    executor = executor or process_pool()
    try:
        cases = [(d * a, o) for d in directions for o in onsets for a in amplitudes]
        pairs = [(o, d) for d in directions for o in onsets]
        batches = [cases[i : i + LANES] for i in range(0, len(cases), LANES)]
        runs = [
            r for batch in executor.map(run_pushes, [setup] * len(batches), batches) for r in batch
        ]
        pair_batches = [pairs[i : i + LANES] for i in range(0, len(pairs), LANES)]
        limits = [
            limit
            for batch in executor.map(
                largest_survivable,
                [setup] * len(pair_batches),
                pair_batches,
                [resolution] * len(pair_batches),
            )
            for limit in batch
        ]
    finally:
        if own:
            executor.shutdown()
    survivable = [
        {
            "onset": o,
            "direction": "forward" if d > 0 else "backward",
            "largest_survivable_push": limit,
        }
        for (o, d), limit in zip(pairs, limits)
    ]
    return runs, survivable


@dataclass
class SweepResult:
    """A push sweep: every run, the largest survivable push per (onset, direction), the
    paper's Fig. 5 time histories, and metrics.json's figures (``summary``: the sweep's
    settings, counts and wall time (s), the footfalls after the paper's pushes, and with
    the stability measures, which of them tracks the survivable push)."""

    runs: list[dict]
    survivable: list[dict]
    histories: list[dict]
    summary: dict


def push_sweep(
    setup: SweepSetup,
    amplitudes,
    onsets,
    directions: dict[str, float],
    executor: Executor | None = None,
    stability: bool = False,
    progress=print,
) -> SweepResult:
    """:func:`sweep` over ``directions`` (name: sign) on ``executor`` (a process pool on
    every core if None); with ``stability``, the orbit's Floquet multipliers and gait
    sensitivity norms beside it; and the paper's Fig. 5 pushes at its onset."""
    import time

    start = time.perf_counter()
    runs, survivable = sweep(setup, amplitudes, onsets, list(directions.values()), executor)
    summary = {
        "controller_file": setup.params,
        "mode": setup.mode,
        "cycles": setup.cycles,
        "amplitudes": list(amplitudes),
        "onsets": list(onsets),
        "directions": list(directions),
        "runs": len(runs),
        "fell": sum(r["fell"] for r in runs),
        "survivable": survivable,
        "wall_time": time.perf_counter() - start,
    }
    if stability:
        measures = stability_measures(setup, onsets)
        summary["stability"] = measures
        if measures["largest_floquet_multiplier"] is None:
            progress(
                f"no periodic orbit found (residual {measures['orbit_residual']:.2g}): "
                "no Floquet multipliers or gait sensitivity norms"
            )
        else:
            summary["which_tracks_survivable_push"] = which_tracks_survivable(measures, survivable)
    signs = list(directions.values())
    paper = paper_push_runs(setup, signs)
    summary["footfalls"] = paper_push_footfalls(setup, paper, signs)
    histories = time_histories(setup, paper)
    return SweepResult(runs, survivable, histories, summary)


def write_sweep(
    out, runs: list[dict], survivable: list[dict], summary: dict, histories: list[dict] = ()
):
    """``runs.csv``, ``survivable.csv``, ``metrics.json`` and the figures (the
    paper's Fig. 5 from ``histories``: tilt, speed and joint error over time per push; its
    Fig. 6: joint RMSE against amplitude with linear fits and R², mean tilt and speed
    against amplitude; the survivable push against onset, with the gait sensitivity norm
    when ``summary`` has the stability measures), into the existing folder ``out`` (a
    :class:`~biogait.atomic.ResultFolder`'s scratch)."""
    import csv

    from ..result_files import write_typed
    from .sweep_figures import draw_sweep_figures  # matplotlib

    folder = Path(out)
    for name, rows in (("runs.csv", runs), ("survivable.csv", survivable)):
        with open(folder / name, "w", newline="") as handle:
            writer = csv.DictWriter(handle, fieldnames=list(rows[0]))
            writer.writeheader()
            writer.writerows(rows)
    write_typed(folder / "metrics.json", "robustness", summary)
    draw_sweep_figures(folder, runs, survivable, summary, histories)


def read_sweep_metrics(out) -> dict:
    """The figures :func:`write_sweep` wrote into ``out``'s metrics.json
    (:class:`~biogait.result_files.ResultFileError` if it holds others)."""
    from ..result_files import read_typed

    return read_typed(Path(out) / "metrics.json", "robustness")
