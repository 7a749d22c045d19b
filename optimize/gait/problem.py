"""What the gait problem asks, apart from how it is transcribed and solved.

One periodic walking cycle of the model (period T, the data's), on a ground, with no
controller in it: the joint torques are whatever the motion needs, and the base moves only
as the contact forces let it.

    minimise   J = Σ_terms w[term.weight] (1/T) ∫ term.integrand dt          (:mod:`.terms`)
    over       the motion q(t) (the states and their accelerations)
    subject to the base's equations of motion (no force acts on the unactuated pelvis);
               periodicity of every state but pelvis tx (on a slope pelvis ty rises by
               the grade times the advance); the pelvis's forward speed within
               ``speed_band`` times its cycle mean at every instant; every sphere of a
               swinging foot ``swing_clearance`` above the ground within the contact
               pattern's swing, ``swing_margin`` of the cycle in from each end; every
               joint moment within ``moment_limits`` (N m/kg, by joint kind); the
               pelvis tilt inside the fall limits and its height above the fall height.

The energy measure's smoothing ε is reached through ``smoothing_stages`` (W): each stage a
solve warm-started from the last (:mod:`.solve`). The human vertical force target H(t) lies
over ``contact_pattern``, a normative symmetric one by default.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from ...controller.contact_pattern import (
    HUMAN_PEAK_MOMENTS,
    NORMATIVE_PATTERN,
    ContactPattern,
    human_vertical_grf,
)
from ...controller.ground import LEVEL, GroundModel
from ...controller.reference import FourierGait
from ...model import GeneratedModel
from ..weights import load_weights
from .terms import TERMS, Term

SMOOTHING_STAGES = (30.0, 10.0)  # W, ε of the energy measure, stage by stage
SPEED_BAND = (0.85, 1.15)  # the pelvis's forward speed over its cycle mean, at every instant
# Every sphere of a swinging foot keeps this far (m) above the ground, from ``SWING_MARGIN``
# of the cycle after the contact pattern's toe-off to as long before its heel strike: the
# human toe clears the ground by 1 to 2 cm in mid-swing (Winter 1992)
SWING_CLEARANCE = 0.01
SWING_MARGIN = 0.02
# The largest joint moment of each kind of joint, N m per kg of body mass: the top of the
# human range of peak moments in level walking
MOMENT_LIMITS = {kind: high for kind, (_, high) in HUMAN_PEAK_MOMENTS.items()}


@dataclass(frozen=True)
class GaitProblem:
    """The gait problem (module docstring): ``model`` (a subject's, if any), the human
    ``data`` (joint angles, a Fourier series; its period is the cycle's), the ``ground``,
    the objective ``weights`` by key, the ``contact_pattern`` of the force target, the
    ``speed_band``, the ``smoothing_stages`` and the objective's ``terms`` (:mod:`.terms`;
    each term's weight is ``weights[term.weight]``)."""

    model: GeneratedModel
    data: FourierGait
    ground: GroundModel = LEVEL
    weights: dict = field(default_factory=lambda: load_weights())  # the shipped file's
    contact_pattern: ContactPattern = NORMATIVE_PATTERN
    speed_band: tuple[float, float] = SPEED_BAND
    smoothing_stages: tuple[float, ...] = SMOOTHING_STAGES
    swing_clearance: float = SWING_CLEARANCE
    swing_margin: float = SWING_MARGIN
    moment_limits: dict = field(default_factory=lambda: dict(MOMENT_LIMITS))
    terms: tuple[Term, ...] = TERMS

    def __post_init__(self):
        missing = [
            key for key in dict.fromkeys(t.weight for t in self.terms) if key not in self.weights
        ]
        if missing:
            raise ValueError(f"no weight for {', '.join(missing)}")
        if not self.ground.periodic:
            raise ValueError(f"ground {self.ground.spec}: no periodic gait repeats on it")

    @property
    def period(self) -> float:
        return self.data.period

    @property
    def human_grf(self) -> FourierGait:
        """H(t): each foot's target vertical force, body weights (rows r, l)."""
        return human_vertical_grf(self.model, self.data, pattern=self.contact_pattern)

    def point_functions(self, compile_c: bool = True):
        """The problem's :class:`~.points.PointFunctions`."""
        from .points import PointFunctions

        return PointFunctions(
            self.model, self.data, self.human_grf, self.ground, self.terms, compile_c
        )
