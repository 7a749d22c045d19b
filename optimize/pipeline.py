"""The co-optimization workflow as a library call: what ``biogait optimize`` does.

    >>> from biogait.optimize.pipeline import OptimizeSettings, co_optimize, load_inputs
    >>> settings = OptimizeSettings(mesh=50)
    >>> result = co_optimize(settings, load_inputs(settings))
    >>> result.solution.objective, result.metrics["mesh_check"]["objective_change"]

In order: the guess (a simulated cycle of the start controller), the nominal solve, the
optional stages (push scenarios, balance gains, the stabilization's cut steps), the
simulation's own periodic orbit next to the collocated cycle (the start state written to
the controller file when it follows the collocated cycle to ORBIT_MATCH), the mesh check,
the written controller's walk in each controller mode (its angles, contact pattern and
peak moments; :mod:`..controller.evaluation`), and the metrics. Nothing is written: :func:`.output.write_optimization` writes a result.
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

import numpy as np

from ..controller.contact_pattern import human_pattern
from ..controller.parameters import (ControllerParameters, ParameterLayout, controller_path,
                                     load_controller, with_gains)
from ..controller.reference import FourierGait, load_fourier_csv
from ..controller.evaluation import evaluate_walk
from ..controller.ground import LEVEL, GroundModel
from ..controller.simulation import (FILE_START, MODES, TILT_LIMITS, for_subject, start_ground,
                                     tracked_reference_and_start)
from ..controller.stability import periodic_orbit
from ..anthropometry import Subject, subject_model
from ..model import GeneratedModel, load
from .balance import rebalance
from .defaults import (GUESS_CYCLE, GUESSES, HESSIANS, MAX_ITER, PRINT_EVERY, ROBUST_RAMP,
                       STABILIZE, STABLE_MODES, STABLE_TARGET)
from .guess import simulated_cycle
from .mesh_check import refined_cycle, simulated_difference
from .held_bound import held_bound_violations
from .problem import GaitProblem
from .terms import Weights
from .push_continuation import solve_with_pushes
from .solve import Solution, solve
from .stabilize import stabilize
from .weights import DEFAULT_WEIGHTS, load_weights

ORBIT_MATCH = 1.0  # deg: a simulated orbit farther from the collocated cycle is another one


class SettingsError(ValueError):
    """Settings that cannot be optimized from (the message names the file and the value)."""


@dataclass(frozen=True)
class OptimizeSettings:
    """What ``biogait optimize`` takes; the defaults are the command's.

    ``params``: the start controller, a file or a shipped controller's name (default the
    baseline; its gains, BDCs, reference and start state make the guess); ``subject``: the
    subject optimized for (:mod:`~biogait.anthropometry`; default the shipped model's);
    ``reference``: a reference file the start controller tracks instead of its own, its
    start state the reference's (e.g. one fitted for the subject); ``ground``: level or a
    slope (:mod:`~biogait.controller.ground`), the cycle's and the walks'; ``gains``:
    another controller whose gains replace its gains; ``guess``: one of
    GUESSES; ``guess_cycle``: the simulated cycle taken as the guess (default 0 from the
    file's own start state, else GUESS_CYCLE from the consistent reference's);
    ``trust_radius``: the controller and reference kept within that many times
    :meth:`.GaitProblem.confine`'s box of the guess's; ``push_directions``: the signs of
    the push scenarios of ``robust``; ``balance_gains``: (Λp_u 1/s², Λd_u 1/s) raised to in
    stages (:mod:`.balance`); ``hold_gains``: the 14 gains held at the guess's;
    ``tilt_band`` (rad): the nominal cycle's pelvis tilt range; ``ipopt``: more Ipopt
    options ("ipopt.NAME": value); ``print_every``: Ipopt's iteration lines, one per that
    many."""

    params: str | Path | None = None
    gains: str | Path | None = None
    subject: Subject | None = None
    reference: Path | None = None
    ground: GroundModel = LEVEL
    weights: Path = DEFAULT_WEIGHTS
    mesh: int = 50
    guess: str = "default"
    guess_cycle: int | None = None
    trust_radius: float | None = None
    hessian: str = HESSIANS[0]
    robust: bool = False
    push_forces: tuple[float, ...] = ROBUST_RAMP
    push_directions: tuple[float, ...] = (1.0, -1.0)
    balance_gains: tuple[float, float] | None = None
    hold_gains: bool = False
    tilt_band: tuple[float, float] = TILT_LIMITS
    stabilize: bool = STABILIZE
    stable_target: float = STABLE_TARGET
    stable_modes: tuple[str, ...] = STABLE_MODES
    max_iter: int = MAX_ITER
    print_every: int = PRINT_EVERY
    ipopt: dict = field(default_factory=dict)

    def __post_init__(self):
        if self.guess not in GUESSES:
            raise ValueError(f"guess {self.guess!r}: one of {', '.join(GUESSES)}")
        if self.hessian not in HESSIANS:
            raise ValueError(f"hessian {self.hessian!r}: one of {', '.join(HESSIANS)}")
        if not self.ground.periodic:
            raise ValueError(f"ground {self.ground.spec}: a periodic gait needs level ground "
                             "or a slope")


@dataclass(frozen=True)
class OptimizeInputs:
    """The settings' files, loaded and checked (:func:`load_inputs`)."""

    model: GeneratedModel
    start: ControllerParameters  # the start controller, with the --gains file's gains
    data: FourierGait  # the human data J tracks
    weights: Weights


@dataclass
class OptimizeResult:
    """The final problem (with its scenarios or cuts) and solution, the metrics of
    ``metrics.json`` (all but the provenance, which names the command line), and the
    comment lines of ``controller.toml``."""

    problem: GaitProblem
    solution: Solution
    metrics: dict
    comments: list[str]
    start_cycle: int  # the simulated cycle the guess was


def load_inputs(settings: OptimizeSettings) -> OptimizeInputs:
    """Load and check the settings' files, before anything is computed: a controller
    file's problems raise ControllerFileError, gains that the held-torque bound excludes
    with ``hold_gains`` raise SettingsError."""
    model = subject_model(load(), settings.subject)
    start = load_controller(controller_path(settings.params), tuple(model.actuated))
    start.start_state(model.coordinates)  # an [initial_state] that does not fit fails now
    if settings.reference is not None:
        start = replace(start, reference=load_fourier_csv(settings.reference),
                        initial_state=None, source=f"{start.source} tracking "
                        f"{settings.reference}")
    if settings.gains is not None:
        start = with_gains(start, load_controller(controller_path(settings.gains),
                                                  tuple(model.actuated)))
    layout = ParameterLayout(len(model.actuated))
    broken = (held_bound_violations(_guess_controller(start, settings)[layout.gains],
                                    tuple(model.actuated)) if settings.hold_gains else [])
    if broken:
        raise SettingsError(f"{start.source}: gains outside the held-torque bound the NLP "
                            f"keeps: {'; '.join(broken)}")
    return OptimizeInputs(model, start, load_fourier_csv(), load_weights(settings.weights))


def _guess_controller(start: ControllerParameters, settings: OptimizeSettings) -> np.ndarray:
    """The controller vector of the guess: the start's, its gains halved for "halved"."""
    c = start.vector()
    if settings.guess == "halved":
        c[ParameterLayout(len(start.joints)).gains] *= 0.5
    return c


def nominal_problem(settings: OptimizeSettings, inputs: OptimizeInputs) -> GaitProblem:
    """The NLP of the workflow's nominal solve, before any push scenario or later stage:
    regularized towards the start controller, with its gains held for ``hold_gains``."""
    layout = ParameterLayout(len(inputs.model.actuated))
    held = _guess_controller(inputs.start, settings)[layout.gains] if settings.hold_gains else None
    return GaitProblem(inputs.model, inputs.data, mesh=settings.mesh, weights=inputs.weights,
                       tilt_band=settings.tilt_band, held_gains=held,
                       prior=inputs.start.vector(), ground=settings.ground)


def nominal_guess(settings: OptimizeSettings, inputs: OptimizeInputs, problem: GaitProblem
                  ) -> tuple[np.ndarray, int]:
    """The nominal solve's guess (a decision vector of ``problem``: a simulated cycle of the
    start controller tracking the consistent reference, :func:`.guess.simulated_cycle`)
    and the number of that cycle; raises SettingsError where no guess can be made."""
    model, start_params = inputs.model, inputs.start
    reference, x_start, start_from = tracked_reference_and_start(model, start_params)
    x_start = for_subject(model, start_params, start_from, x_start, settings.subject)
    own_start = start_from == FILE_START
    layout = ParameterLayout(len(model.actuated))
    c = _guess_controller(start_params, settings)
    # the guess's cycle: of a walk from the controller file's own start, if it has one
    # (by default its first cycle, the file's own), else from the consistent reference's
    # state (by default cycle GUESS_CYCLE: the baseline needs that to settle)
    if own_start:
        cycle = settings.guess_cycle or 0
    else:
        cycle = GUESS_CYCLE if settings.guess_cycle is None else settings.guess_cycle
    walked_on = start_ground(start_params, start_from)
    if not walked_on.periodic:
        raise SettingsError(f"its [initial_state] stands on {walked_on.spec}: a guess needs "
                            "level ground or a slope")
    try:
        states = simulated_cycle(problem, start_params.vector(), reference, x_start, cycle,
                                 walked_on)
    except ValueError as err:
        raise SettingsError(str(err)) from None
    if settings.guess == "uniform":
        free = problem.free_bdc()
        c[layout.bdc] = (free / free.sum(axis=0)).T.ravel()
    if settings.trust_radius is not None:  # kept by the push stages; the cut steps have their own
        problem.confine(c, reference, settings.trust_radius)
    guess = problem.pack(states, c, reference)
    return guess, cycle


def co_optimize(settings: OptimizeSettings, inputs: OptimizeInputs,
                progress=print) -> OptimizeResult:
    """Run the workflow (module docstring); ``progress`` gets one line per stage. The result's
    ``solution.success`` says whether every solve succeeded; raises SettingsError if the
    start controller falls before its guess cycle."""

    model, start_params, data = inputs.model, inputs.start, inputs.data
    begin = time.perf_counter()
    problem = nominal_problem(settings, inputs)
    build = time.perf_counter() - begin
    progress(f"NLP: {problem.layout.size} variables, {problem.nlp['g'].shape[0]} constraints, "
             f"mesh {settings.mesh} x Radau {problem.degree}; built in {build:.1f} s")
    guess, cycle = nominal_guess(settings, inputs, problem)
    options = {"ipopt.max_iter": settings.max_iter,
               "ipopt.print_frequency_iter": settings.print_every, **settings.ipopt}
    solution = solve(problem, guess, hessian=settings.hessian, options=options,
                     build_time=build, template=start_params)
    nominal = {"status": solution.status, "iterations": solution.iterations,
               "wall_time": solution.wall_time, "function_time": solution.function_time,
               "objective": solution.objective}
    stages, balance, steps = [], [], []
    if settings.robust and solution.success:
        progress(f"nominal cycle: {solution.status}, J = {solution.objective:.5g}; adding push "
                 f"scenarios ({', '.join(f'{d:+g}' for d in settings.push_directions)}) of "
                 f"{', '.join(f'{f:g}' for f in settings.push_forces)} N in turn")
        problem, solution, stages = solve_with_pushes(
            problem, solution, forces=settings.push_forces,
            directions=settings.push_directions, progress=progress, hessian=settings.hessian,
            options=options, template=start_params)
    if settings.balance_gains is not None and solution.success:
        kp, kd = settings.balance_gains
        progress(f"J = {solution.objective:.5g}; raising the tilt gains to {kp:g} 1/s^2, "
                 f"{kd:g} 1/s, the tilt reference's oscillation keeping the balance term")
        problem, solution, balance = rebalance(problem, solution, kp, kd, progress=progress,
                                               hessian=settings.hessian, options=options,
                                               template=start_params, print_level=0)
    if settings.stabilize and solution.success:
        progress(f"J = {solution.objective:.5g}; stabilizing the simulation's orbit in "
                 f"{', '.join(settings.stable_modes)} mode (largest |multiplier| to "
                 f"{settings.stable_target:g})")
        problem, solution, steps = stabilize(problem, solution, settings.stable_target,
                                             settings.stable_modes, progress=progress,
                                             hessian=settings.hessian,
                                             options=options, template=start_params,
                                             print_level=0)
    solves = {"nominal_solve": nominal, "push_stages": stages, "balance_stages": balance,
              "stabilize_steps": [asdict(step) for step in steps],
              "total_iterations": sum(part["iterations"] for part in [nominal, *stages, *balance])
              + sum(step.iterations for step in steps),
              "total_ipopt_time": sum(part["wall_time"] for part in [nominal, *stages, *balance])
              + sum(step.wall_time for step in steps)}
    if not solution.success:
        return OptimizeResult(problem, solution, solves, [], cycle)
    metrics = _solution_metrics(settings, inputs, problem, solution, cycle, solves)
    solution, start_on = _start_on_the_orbit(problem, solution, metrics, progress,
                                             settings.subject)
    check = refined_cycle(problem, solution)
    metrics["mesh_check"] = check
    worst = max(check["largest_difference_deg"], key=check["largest_difference_deg"].get)
    if check["status"] == "Solve_Succeeded":
        progress(f"mesh check, the controller held on {check['mesh']} intervals: J = "
                 f"{check['objective']:.5g} ({check['objective_change']:+.1%}); the cycles "
                 f"differ by up to {check['largest_difference_deg'][worst]:.2f} deg ({worst})")
    else:
        progress(f"mesh check: the controller held on {check['mesh']} intervals has no periodic "
                 f"cycle next to the collocated one (Ipopt {check['status']}): the mesh does "
                 "not resolve this gait")
    human = human_pattern(model, data)
    metrics["human_contact_pattern"] = human.as_dict()
    metrics["walks"] = {}
    for mode in MODES:  # the written controller as `biogait simulate` runs it
        walk = evaluate_walk(model, solution.controller, data, mode)
        metrics["walks"][mode] = walk.as_dict()
        progress(walk.describe(human))
    comments = _comments(settings, problem, solution, cycle, start_on, steps, inputs.weights)
    if steps:
        kept = [step for step in steps if step.kept]
        metrics["stabilized_multipliers"] = kept[-1].after if kept else steps[0].before
    return OptimizeResult(problem, solution, metrics, comments, cycle)


def _solution_metrics(settings: OptimizeSettings, inputs: OptimizeInputs, problem: GaitProblem,
                      solution: Solution, cycle: int, solves: dict) -> dict:
    """The solution's part of metrics.json: status, J and its terms, the settings, the
    ``solves`` (each stage's iterations and time), speed and the distances of the cycle and
    of the reference from the data."""
    model, data, weights = inputs.model, inputs.data, inputs.weights
    joints = model.actuated
    fine = np.linspace(0, data.period, 1121)[:-1]
    moved = np.rad2deg(solution.controller.reference.select(joints).sample(fine)
                       - data.select(joints).sample(fine))
    collocated = np.rad2deg(solution.states[model.actuated_index]
                            - data.select(joints).sample(solution.times))
    return {
        "status": solution.status, "iterations": solution.iterations,
        "wall_time": solution.wall_time, "build_time": solution.build_time,
        "objective": solution.objective, "regularization": solution.regularization,
        "tracking_deg2": solution.tracking,
        "energy_W": solution.energy, "contact_bw2": solution.contact,
        "constraint_violation": solution.constraint_violation,
        "weights": vars(weights), "mesh": settings.mesh, "degree": problem.degree,
        "tilt_band_deg": np.rad2deg(problem.tilt_band).round(6).tolist(),
        "hessian": settings.hessian, "guess": settings.guess,
        "hold_gains": settings.hold_gains, "guess_cycle": cycle,
        "trust_radius": settings.trust_radius,
        "scenarios": [vars(s) for s in problem.scenarios], **solves,
        "mean_speed": float(solution.states[model.forward_index, -1] / data.period),
        "collocated_rmse_deg": dict(zip(joints, np.sqrt(np.mean(collocated ** 2, axis=1))
                                        .round(4).tolist())),
        "reference_from_data_rmse_deg": dict(zip(joints, np.sqrt(np.mean(moved ** 2, axis=1))
                                                 .round(4).tolist())),
        "model": model.name, "model_file_sha256": model.manifest["model_file_sha256"],
        "subject": settings.subject and vars(settings.subject),
        "ground": settings.ground.spec,
    }


def _start_on_the_orbit(problem: GaitProblem, solution: Solution, metrics: dict, progress,
                        subject: Subject | None):
    """The solution with its controller's start state on the simulation's own periodic orbit
    next to the collocated cycle, when Newton finds one that the simulation follows to
    ORBIT_MATCH; else on the collocated start. The collocation's discretization error
    (largest at the impacts) leaves its start a little off the orbit. Adds the orbit and
    the choice to ``metrics``; the start state records the ground and the ``subject`` it
    was made for. Returns (solution, a phrase saying where it starts)."""
    model = problem.model
    c_opt, ref_opt = solution.controller.vector(), solution.controller.reference
    x_collocated = x_start = solution.states[:, 0]
    on_orbit = False
    level = problem.ground == LEVEL  # the orbit search runs on level ground
    orbit = periodic_orbit(model, x_collocated, c_opt, ref_opt) if level else None
    start_on = ("the collocated cycle's start (no periodic orbit of the simulation next to it)"
                if level else "the collocated cycle's start")
    if orbit is not None:
        x_star, newton_iterations = orbit.states[0], orbit.iterations
        multipliers = np.abs(orbit.multipliers)
        metrics["simulated_orbit"] = {
            "cycles": orbit.cycles, "newton_iterations": newton_iterations,
            "residual": orbit.residual,
            "distance_from_collocated_start": float(np.abs(x_star - x_collocated).max()),
            "largest_floquet_multiplier": float(multipliers[0])}
        progress(f"the simulation's periodic orbit: {newton_iterations} Newton iterations, "
                 f"{np.abs(x_star - x_collocated).max():.3g} from the collocated start; "
                 f"largest Floquet multiplier {multipliers[0]:.3g}")
        difference = simulated_difference(problem, solution, x_star)
        metrics["simulation_vs_collocation_deg"] = difference
        if "fell_at" in difference:
            progress(f"from the orbit's start the simulation falls at "
                     f"{difference['fell_at']:.3f} s")
        else:
            worst = max(difference, key=difference.get)
            progress(f"simulated from there, the cycle differs from the collocated one by up "
                     f"to {difference[worst]:.2f} deg ({worst})")
        if "fell_at" not in difference and max(difference.values()) <= ORBIT_MATCH:
            x_start, on_orbit = x_star, True
            start_on = ("the simulation's periodic orbit next to the collocated cycle (Newton "
                        "on the continuous-mode one-cycle map; metrics.json says how far)")
        else:
            start_on = (f"the collocated cycle's start: the simulation's periodic orbit Newton "
                        f"found is another cycle (more than {ORBIT_MATCH:g} deg from it)")
    n = model.n_coordinates
    solution.controller = replace(solution.controller, initial_state={
        "q": dict(zip(model.coordinates, x_start[:n].tolist())),
        "qd": dict(zip(model.coordinates, x_start[n:].tolist())),
        **({} if level else {"ground": problem.ground.spec}),
        **({} if subject is None else {"subject": subject.spec})})
    metrics["initial_state"] = "orbit" if on_orbit else "collocated"
    return solution, start_on


def _comments(settings: OptimizeSettings, problem: GaitProblem, solution: Solution, cycle: int,
              start_on: str, steps: list, weights: Weights) -> list[str]:
    """The comment lines of the written controller.toml: how it was made."""
    comments = [
        f"Controller co-optimized by `biogait optimize` (Ipopt {solution.status}, "
        f"{solution.iterations} iterations): mesh {settings.mesh} x Radau {problem.degree}, "
        f"weights tracking {weights.tracking:g}/deg^2, energy {weights.energy:g}/W, contact "
        f"{weights.contact:g}/BW^2;",
        f"started from {settings.params or 'baseline'}"  # as given: no installation's path
        + (f" with the gains of {settings.gains}" if settings.gains else "")
        + f" ({settings.guess} guess, cycle {cycle} of its walk"
        + (f", within trust radius {settings.trust_radius:g} of it"
           if settings.trust_radius else "")
        + f"). J = {solution.objective:.6g} "
        f"(J_TE {solution.tracking:.4g} deg^2, J_ME {solution.energy:.4g} W, J_GRF "
        f"{solution.contact:.3g} BW^2).",
        "Gains as in baseline.toml; [reference] is the optimized reference the controller "
        f"tracks; [initial_state] is {start_on}"
        + (f", on the ground {settings.ground.spec}" if settings.ground != LEVEL else "")
        + (f"; subject {settings.subject.spec} (m, kg; de Leva's table)"
           if settings.subject else "") + ".",
    ]
    if steps:
        kept = [step for step in steps if step.kept]
        final = kept[-1].after if kept else steps[0].before
        first = steps[0].before
        comments.append(f"Stabilized in {len(steps)} cut steps ({len(kept)} kept): largest "
                        "Floquet multiplier " + ", ".join(
                            f"{mode} {first[mode]:.3g} -> {final[mode]:.3g}" if mode in first
                            else f"{mode} (no orbit at first) -> {final[mode]:.3g}"
                            for mode in final) + ".")
    return comments
