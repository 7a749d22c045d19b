"""How a controller walks, judged as a gait: a simulated walk from its start state in one
controller mode, with its angles against the human data, its contact pattern against the
human one, its peak ground force and its peak joint moments."""

from __future__ import annotations

from dataclasses import dataclass

from ..model import GeneratedModel
from .contact_pattern import ContactPattern, contact_pattern, describe, peak_moments
from .parameters import ControllerParameters
from .reference import FourierGait
from .results import metrics
from .simulation import ClosedLoop, tracked_reference_and_start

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
        return {"mode": self.mode, "cycles": self.cycles, "fall_time": self.fall_time,
                "rmse_deg": self.rmse_deg,
                "contact_pattern": self.contact.as_dict() if self.contact else None,
                "peak_moment_nm_per_kg": self.peak_moment_nm_per_kg}

    def describe(self, human: ContactPattern) -> str:
        """One line: walked or fell, the largest RMSE, the contact pattern."""
        worst = max(self.rmse_deg, key=self.rmse_deg.get)
        walked = (f"fell at {self.fall_time:.2f} s" if self.fall_time is not None
                  else f"walked {self.cycles} cycles")
        return (f"{self.mode}: {walked}, RMSE up to {self.rmse_deg[worst]:.2f} deg ({worst}); "
                + describe(self.contact, human))


def evaluate_walk(model: GeneratedModel, controller: ControllerParameters, data: FourierGait,
                  mode: str, cycles: int = WALK_CYCLES) -> WalkEvaluation:
    """Simulate ``controller`` from its start state (as ``biogait simulate`` does) and judge
    the walk."""
    reference, x0, _ = tracked_reference_and_start(model, controller)
    loop = ClosedLoop(model, reference.harmonics, reference.period, mode=mode)
    run = loop.run(x0, cycles * reference.period, controller.vector(), reference,
                   model.default_parameters)
    rmse = metrics(model, run, data, reference, cycles * reference.period)["rmse_deg"]
    return WalkEvaluation(mode, cycles, run["fall_time"], rmse, contact_pattern(model, run),
                          peak_moments(model, run))
