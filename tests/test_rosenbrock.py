"""The held-torque integrator's parts (controller/rosenbrock.py): the stiffness from the
inverse dynamics is the forward dynamics' Jacobian, the LU solve is a solve, a Rodas3 step
is the method's formula, and the method is third order."""

from __future__ import annotations

import casadi as ca
import numpy as np
from conftest import random_states

from biogait.controller.reference import CONSISTENT_REFERENCE, load_fourier_csv
from biogait.controller.rosenbrock import (
    GAMMA,
    inverse_dynamics_stiffness,
    lu_solver,
    rodas3_period,
)
from biogait.controller.simulation import closed_loop_functions, point_wrenches, reference_state


def _near_the_ground(model, count, seed):
    """Random states with the pelvis low enough that the foot spheres carry load."""
    y = model.coordinates.index("pelvis_ty")
    for q, qd in random_states(model.n_coordinates, count, seed):
        q, qd = 0.4 * q, 0.5 * qd
        q[y] = 0.88
        yield q, qd


def test_inverse_dynamics_stiffness_is_the_forward_dynamics_jacobian(model):
    """M⁻¹ [K, D] = ∂q̈/∂(q, q̇) of the plant under held torques, at states in contact."""
    n, n_a = model.n_coordinates, len(model.actuated)
    rate_held = closed_loop_functions(model)["rate_held"]
    x, tau = ca.SX.sym("x", 2 * n), ca.SX.sym("tau", n_a)
    p, push = model.default_parameters, ca.DM([0.0, 0.0, 0.0])
    qdd = rate_held(x, 0.0, tau, p, push)[n:]
    K, D = inverse_dynamics_stiffness(
        model, x[:n], x[n:], qdd, p, lambda q, qd: point_wrenches(model, q, qd, p, 0.0)
    )
    ours = ca.Function(
        "ours", [x, tau], [ca.solve(model["mass_matrix"](x[:n], p), ca.horzcat(K, D))]
    )
    exact = ca.Function("exact", [x, tau], [ca.jacobian(qdd, x)])
    rng = np.random.default_rng(5)
    loaded = 0
    for q, qd in _near_the_ground(model, 20, seed=41):
        state, torque = np.r_[q, qd], rng.normal(0, 30, n_a)
        expected = np.array(exact(state, torque))
        np.testing.assert_allclose(
            np.array(ours(state, torque)), expected, rtol=0, atol=1e-9 * np.abs(expected).max()
        )
        pos = np.array(model["points"](q, qd, p)[0])
        loaded += pos[1].min() < 0.05
    assert loaded >= 10  # the contact's stiffness was in the comparison


def test_lu_solver_solves():
    rng = np.random.default_rng(6)
    S = rng.normal(size=(9, 9)) + 9 * np.eye(9)
    b = rng.normal(size=9)
    symbols = ca.SX.sym("S", 9, 9)
    rhs = ca.SX.sym("b", 9)
    solve = ca.Function("solve", [symbols, rhs], [lu_solver(symbols)(rhs)])
    np.testing.assert_allclose(np.array(solve(S, b)).ravel(), np.linalg.solve(S, b), rtol=1e-12)


def test_one_step_is_the_rodas3_formula(model):
    """One Rodas3 step against the formula with numpy's W = I − γhA, A the exact Jacobian."""
    n, n_a = model.n_coordinates, len(model.actuated)
    rate_held = closed_loop_functions(model)["rate_held"]
    p, push, h = model.default_parameters, np.zeros(3), 1e-3
    step = rodas3_period(
        model, rate_held, lambda q, qd, p_, force: point_wrenches(model, q, qd, p_, force), h, 1
    )
    x = ca.SX.sym("x", 2 * n)
    tau_sym = ca.SX.sym("tau", n_a)
    jacobian = ca.Function("A", [x, tau_sym], [ca.jacobian(rate_held(x, 0.0, tau_sym, p, push), x)])
    rng = np.random.default_rng(7)
    for q, qd in _near_the_ground(model, 5, seed=42):
        x0, tau = np.r_[q, qd], rng.normal(0, 30, n_a)

        def f(state, tau=tau):
            return np.array(rate_held(state, 0.0, tau, p, push)).ravel()

        W = (np.eye(2 * n) - GAMMA * h * np.array(jacobian(x0, tau))) / (GAMMA * h)
        k1 = np.linalg.solve(W, f(x0))
        k2 = np.linalg.solve(W, f(x0) + 4 / h * k1)
        k3 = np.linalg.solve(W, f(x0 + 2 * k1) + (k1 - k2) / h)
        k4 = np.linalg.solve(W, f(x0 + 2 * k1 + k3) + (k1 - k2 - 8 / 3 * k3) / h)
        expected = x0 + 2 * k1 + k3 + k4
        got = np.array(step(x0, 0.0, tau, p, push, f(x0))).ravel()
        np.testing.assert_allclose(got, expected, rtol=0, atol=1e-9 * np.abs(expected).max())


def test_rodas3_is_third_order(model):
    """Halving the step divides the error over 8 ms of held-torque motion by about 2³
    (against a run at a sixteenth of the step), from the walking start state lifted 0.3 m
    off the ground (the method's order; in contact the stiff spheres dominate the error)."""
    n_a = len(model.actuated)
    rate_held = closed_loop_functions(model)["rate_held"]
    p, push = model.default_parameters, np.zeros(3)
    x0 = reference_state(model, load_fourier_csv(CONSISTENT_REFERENCE))
    x0[model.height_index] += 0.3
    tau = np.random.default_rng(5).normal(0, 30, n_a)

    def run(h):
        period = rodas3_period(
            model,
            rate_held,
            lambda q_, qd_, p_, force: point_wrenches(model, q_, qd_, p_, force),
            h,
            1,
        )
        x = x0
        for _ in range(round(8e-3 / h)):
            xdot = np.array(rate_held(x, 0.0, tau, p, push)).ravel()
            x = np.array(period(x, 0.0, tau, p, push, xdot)).ravel()
        return x

    exact = run(1e-3 / 16)
    errors = [np.abs(run(h) - exact).max() for h in (1e-3, 5e-4, 2.5e-4)]
    ratios = np.array(errors[:-1]) / np.array(errors[1:])
    assert np.all(ratios > 6), (errors, ratios)
