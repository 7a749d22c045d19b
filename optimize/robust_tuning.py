"""Robust tuning of the gains over pushed simulations: the second stage after collocation.

Why a second stage. The collocated optimum walks, but its basin is small: on its periodic
orbit a 5 N push at 1.5 s already topples it, and the multi-scenario collocation
(``biogait optimize --robust``) diverges from the nominal optimum. Survival is a property
of whole nonlinear trajectories with contact changes, so this stage measures it the way
the paper did, by simulating the pushes, with a derivative-free search (CMA-ES, the
``cma`` package, instead of the paper's genetic algorithm).

Variables: the 12 joint gains and the 2 tilt gains (Λp, Λd of each, 1/s² and 1/s), searched
in log space within [1, 10000] (the paper's bounds, without exact zeros). Fixed: the BDCs,
the tilt set point, the reference and the start state of the input controller file.

Cost of a gain set: each push of the scenario set (force N at ``onset`` s, 0.2 s) that
fells the model costs FALL_COST plus the seconds it had left; a survived push costs the
seconds its recovery took beyond RECOVERY_LIMIT (the paper's 2 s; the recovery is that of
:func:`biogait.controller.results.recovery_time`, against the bands of the same gains'
unpushed run). Added to that is the unpushed run's J = w_track J_TE + w_energy J_ME after
its first cycle (the collocation's objective, weights from the same file), divided by J
of the starting gains, so that among robust gain sets the better-walking one wins.
Every evaluation is a pure function of its inputs: results do not depend on the workers.
"""

from __future__ import annotations

import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass

import numpy as np

from ..controller.reference import FourierGait
from ..controller.results import nominal_bands, recovery_time, tilt_and_speed
from ..controller.robustness import PAPER_ONSET, PUSH_DURATION, SweepSetup, run_context
from ..controller.simulation import Push
from .weights import DEFAULT_WEIGHTS, load_weights

ROBUST_PUSHES = (30.0, -30.0, 150.0, -150.0, 300.0, -300.0)  # N: the paper's, both ways
FALL_COST = 100.0
RECOVERY_LIMIT = 2.0  # s
GAIN_BOUNDS = (1.0, 10000.0)


@dataclass(frozen=True)
class TuningSetup:
    """What every evaluation shares: the controller file, the pushes and the run."""

    params: str
    pushes: tuple[float, ...] = ROBUST_PUSHES
    onset: float = PAPER_ONSET
    mode: str = "held"
    cycles: float = 6.0
    weights: str = str(DEFAULT_WEIGHTS)

    @property
    def runs(self) -> SweepSetup:
        return SweepSetup(self.params, self.mode, self.cycles)


def gain_count(n_joints: int) -> int:
    """The gains lead the controller vector: kp, kd per joint, then kp_tilt, kd_tilt."""
    return 2 * n_joints + 2


def simulated_objective(model, run: dict, data: FourierGait, weights, after: float) -> float:
    """J = w_track · mean Σ_joints (angle − data)² (deg²) + w_energy · mean Σ |τ q̇| (W) of a
    simulated run from ``after`` s on."""
    keep = run["t"] >= after
    joints = model.actuated_index
    q = run["x"][:, keep]
    error = np.rad2deg(q[joints] - data.select(model.actuated).sample(run["t"][keep]))
    power = np.abs(run["tau"][:, keep] * q[model.n_coordinates + joints])
    return float(weights.tracking * np.mean(np.sum(error ** 2, axis=0))
                 + weights.energy * np.mean(np.sum(power, axis=0)))


def evaluate(setup: TuningSetup, gains, objective_scale: float = 1.0) -> dict:
    """Cost of one gain set (see the module docstring) and what went into it."""
    w = run_context(setup.runs)
    model, loop, reference = w["model"], w["loop"], w["reference"]
    p = model.default_parameters
    c = np.array(w["c"], dtype=float)
    c[:len(gains)] = gains
    nominal = loop.run(w["x0"], w["duration"], c, reference, p)
    if nominal["fall_time"] is not None:
        return {"cost": FALL_COST * (len(setup.pushes) + 1), "objective": None,
                "pushes": [], "nominal_fall_time": nominal["fall_time"]}
    objective = simulated_objective(model, nominal, w["data"], load_weights(setup.weights),
                                    reference.period)
    bands = nominal_bands(model, nominal, reference.period)
    cost, outcomes = objective / objective_scale, []
    for force in setup.pushes:
        run = loop.run(w["x0"], w["duration"], c, reference, p,
                       Push(force, setup.onset, PUSH_DURATION))
        end = setup.onset + PUSH_DURATION
        if run["fall_time"] is not None:
            cost += FALL_COST + w["duration"] - run["fall_time"]
            recovery = None
        else:
            recovery = recovery_time(run["t"], tilt_and_speed(model, run["x"]), bands, end)
            cost += max(0.0, (w["duration"] - end if recovery is None else recovery)
                        - RECOVERY_LIMIT)
        outcomes.append({"force": force, "fall_time": run["fall_time"],
                         "recovery_time": recovery})
    return {"cost": float(cost), "objective": objective, "pushes": outcomes,
            "nominal_fall_time": None}


def tune(setup: TuningSetup, evaluations: int = 600, workers: int | None = None,
         seed: int = 1, sigma: float = 0.7, progress=print) -> dict:
    """CMA-ES over log gains from the file's gains; returns the best gains, their
    evaluation, the start's evaluation and the search history."""
    import cma

    context = run_context(setup.runs)
    start_gains = np.clip(context["c"][:gain_count(len(context["model"].actuated))],
                          *GAIN_BOUNDS)
    begin = time.perf_counter()
    start = evaluate(setup, start_gains)
    scale = start["objective"] or 1.0
    start = evaluate(setup, start_gains, scale)
    search = cma.CMAEvolutionStrategy(np.log(start_gains), sigma, {
        "bounds": [np.log(GAIN_BOUNDS[0]), np.log(GAIN_BOUNDS[1])], "seed": seed,
        "verbose": -9, "maxfevals": evaluations})
    best_gains, best, history = start_gains, start, []
    with ProcessPoolExecutor(max_workers=workers) as pool:
        while not search.stop():
            candidates = search.ask()
            gains = [np.exp(z) for z in candidates]
            results = list(pool.map(evaluate, [setup] * len(gains), gains,
                                    [scale] * len(gains)))
            search.tell(candidates, [r["cost"] for r in results])
            for g, r in zip(gains, results):
                if r["cost"] < best["cost"]:
                    best_gains, best = g, r
            history.append({"evaluations": int(search.result.evaluations),
                            "best_cost": best["cost"],
                            "falls": sum(o["fall_time"] is not None for o in best["pushes"])})
            progress(f"  {history[-1]['evaluations']:>5} simulated gain sets: best cost "
                     f"{best['cost']:.4g}, {history[-1]['falls']} of {len(setup.pushes)} "
                     f"pushes fall ({time.perf_counter() - begin:.0f} s)")
    return {"gains": np.asarray(best_gains), "best": best, "start": start,
            "start_gains": start_gains, "history": history,
            "wall_time": time.perf_counter() - begin, "objective_scale": scale}
