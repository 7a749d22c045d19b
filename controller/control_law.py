"""The paper's bio-inspired gait controller (eqs. 6-13), as CasADi expressions built once
from the generated model functions.

With a = actuated joints, u = the unactuated base (pelvis tilt, tx, ty), the model
M q̈ + h = Sᵀτ + Jᵀf gives, eliminating q̈_u (Schur complement of M_uu):

    τ = M* P + b*,   M* = M_aa − M_au M_uu⁻¹ M_ua,   b* = g_a − M_au M_uu⁻¹ g_u,   g = h − Jᵀf

so that, on a perfect model with the measured wrenches f, q̈_a = P exactly. (The paper's
V* + H* is b*: its H = G + J_eᵀF_e has F_e the force on the environment, −f here.)

    P   = P_a + s Π P_u
    P_a = q̈_ref − Λd (q̇_a − q̇_ref) − Λp (q_a − q_ref)
    P_u = −Λd_u (θ̇ − θ̃̇) − Λp_u (θ − θ_set − θ̃)   θ the pelvis tilt

θ̃(t) is the periodic part of the tilt reference (the reference's TILT_OSCILLATION row;
zero, the paper's constant set point, unless the controller file gives one). With it the
balance loop can follow the gait's own tilt: on the nominal cycle P_u is then whatever the
reference makes it, for any Λp_u, Λd_u, so the tilt gains can be raised for pushes without
moving the gait (``biogait optimize --balance-gains``).

Π (per actuated joint) is the phase-weighted balance distribution (:mod:`.phases`).
The sign s: the paper writes +1, its reference implementation applies −1. With x forward
and angles counter-clockwise, a forward-leaning trunk (θ < θ_set, P_u > 0) is pulled back
by accelerating the stance hip and ankle angles negatively, so s = −1 (BALANCE_SIGN); a
test shows the tilt acceleration each sign produces.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca

from ..model import GeneratedModel
from .parameters import PHASES, ParameterLayout
from .phases import phase_weights

BALANCE_SIGN = -1.0


def reference_rows(n_joints: int) -> int:
    """Rows of the controller's reference coefficients: the joints', then θ̃'s."""
    return n_joints + 1


def split_controller_vector(c, n_joints: int):
    """kp, kd, kp_tilt, kd_tilt, tilt_target, bdc (n_joints × phases) from the flat
    controller vector (:class:`~.parameters.ParameterLayout`); symbolic or numeric."""
    layout = ParameterLayout(n_joints)
    bdc = ca.reshape(c[layout.bdc], n_joints, len(PHASES))
    return (
        c[layout.kp],
        c[layout.kd],
        c[layout.kp_tilt],
        c[layout.kd_tilt],
        c[layout.tilt_target],
        bdc,
    )


@dataclass(frozen=True)
class ControlLaw:
    """What the control law computes at one instant, as expressions (or numbers):
    τ (N m, actuated order), the commanded joint accelerations P (rad/s²), the base
    accelerations q̈_u (rad/s², m/s²: pelvis tilt, tx, ty in the model's unactuated order)
    that the plant has under τ when it is the controller's own model with the measured
    wrenches, P_u (rad/s²) and the phase weights (ES, MS, TS, S)."""

    tau: object
    P: object
    base_acceleration: object
    P_u: object
    weights: object


def control_law(model: GeneratedModel, q, qd, f, reference, c, p) -> ControlLaw:
    """The control law at (q, q̇) with measured point wrenches ``f`` (3 per model point,
    ground frame).

    ``reference`` stacks q_ref, q̇_ref, q̈_ref of the controller's rows: the actuated
    joints, then θ̃ (:meth:`~.reference.FourierGait.controller_rows`), or the joints alone
    (θ̃ = 0; the collocation's form without balance gains); ``c`` the controller vector;
    ``p`` the model parameters. Symbolic (SX/MX) or numeric.

    On its own model the closed loop's accelerations are q̈_a = P and q̈_u =
    −M_uu⁻¹ (M_ua P + g_u) exactly, so a continuous-mode rate needs neither τ nor the
    forward dynamics (:func:`~.simulation.closed_loop_expressions`)."""
    a, u = model.actuated_index, model.unactuated_index
    n_a = len(a)
    tilt = model.tilt_index
    kp, kd, kp_tilt, kd_tilt, tilt_target, bdc = split_controller_vector(c, n_a)
    rows = reference.shape[0] // 3
    if rows not in (n_a, reference_rows(n_a)):
        raise ValueError(
            f"reference of {reference.shape[0]} entries: 3 x {n_a} joints, or 3 x "
            f"{reference_rows(n_a)} with the tilt reference"
        )
    q_ref, qd_ref = reference[:n_a], reference[rows : rows + n_a]
    qdd_ref = reference[2 * rows : 2 * rows + n_a]

    M = model["mass_matrix"](q, p)
    g = model["bias"](q, qd, p) - ca.mtimes(model["jacobians"](q, p).T, f)
    M_aa, M_au, M_uu = M[a, a], M[a, u], M[u, u]
    coupling = ca.solve(M_uu, ca.horzcat(M[u, a], g[u]))  # M_uu⁻¹ [M_ua, g_u]
    M_star = M_aa - ca.mtimes(M_au, coupling[:, :n_a])
    b_star = g[a] - ca.mtimes(M_au, coupling[:, n_a])

    P_a = qdd_ref - kd * (qd[a] - qd_ref) - kp * (q[a] - q_ref)
    if rows == n_a:  # the paper's constant set point
        P_u = -kd_tilt * qd[tilt] - kp_tilt * (q[tilt] - tilt_target)
    else:
        tilt_oscillation, tilt_oscillation_rate = reference[n_a], reference[rows + n_a]
        P_u = -kd_tilt * (qd[tilt] - tilt_oscillation_rate) - kp_tilt * (
            q[tilt] - tilt_target - tilt_oscillation
        )
    weights = phase_weights(model, f)
    Pi = ca.mtimes(bdc, weights)
    P = P_a + BALANCE_SIGN * Pi * P_u
    return ControlLaw(
        tau=ca.mtimes(M_star, P) + b_star,
        P=P,
        base_acceleration=-(ca.mtimes(coupling[:, :n_a], P) + coupling[:, n_a]),
        P_u=P_u,
        weights=weights,
    )


def control_function(model: GeneratedModel) -> ca.Function:
    """control(q, qd, f, reference, c, p) -> (tau, P_u, phase_weights), built once."""
    n, k, n_a = model.n_coordinates, len(model.point_names), len(model.actuated)
    q, qd, f = ca.SX.sym("q", n), ca.SX.sym("qd", n), ca.SX.sym("f", 3 * k)
    reference = ca.SX.sym("reference", 3 * reference_rows(n_a))
    c = ca.SX.sym("c", ParameterLayout(n_a).size)
    p = ca.SX.sym("p", len(model.parameter_names))
    law = control_law(model, q, qd, f, reference, c, p)
    return ca.Function(
        "control",
        [q, qd, f, reference, c, p],
        [law.tau, law.P_u, law.weights],
        ["q", "qd", "f", "reference", "c", "p"],
        ["tau", "P_u", "phase"],
    )
