"""Symbolic derivation (SymPy) of the planar floating-base equations of motion.

Equations: ``M(q) q̈ + V(q, q̇) + G(q) = Sᵀ τ + Jᵀ f`` with, for each body b of mass m_b,
inertia I_b about its centre of mass c_b and absolute angle θ_b,

    M = Σ_b m_b J_bᵀ J_b + I_b A_bᵀ A_b        J_b = ∂c_b/∂q (2×n),  A_b = ∂θ_b/∂q (1×n)
    V = Σ_b m_b J_bᵀ (J̇_b q̇)                  (planar: A_b is constant, no gyroscopic term)
    G = Σ_b m_b g J_b[y]ᵀ                      (gravity along −y)

Every body angle is a sum of coordinates, so positions are polynomials in the base
translation and in c_b = cos θ_b, s_b = sin θ_b, which are kept as symbols: derivatives
follow from ∂c_b/∂θ_b = −s_b, ∂s_b/∂θ_b = c_b and ∂θ_b/∂q_j = A_b[j] ∈ {0, 1}. The
emitter later binds c_b, s_b to cos and sin of the summed coordinates (one sincos per body).

Body parameters (masses, centres of mass, inertias, joint offsets, point positions and
radii, gravity) are symbols too: they become the parameter-vector input ``p``.
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from .model_file import Model

Vec2 = tuple[sp.Expr, sp.Expr]


@dataclass(frozen=True)
class Parameter:
    """One entry of the parameter vector: its name (e.g. ``thigh_r.mass``), SymPy symbol
    and default value from the model file (SI units)."""

    name: str
    symbol: sp.Symbol
    default: float


@dataclass
class SymbolicModel:
    """The derived expressions. Matrices are SymPy ``Matrix`` objects; all expressions are
    in the coordinate order of ``model.coordinates``."""

    model: Model
    q: list[sp.Symbol]
    qd: list[sp.Symbol]
    parameters: list[Parameter]
    body_trig: dict[str, tuple[sp.Symbol, sp.Symbol]]  # body -> (cos θ_b, sin θ_b) symbols
    body_path: dict[str, list[int]]  # body -> A_b, 0/1 per coordinate
    mass_matrix: sp.Matrix  # n×n, kg m^2 / kg
    coriolis: sp.Matrix  # n×1, V(q, q̇)
    gravity: sp.Matrix  # n×1, G(q)
    point_positions: sp.Matrix  # 2×n_points, ground frame (m)
    point_velocities: sp.Matrix  # 2×n_points (m/s)
    point_omegas: sp.Matrix  # 1×n_points, angular velocity of each point's body (rad/s)
    point_jacobians: sp.Matrix  # 3 n_points × n: rows (ẋ, ẏ, ω) of each point
    com_position: sp.Matrix  # 2×1, whole-body centre of mass
    com_velocity: sp.Matrix  # 2×1
    kinetic_energy: sp.Expr  # J
    potential_energy: sp.Expr  # J, zero at y = 0


def parameter_layout(model: Model) -> list[tuple[str, float]]:
    """Names and defaults of the parameter vector, in order: gravity; per body (parents
    first) mass, com_x, com_y, inertia and, but for the base, joint_x, joint_y; per point
    x, y and, for a contact sphere, radius."""
    layout = [("gravity", model.gravity)]
    for b in model.bodies:
        layout += [
            (f"{b.name}.mass", b.mass),
            (f"{b.name}.com_x", b.com[0]),
            (f"{b.name}.com_y", b.com[1]),
            (f"{b.name}.inertia", b.inertia),
        ]
        if b.joint_in_parent is not None:
            layout += [
                (f"{b.name}.joint_x", b.joint_in_parent[0]),
                (f"{b.name}.joint_y", b.joint_in_parent[1]),
            ]
    for pt in model.points:
        layout += [(f"{pt.name}.x", pt.position[0]), (f"{pt.name}.y", pt.position[1])]
        if pt.radius is not None:
            layout.append((f"{pt.name}.radius", pt.radius))
    return layout


def derive(model: Model) -> SymbolicModel:
    """Derive every expression of the generated functions for ``model``."""
    n = len(model.coordinates)
    index = {c: i for i, c in enumerate(model.coordinates)}
    q = [sp.Symbol(f"q_{c}") for c in model.coordinates]
    qd = [sp.Symbol(f"qd_{c}") for c in model.coordinates]
    parameters = [
        Parameter(name, sp.Symbol("p_" + name.replace(".", "__")), value)
        for name, value in parameter_layout(model)
    ]
    par = {p.name: p.symbol for p in parameters}

    trig: dict[str, tuple[sp.Symbol, sp.Symbol]] = {}
    path: dict[str, list[int]] = {}
    origin: dict[str, Vec2] = {}
    for b in model.bodies:  # parents first
        trig[b.name] = (sp.Symbol(f"cos_{b.name}"), sp.Symbol(f"sin_{b.name}"))
        if b.parent is None:
            a = [0] * n
            a[index[model.base.rotation]] = 1
            origin[b.name] = (q[index[model.base.x]], q[index[model.base.y]])
        else:
            a = list(path[b.parent])
            a[index[b.joint]] = 1
            offset = (par[f"{b.name}.joint_x"], par[f"{b.name}.joint_y"])
            origin[b.name] = _add(origin[b.parent], _rotate(trig[b.parent], offset))
        path[b.name] = a

    def on_body(body: str, local: Vec2) -> Vec2:
        return _add(origin[body], _rotate(trig[body], local))

    omega = {b: sum((qd[j] for j in range(n) if path[b][j]), sp.Integer(0)) for b in path}

    def jacobian(pos: Vec2) -> sp.Matrix:
        """∂pos/∂q, 2×n."""
        cols = []
        for j in range(n):
            col = [sp.Integer(0), sp.Integer(0)]
            if j == index[model.base.x]:
                col[0] = sp.Integer(1)
            elif j == index[model.base.y]:
                col[1] = sp.Integer(1)
            else:
                for b in path:
                    if path[b][j]:
                        d = _d_dtheta(pos, trig[b])
                        col = [col[0] + d[0], col[1] + d[1]]
            cols.append(col)
        return sp.Matrix(2, n, lambda i, j: cols[j][i])

    def convective(pos: Vec2) -> sp.Matrix:
        """J̇ q̇ = Σ_ab ∂²pos/∂θ_a∂θ_b ω_a ω_b, 2×1."""
        acc = [sp.Integer(0), sp.Integer(0)]
        for a in path:
            first = _d_dtheta(pos, trig[a])
            if first == (0, 0):
                continue
            for b in path:
                second = _d_dtheta(first, trig[b])
                acc = [acc[i] + second[i] * omega[a] * omega[b] for i in range(2)]
        return sp.Matrix(acc)

    qd_vec = sp.Matrix(qd)
    mass_matrix = sp.zeros(n, n)
    coriolis = sp.zeros(n, 1)
    gravity = sp.zeros(n, 1)
    com_sum = sp.zeros(2, 1)
    com_velocity_sum = sp.zeros(2, 1)
    kinetic = sp.Integer(0)
    potential = sp.Integer(0)
    total_mass = sp.Integer(0)
    g = par["gravity"]
    for b in model.bodies:
        m, inertia = par[f"{b.name}.mass"], par[f"{b.name}.inertia"]
        com = on_body(b.name, (par[f"{b.name}.com_x"], par[f"{b.name}.com_y"]))
        jac = jacobian(com)
        a = sp.Matrix([path[b.name]])
        mass_matrix += m * jac.T * jac + inertia * a.T * a
        coriolis += m * jac.T * convective(com)
        gravity += m * g * jac[1, :].T
        velocity = jac * qd_vec
        com_sum += m * sp.Matrix(com)
        com_velocity_sum += m * velocity
        kinetic += (m * (velocity[0] ** 2 + velocity[1] ** 2) + inertia * omega[b.name] ** 2) / 2
        potential += m * g * com[1]
        total_mass += m
    # Symmetrise exactly: build the upper triangle once and mirror it.
    mass_matrix = sp.Matrix(n, n, lambda i, j: mass_matrix[min(i, j), max(i, j)])

    n_points = len(model.points)
    positions, velocities, omegas, rows = [], [], [], []
    for pt in model.points:
        pos = on_body(pt.body, (par[f"{pt.name}.x"], par[f"{pt.name}.y"]))
        jac = jacobian(pos)
        positions.append(pos)
        velocities.append(tuple(jac * qd_vec))
        omegas.append(omega[pt.body])
        rows += [jac[0, :], jac[1, :], sp.Matrix([path[pt.body]])]

    return SymbolicModel(
        model=model,
        q=q,
        qd=qd,
        parameters=parameters,
        body_trig=trig,
        body_path=path,
        mass_matrix=mass_matrix,
        coriolis=coriolis,
        gravity=gravity,
        point_positions=sp.Matrix(2, n_points, lambda i, k: positions[k][i]),
        point_velocities=sp.Matrix(2, n_points, lambda i, k: velocities[k][i]),
        point_omegas=sp.Matrix(1, n_points, lambda i, k: omegas[k]),
        point_jacobians=sp.Matrix.vstack(*rows) if rows else sp.zeros(0, n),
        com_position=com_sum / total_mass,
        com_velocity=com_velocity_sum / total_mass,
        kinetic_energy=kinetic,
        potential_energy=potential,
    )


def _rotate(cs: tuple[sp.Symbol, sp.Symbol], r: Vec2) -> Vec2:
    """R(θ) r for the body whose (cos θ, sin θ) symbols are ``cs``."""
    c, s = cs
    return (c * r[0] - s * r[1], s * r[0] + c * r[1])


def _add(a: Vec2, b: Vec2) -> Vec2:
    return (a[0] + b[0], a[1] + b[1])


def _d_dtheta(v: Vec2, cs: tuple[sp.Symbol, sp.Symbol]) -> Vec2:
    """∂v/∂θ for the body angle θ whose (cos θ, sin θ) symbols are ``cs``."""
    c, s = cs
    return tuple(sp.expand(x.diff(c) * (-s) + x.diff(s) * c) for x in v)
