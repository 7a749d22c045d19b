"""The generated equations of motion against Pinocchio, built independently from the same
model file, at 100 random states."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import random_states
from oracles import PinocchioModel

N_STATES = 100


def relative_error(a, b):
    return np.max(np.abs(np.asarray(a) - np.asarray(b))) / max(np.max(np.abs(b)), 1e-300)


@pytest.fixture(scope="module")
def oracle(model_description):
    return PinocchioModel(model_description)


def call(model, name, *args):
    out = model[name](*args)
    out = out if isinstance(out, tuple) else (out,)
    return [np.array(o) for o in out]


def test_mass_matrix_and_bias_match_pinocchio(model, oracle):
    p = model.default_parameters
    worst_M = worst_h = 0.0
    for q, qd in random_states(model.n_coordinates, N_STATES):
        (M,) = call(model, "mass_matrix", q, p)
        (h,) = call(model, "bias", q, qd, p)
        worst_M = max(worst_M, relative_error(M, oracle.mass_matrix(q)))
        worst_h = max(worst_h, relative_error(h.ravel(), oracle.bias(q, qd)))
    assert worst_M <= 1e-10
    assert worst_h <= 1e-10


def test_coriolis_plus_gravity_is_bias(model, oracle):
    p = model.default_parameters
    for q, qd in random_states(model.n_coordinates, 10, seed=1):
        (V,) = call(model, "coriolis", q, qd, p)
        (G,) = call(model, "gravity", q, p)
        (h,) = call(model, "bias", q, qd, p)
        assert relative_error(G.ravel(), oracle.gravity(q)) <= 1e-10
        np.testing.assert_allclose(V + G, h, rtol=0, atol=1e-12 * np.abs(h).max())


def test_mass_matrix_symmetric_positive_definite(model):
    p = model.default_parameters
    for q, _ in random_states(model.n_coordinates, N_STATES, seed=2):
        (M,) = call(model, "mass_matrix", q, p)
        assert np.array_equal(M, M.T)
        assert np.linalg.eigvalsh(M).min() > 0


def test_forward_dynamics_matches_pinocchio_aba(model, oracle):
    p = model.default_parameters
    n, k = model.n_coordinates, len(model.point_names)
    rng = np.random.default_rng(3)
    for q, qd in random_states(n, 20, seed=3):
        tau = rng.normal(0, 50, len(model.actuated))
        (qdd,) = call(model, "forward_dynamics", q, qd, tau, np.zeros(3 * k), p)
        full = np.zeros(n)
        full[model.actuated_index] = tau
        assert relative_error(qdd.ravel(), oracle.forward_dynamics(q, qd, full)) <= 1e-10


def test_forward_dynamics_inverts_inverse_dynamics(model):
    p = model.default_parameters
    n, k = model.n_coordinates, len(model.point_names)
    rng = np.random.default_rng(4)
    worst = 0.0
    for q, qd in random_states(n, N_STATES, seed=4):
        tau = rng.normal(0, 50, len(model.actuated))
        f = rng.normal(0, 200, 3 * k)
        (qdd,) = call(model, "forward_dynamics", q, qd, tau, f, p)
        (Q,) = call(model, "inverse_dynamics", q, qd, qdd, f, p)
        expected = np.zeros(n)
        expected[model.actuated_index] = tau
        worst = max(worst, np.abs(Q.ravel() - expected).max() / np.abs(tau).max())
    assert worst <= 1e-10


def test_points_match_pinocchio_frames(model, oracle):
    p = model.default_parameters
    for q, qd in random_states(model.n_coordinates, 20, seed=5):
        pos, vel, angle, omega = call(model, "points", q, qd, p)
        (J,) = call(model, "jacobians", q, p)
        pos_o, vel_o, J_o = oracle.points(q, qd)
        assert relative_error(pos, pos_o) <= 1e-12
        assert relative_error(vel, vel_o) <= 1e-12
        assert relative_error(J, J_o) <= 1e-12
        np.testing.assert_allclose(omega.ravel(), J_o[2::3] @ qd, atol=1e-12)
        np.testing.assert_allclose(angle.ravel(), J_o[2::3] @ q, atol=1e-12)


def test_point_jacobians_match_finite_differences(model):
    p = model.default_parameters
    n = model.n_coordinates
    step = 1e-6
    for q, _ in random_states(n, 10, seed=6):
        (J,) = call(model, "jacobians", q, p)
        for j in range(n):
            dq = np.zeros(n)
            dq[j] = step
            plus = call(model, "points", q + dq, np.zeros(n), p)
            minus = call(model, "points", q - dq, np.zeros(n), p)
            d_pos = (plus[0] - minus[0]) / (2 * step)  # 2×k
            d_angle = (plus[2] - minus[2]) / (2 * step)  # 1×k
            np.testing.assert_allclose(J[0::3, j], d_pos[0], atol=1e-8)
            np.testing.assert_allclose(J[1::3, j], d_pos[1], atol=1e-8)
            np.testing.assert_allclose(J[2::3, j], d_angle[0], atol=1e-8)


def test_com_and_energy_match_pinocchio(model, oracle):
    p = model.default_parameters
    for q, qd in random_states(model.n_coordinates, 20, seed=7):
        com, com_vel = call(model, "com", q, qd, p)
        kinetic, potential = call(model, "energy", q, qd, p)
        com_o, com_vel_o = oracle.com(q, qd)
        kinetic_o, potential_o = oracle.energy(q, qd)
        assert relative_error(com.ravel(), com_o) <= 1e-12
        assert relative_error(com_vel.ravel(), com_vel_o) <= 1e-12
        assert abs(kinetic.item() - kinetic_o) <= 1e-12 * abs(kinetic_o)
        assert abs(potential.item() - potential_o) <= 1e-12 * abs(potential_o)


def test_external_wrench_enters_through_point_jacobian(model, oracle):
    """A wrench (fx, fy, mz) at a point equals generalized forces Jᵀ f in Pinocchio's aba."""
    p = model.default_parameters
    n, k = model.n_coordinates, len(model.point_names)
    rng = np.random.default_rng(8)
    for q, qd in random_states(n, 10, seed=8):
        f = rng.normal(0, 100, 3 * k)
        (qdd,) = call(model, "forward_dynamics", q, qd, np.zeros(len(model.actuated)), f, p)
        _, _, J_o = oracle.points(q, qd)
        assert relative_error(qdd.ravel(), oracle.forward_dynamics(q, qd, J_o.T @ f)) <= 1e-10
