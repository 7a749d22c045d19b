"""Everything nonlinear in the gait problem, at one collocation point, compiled to C.

At a point the variables are the state x = (q, q̇) and the accelerations q̈ (model order);
t (s) and ε (W, the energy measure's smoothing) are inputs. From them, by the generated
inverse dynamics with the contact law's wrenches (the simulation's own,
:func:`~biogait.controller.simulation.sphere_contacts`):

    Q = M(q) q̈ + h(q, q̇) − J(q)ᵀ f(q, q̇)          generalized forces (N m, N)
    base rows     Q_u / (m g) = 0                   the unactuated base: no force acts there
    joint torques τ = Q_a                           N m, what the joints must produce
    clearances    each contact sphere's distance from the ground (m, + above it)

and every term's integrand (:mod:`.terms`) from :class:`PointQuantities`. The point's
constraint rows are the base rows, the clearances (the NLP bounds those of a swinging
foot) and the joint moments τ/m (N m/kg, bounded by the human range).
:class:`PointFunctions` builds the three functions the NLP maps over its points, each
generated to C and compiled once (cached by hash):

* ``value(x, q̈, t, ε) → (constraint rows, integrands (terms))``;
* ``first(x, q̈, t, ε, σ) → (∂ constraint rows / ∂v, ∇_v σ·integrands)``, v = (x, q̈);
* ``second(x, q̈, t, ε, λ, σ) → triu ∇²_v (λ·constraint rows + σ·integrands)``: the point's
  share of the Lagrangian's Hessian (everything else in the NLP is linear).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import casadi as ca
import numpy as np

from ...clib import compiled_function
from ...controller.body import body_mass, body_weight
from ...controller.ground import GroundModel
from ...controller.reference import FourierGait, fourier_basis
from ...controller.simulation import point_wrenches, sphere_contacts
from ...legs import SIDES, foot_spheres
from ...model import GeneratedModel
from .terms import TERMS, Term


@dataclass(frozen=True)
class PointQuantities:
    """One point's quantities, as SX expressions: what the terms' integrands read."""

    q: object  # the coordinates (the model's order; rad, m)
    qd: object  # their rates (rad/s, m/s)
    qdd: object  # their accelerations (rad/s², m/s²)
    joint_error_deg: object  # q_a − d(t), deg, the actuated joints against the human data
    joint_torque: object  # τ, N m
    joint_power: object  # τ_j q̇_j, W
    smoothing: object  # ε, W
    friction_power: object  # W dissipated by the spheres' friction
    vertical_grf_bw: object  # each foot's vertical ground force (SIDES), body weights
    human_grf_bw: object  # the target's, H(t) (SIDES), body weights
    body_mass: float  # kg


class PointFunctions:
    """The point functions of a model, data, human force target and ground (module
    docstring); each built on first use and kept."""

    def __init__(
        self,
        model: GeneratedModel,
        data: FourierGait,
        human_grf: FourierGait,
        ground: GroundModel,
        terms: tuple[Term, ...] = TERMS,
        compile_c: bool = True,
    ):
        self.model, self.compile_c, self.terms = model, compile_c, terms
        n = model.n_coordinates
        x, qdd = ca.SX.sym("x", 2 * n), ca.SX.sym("qdd", n)
        t, smoothing = ca.SX.sym("t"), ca.SX.sym("smoothing")
        base_rows, clearances, self.quantities = point_equations(
            model, x, qdd, t, smoothing, data, human_grf, ground
        )
        self.n_base = base_rows.numel()
        self.spheres = model.sphere_indices  # the clearance rows' order
        self.constraint_rows = ca.vertcat(
            base_rows, clearances, self.quantities.joint_torque / self.quantities.body_mass
        )
        self.integrands = ca.vertcat(*[term.integrand(self.quantities) for term in terms])
        self.variables = ca.vertcat(x, qdd)
        self.inputs = [x, qdd, t, smoothing]
        self.n_variables = self.variables.numel()

    def _compiled(
        self, function: ca.Function, optimization: str = "-O2", derivatives: bool = False
    ) -> ca.Function:
        return (
            compiled_function(function, f"biogait_{function.name()}", optimization, derivatives)
            if self.compile_c
            else function
        )

    @cached_property
    def value(self) -> ca.Function:
        """(With its Jacobian, for what CasADi's Ipopt interface derives itself.)"""
        return self._compiled(
            ca.Function(
                "gait_point", self.inputs, [self.constraint_rows, self.integrands], {"cse": True}
            ),
            derivatives=True,
        )

    @cached_property
    def first(self) -> ca.Function:
        sigma = ca.SX.sym("sigma", len(self.terms))
        return self._compiled(
            ca.Function(
                "gait_point_first",
                self.inputs + [sigma],
                [
                    ca.densify(ca.jacobian(self.constraint_rows, self.variables)),
                    ca.gradient(ca.dot(sigma, self.integrands), self.variables),
                ],
                {"cse": True},
            )
        )

    @cached_property
    def second(self) -> ca.Function:
        lam = ca.SX.sym("lam", self.constraint_rows.numel())
        sigma = ca.SX.sym("sigma", len(self.terms))
        lagrangian = ca.dot(lam, self.constraint_rows) + ca.dot(sigma, self.integrands)
        hessian = ca.triu(ca.hessian(lagrangian, self.variables)[0])
        return self._compiled(
            ca.Function("gait_point_second", self.inputs + [lam, sigma], [hessian], {"cse": True}),
            "-O1",
        )


def point_equations(
    model: GeneratedModel,
    x,
    qdd,
    t,
    smoothing,
    data: FourierGait,
    human_grf: FourierGait,
    ground: GroundModel,
):
    """(base rows, sphere clearances, :class:`PointQuantities`) at one point, as
    expressions in the caller's symbols (module docstring)."""
    n, p = model.n_coordinates, model.default_parameters
    q, qd = x[:n], x[n:]
    contacts = sphere_contacts(model, q, qd, p, ground)
    positions = model["points"](q, qd, p)[0]
    clearances = []
    for i in model.sphere_indices:
        height, (_, normal_y) = ground.surface(positions[0, i])
        radius = p[model.parameter_names.index(f"{model.point_names[i]}.radius")]
        clearances.append((positions[1, i] - height) * normal_y - radius)
    f = point_wrenches(model, q, qd, p, 0.0, ground, contacts)
    Q = model["inverse_dynamics"](q, qd, qdd, f, p)
    mass = body_mass(model)
    weight = body_weight(model)
    a = model.actuated_index
    tau = Q[a]
    d = ca.mtimes(
        data.select(model.actuated).coefficients,
        fourier_basis(t, data.harmonics, data.period, ca)[0],
    )
    vertical = (
        ca.vertcat(*[sum(contacts[i].fy for i in foot_spheres(model, side)[1]) for side in SIDES])
        / weight
    )
    target = ca.mtimes(
        human_grf.coefficients, fourier_basis(t, human_grf.harmonics, human_grf.period, ca)[0]
    )
    quantities = PointQuantities(
        q=q,
        qd=qd,
        qdd=qdd,
        joint_error_deg=(q[a] - d) * (180 / np.pi),
        joint_torque=tau,
        joint_power=tau * qd[a],
        smoothing=smoothing,
        friction_power=sum(contact.friction_power for contact in contacts.values()),
        vertical_grf_bw=vertical,
        human_grf_bw=target,
        body_mass=mass,
    )
    return Q[model.unactuated_index] / weight, ca.vertcat(*clearances), quantities
