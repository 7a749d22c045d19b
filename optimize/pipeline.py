"""What ``biogait optimize`` does, as a library call: the gait first, then its reference.

    >>> from biogait.optimize.pipeline import OptimizeSettings, load_inputs, optimize_gait
    >>> settings = OptimizeSettings()
    >>> result = optimize_gait(settings, load_inputs(settings))
    >>> result.solution.iterations, result.figures["objective"]

In order: the guess (a cycle of the ``params`` controller's walk, :mod:`.gait.guess`), the
gait problem's smoothing stages (:mod:`.gait.solve`), the gait's figures
(:mod:`.gait.report`), the exact gait (the base's periodic response to the collocated
joints, :mod:`~biogait.controller.exact_gait`), the reference that makes the controller walk
it (:mod:`~biogait.controller.derived_reference`, the controller's gains and balance
coefficients kept), the mesh check (:mod:`.gait.mesh_check`), how far the closed loop strays
from the gait over a cycle, and the controller's walk in each mode. Nothing is written:
:func:`.output.write_optimize_result` writes a result.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from ..anthropometry import PAPER_SUBJECT, Subject, subject_model
from ..controller.contact_pattern import human_pattern
from ..controller.derived_reference import derived_reference, following_error, knot_count
from ..controller.evaluation import evaluate_walk
from ..controller.exact_gait import ExactGait, ExactGaitError, exact_gait
from ..controller.ground import LEVEL, GroundModel
from ..controller.limits import angle_rows_problem
from ..controller.parameters import ControllerParameters, controller_path, load_controller
from ..controller.reference import (
    CONSISTENT_REFERENCE,
    FourierGait,
    SplineGait,
    load_fourier_csv,
    model_gait,
)
from ..controller.simulation import (
    MODES,
    file_start_state,
    for_subject,
    lift_onto,
    start_ground,
    tracked_reference_and_start,
)
from ..model import GeneratedModel, load
from ..model_spec import load_from
from .controller_problem import ControllerProblem
from .controller_search import ControllerSearch, search_controller
from .defaults import (
    CHECK_MESH,
    EVALUATIONS,
    GUESS_CYCLE,
    GUESSES,
    MAX_ITER,
    MESH,
    PRINT_EVERY,
    SEED,
)
from .gait.guess import GuessError, data_cycle, perturbed, walked_cycle
from .gait.mesh_check import MeshCheckThread
from .gait.problem import GaitProblem
from .gait.report import gait_figures
from .gait.solve import GaitSolution, solve_gait
from .gait.transcription import GaitCollocation
from .weights import DEFAULT_WEIGHTS, load_weights


@dataclass(frozen=True)
class OptimizeSettings:
    """What ``biogait optimize`` takes; the defaults are the command's.

    ``params``: the controller (a file or a shipped controller's name; default the baseline)
    whose walk is the guess and whose gains and balance coefficients the derived reference
    is for; ``model``: the model (a name or model file,
    :func:`~biogait.model_spec.load_from`; default the default model); ``subject``: the
    subject (:mod:`~biogait.anthropometry`; default the shipped model's); ``ground``: level
    or a slope; ``weights``: the objective's weights file; ``mesh``: collocation intervals;
    ``check_mesh``: the mesh check's (0: none); ``guess``: one of GUESSES (the walk's cycle,
    or it perturbed); ``guess_cycle``: which cycle; ``max_iter``: Ipopt's limit per stage;
    ``ipopt``: more Ipopt options ("ipopt.NAME": value); ``print_every``: Ipopt's iteration
    lines, one per that many (0: none); ``robust``: then the controller for the gait
    (:mod:`.controller_problem`), from the ``params`` controller, over ``evaluations``
    candidates with ``seed`` on ``workers`` processes (default one per core)."""

    params: str | Path | None = None
    model: str | Path | None = None
    subject: Subject | None = None
    ground: GroundModel = LEVEL
    weights: Path = DEFAULT_WEIGHTS
    mesh: int = MESH
    check_mesh: int = CHECK_MESH
    guess: str = GUESSES[0]
    guess_cycle: int = GUESS_CYCLE
    max_iter: int = MAX_ITER
    print_every: int = PRINT_EVERY
    ipopt: dict = field(default_factory=dict)
    robust: bool = False
    evaluations: int = EVALUATIONS
    seed: int = SEED
    workers: int | None = None

    def __post_init__(self):
        if self.guess not in GUESSES:
            raise ValueError(f"guess {self.guess!r}: one of {', '.join(GUESSES)}")
        if not self.ground.periodic:
            raise ValueError(
                f"ground {self.ground.spec}: a periodic gait needs level ground or a slope"
            )

    def ipopt_options(self) -> dict:
        options = {"ipopt.max_iter": self.max_iter, **self.ipopt}
        if self.print_every:
            options.update({"ipopt.print_level": 5, "ipopt.print_frequency_iter": self.print_every})
        return options


@dataclass(frozen=True)
class OptimizeInputs:
    """The settings' files, loaded and checked (:func:`load_inputs`)."""

    model: GeneratedModel
    controller: ControllerParameters
    data: FourierGait  # the human data
    weights: dict[str, float]


@dataclass
class OptimizeResult:
    """The problem, its collocation and solution, the gait's figures, the exact gait, the
    controller with the derived reference and the gait's start, the mesh check (None
    without one), metrics.json's figures (all but the provenance) with the controller
    file's comments, and the failure (None if every step succeeded)."""

    problem: GaitProblem
    collocation: GaitCollocation
    solution: GaitSolution
    figures: dict
    controller: ControllerParameters | None = None
    exact: ExactGait | None = None
    mesh_check: dict | None = None
    failure: str | None = None  # why no controller came of it (a failed step), in words
    search: ControllerSearch | None = None  # the controller search (robust), if run
    metrics: dict = field(default_factory=dict)
    comments: list[str] = field(default_factory=list)


def load_inputs(settings: OptimizeSettings) -> OptimizeInputs:
    """Load and check the settings' files before anything is computed: a bad controller or
    weights file raises a one-line ControllerFileError."""
    model = subject_model(load_from(settings.model), settings.subject)
    controller = load_controller(controller_path(settings.params), model)
    file_start_state(model, controller)  # an [initial_state] out of its ranges fails now
    return OptimizeInputs(model, controller, model_gait(model), load_weights(settings.weights))


def gait_guess(
    collocation: GaitCollocation, inputs: OptimizeInputs, settings: OptimizeSettings
) -> tuple[np.ndarray, str]:
    """Ipopt's z̃ to start from and where it came from, in words: cycle ``guess_cycle`` of
    the controller's walk on the problem's model and ground; if that walk falls, the same
    cycle on the shipped model and level ground, its translations scaled by the subjects'
    heights and raised along the slope."""
    problem, controller = collocation.problem, inputs.controller
    model, ground = problem.model, problem.ground
    if settings.guess == "data":
        base = load_fourier_csv(CONSISTENT_REFERENCE)
        states, accelerations = _fitted(
            problem,
            settings,
            *data_cycle(replace(problem, model=load(), ground=LEVEL), collocation.times, base),
        )
        return (
            collocation.pack(states, accelerations),
            "the human data's joint angles on the shipped consistent reference's base",
        )
    reference, x0, start_from = tracked_reference_and_start(model, controller)
    x0 = lift_onto(
        model,
        for_subject(model, controller, start_from, x0, settings.subject),
        ground,
        start_ground(controller, start_from),
    )
    try:
        states, accelerations = walked_cycle(
            problem, collocation.times, controller, reference, x0, settings.guess_cycle
        )
        source = f"cycle {settings.guess_cycle} of the {_name(settings)} controller's walk"
    except GuessError:
        states, accelerations = _shipped_walk(collocation, inputs, settings)
        source = (
            f"cycle {settings.guess_cycle} of the {_name(settings)} controller's walk "
            "on the shipped model and level ground, scaled and raised"
        )
    if settings.guess == "perturbed":
        states, accelerations = perturbed(states, accelerations)
        source += ", perturbed"
    return collocation.pack(states, accelerations), source


def _name(settings: OptimizeSettings) -> str:
    return str(settings.params or "baseline")


def _shipped_walk(
    collocation: GaitCollocation, inputs: OptimizeInputs, settings: OptimizeSettings
) -> tuple[np.ndarray, np.ndarray]:
    problem = collocation.problem
    shipped = replace(problem, model=load(), ground=LEVEL)
    controller = inputs.controller
    reference, x0, _ = tracked_reference_and_start(shipped.model, controller)
    states, accelerations = walked_cycle(
        shipped, collocation.times, controller, reference, x0, settings.guess_cycle
    )
    return _fitted(problem, settings, states, accelerations)


def _fitted(
    problem: GaitProblem, settings: OptimizeSettings, states: np.ndarray, accelerations: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """A motion of the shipped model on level ground made a guess for ``problem``: its
    translations scaled by the subject's height over the shipped model's, and raised along
    the problem's slope."""
    model = problem.model
    scale = (settings.subject.height / PAPER_SUBJECT.height) if settings.subject else 1.0
    tx, ty, n = model.forward_index, model.height_index, model.n_coordinates
    for row in (tx, ty, n + tx, n + ty):
        states[row] *= scale
    accelerations[[tx, ty]] *= scale
    states[ty] += problem.ground.grade(0.0) * states[tx]
    states[n + ty] += problem.ground.grade(0.0) * states[n + tx]
    return states, accelerations


def optimize_gait(
    settings: OptimizeSettings, inputs: OptimizeInputs, progress=print
) -> OptimizeResult:
    """The workflow of the module docstring; ``progress(text)`` hears of each step."""
    clock = time.perf_counter()
    problem = GaitProblem(inputs.model, inputs.data, settings.ground, inputs.weights)
    collocation = GaitCollocation(problem, settings.mesh)
    guess, source = gait_guess(collocation, inputs, settings)
    progress(
        f"the gait on {settings.mesh} intervals from {source}; smoothing stages "
        f"{', '.join(f'{e:g}' for e in problem.smoothing_stages)} W"
    )
    options = settings.ipopt_options()
    solution = solve_gait(collocation, guess, options, progress=progress)
    figures = gait_figures(collocation, solution.scaled, solution.smoothing)
    result = OptimizeResult(problem, collocation, solution, figures)
    result.metrics = {"guess": source, "solve": _solve_metrics(solution), "gait": figures}
    if not solution.success:
        result.failure = f"Ipopt {solution.status} after {solution.iterations} iterations"
        return result
    progress("the exact gait: the base's periodic response to the collocated joints")
    try:
        result.exact = exact_gait_of(result, inputs.controller)
    except ExactGaitError as error:
        result.failure = f"no exact gait near the collocated one: {error}"
        return result
    result.metrics["exact_gait"] = exact_gait_figures(result)
    controller = inputs.controller
    check = None
    if settings.check_mesh:
        progress(
            f"the mesh check on {settings.check_mesh} intervals"
            + (", beside the controller search" if settings.robust else "")
        )
        check = MeshCheckThread(
            collocation,
            solution,
            settings.check_mesh,
            {**options, "ipopt.print_level": 0},
            progress,
        )
    if settings.robust:
        progress(
            f"the controller for the gait: CMA-ES over {settings.evaluations} "
            f"controllers from the {_name(settings)} one, each simulated unpushed in "
            "both modes and pushed"
        )
        result.search = search_controller(  # the check's thread starts once the pool is up
            ControllerProblem(result.exact, controller),
            controller,
            settings.evaluations,
            settings.workers,
            settings.seed,
            progress,
            check.start if check else None,
        )
        result.metrics["controller_search"] = search_figures(result.search)
        controller = result.search.controller
    if check is not None:
        result.mesh_check = check.result()  # runs it here if no search ran beside it
        result.metrics["mesh_check"] = {
            k: v for k, v in result.mesh_check.items() if k != "solution"
        }
    controller = with_derived_reference(result, controller, settings)
    problem_of_reference = angle_rows_problem(controller.reference)
    if problem_of_reference:  # a file load_controller would refuse: none is written
        result.failure = f"the derived reference: {problem_of_reference}"
        return result
    result.controller = controller
    following = {
        mode: following_error(
            problem.model,
            controller,
            controller.reference,
            result.exact.at,
            problem.period,
            mode,
            problem.ground,
        )
        for mode in MODES
    }
    walks = {}
    for mode in MODES:
        walk = evaluate_walk(problem.model, controller, inputs.data, mode)
        progress(walk.describe(human_pattern(problem.model, inputs.data)))
        walks[mode] = walk.as_dict()
    result.metrics.update(
        {
            "derived_reference": {
                "knots": controller.reference.knots,
                "following_cycle_deg": {
                    mode: {key: _jsonable(value) for key, value in f.items()}
                    for mode, f in following.items()
                },
            },
            "walks": walks,
            "human_contact_pattern": human_pattern(problem.model, inputs.data).as_dict(),
            "wall_time": time.perf_counter() - clock,
        }
    )
    result.comments = _comments(result, settings, source)
    return result


def exact_gait_of(result: OptimizeResult, controller: ControllerParameters) -> ExactGait:
    """The exact periodic motion of the collocated gait (:mod:`~biogait.controller.exact_gait`):
    its joints the spline through the collocated joints at the derived reference's knots,
    its base the periodic response to them, started from the collocated base."""
    problem, collocation, solution = result.problem, result.collocation, result.solution
    model, period = problem.model, problem.period
    knots = knot_count(period)
    states = collocation.interpolate(solution.states, np.arange(knots) * period / knots)
    joints = SplineGait.through(model.actuated, states[model.actuated_index], period)
    return exact_gait(model, joints, solution.states[:, 0], controller, problem.ground)


def exact_gait_figures(result: OptimizeResult) -> dict:
    """How far the exact gait is from the collocated one (the largest distance over the
    cycle: joints and tilt deg, pelvis ty mm, the stride %) and its Newton solve."""
    exact, model = result.exact, result.problem.model
    collocated = result.collocation.interpolate(result.solution.states, exact.times)
    a, tilt, tx, ty = (
        model.actuated_index,
        model.tilt_index,
        model.forward_index,
        model.height_index,
    )
    stride = exact.states[tx, -1] - exact.states[tx, 0]
    collocated_stride = collocated[tx, -1] - collocated[tx, 0]
    return {
        "newton_iterations": exact.iterations,
        "residual": exact.residual,
        "base_multipliers": exact.base_multipliers.tolist(),
        "joints_from_collocated_deg": dict(
            zip(
                model.actuated,
                np.rad2deg(np.abs(exact.states[a] - collocated[a]).max(axis=1)).tolist(),
            )
        ),
        "tilt_from_collocated_deg": float(
            np.rad2deg(np.abs(exact.states[tilt] - collocated[tilt]).max())
        ),
        "height_from_collocated_mm": float(1e3 * np.abs(exact.states[ty] - collocated[ty]).max()),
        "stride_change_percent": float(100 * (stride / collocated_stride - 1)),
    }


def search_figures(search: ControllerSearch) -> dict:
    """metrics.json's account of a controller search: its budget, seed and time, the
    start's and the best's evaluations, and the history."""
    return {
        "method": "CMA-ES (cma) over simulations, optimize/controller_problem.py",
        "evaluations": search.evaluations,
        "seed": search.seed,
        "wall_time": search.wall_time,
        "start": search.start,
        "best": search.best,
        "history": search.history,
    }


def with_derived_reference(
    result: OptimizeResult, controller: ControllerParameters, settings: OptimizeSettings
) -> ControllerParameters:
    """``controller`` with the reference that walks the exact gait and the gait's start as
    its [initial_state] (its ground and subject recorded)."""
    problem, exact = result.problem, result.exact
    model = problem.model
    states = exact.knot_states(knot_count(problem.period))
    reference = derived_reference(model, states, problem.period, controller, problem.ground)
    n = model.n_coordinates
    start = exact.start
    initial = {
        "q": dict(zip(model.coordinates, start[:n].tolist())),
        "qd": dict(zip(model.coordinates, start[n:].tolist())),
    }
    if problem.ground.spec != "level":
        initial["ground"] = problem.ground.spec
    if settings.subject is not None:
        initial["subject"] = settings.subject.spec
    return replace(controller, reference=reference, initial_state=initial)


def _solve_metrics(solution: GaitSolution) -> dict:
    return {
        "status": solution.status,
        "success": solution.success,
        "iterations": solution.iterations,
        "wall_time": solution.wall_time,
        "stages": [vars(stage) for stage in solution.stages],
    }


def _jsonable(value):
    return value.tolist() if isinstance(value, np.ndarray) else value


def _comments(result: OptimizeResult, settings: OptimizeSettings, source: str) -> list[str]:
    solution, figures, search = result.solution, result.figures, result.search
    if search is None:
        controller = f"the gains and balance coefficients are the {_name(settings)} controller's"
    else:
        controller = (
            f"the gains, balance coefficients and tilt set point are CMA-ES's best "
            f"of {search.evaluations} controllers simulated on that gait, unpushed "
            f"and pushed (optimize/controller_problem.py, from the "
            f"{_name(settings)} controller, seed {search.seed})"
        )
    return [
        f"The gait of `biogait optimize` ({solution.status} in {solution.iterations} Ipopt "
        f"iterations over the smoothing stages, mesh {settings.mesh}, from {source}), J = "
        f"{figures['objective']:.5g}; {controller}; the [reference] the one under which "
        "they walk the gait (controller/derived_reference.py), the [initial_state] the "
        "gait's start."
    ]
