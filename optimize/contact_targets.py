"""The human contact pattern as bounds on each foot's vertical ground force in the NLP.

At a time of the cycle (a fraction φ of it after right heel strike) a foot is

- in its stance, farther than EVENT_MARGIN from its heel strike and toe-off: it carries at
  least STANCE_MIN_LOAD, so the simulation counts it as in stance
  (:data:`~biogait.controller.contact_pattern.STANCE_LOAD`, 20 N);
- in its swing, as far from both events: it carries at most SWING_MAX_LOAD;
- near an event: free.

At every time each foot carries at most PEAK_LOAD body weights. So the collocated cycle's
events lie within EVENT_MARGIN of the human ones (:func:`.contact_pattern.human_pattern`),
and its stance and double support within twice that.
"""

from __future__ import annotations

import numpy as np

from ..controller.contact_pattern import ContactPattern
from ..controller.phases import SIDES

EVENT_MARGIN = 0.025  # fraction of the cycle each side of an event where the load is free
STANCE_MIN_LOAD = 50.0  # N, the least load of a foot in stance
SWING_MAX_LOAD = 10.0  # N, the most load of a foot in swing
PEAK_LOAD = 1.5  # body weights, the most load of a foot


def foot_load_bounds(pattern: ContactPattern, phases: np.ndarray, body_weight: float,
                     margin: float = EVENT_MARGIN) -> tuple[np.ndarray, np.ndarray]:
    """(lower, upper) bounds in N on the vertical load of each foot (rows SIDES) at each
    of ``phases`` (fractions of the cycle after right heel strike); −inf where free."""
    lower = np.full((len(SIDES), len(phases)), -np.inf)
    upper = np.full((len(SIDES), len(phases)), PEAK_LOAD * body_weight)
    for row, side in enumerate(SIDES):
        strike, toe_off = pattern.stance_interval(side)
        into = np.mod(phases - strike, 1.0)  # fraction of the cycle since heel strike
        stance = toe_off - strike
        lower[row, (into > margin) & (into < stance - margin)] = STANCE_MIN_LOAD
        upper[row, (into > stance + margin) & (into < 1.0 - margin)] = SWING_MAX_LOAD
    return lower, upper
