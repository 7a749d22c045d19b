"""The nonlinear part of the gait NLP at one collocation point: the closed loop's rate, the
objective's integrands and the reference-distance rows, their Jacobian and the Hessian of
the point's Lagrangian, compiled to C and mapped over the points by
:class:`~.problem.GaitProblem`."""

from __future__ import annotations

from functools import cached_property

import casadi as ca
import numpy as np

from ..clib import compiled_function
from ..controller.contact_pattern import human_vertical_grf
from ..controller.control_law import reference_rows
from ..controller.parameters import ParameterLayout
from ..controller.phases import SIDES, foot_spheres
from ..controller.reference import FourierGait, fourier_basis
from ..controller.results import GRAVITY, body_mass
from ..controller.ground import LEVEL, GroundModel
from ..controller.simulation import closed_loop_expressions, reference_stack
from ..model import GeneratedModel

POWER_SMOOTHING = 1.0  # W, ε of the smoothed |τ q̇|
GAIN_SCALE = 1e3  # gains are optimized in units of 1000 s⁻² or s⁻¹


def controller_scale(n_joints: int) -> np.ndarray:
    """Scale of each controller-vector entry (its value = scale × decision variable)."""
    layout = ParameterLayout(n_joints)
    scale = np.ones(layout.size)
    scale[layout.gains] = GAIN_SCALE
    scale[layout.tilt_target] = 0.1  # rad
    return scale


class PointFunctions:
    """The closed loop at one collocation point, the Jacobian of what the constraints use
    of it, and the Hessian of its Lagrangian; each is built on first use (the Hessian is
    the large one, needed only with ``--hessian exact``), generated to C and compiled if
    ``compile_c`` (cached by hash), and kept: problems made by :meth:`GaitProblem.alike`
    share them.

    ``point`` = ``collocation_point(x, t, c, r, push) → (ẋ, tracking integrand deg², power
    integrand W, squared distance of each joint from its reference deg², contact integrand
    BW²: Σ over the feet of (vertical GRF − the human one, :func:`human_vertical_grf`)²)``:
    c the scaled controller vector (decision-variable units, :func:`controller_scale`), r
    the reference coefficients (the actuated joints', then θ̃'s if ``tilt_reference``;
    × 2K+1), push the force on the push point (N); the feet on ``ground`` (:mod:`~biogait.
    controller.ground`).

    ``jacobian`` = ``collocation_point_jacobian(x, t, c, r, push) → ∂(ẋ, distance²)/∂(x,
    c, vec r)``.

    ``hessian`` = ``collocation_point_hessian(x, t, c, r, push, λ, σ_track, σ_power, μ,
    σ_contact) → triu ∇²ℓ`` over (x, c, vec r), ℓ = λ·ẋ + σ_track·tracking +
    σ_power·power + μ·distance² + σ_contact·contact: every term of the NLP's Lagrangian
    that is not linear, for one point. The point sees r only through ref = (q_ref, q̇_ref,
    q̈_ref of every row) = T(t) vec r, so ℓ is differentiated twice over (x, c, ref), 75
    numbers (78 with θ̃), and the r rows follow by the chain rule (T ref-Hessian Tᵀ)."""

    def __init__(self, model: GeneratedModel, data: FourierGait, harmonics: int,
                 period: float, compile_c: bool = True, tilt_reference: bool = False,
                 ground: GroundModel = LEVEL):
        self.compile_c, self.tilt_reference, self.ground = compile_c, tilt_reference, ground
        n, n_a = model.n_coordinates, len(model.actuated)
        x, t = ca.SX.sym("x", 2 * n), ca.SX.sym("t")
        rows = reference_rows(n_a) if tilt_reference else n_a
        c, r = ca.SX.sym("c", ParameterLayout(n_a).size), ca.SX.sym("r", rows, 2 * harmonics + 1)
        push, ref = ca.SX.sym("push"), ca.SX.sym("ref", 3 * rows)
        rate, tau, f, *_ = closed_loop_expressions(model, x, c * controller_scale(n_a), ref,
                                                   model.default_parameters, push, ground)
        d = ca.mtimes(data.select(model.actuated).coefficients,
                      fourier_basis(t, data.harmonics, data.period, ca)[0])
        error = (x[model.actuated_index] - d) * (180 / np.pi)
        own = (x[model.actuated_index] - ref[:n_a]) * (180 / np.pi)
        power = tau * x[n + model.actuated_index]
        human = human_vertical_grf(model, data)
        weight = body_mass(model) * GRAVITY
        vertical = ca.vertcat(*[sum(f[3 * i + 1] for i in foot_spheres(model, side)[1])
                                for side in SIDES]) / weight
        target = ca.mtimes(human.coefficients, fourier_basis(t, human.harmonics,
                                                             human.period, ca)[0])
        self._terms = (rate, ca.sumsqr(error),
                       ca.sum1(ca.sqrt(power ** 2 + POWER_SMOOTHING ** 2) - POWER_SMOOTHING),
                       own ** 2, ca.sumsqr(vertical - target))
        self._x, self._c, self._r, self._ref = x, c, r, ref
        self._reference = reference_stack(t, r, harmonics, period)
        self._inputs = [x, t, c, r, push]
        terms = ca.substitute(list(self._terms), [ref], [self._reference])
        self.symbolic_point = ca.Function("collocation_point", self._inputs, terms,
                                          {"cse": True})
        self._constrained = ca.vertcat(terms[0], terms[3])

    @cached_property
    def point(self) -> ca.Function:
        return (compiled_function(self.symbolic_point, f"biogait_{self.symbolic_point.name()}",
                                  derivatives=True)
                if self.compile_c else self.symbolic_point)

    @cached_property
    def jacobian(self) -> ca.Function:
        jacobian = ca.Function("collocation_point_jacobian", self._inputs, [ca.jacobian(
            self._constrained, ca.vertcat(self._x, self._c, ca.vec(self._r)))],
            {"cse": True})
        return (compiled_function(jacobian, f"biogait_{jacobian.name()}") if self.compile_c
                else jacobian)

    @cached_property
    def hessian(self) -> ca.Function:
        (rate, tracking, smooth_abs, own_squared, contact), ref = self._terms, self._ref
        lam, mu = ca.SX.sym("lam", rate.numel()), ca.SX.sym("mu", own_squared.numel())
        sigma_track, sigma_power = ca.SX.sym("sigma_track"), ca.SX.sym("sigma_power")
        sigma_contact = ca.SX.sym("sigma_contact")
        lagrangian = (ca.dot(lam, rate) + sigma_track * tracking + sigma_power * smooth_abs
                      + ca.dot(mu, own_squared) + sigma_contact * contact)
        local = ca.hessian(lagrangian, ca.vertcat(self._x, self._c, ref))[0]
        m = self._x.numel() + self._c.numel()
        T = ca.jacobian(self._reference, ca.vec(self._r))  # constant in r: the basis at t
        hessian = ca.blockcat([[local[:m, :m], ca.mtimes(local[:m, m:], T)],
                               [ca.mtimes(T.T, local[m:, :m]),
                                ca.mtimes([T.T, local[m:, m:], T])]])
        hessian = ca.substitute(ca.triu(hessian), ref, self._reference)
        hessian = ca.Function("collocation_point_hessian",
                              self._inputs + [lam, sigma_track, sigma_power, mu, sigma_contact],
                              [hessian],
                              {"cse": True})
        return (compiled_function(hessian, f"biogait_{hessian.name()}", "-O1") if self.compile_c
                else hessian)
