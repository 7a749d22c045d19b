"""The demo workflow: the gait and its controller, then the controllers compared under the
paper's push.

:func:`run_demo` writes one result folder per step into ``out``, each as its command
writes it:

1. ``optimize``: :func:`~.pipeline.optimize_gait` with the defaults and ``robust`` (the
   gait, then the controller for it: gains, balance coefficients and tilt set point chosen
   by simulated pushes, :mod:`.controller_problem`), without the mesh check (``biogait
   optimize`` runs it);
2. ``NAME`` and ``NAME-continuous``: the baseline and that controller simulated for
   :data:`CYCLES` cycles under :data:`PUSH`, in both controller modes, with their figures.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from ..atomic import ResultFolder
from ..controller.evaluation import simulate_controller, write_simulation
from ..controller.parameters import BASELINE, load_controller
from ..controller.reference import CONSISTENT_REFERENCE, model_gait
from ..controller.simulation import MODES, Push, for_subject, tracked_reference_and_start
from .output import write_optimize_result
from .pipeline import OptimizeSettings, load_inputs, optimize_gait

CYCLES = 6  # gait cycles of the comparison's simulations
PUSH = Push(150.0, 1.5, 0.2)  # the paper's push of the comparison: N forward, at s, for s


@dataclass(frozen=True)
class DemoSettings:
    """What ``biogait demo`` takes; the defaults are the command's: ``optimize``, the
    settings of its optimization."""

    optimize: OptimizeSettings = OptimizeSettings(robust=True, check_mesh=0)


@dataclass
class DemoResult:
    """The optimization's metrics, and the comparison's simulations by folder name for each
    of ``controllers``."""

    optimize: dict
    runs: dict[str, dict]
    controllers: tuple[str, ...]


class DemoFailed(RuntimeError):
    """A step of the demo did not succeed; the message names it."""


def run_demo(settings: DemoSettings, out: Path, argv: list[str], progress=print) -> DemoResult:
    """Run the demo's steps (module docstring) into the existing folder ``out``; ``argv``
    is the command line recorded in every step's provenance. Raises :class:`DemoFailed`
    when the optimization fails."""
    out = Path(out)
    inputs = load_inputs(settings.optimize)
    result = optimize_gait(settings.optimize, inputs, progress)
    if result.failure:
        raise DemoFailed(f"the gait: {result.failure}")
    with _step_folder(out / "optimize", argv) as step:
        write_optimize_result(step.path, result, settings.optimize, inputs, argv)
    controllers = {"baseline": BASELINE, "robust": out / "optimize" / "controller.toml"}
    runs = _compare(inputs.model, settings.optimize.subject, controllers, out, argv)
    return DemoResult(result.metrics, runs, tuple(controllers))


def _step_folder(path: Path, argv: list[str]) -> ResultFolder:
    """The result folder of one step, inside the demo's own."""
    return ResultFolder(path, "--out", (), command=" ".join(["biogait", *argv]))


def _compare(model, subject, controllers: dict[str, Path], out: Path, argv) -> dict[str, dict]:
    """Each controller simulated on ``model`` (``subject``'s, None: the shipped one's) under
    :data:`PUSH` in both modes, from its own start state, written into ``out/NAME`` (held)
    and ``out/NAME-continuous``; their metrics by folder name."""
    data = model_gait(model)
    runs = {}
    for name, path in controllers.items():
        controller = load_controller(path, model)
        reference, x0, start_from = tracked_reference_and_start(model, controller)
        x0 = for_subject(model, controller, start_from, x0, subject)
        own = controller.reference is not None
        for mode in MODES:
            folder = out / (name + ("" if mode == "held" else "-continuous"))
            result = simulate_controller(model, controller, reference, x0, CYCLES, data, mode, PUSH)
            result.summary.update(
                {
                    "reference": f"{name} [reference]" if own else "consistent",
                    "controller_file": str(path),
                    "initial_state_from": start_from,
                }
            )
            with _step_folder(folder, argv) as step:
                write_simulation(
                    step.path,
                    result,
                    {"controller": path, "reference": path if own else CONSISTENT_REFERENCE},
                    argv,
                    f"{name} controller, {mode} torques",
                )
            runs[folder.name] = result.summary
    return runs
