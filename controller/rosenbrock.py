"""The held-torque plant's integrator: the linearly implicit two-stage Rosenbrock method
ROS2 (Verwer, Spee, Blom and Hundsdorfer 1999, SIAM J Sci Comput 20:1456), four steps of
0.25 ms per control period by default (:data:`~.simulation.DEFAULT_STEPS`).

Between two control updates the torques are held, so the plant ẋ = f(x) (x = (q, q̇);
q̈ the forward dynamics under the held τ, the contact wrenches and the push) is stiff only
through the contact: the Jacobian's eigenvalues reach about −10⁴ s⁻¹, which limits
explicit RK4 to steps of about 0.25 ms. ROS2 is L-stable, so the step is set by accuracy
alone:

    W = I − γ h A,   γ = 1 + 1/√2,   A = ∂f/∂x at the step's start
    W k₁ = f(x₀)
    W k₂ = f(x₀ + h k₁) − 2 k₁
    x₁  = x₀ + h (3/2 k₁ + 1/2 k₂)

It is second order for any matrix A (a W-method: A cancels from the h² term), so A is
evaluated once per control period and kept by its steps; this module uses the exact A at
the period's start. The step is set by what the shipped controllers do with it: at
0.25 ms the baseline's fall after the paper's −150 N push comes at 2.619 s, as with RK4 at
0.1 ms (2.620 s), and halving the step changes no joint RMSE by 1 % and the final pelvis
tx by under 1 mm (tests/test_simulation_convergence.py); at 0.5 ms that fall comes at
2.41 s.

A comes from the inverse dynamics, not from differentiating the forward dynamics. With
a = q̈(x₀) held, r(q, q̇) = M(q) a + h(q, q̇) − Jᵀf(q, q̇) − Sᵀτ vanishes along the
motion, so M A = [K, D] with K = −∂r/∂q and D = −∂r/∂q̇ (N m per rad or m, N m s per rad
or m). W's lower block then reduces to one n × n system,

    (M − γh D − γ²h² K) k_v = M r_v + γh K r_q,   k_q = r_q + γh k_v,

for a right-hand side r = (r_q, r_v), solved by an LU factorization without pivoting
built once per step: the matrix is the mass matrix (symmetric positive definite) plus
the contact's damping and stiffness scaled by γh and γ²h², which only add to its
diagonal dominance for the dissipative contact law.
"""

from __future__ import annotations

import casadi as ca

from ..model import GeneratedModel

GAMMA = 1 + 2 ** -0.5  # ROS2's γ: L-stable, second order


def lu_solver(S):
    """The solve b ↦ S⁻¹ b for a square SX matrix S, by an LU factorization without
    pivoting (Doolittle), the factors shared by every solve."""
    m = S.shape[0]
    upper = [[S[i, j] for j in range(m)] for i in range(m)]
    lower = [[None] * m for _ in range(m)]
    for k in range(m):
        for i in range(k + 1, m):
            lower[i][k] = upper[i][k] / upper[k][k]
            for j in range(k + 1, m):
                upper[i][j] = upper[i][j] - lower[i][k] * upper[k][j]
    inverse_diagonal = [1 / upper[k][k] for k in range(m)]

    def solve(b):
        y = [b[i] for i in range(m)]
        for i in range(m):
            for k in range(i):
                y[i] = y[i] - lower[i][k] * y[k]
        x = [None] * m
        for i in reversed(range(m)):
            total = y[i]
            for j in range(i + 1, m):
                total = total - upper[i][j] * x[j]
            x[i] = total * inverse_diagonal[i]
        return ca.vertcat(*x)

    return solve


def inverse_dynamics_stiffness(model: GeneratedModel, q, qd, qdd, p, wrenches):
    """(K, D): −∂r/∂q and −∂r/∂q̇ (n × n) of the inverse-dynamics residual r = M(q) q̈ +
    h(q, q̇) − J(q)ᵀ f(q, q̇) (the generated ``inverse_dynamics``) at the given q̈ held
    fixed; ``wrenches(q, q̇)`` gives the point wrenches f (3 per model point, ground
    frame). Symbolic (SX)."""
    n = model.n_coordinates
    q_s, qd_s = ca.SX.sym("q", n), ca.SX.sym("qd", n)
    residual = model["inverse_dynamics"](q_s, qd_s, qdd, wrenches(q_s, qd_s), p)
    K = -ca.jacobian(residual, q_s)
    D = -ca.jacobian(residual, qd_s)
    return ca.substitute([K, D], [q_s, qd_s], [q, qd])


def ros2_period(model: GeneratedModel, rate_held: ca.Function, wrenches, step: float,
                substeps: int) -> ca.Function:
    """``ros2_period(x, t, tau, p, push, xdot) → x(t + substeps·step)``: ``substeps`` ROS2
    steps of ``step`` s under the held torques τ, an SX function; ``xdot`` is the plant's ẋ
    at (x, t), which the caller has from the control update. ``rate_held(x, t, tau, p, push)``
    is the plant's ẋ and ``wrenches(q, q̇, p, push_force)`` its point wrenches (push =
    (force N, start s, stop s), as in :func:`~.simulation.closed_loop_functions`). The
    Jacobian is evaluated once, at (x, t), and kept by every step: a W-method stays second
    order with it. The push is a step in time that the plant sees at each stage's time;
    the plant has no other time dependence."""
    n, n_a = model.n_coordinates, len(model.actuated)
    x, t = ca.SX.sym("x", 2 * n), ca.SX.sym("t")
    tau, p = ca.SX.sym("tau", n_a), ca.SX.sym("p", len(model.parameter_names))
    push, xdot = ca.SX.sym("push", 3), ca.SX.sym("xdot", 2 * n)
    rate = xdot
    q, qd = x[:n], x[n:]
    push_force = push[0] * (t >= push[1]) * (t < push[2])
    K, D = inverse_dynamics_stiffness(model, q, qd, rate[n:], p,
                                      lambda q_s, qd_s: wrenches(q_s, qd_s, p, push_force))
    M = model["mass_matrix"](q, p)
    gh = GAMMA * step
    solve = lu_solver(M - gh * D - gh * gh * K)

    def w_solve(r):  # W⁻¹ r
        kv = solve(ca.mtimes(M, r[n:]) + gh * ca.mtimes(K, r[:n]))
        return ca.vertcat(r[:n] + gh * kv, kv)

    state = x
    for s in range(substeps):
        time = t + s * step
        if s > 0:
            rate = rate_held(state, time, tau, p, push)
        k1 = w_solve(rate)
        k2 = w_solve(rate_held(state + step * k1, time + step, tau, p, push) - 2 * k1)
        state = state + step * (1.5 * k1 + 0.5 * k2)
    return ca.Function("ros2_period", [x, t, tau, p, push, xdot], [state], {"cse": True})
