"""How a controller walks, judged as a gait: a simulated run in one controller mode, with its
angles against the human data, its contact pattern against the human one, its peak ground
force and its peak joint moments (:func:`simulate_controller`, the run of ``biogait
simulate``), and the shorter judgement of a walk from a controller's own start state
(:func:`evaluate_walk`, the walks of ``biogait optimize``)."""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol

import numpy as np

from ..model import GeneratedModel
from ..provenance import provenance
from .contact_pattern import ContactPattern, contact_pattern, describe, human_pattern, peak_moments
from .ground import LEVEL, GroundModel
from .parameters import ControllerParameters
from .reference import RAW_REFERENCE, FourierGait
from .results import metrics, write_results
from .simulation import (
    DEFAULT_STEPS,
    NO_PUSH,
    ClosedLoop,
    Push,
    lift_onto,
    start_ground,
    tracked_reference_and_start,
)

OWN_PLANT = "biogait"  # the forward dynamics of the compiled closed loop (ClosedLoop)


class Plant(Protocol):
    """Forward dynamics other than our compiled loop's, driven by our controller with held
    torques, without a push, on level ground; e.g.
    :class:`biogait.interop.opensim_plant.OpenSimPlant`."""

    name: str

    def run(self, model: GeneratedModel, x0, duration: float, c, reference) -> dict:
        """``duration`` s from the state ``x0`` under the controller vector ``c`` tracking
        ``reference``, as :meth:`ClosedLoop.run`'s result."""


WALK_CYCLES = 10  # gait cycles of an evaluation walk


@dataclass(frozen=True)
class WalkEvaluation:
    """A walk of ``cycles`` gait cycles in ``mode``: ``fall_time`` s (None if it walked),
    the joints' RMSE against the data (deg, over the whole walk), the contact pattern
    (None without a complete steady cycle) and the peak joint moments (N m/kg)."""

    mode: str
    cycles: int
    fall_time: float | None
    rmse_deg: dict[str, float]
    contact: ContactPattern | None
    peak_moment_nm_per_kg: dict[str, float]

    def as_dict(self) -> dict:
        return {
            "mode": self.mode,
            "cycles": self.cycles,
            "fall_time": self.fall_time,
            "rmse_deg": self.rmse_deg,
            "contact_pattern": self.contact.as_dict() if self.contact else None,
            "peak_moment_nm_per_kg": self.peak_moment_nm_per_kg,
        }

    def describe(self, human: ContactPattern) -> str:
        """One line: walked or fell, the largest RMSE, the contact pattern."""
        worst = max(self.rmse_deg, key=self.rmse_deg.get)
        walked = (
            f"fell at {self.fall_time:.2f} s"
            if self.fall_time is not None
            else f"walked {self.cycles} cycles"
        )
        return (
            f"{self.mode}: {walked}, RMSE up to {self.rmse_deg[worst]:.2f} deg ({worst}); "
            + describe(self.contact, human)
        )


def evaluate_walk(
    model: GeneratedModel,
    controller: ControllerParameters,
    data: FourierGait,
    mode: str,
    cycles: int = WALK_CYCLES,
) -> WalkEvaluation:
    """Simulate ``controller`` from its start state on the ground it stands on (as ``biogait
    simulate`` does) and judge the walk."""
    reference, x0, start_from = tracked_reference_and_start(model, controller)
    loop = ClosedLoop(model, mode=mode, ground=start_ground(controller, start_from))
    run = loop.run(
        x0, cycles * reference.period, controller.vector(), reference, model.default_parameters
    )
    rmse = metrics(model, run, data, reference, cycles * reference.period)["rmse_deg"]
    return WalkEvaluation(
        mode, cycles, run["fall_time"], rmse, contact_pattern(model, run), peak_moments(model, run)
    )


@dataclass
class SimulationResult:
    """A closed-loop run and its judgement: ``run`` (:meth:`ClosedLoop.run`'s arrays),
    ``summary`` (metrics.json's figures: :func:`~.results.metrics`, the contact pattern of
    the unpushed run beside the human one, the peak joint moments, and the run's settings
    and times), ``pattern`` and ``human`` (the two contact patterns), ``step`` (the
    integrator's step, s), and what the run was of: the model, the reference tracked, the
    human data and the push."""

    run: dict
    summary: dict
    pattern: ContactPattern | None
    human: ContactPattern
    step: float
    model: GeneratedModel
    reference: FourierGait
    data: FourierGait
    push: Push


def simulate_controller(
    model: GeneratedModel,
    controller: ControllerParameters,
    reference: FourierGait,
    x0,
    cycles: float,
    data: FourierGait,
    mode: str = "held",
    push: Push = NO_PUSH,
    plant: Plant | None = None,
    progress=None,
    ground: GroundModel = LEVEL,
    made_for: GroundModel = LEVEL,
) -> SimulationResult:
    """Simulate ``controller`` tracking ``reference`` from state ``x0`` for ``cycles`` gait
    cycles of the reference's period in controller ``mode``, under ``push`` (the unpushed
    run too when there is one: its tilt and speed bands define the recovery, its contact
    pattern is the one reported), on ``plant`` (None: our compiled loop; another
    :class:`Plant`: held torques without a push only, on level ground), and judge it against
    the human ``data``. The feet meet ``ground`` (:mod:`.ground`), x0 (made for the ground
    ``made_for``) lifted onto it (:func:`~.simulation.lift_onto`).
    ``progress(t, duration)`` as for :meth:`ClosedLoop.run`."""
    if plant is not None and (push.force or mode != "held" or ground != LEVEL):
        raise ValueError(f"the {plant.name} plant: held torques only, no push, level ground")
    x0 = lift_onto(model, x0, ground, made_for)
    duration = cycles * reference.period
    c = controller.vector()
    start = time.perf_counter()
    if plant is not None:  # our loop is not needed
        built = start
        run, nominal = plant.run(model, x0, duration, c, reference), None
    else:
        loop = ClosedLoop(model, mode=mode, ground=ground)
        built = time.perf_counter()
        run = loop.run(
            x0, duration, c, reference, model.default_parameters, push, progress=progress
        )
        nominal = (
            loop.run(x0, duration, c, reference, model.default_parameters) if push.force else None
        )
    wall = time.perf_counter() - built
    summary = metrics(model, run, data, reference, duration, push, nominal)
    pattern, human = contact_pattern(model, nominal or run), human_pattern(model, data)
    summary.update(
        {
            "contact_pattern": pattern.as_dict() if pattern else None,
            "human_contact_pattern": human.as_dict(),
            "peak_moment_nm_per_kg": peak_moments(model, run),
            "wall_time": wall,
            "build_time": built - start,
            "mode": mode,
            "plant": plant.name if plant else OWN_PLANT,
            "cycles": cycles,
            "push": vars(push),
            "ground": ground.spec,
            "controller": controller.named(),
            "model": model.name,
            "model_file_sha256": model.manifest["model_file_sha256"],
            "initial_state": np.asarray(x0).tolist(),
        }
    )
    return SimulationResult(
        run, summary, pattern, human, DEFAULT_STEPS[mode], model, reference, data, push
    )


def write_simulation(
    folder: Path,
    result: SimulationResult,
    inputs: dict,
    argv: list[str],
    label: str | None = None,
    csv: bool = False,
):
    """:func:`~.results.write_results` of a :func:`simulate_controller` run, with its
    provenance (``inputs``: the controller and reference files by role, the human data
    added; ``argv`` the command line) and, given a ``label`` (the figures' titles), its
    figures."""
    result.summary["provenance"] = provenance(
        {**inputs, "data": RAW_REFERENCE},
        result.model,
        step=result.step,
        mode=result.summary["mode"],
        argv=argv,
    )
    figures = None
    if label is not None:
        from .figures import draw_run_figures  # matplotlib: about a second

        def figures(out):
            draw_run_figures(
                out,
                result.model,
                result.run,
                result.data,
                result.reference,
                label,
                result.push,
                result.summary["recovery_time"],
            )

    write_results(folder, result.summary, result.model, result.run, figures, csv)
