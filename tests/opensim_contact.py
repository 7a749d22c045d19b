"""How our contact law meets OpenSim's SmoothSphereHalfSpaceForce, for the tests that compare
them: the same law wherever the slip ratio lies FRICTION_SMOOTHING or more from 1, and within
that window the friction force at most μ_d δ/2 of the normal force apart
(biogait/contact/hunt_crossley.py)."""

from __future__ import annotations

import numpy as np

from biogait.contact import SphereContact
from biogait.contact.hunt_crossley import FRICTION_SMOOTHING


def slip_ratio(law: SphereContact, constants: dict) -> float:
    """r = √(|v_t|² + cf) / v_tr of one sphere's contact."""
    slip = np.hypot(float(law.slip_x), float(law.slip_y))
    return float(
        np.sqrt(slip**2 + constants["constant_contact_force"]) / constants["transition_velocity"]
    )


def agrees_with_opensim(
    law: SphereContact, theirs, constants: dict, tolerance: float = 1e-8
) -> bool:
    """Whether our wrench ``law`` is OpenSim's ``theirs`` (fx, fy, mz): to ``tolerance``
    of its size outside the smoothing's window, within the window's bound inside it."""
    ours = np.array([float(v) for v in law.wrench])
    theirs = np.asarray(theirs, dtype=float)
    if abs(slip_ratio(law, constants) - 1) >= FRICTION_SMOOTHING:
        return bool(np.abs(ours - theirs).max() <= tolerance * max(np.abs(theirs).max(), 1.0))
    bound = constants["dynamic_friction"] * FRICTION_SMOOTHING / 2 * float(law.normal)
    return bool(np.abs(ours[:2] - theirs[:2]).max() <= bound * (1 + 1e-9) + 1e-9)


def in_window(law: SphereContact, constants: dict) -> bool:
    return abs(slip_ratio(law, constants) - 1) < FRICTION_SMOOTHING
