"""The demo workflow: the co-optimization, the push branch, and the controllers compared.

:func:`run_demo` writes one result folder per step into ``out``, each as its command
writes it:

1. ``optimize-GUESS``: :func:`~.pipeline.co_optimize` from each of ``guesses`` (a guess
   that fails is left out), the lowest J kept;
2. ``refit-0``: the optimum's gait refit to the gains of ``refit_gains`` (held gains, the
   BDCs, tilt set point and reference free), unless ``refit_gains`` is None;
3. ``rounds`` times: ``robustify-K``, the gains tuned for pushes
   (:func:`~.robust_tuning.robustify`), and ``refit-K``, the gait refit to them on
   ``refit_mesh`` from the tuned gains' settled gait, within ``refit_radius`` of it;
4. ``NAME`` and ``NAME-continuous``: the baseline, the optimum, the last tuning and the
   last refit simulated for :data:`CYCLES` cycles under :data:`PUSH`, in both controller
   modes, with their figures.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from ..atomic import ResultFolder
from ..controller.evaluation import simulate_controller
from ..controller.parameters import BASELINE, controller_path, load_controller
from ..controller.reference import CONSISTENT_REFERENCE, load_fourier_csv
from ..controller.results import write_simulation
from ..controller.simulation import MODES, Push, tracked_reference_and_start
from ..model import load
from . import defaults
from .output import write_optimize_result
from .pipeline import OptimizeSettings, co_optimize, load_inputs
from .robust_tuning import TuningSetup, robustify
from .tuning_output import write_tuning_result

CYCLES = 6  # gait cycles of the comparison's simulations
PUSH = Push(150.0, 1.5, 0.2)  # the paper's push of the comparison: N forward, at s, for s


@dataclass(frozen=True)
class DemoSettings:
    """What ``biogait demo`` takes; the defaults are the command's. ``mesh``: the
    optimization's and the first refit's intervals; ``robust``: optimize with the push
    scenarios; ``refit_gains``: a controller file or shipped name whose gains the optimum's
    gait is first refit to, where the tuning starts (None: the tuning starts from the
    optimum); ``evaluations``: gain sets per tuning; ``refit_radius``: the trust radius of
    the refits to tuned gains (0: none)."""

    guesses: tuple[str, ...] = ("default",)
    mesh: int = 50
    robust: bool = False
    refit_gains: str | None = "robust"
    rounds: int = defaults.DEMO_ROUNDS
    evaluations: int = 600
    refit_mesh: int = defaults.REFIT_MESH
    refit_radius: float = defaults.REFIT_RADIUS

    def __post_init__(self):
        unknown = [guess for guess in self.guesses if guess not in defaults.GUESSES]
        if not self.guesses or unknown:
            raise ValueError(f"guesses: a list of {', '.join(defaults.GUESSES)}, not "
                             f"{', '.join(self.guesses) or 'none'}")


@dataclass
class DemoResult:
    """Every step's metrics.json: ``solves`` by guess (the failed ones absent) and the
    ``best`` guess; ``rounds``, a (tuning or None for refit-0, refit) pair per refit;
    ``runs``, the comparison's simulations by folder name, for each of ``controllers``."""

    solves: dict[str, dict]
    best: str
    rounds: list[tuple[dict | None, dict]]
    runs: dict[str, dict]
    controllers: tuple[str, ...]


class DemoFailed(RuntimeError):
    """A step of the demo did not succeed; the message names it."""


def run_demo(settings: DemoSettings, out: Path, argv: list[str], progress=print
             ) -> DemoResult:
    """Run the demo's steps (module docstring) into the existing folder ``out``; ``argv``
    is the command line recorded in every step's provenance. Raises :class:`DemoFailed`
    when no guess converges or a refit fails."""
    out = Path(out)
    solves = {}
    for guess in settings.guesses:
        metrics = _optimize(OptimizeSettings(guess=guess, mesh=settings.mesh,
                                             robust=settings.robust),
                            out / f"optimize-{guess}", argv, progress)
        if metrics is not None:
            solves[guess] = metrics
    if not solves:
        raise DemoFailed("no guess converged")
    best = min(solves, key=lambda guess: solves[guess]["objective"])
    optimum = out / f"optimize-{best}" / "controller.toml"
    params, rounds, tuned = optimum, [], None
    if settings.refit_gains is not None:
        params, fit = _refit(OptimizeSettings(params=optimum, gains=settings.refit_gains,
                                              mesh=settings.mesh, **_HELD),
                             out / "refit-0", argv, progress)
        rounds.append((None, fit))
    for k in range(1, settings.rounds + 1):  # gains for pushes, then the gait refit to them
        tuned, tuning = _robustify(params, settings.evaluations, out / f"robustify-{k}", argv,
                                   progress)
        # from the tuned gains' settled gait: the tuning keeps its input's start state
        params, fit = _refit(OptimizeSettings(params=tuned, mesh=settings.refit_mesh,
                                              guess_cycle=defaults.GUESS_CYCLE,
                                              trust_radius=settings.refit_radius or None,
                                              **_HELD),
                             out / f"refit-{k}", argv, progress)
        rounds.append((tuning, fit))
    controllers = {"baseline": BASELINE, "optimized": optimum}
    if tuned is not None:
        controllers["robust"] = tuned
    if rounds:
        controllers["refit"] = params
    runs = _compare(controllers, out, argv)
    return DemoResult(solves, best, rounds, runs, tuple(controllers))


# the refits: the gains held, with MUMPS's pivot tolerance for held gains
_HELD = {"hold_gains": True, "ipopt": {"ipopt.mumps_pivtol": defaults.HELD_PIVTOL}}


def _step_folder(path: Path, argv: list[str]) -> ResultFolder:
    """The result folder of one step, inside the demo's own."""
    return ResultFolder(path, "--out", (), command=" ".join(["biogait", *argv]))


def _optimize(settings: OptimizeSettings, folder: Path, argv, progress) -> dict | None:
    """One co-optimization written into ``folder``; its metrics, None if Ipopt failed."""
    inputs = load_inputs(settings)
    result = co_optimize(settings, inputs, progress=progress)
    if not result.solution.success:
        progress(f"{folder.name}: Ipopt {result.solution.status} after "
                 f"{result.solution.iterations} iterations; left out")
        return None
    with _step_folder(folder, argv) as step:
        write_optimize_result(step.path, result, settings, inputs, argv)
    return result.metrics


def _refit(settings: OptimizeSettings, folder: Path, argv, progress) -> tuple[Path, dict]:
    """A refit written into ``folder``: its controller file and metrics."""
    metrics = _optimize(settings, folder, argv, progress)
    if metrics is None:
        raise DemoFailed(f"the refit {folder.name} did not converge")
    return folder / "controller.toml", metrics


def _robustify(params: Path, evaluations: int, folder: Path, argv, progress
               ) -> tuple[Path, dict]:
    """The gains of ``params`` tuned for pushes, written into ``folder``: its controller
    file and metrics."""
    model = load()
    controller = load_controller(params, tuple(model.actuated))
    setup = TuningSetup(str(params))
    progress(f"robust tuning of {params}: {evaluations} gain sets")
    tuning = robustify(setup, controller, evaluations, name=str(params), progress=progress)
    with _step_folder(folder, argv) as step:
        write_tuning_result(step.path, tuning, setup, model, argv)
    return folder / "controller.toml", tuning.metrics


def _compare(controllers: dict[str, Path], out: Path, argv) -> dict[str, dict]:
    """Each controller simulated under :data:`PUSH` in both modes, from its own start
    state, written into ``out/NAME`` (held) and ``out/NAME-continuous``; their metrics by
    folder name."""
    model, data = load(), load_fourier_csv()
    runs = {}
    for name, path in controllers.items():
        controller = load_controller(path, tuple(model.actuated))
        reference, x0, start_from = tracked_reference_and_start(model, controller)
        own = controller.reference is not None
        for mode in MODES:
            folder = out / (name + ("" if mode == "held" else "-continuous"))
            result = simulate_controller(model, controller, reference, x0, CYCLES, data,
                                         mode, PUSH)
            result.summary.update({
                "reference": f"{name} [reference]" if own else "consistent",
                "controller_file": str(path), "initial_state_from": start_from})
            with _step_folder(folder, argv) as step:
                write_simulation(step.path, result, {
                    "controller": path, "reference": path if own else CONSISTENT_REFERENCE},
                    argv, f"{name} controller, {mode} torques")
            runs[folder.name] = result.summary
    return runs


def check_refit_gains(settings: DemoSettings) -> Path | None:
    """The refit gains' controller file, loaded now so that a bad one is refused before
    the solves; None without one."""
    if settings.refit_gains is None:
        return None
    path = controller_path(settings.refit_gains)
    load_controller(path, tuple(load().actuated))
    return path
