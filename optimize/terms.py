"""The terms of the co-optimization problem, apart from their transcription
(:class:`~.problem.GaitProblem`): the objective's weights and prior term, the push
scenarios the gait must recover from, linear cuts on the controller and the reference,
the trust region's box, and the bound on how far a joint may stray from its reference."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

REFERENCE_RMS_LIMIT = 0.8  # deg, largest RMS distance of a joint from its reference
REGULARIZATION = 1e-4  # ρ, per squared unit of the scaled controller's distance from the prior


@dataclass(frozen=True)
class Weights:
    """Objective weights: per deg² of summed mean-squared joint error, per W of mean
    absolute joint power, per BW² of summed mean-squared error of the feet's vertical
    ground reaction forces from the human ones."""

    tracking: float = 1.0
    energy: float = 0.1
    contact: float = 0.0

    def objective(self, tracking: float, energy: float, contact: float) -> float:
        """J = w_track J_TE + w_energy J_ME + w_contact J_GRF."""
        return self.tracking * tracking + self.energy * energy + self.contact * contact


@dataclass(frozen=True)
class PushScenario:
    """A push the gait must recover from: the trajectory starts on the nominal cycle at
    ``onset`` (s into the cycle, snapped to the nominal mesh), takes ``force`` (N, +
    forward, on the push point) for ``duration`` s, and must be back on the nominal cycle
    (every state but pelvis tx) ``cycles`` gait cycles later: within ``band`` of it (rad
    or m; per s, ten times that), or exactly with band 0. Defaults: the paper's 150 N from
    1.5 s (0.38 s into the second cycle) for 0.2 s, exactly back 2 cycles later."""

    force: float = 150.0
    onset: float = 0.38
    duration: float = 0.2
    cycles: int = 2
    band: float = 0.0


@dataclass(frozen=True)
class ParameterCuts:
    """Linear constraints on the controller and the reference, ``rows`` (p − ``at``) ≤
    ``upper``, with p = (controller vector c, reference coefficients r column by column):
    the order of :class:`~biogait.controller.stability.MultiplierGradient`."""

    rows: np.ndarray  # (m, len(c) + r.size)
    at: np.ndarray  # (len(c) + r.size,)
    upper: np.ndarray  # (m,)


# A box around a controller and reference per unit radius (:meth:`.problem.GaitProblem.confine`):
# gains relative to their value (at least CONFINE_GAIN_FLOOR s⁻² or s⁻¹), the tilt set
# point and the reference coefficients in rad, the BDCs absolute.
CONFINE_GAIN_FLOOR = 50.0
CONFINE_TILT = 0.005
CONFINE_BDC = 0.5
CONFINE_COEFFICIENT = 0.01
