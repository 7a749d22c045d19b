"""Gait phases of the right leg from which contact spheres carry load, as smooth weights.

A sphere is *loaded* when its vertical ground force exceeds LOAD_THRESHOLD (20 N), smoothed
by a logistic of width LOAD_WIDTH (5 N): σ(F) = ½ (1 + tanh((F − 20 N) / 5 N)). A foot is
loaded if any of its spheres is: L = 1 − Π (1 − σ_i). With R, L the right and left foot
and h_r, h_l their heels, the weights of the four phases (ES, MS, TS, S) are

    ES = R L (1 + h_r − h_l) / 2     double support, right heel down, left on its forefoot
    MS = R (1 − L)                   right single stance
    TS = R L (1 − h_r + h_l) / 2     double support, right on its forefoot, left heel down
    S  = (1 − R) L                   right swing (left single stance)

They sum to 1 except in flight, (1 − R)(1 − L), where no balance coefficient applies. These
smooth functions of the state serve the simulation and the collocation alike; rounding
them (the largest weight wins) gives the reference implementation's discrete phases.
"""

from __future__ import annotations

import casadi as ca

from ..legs import SIDES, foot_spheres

LOAD_THRESHOLD = 20.0  # N
LOAD_WIDTH = 5.0  # N


def _loaded(vertical_force):
    return 0.5 * (1 + ca.tanh((vertical_force - LOAD_THRESHOLD) / LOAD_WIDTH))


def phase_weights(model, f):
    """(ES, MS, TS, S) weights, a 4-vector, from the point wrenches f (3 per point)."""
    loads, heels = [], []
    for side in SIDES:
        heel, spheres = foot_spheres(model, side)
        unloaded = 1
        for i in spheres:
            unloaded = unloaded * (1 - _loaded(f[3 * i + 1]))
        loads.append(1 - unloaded)
        heels.append(_loaded(f[3 * heel + 1]))
    (R, L), (h_r, h_l) = loads, heels
    return ca.vertcat(
        R * L * (1 + h_r - h_l) / 2, R * (1 - L), R * L * (1 - h_r + h_l) / 2, (1 - R) * L
    )
