"""Forward dynamics by the articulated-body algorithm, written over CasADi SX symbols.

Featherstone's recursion (Rigid Body Dynamics Algorithms, 2008, Table 7.1 and §9.3 for the
floating base) specialised to planar trees: O(n) operations where the symbolic route's
dense LDLᵀ of M grows as O(n³). It is built once at generation time from the model file
alone (no SymPy) and emitted like every other contract function.

Planar spatial vectors, in a body's frame at its origin (the joint with its parent):
motion (ω, vx, vy) in rad/s and m/s, force (n, fx, fy) in N m and N. A revolute joint's
motion subspace is S = (1, 0, 0) in the child frame. ``X`` below maps motion vectors from
the parent frame to the child frame; its transpose maps child forces to the parent.
Conventions (x forward, y up, angles counter-clockwise) are the model file's, and the
inputs and output are exactly those of the contract's ``forward_dynamics``.
"""

from __future__ import annotations

import casadi as ca

from .ldl import ldl_solve
from .model_file import Model


def motion_transform(c: ca.SX, s: ca.SX, offset: tuple) -> ca.SX:
    """X (3×3) from a parent frame to a child frame whose origin is at ``offset`` (m, in
    the parent frame) and which is rotated relative to the parent by the angle whose
    cosine and sine are ``c`` and ``s``."""
    rx, ry = offset
    return ca.vertcat(
        ca.horzcat(1, 0, 0), ca.horzcat(-c * ry + s * rx, c, s), ca.horzcat(s * ry + c * rx, -s, c)
    )


def spatial_inertia(mass: ca.SX, com: tuple, inertia: ca.SX) -> ca.SX:
    """Planar spatial inertia (3×3) about the body origin, of a body of ``mass`` (kg) with
    its centre of mass at ``com`` (m, body frame) and ``inertia`` about it (kg m²)."""
    cx, cy = com
    return ca.vertcat(
        ca.horzcat(inertia + mass * (cx * cx + cy * cy), -mass * cy, mass * cx),
        ca.horzcat(-mass * cy, mass, 0),
        ca.horzcat(mass * cx, 0, mass),
    )


def motion_cross(v: ca.SX, m: ca.SX) -> ca.SX:
    """v ×ₘ m for planar motion vectors."""
    return ca.vertcat(0, -v[0] * m[2] + v[2] * m[0], v[0] * m[1] - v[1] * m[0])


def force_cross(v: ca.SX, f: ca.SX) -> ca.SX:
    """v ×* f for a planar motion vector v and force vector f."""
    return ca.vertcat(v[1] * f[2] - v[2] * f[1], -v[0] * f[2], v[0] * f[1])


def _force_at(local: tuple, force_x: ca.SX, force_y: ca.SX, moment: ca.SX) -> ca.SX:
    """Spatial force at a body origin of a force (body frame, N) applied at ``local`` (m,
    body frame) plus a free ``moment`` (N m)."""
    return ca.vertcat(moment + local[0] * force_y - local[1] * force_x, force_x, force_y)


def articulated_forward_dynamics(
    model: Model, q: ca.SX, qd: ca.SX, tau: ca.SX, f: ca.SX, p: ca.SX, parameter_names: list[str]
) -> ca.SX:
    """q̈ (n) of ``M q̈ + h = Sᵀτ + Jᵀf`` by the articulated-body algorithm.

    ``f`` stacks a ground-frame wrench (fx, fy, mz) per model point, applied at the point;
    ``tau`` holds the actuated coordinates' generalized forces in coordinate order; ``p`` is
    the parameter vector whose entry names are ``parameter_names``."""
    index = {c: i for i, c in enumerate(model.coordinates)}
    par = {name: p[i] for i, name in enumerate(parameter_names)}
    generalized = [ca.SX(0)] * len(model.coordinates)
    for a, name in enumerate(model.actuated):
        generalized[index[name]] = tau[a]
    base = model.base
    rot, bx, by = (index[c] for c in base.coordinates)

    # (cos, sin) of each body's absolute angle, composed along the tree (no extra trig).
    rotation, velocity, bias, inertia, transform, bias_accel = {}, {}, {}, {}, {}, {}
    for b in model.bodies:  # parents first: velocities and velocity-product terms
        if b.parent is None:
            c, s = ca.cos(q[rot]), ca.sin(q[rot])
            rotation[b.name] = (c, s)
            velocity[b.name] = ca.vertcat(
                qd[rot], c * qd[bx] + s * qd[by], -s * qd[bx] + c * qd[by]
            )
        else:
            j = index[b.joint]
            cj, sj = ca.cos(q[j]), ca.sin(q[j])
            cp, sp = rotation[b.parent]
            rotation[b.name] = (cp * cj - sp * sj, sp * cj + cp * sj)
            transform[b.name] = motion_transform(
                cj, sj, (par[f"{b.name}.joint_x"], par[f"{b.name}.joint_y"])
            )
            joint_velocity = ca.vertcat(qd[j], 0, 0)
            velocity[b.name] = ca.mtimes(transform[b.name], velocity[b.parent]) + joint_velocity
            bias_accel[b.name] = motion_cross(velocity[b.name], joint_velocity)
        inertia[b.name] = spatial_inertia(
            par[f"{b.name}.mass"],
            (par[f"{b.name}.com_x"], par[f"{b.name}.com_y"]),
            par[f"{b.name}.inertia"],
        )
        bias[b.name] = force_cross(velocity[b.name], ca.mtimes(inertia[b.name], velocity[b.name]))

    for k, pt in enumerate(model.points):  # external wrenches, ground frame → body frame
        c, s = rotation[pt.body]
        fx, fy, mz = f[3 * k], f[3 * k + 1], f[3 * k + 2]
        local = (par[f"{pt.name}.x"], par[f"{pt.name}.y"])
        bias[pt.body] = bias[pt.body] - _force_at(local, c * fx + s * fy, -s * fx + c * fy, mz)
    c, s = rotation[base.body]  # generalized forces on the base coordinates
    bias[base.body] = bias[base.body] - ca.vertcat(
        generalized[rot],
        c * generalized[bx] + s * generalized[by],
        -s * generalized[bx] + c * generalized[by],
    )

    column, inverse_pivot, residual = {}, {}, {}
    for b in reversed(model.bodies[1:]):  # leaves first: articulated inertias and biases
        U = column[b.name] = inertia[b.name][:, 0]  # U = Iᴬ S
        inverse_pivot[b.name] = 1 / U[0]  # 1 / D, D = Sᵀ U
        residual[b.name] = generalized[index[b.joint]] - bias[b.name][0]  # u = τ − Sᵀ pᴬ
        scaled = U * inverse_pivot[b.name]
        reduced = inertia[b.name] - ca.mtimes(scaled, U.T)
        passed = bias[b.name] + ca.mtimes(reduced, bias_accel[b.name]) + scaled * residual[b.name]
        X = transform[b.name]
        inertia[b.parent] = inertia[b.parent] + ca.mtimes([X.T, reduced, X])
        bias[b.parent] = bias[b.parent] + ca.mtimes(X.T, passed)

    # Gravity enters as a uniform field: every acceleration below is relative to free fall
    # (a − a_g), which a uniform field adds to all bodies alike (Featherstone §5.3).
    qdd = [None] * len(model.coordinates)
    accel = {base.body: ldl_solve(inertia[base.body], -bias[base.body], [0, 1, 2])}
    for b in model.bodies[1:]:  # parents first: accelerations
        a = ca.mtimes(transform[b.name], accel[b.parent]) + bias_accel[b.name]
        qdd[index[b.joint]] = (residual[b.name] - ca.dot(column[b.name], a)) * inverse_pivot[b.name]
        accel[b.name] = a + ca.vertcat(qdd[index[b.joint]], 0, 0)

    a0, v0 = accel[base.body], velocity[base.body]
    # Spatial → classical acceleration of the base origin, then body → ground frame, then
    # back from free fall: gravity (0, −g) in the ground frame.
    ax, ay = a0[1] - v0[0] * v0[2], a0[2] + v0[0] * v0[1]
    qdd[rot], qdd[bx], qdd[by] = a0[0], c * ax - s * ay, s * ax + c * ay - par["gravity"]
    return ca.vertcat(*qdd)
