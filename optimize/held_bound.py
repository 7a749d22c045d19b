"""The held-torque sampling bound on the gains. With torques held for Δt = 1 ms, a joint
under q̈ = −Λp e − Λd ė is stable only if Λp Δt / 2 < Λd < 2 / Δt (the Jury conditions of
the sampled double integrator). The NLP and the robust tuning keep
Λp Δt ≤ Λd ≤ HELD_DAMPING_LIMIT / Δt, and Λd_u likewise (its balance term reaches the
joints through BDCs ≤ 1); the baseline's largest Λd Δt is 1.94."""

from __future__ import annotations

import casadi as ca
import numpy as np

from ..controller.parameters import GAIN_BOUNDS, ParameterLayout
from ..controller.simulation import CONTROL_PERIOD

HELD_DAMPING_LIMIT = 1.95  # largest Λd Δt (2 is the edge of stability)
# the searches' bounds on every gain: the paper's, with a positive floor for a log space
SEARCH_BOUNDS = (1.0, GAIN_BOUNDS[1])


def held_bound_rows(c, n_joints: int):
    """≤ 0 rows of the held-torque bound on the controller vector ``c`` (physical units;
    symbolic or numeric): Λp Δt − Λd and Λd Δt − HELD_DAMPING_LIMIT per joint, and the
    latter for Λd_u."""
    layout = ParameterLayout(n_joints)
    kp, kd, kd_tilt = c[layout.kp], c[layout.kd], c[layout.kd_tilt]
    return ca.vertcat(
        kp * CONTROL_PERIOD - kd,
        kd * CONTROL_PERIOD - HELD_DAMPING_LIMIT,
        kd_tilt * CONTROL_PERIOD - HELD_DAMPING_LIMIT,
    )


def held_bound_violations(gains: np.ndarray, joints: tuple[str, ...]) -> list[str]:
    """What of the 14 gains (Λp, Λd of ``joints``, Λp_u, Λd_u; s⁻², s⁻¹) breaks
    :func:`held_bound_rows`, one phrase each (empty if none)."""
    n_a, layout = len(joints), ParameterLayout(len(joints))
    kp, kd = gains[layout.kp], gains[layout.kd]
    top = HELD_DAMPING_LIMIT / CONTROL_PERIOD
    phrases = (
        [f"{name} kd {d:g} < kp dt {p * CONTROL_PERIOD:g}" for name, p, d in zip(joints, kp, kd)]
        + [f"{name} kd {d:g} > {top:g}" for name, d in zip(joints, kd)]
        + [f"kd_tilt {gains[layout.kd_tilt]:g} > {top:g}"]
    )
    rows = np.array(held_bound_rows(np.asarray(gains, dtype=float), n_a)).ravel()
    return [phrase for phrase, row in zip(phrases, rows) if row > 0]


def held_feasible(gains) -> np.ndarray:
    """The gains clipped into SEARCH_BOUNDS and onto the held-torque bound of
    :func:`held_bound_rows`: Λd ≤ HELD_DAMPING_LIMIT / Δt for every joint and the tilt, and
    Λp ≤ Λd / Δt for every joint."""
    gains = np.clip(np.asarray(gains, dtype=float), *SEARCH_BOUNDS)
    layout = ParameterLayout((len(gains) - 2) // 2)
    kd = np.minimum(gains[layout.kd], HELD_DAMPING_LIMIT / CONTROL_PERIOD)
    kp = np.minimum(gains[layout.kp], np.maximum(kd / CONTROL_PERIOD, SEARCH_BOUNDS[0]))
    kd_tilt = min(gains[layout.kd_tilt], HELD_DAMPING_LIMIT / CONTROL_PERIOD)
    return np.r_[kp, kd, gains[layout.kp_tilt], kd_tilt]
