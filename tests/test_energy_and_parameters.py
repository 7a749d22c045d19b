"""Energy conservation of the free system, and parameters as true inputs."""

from __future__ import annotations

import casadi as ca
import numpy as np
from conftest import random_states
from oracles import PinocchioModel


def test_free_motion_conserves_energy(model):
    """No torque, no contact, no external force: 1 s of RK4 at 0.1 ms from a moving state
    keeps kinetic + potential energy to a relative drift below 1e-8."""
    n, k = model.n_coordinates, len(model.point_names)
    p = model.default_parameters
    fd = model["forward_dynamics"]
    x = ca.MX.sym("x", 2 * n)
    dt = 1e-4

    def rate(state):
        return ca.vertcat(
            state[n:], fd(state[:n], state[n:], np.zeros(len(model.actuated)), np.zeros(3 * k), p)
        )

    k1 = rate(x)
    k2 = rate(x + dt / 2 * k1)
    k3 = rate(x + dt / 2 * k2)
    k4 = rate(x + dt * k3)
    step = ca.Function("rk4", [x], [x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)])
    one_second = step.mapaccum(10_000)

    rng = np.random.default_rng(11)
    q0 = rng.uniform(-0.8, 0.8, n)
    qd0 = rng.uniform(-2, 2, n)
    energy = model["energy"]
    e0 = float(sum(energy(q0, qd0, p)))
    history = np.array(one_second(np.concatenate([q0, qd0])))
    drift = max(abs(float(sum(energy(s[:n], s[n:], p))) - e0) for s in history.T[::500]) / abs(e0)
    assert float(energy(q0, qd0, p)[0]) > 10  # really moving: kinetic energy above 10 J
    assert drift <= 1e-8


def test_doubling_every_mass_scales_M_and_G_by_two(model):
    """Masses and mass moments of inertia doubled: M and G double (exactly, in floating
    point: every term is linear in one mass or inertia)."""
    names = model.parameter_names
    p = model.default_parameters
    doubled = p.copy()
    for i, name in enumerate(names):
        if name.endswith((".mass", ".inertia")):
            doubled[i] *= 2
    for q, _ in random_states(model.n_coordinates, 20, seed=12):
        M, M2 = (np.array(model["mass_matrix"](q, pp)) for pp in (p, doubled))
        G, G2 = (np.array(model["gravity"](q, pp)) for pp in (p, doubled))
        np.testing.assert_allclose(M2, 2 * M, rtol=1e-15, atol=0)
        np.testing.assert_allclose(G2, 2 * G, rtol=1e-15, atol=0)
        assert not np.allclose(M, M2)


def test_changed_parameters_change_the_answer_without_regenerating(model, model_description):
    """A longer right thigh, heavier foot and stronger gravity, given only through p, agree
    with a Pinocchio model built with those numbers."""
    overrides = {
        "shank_r.joint_y": -0.5,
        "foot_l.mass": 2.0,
        "gravity": 9.5,
        "toe_r.x": 0.25,
        "hat.com_y": 0.3,
    }
    p = model.parameters(overrides)
    oracle = PinocchioModel(model_description, overrides)
    default_oracle = PinocchioModel(model_description)
    for q, qd in random_states(model.n_coordinates, 20, seed=13):
        M = np.array(model["mass_matrix"](q, p))
        h = np.array(model["bias"](q, qd, p)).ravel()
        np.testing.assert_allclose(M, oracle.mass_matrix(q), rtol=0, atol=1e-10 * np.abs(M).max())
        np.testing.assert_allclose(h, oracle.bias(q, qd), rtol=0, atol=1e-10 * np.abs(h).max())
        assert not np.allclose(M, default_oracle.mass_matrix(q))
        pos = np.array(model["points"](q, qd, p)[0])
        np.testing.assert_allclose(pos, oracle.points(q, qd)[0], atol=1e-12)
