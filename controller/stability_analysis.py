"""The workflow of ``biogait stability``: a controller's periodic gait in each controller
mode, found by Newton's method on the one-cycle map from the controller's start state, its
Floquet multipliers, and the gait sensitivity norm of pushes at given onsets (continuous
mode's; Hobbelen and Wisse 2007)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

from ..model import GeneratedModel
from .defaults import PUSH_DURATION
from .parameters import ControllerParameters
from .simulation import for_subject, tracked_reference_and_start
from .stability import PeriodicOrbit, PushSensitivity, gait_sensitivity_norm, periodic_orbit
from .stability_file import stability_figures


@dataclass
class StabilityAnalysis:
    """Each mode's periodic orbit (None where Newton found none: the gait falls or
    diverges) and the gait sensitivity norm (per N) of a push at each onset (s into the
    cycle)."""

    orbits: dict[str, PeriodicOrbit | None]
    norms: dict[float, float] = field(default_factory=dict)

    @property
    def failed_mode(self) -> str | None:
        """The first mode without an orbit, if any."""
        return next((mode for mode, orbit in self.orbits.items() if orbit is None), None)

    def figures(self) -> dict:
        """The JSON-ready figures of the ``stability`` file (:func:`stability_figures`)."""
        return stability_figures(self.orbits, self.norms)


def analyse_stability(
    model: GeneratedModel,
    controller: ControllerParameters,
    modes: tuple[str, ...],
    push_starts: tuple[float, ...] = (),
    subject=None,
    on_orbit: Callable[[str, PeriodicOrbit], None] | None = None,
) -> StabilityAnalysis:
    """The orbits of ``controller`` on ``model`` (``subject``'s, None: the shipped one's)
    in each of ``modes``, from its start state (settled for a subject), stopping at the
    first mode without one; then, with a continuous-mode orbit, the gait sensitivity norm of
    a push at each of ``push_starts``. ``on_orbit(mode, orbit)`` hears of each orbit."""
    reference, x0, start_from = tracked_reference_and_start(model, controller)
    x0 = for_subject(model, controller, start_from, x0, subject)
    c = controller.vector()
    analysis = StabilityAnalysis({})
    for mode in modes:
        orbit = periodic_orbit(model, x0, c, reference, mode=mode)
        analysis.orbits[mode] = orbit
        if orbit is None:
            return analysis
        if on_orbit:
            on_orbit(mode, orbit)
    orbit = analysis.orbits.get("continuous")
    if push_starts and orbit is not None:
        sensitivity = PushSensitivity(model, reference)
        for phase in push_starts:
            analysis.norms[phase] = gait_sensitivity_norm(
                sensitivity, orbit, c, phase, PUSH_DURATION
            ).norm
    return analysis
