"""The human contact pattern as bounds on the contact spheres' depths in the ground, in the
NLP.

At a time of the cycle (a fraction φ of it after right heel strike) a foot is in its
stance, in its swing, or within EVENT_MARGIN of one of its events (heel strike, toe-off),
where it is free. In stance, as the consistent reference has it
(:mod:`~biogait.controller.reference_fit`), the heel is loaded over the first
HEEL_LOADED of the stance and the toe from TOE_LOADED of it to toe-off: each loaded
sphere reaches at least STANCE_DEPTH into the ground, so it carries about 50 N or more
and the simulation counts the foot as in stance
(:data:`~biogait.controller.contact_pattern.STANCE_LOAD`, 20 N). In swing no sphere of
the foot reaches deeper than SWING_DEPTH: it carries a few newtons at most. So the
collocated cycle's gait events lie within EVENT_MARGIN of the human ones
(:func:`~biogait.controller.contact_pattern.human_pattern`).

The bounds are on depths, not forces: a depth is a smooth function of the coordinates,
of the scale of the segment lengths, while the Hunt–Crossley force grows as depth^1.5 with
a curvature that an L-BFGS Hessian of the Lagrangian cannot follow.
"""

from __future__ import annotations

import numpy as np

from ..controller.contact_pattern import ContactPattern
from ..controller.phases import SIDES
from ..controller.reference_fit import HEEL_LOADED, TOE_LOADED
from ..controller.simulation import contact_spheres
from ..model import GeneratedModel

EVENT_MARGIN = 0.025  # fraction of the cycle each side of an event where a foot is free
STANCE_DEPTH = 0.003  # m, the least depth of a loaded sphere (the heel's: about 50 N at rest)
SWING_DEPTH = 0.0  # m, the most depth of a swinging foot's spheres: at most touching


def indentation_bounds(model: GeneratedModel, pattern: ContactPattern, phases: np.ndarray
                       ) -> tuple[np.ndarray, np.ndarray]:
    """(lower, upper) bounds in m on the depth of each contact sphere (rows in the order of
    :func:`~biogait.controller.simulation.contact_spheres`) at each of ``phases``
    (fractions of the cycle after right heel strike); ∓inf where free."""
    spheres = contact_spheres(model)
    lower = np.full((len(spheres), len(phases)), -np.inf)
    upper = np.full((len(spheres), len(phases)), np.inf)
    names = [model.point_names[i] for i in spheres]
    for side in SIDES:
        strike, toe_off = pattern.stance_interval(side)
        stance = toe_off - strike
        into = np.mod(phases - strike, 1.0)  # fraction of the cycle since heel strike
        of_stance = into / stance
        inside = (into > EVENT_MARGIN) & (into < stance - EVENT_MARGIN)
        lower[names.index(f"heel_{side}"), inside & (of_stance < HEEL_LOADED)] = STANCE_DEPTH
        lower[names.index(f"toe_{side}"), inside & (of_stance > TOE_LOADED)] = STANCE_DEPTH
        swing = (into > stance + EVENT_MARGIN) & (into < 1.0 - EVENT_MARGIN)
        for row, name in enumerate(names):
            if name.endswith(f"_{side}"):
                upper[row, swing] = SWING_DEPTH
    return lower, upper
