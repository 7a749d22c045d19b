"""Robust tuning of the gains over pushed simulations: CMA-ES (the ``cma`` package, instead
of the paper's genetic algorithm) searching the gains that survive a set of pushes and
recover within 2 s, measured the way the paper measured them, by simulating the pushes.
Survival is a property of whole nonlinear trajectories with contact changes, which a
derivative-free search over simulations sees as they are.

Variables: the 12 joint gains and the 2 tilt gains (Λp, Λd of each, 1/s² and 1/s), searched
in log space within [1, 10000] (the paper's bounds, without exact zeros) and projected onto
the held-torque bound of the collocation (:func:`held_feasible`), so that the gains stay
stable with the paper's 1 kHz held torques. Fixed: the BDCs, the tilt set point, the
reference and the start state of the input controller file. By default every gain set is
simulated in both controller modes (held at 1 kHz, and continuous), and their costs add.

Cost of a gain set, per mode: each push of the scenario set (force N at ``onset`` s, 0.2 s) that
fells the model costs FALL_COST plus the seconds it had left; a survived push costs the
seconds its recovery took beyond RECOVERY_LIMIT (the paper's 2 s; the recovery is that of
:func:`biogait.controller.results.recovery_time`, against the bands of the same gains'
unpushed run). Added to that is the unpushed run's J = w_track J_TE + w_energy J_ME after
its first cycle (the collocation's objective, weights from the same file), divided by J
of the starting gains (unscaled if those fall unpushed), so that among robust gain sets
the better-walking one wins. A gain set that falls unpushed costs FALL_COST per push and
once more, plus the seconds its unpushed run had left.
Every evaluation is a pure function of its inputs: results do not depend on the workers.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass

import numpy as np

from ..controller.contact_pattern import human_grf_error
from ..controller.parameters import ControllerParameters, ParameterLayout
from ..controller.reference import FourierGait
from ..controller.results import body_mass, nominal_bands, recovery_time, tilt_and_speed
from ..controller.robustness import PAPER_ONSET, PUSH_DURATION, SweepSetup, run_context
from ..controller.simulation import MODES, Push
from ..workers import process_pool
from .held_bound import SEARCH_BOUNDS, held_feasible
from .weights import DEFAULT_WEIGHTS, load_weights

# N: the paper's three (forward) pushes with 50 N steps between them, and backward up to
# the prototype's 150 N. Survival is not monotone in the amplitude (contact timing shifts
# with the push), so gains tuned on the paper's three amplitudes alone fell at some in
# between (130, 160, 240, 250 N held); these steps leave fewer such windows.
ROBUST_PUSHES = (30.0, 50.0, 100.0, 150.0, 200.0, 250.0, 300.0, -30.0, -50.0, -100.0, -150.0)
FALL_COST = 100.0
RECOVERY_LIMIT = 2.0  # s


@dataclass(frozen=True)
class TuningSetup:
    """What every evaluation shares: the controller file, the pushes and the runs."""

    params: str
    pushes: tuple[float, ...] = ROBUST_PUSHES
    onset: float = PAPER_ONSET
    modes: tuple[str, ...] = MODES
    cycles: float = 6.0
    weights: str = str(DEFAULT_WEIGHTS)

    def runs(self, mode: str) -> SweepSetup:
        return SweepSetup(self.params, mode, self.cycles)


def simulated_objective(model, run: dict, data: FourierGait, weights: dict,
                        after: float) -> float:
    """The gait problem's J (:mod:`.gait.terms`, ``weights`` by key) of a simulated run from
    ``after`` s on, of the terms a run gives: the joints against the data (deg²), their
    exact absolute power (W), each foot's vertical force against the human one (BW²,
    :func:`~biogait.controller.contact_pattern.human_grf_error`) and the joint moments per
    body mass ((N m/kg)²); the feet's friction power is left out."""
    keep = run["t"] >= after
    joints = model.actuated_index
    q = run["x"][:, keep]
    error = np.rad2deg(q[joints] - data.select(model.actuated).sample(run["t"][keep]))
    power = np.abs(run["tau"][:, keep] * q[model.n_coordinates + joints])
    contact = np.mean(human_grf_error(model, run, data)[keep]) if weights["contact"] else 0.0
    effort = np.mean(np.sum((run["tau"][:, keep] / body_mass(model)) ** 2, axis=0))
    return float(weights["tracking"] * np.mean(np.sum(error ** 2, axis=0))
                 + weights["energy"] * np.mean(np.sum(power, axis=0))
                 + weights["contact"] * contact + weights["effort"] * effort)


def _evaluate_mode(setup: TuningSetup, mode: str, gains: np.ndarray, scale: float) -> dict:
    w = run_context(setup.runs(mode))
    model, loop, reference = w["model"], w["loop"], w["reference"]
    p = model.default_parameters
    c = np.array(w["c"], dtype=float)
    c[:len(gains)] = gains
    nominal = loop.run(w["x0"], w["duration"], c, reference, p)
    if nominal["fall_time"] is not None:
        return {"cost": FALL_COST * (len(setup.pushes) + 1) + w["duration"]
                - nominal["fall_time"], "objective": None, "pushes": [],
                "nominal_fall_time": nominal["fall_time"]}
    objective = simulated_objective(model, nominal, w["data"], load_weights(setup.weights),
                                    reference.period)
    bands = nominal_bands(model, nominal, reference.period)
    cost, outcomes = objective / scale, []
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


def evaluate(setup: TuningSetup, gains, objective_scale: float = 1.0) -> dict:
    """Cost of one gain set, projected by :func:`held_feasible` (see the module
    docstring), the sum over the modes, and what went into it per mode."""
    gains = held_feasible(gains)
    modes = {mode: _evaluate_mode(setup, mode, gains, objective_scale)
             for mode in setup.modes}
    return {"cost": float(sum(m["cost"] for m in modes.values())), "gains": gains.tolist(),
            "modes": modes}


def falls(evaluation: dict) -> int:
    """Pushes that fell, and unpushed runs that fell, over the modes of an evaluation."""
    return sum(sum(o["fall_time"] is not None for o in m["pushes"])
               + (m["objective"] is None) for m in evaluation["modes"].values())


def tune(setup: TuningSetup, evaluations: int = 600, workers: int | None = None,
         seed: int = 1, sigma: float = 0.7, progress=print) -> dict:
    """CMA-ES over log gains from the file's gains; returns the best evaluation, the
    start's evaluation and the search history."""
    import cma

    context = run_context(setup.runs(setup.modes[0]))
    start_gains = held_feasible(context["c"][ParameterLayout(len(context["model"].actuated)).gains])
    begin = time.perf_counter()
    start = evaluate(setup, start_gains)
    walking = [m["objective"] for m in start["modes"].values() if m["objective"] is not None]
    scale = min(walking) if walking else 1.0
    if not walking:
        progress("  the start falls unpushed in every mode: J enters the cost unscaled")
    start = evaluate(setup, start_gains, scale)
    search = cma.CMAEvolutionStrategy(np.log(start_gains), sigma, {
        "bounds": [np.log(SEARCH_BOUNDS[0]), np.log(SEARCH_BOUNDS[1])], "seed": seed,
        "verbose": -9, "maxfevals": evaluations})
    best, history = start, []
    total = len(setup.modes) * (len(setup.pushes) + 1)
    with process_pool(workers) as pool:
        while not search.stop():
            candidates = search.ask()
            results = list(pool.map(evaluate, [setup] * len(candidates),
                                    [np.exp(z) for z in candidates],
                                    [scale] * len(candidates)))
            search.tell(candidates, [r["cost"] for r in results])
            best = min([best, *results], key=lambda r: r["cost"])
            history.append({"evaluations": int(search.result.evaluations),
                            "best_cost": best["cost"], "falls": falls(best)})
            progress(f"  {history[-1]['evaluations']:>5} simulated gain sets: best cost "
                     f"{best['cost']:.4g}, {falls(best)} of {total} runs fall "
                     f"({time.perf_counter() - begin:.0f} s)")
    return {"best": best, "start": start, "history": history,
            "wall_time": time.perf_counter() - begin, "objective_scale": scale}


@dataclass
class RobustifyResult:
    """A robust tuning, ready to write (:func:`~.tuning_output.write_tuning`): the tuned
    controller (the input file's with the best gains), metrics.json's figures (every push's
    outcome before and after, J, the search) without the provenance, the controller file's
    comment lines, and :func:`tune`'s result."""

    tuned: ControllerParameters
    metrics: dict
    comments: list[str]
    search: dict


def robustify(setup: TuningSetup, controller: ControllerParameters, evaluations: int = 600,
              workers: int | None = None, seed: int = 1, name: str | None = None,
              progress=print) -> RobustifyResult:
    """Tune the gains of ``controller`` (the file ``setup.params``, named ``name`` in the
    comments) for push survival: :func:`tune`, then the tuned file's contents."""
    layout = ParameterLayout(len(controller.kp))
    result = tune(setup, evaluations, workers, seed, progress=progress)
    g = np.array(result["best"]["gains"])
    tuned = dataclasses.replace(controller, kp=g[layout.kp], kd=g[layout.kd],
                                kp_tilt=float(g[layout.kp_tilt]),
                                kd_tilt=float(g[layout.kd_tilt]))
    pushes = ", ".join(f"{force:+g} N" for force in setup.pushes)
    modes = " and ".join(setup.modes)
    metrics = {"controller_file": setup.params, "pushes": list(setup.pushes),
               "onset": setup.onset, "modes": list(setup.modes), "cycles": setup.cycles,
               "weights_file": setup.weights, "start": result["start"],
               "tuned": result["best"], "objective_scale": result["objective_scale"],
               "search": {"method": "CMA-ES (cma), log gains", "seed": seed,
                          "evaluations": result["history"][-1]["evaluations"],
                          "wall_time": result["wall_time"], "history": result["history"]}}
    comments = [f"Gains tuned for push survival by `biogait robustify` from "
                f"{name or setup.params}:",
                f"CMA-ES over simulated pushes {pushes} at {setup.onset:g} s ({modes} torques, "
                f"{setup.cycles:g} cycles, seed {seed}). BDCs, tilt set point, reference and "
                "start state are the input file's."]
    return RobustifyResult(tuned, metrics, comments, result)
