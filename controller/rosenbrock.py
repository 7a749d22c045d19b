"""The held-torque plant's integrator: Rodas3, the four-stage, third-order, stiffly accurate
Rosenbrock method of Sandu, Verwer, Blom, Spee, Carmichael and Potra (1997, Atmos Environ
31:3459, "Benchmarking stiff ODE solvers for atmospheric chemistry problems II"), one step
per 1 ms control period by default (:data:`~.simulation.DEFAULT_STEPS`).

Between two control updates the torques are held, so the plant ẋ = f(x) (x = (q, q̇);
q̈ the forward dynamics under the held τ, the contact wrenches and the push) is stiff only
through the contact: the Jacobian's eigenvalues reach about −10⁴ s⁻¹, which limits
explicit RK4 to steps of about 0.25 ms. Rodas3 is L-stable, so the step is set by accuracy
alone. With A = ∂f/∂x at the step's start, W = I − γhA and γ = 1/2, its stages are

    k₁ = γh W⁻¹ f(x₀)
    k₂ = γh W⁻¹ (f(x₀) + 4 k₁ / h)
    k₃ = γh W⁻¹ (f(x₀ + 2k₁) + (k₁ − k₂) / h)
    k₄ = γh W⁻¹ (f(x₀ + 2k₁ + k₃) + (k₁ − k₂ − 8/3 k₃) / h)
    x₁ = x₀ + 2k₁ + k₃ + k₄

(the coefficients as tabulated by KPP, Damian, Sandu et al. 2002, Comput Chem Eng
26:1567): two new evaluations of f and four solves with one factorization per step. It is a
Rosenbrock method, not a W-method: third order needs the exact Jacobian, so A is evaluated
at every step's start. The push is held over a step as the torques are over a period (its
force at the step's start, so a push edge off the step grid acts from the next step): the
plant is then autonomous within every step and the method keeps its order through a push's
edges.

The step is set by what a user of the results sees (tests/test_simulation_convergence.py):
at 1 ms the baseline's fall after the paper's −150 N push comes at 2.621 s, against 2.620 s
at 0.5 and at 0.25 ms; halving the step moves no joint RMSE by 0.01° and no walking run's
final pelvis x by 2 mm.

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

GAMMA = 0.5  # Rodas3's γ


def rodas3_period(
    model: GeneratedModel, rate_held: ca.Function, wrenches, step: float, substeps: int
) -> ca.Function:
    """``rodas3_period(x, t, tau, p, push, xdot) → x(t + substeps·step)``: ``substeps``
    Rodas3 steps of ``step`` s under the held torques τ, an SX function; ``xdot`` is the
    plant's ẋ at (x, t), which the caller has from the control update. ``rate_held(x, t,
    tau, p, push)`` is the plant's ẋ and ``wrenches(q, q̇, p, push_force)`` its point
    wrenches (push = (force N, start s, stop s), as in
    :func:`~.simulation.closed_loop_functions`). The Jacobian is evaluated and factorized at
    every step's start; the push is the one at t over the whole call (module docstring)."""
    n, n_a = model.n_coordinates, len(model.actuated)
    x, t = ca.SX.sym("x", 2 * n), ca.SX.sym("t")
    tau, p = ca.SX.sym("tau", n_a), ca.SX.sym("p", len(model.parameter_names))
    push, xdot = ca.SX.sym("push", 3), ca.SX.sym("xdot", 2 * n)
    push_force = push[0] * (t >= push[1]) * (t < push[2])
    h, gh = step, GAMMA * step

    def f(state):  # the plant's ẋ, the push as at t
        return rate_held(state, t, tau, p, push)

    state = x
    for s in range(substeps):
        f0 = xdot if s == 0 else f(state)
        q, qd = state[:n], state[n:]
        K, D = inverse_dynamics_stiffness(
            model, q, qd, f0[n:], p, lambda q_s, qd_s: wrenches(q_s, qd_s, p, push_force)
        )
        M = model["mass_matrix"](q, p)
        solve = lu_solver(M - gh * D - gh * gh * K)

        def stage(r, solve=solve, M=M, K=K):  # γh W⁻¹ r
            kv = solve(ca.mtimes(M, r[n:]) + gh * ca.mtimes(K, r[:n]))
            return gh * ca.vertcat(r[:n] + gh * kv, kv)

        k1 = stage(f0)
        k2 = stage(f0 + 4 / h * k1)
        k3 = stage(f(state + 2 * k1) + (k1 - k2) / h)
        k4 = stage(f(state + 2 * k1 + k3) + (k1 - k2 - 8 / 3 * k3) / h)
        state = state + 2 * k1 + k3 + k4
    return ca.Function("rodas3_period", [x, t, tau, p, push, xdot], [state], {"cse": True})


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
