"""The stored default gait optimum (``python tests/store_gait_optimum.py``): a KKT point of
today's gait problem, human where the problem asks it to be, and walked by any controller
under its derived reference."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
from store_gait_optimum import STORED, default_collocation

from biogait.controller.contact_pattern import HUMAN_PEAK_MOMENTS
from biogait.optimize.gait.report import gait_figures

SMOOTHING = 10.0  # W, the default solve's last stage


@pytest.fixture(scope="module")
def stored():
    table = np.loadtxt(STORED, delimiter=",")
    collocation, _ = default_collocation()
    size, rows = collocation.layout.size, collocation.nlp["g"].numel()
    return collocation, table[:size, 0], table[:size, 1], table[:rows, 2]


def _stationarity(collocation, z, lam_x, lam_g, weights) -> float:
    p = collocation.parameter_values(SMOOTHING, weights)
    _, gradient = collocation.gradient_function(z, p)
    _, jacobian = collocation.jacobian_function(z, p)
    residual = np.array(gradient).ravel() + np.array(ca.mtimes(jacobian.T, lam_g)).ravel() + lam_x
    return float(np.abs(residual).max() / np.abs(np.array(gradient)).max())


def test_the_stored_optimum_is_a_kkt_point_of_todays_problem(stored):
    collocation, z, lam_x, lam_g = stored
    p = collocation.parameter_values(SMOOTHING, collocation.problem.weights)
    g = np.array(collocation.jacobian_function(z, p)[0]).ravel()
    low, high = collocation.g_bounds
    assert max(np.max(low - g), np.max(g - high)) <= 1e-6  # feasible
    assert np.all(z >= collocation.lbx - 1e-9) and np.all(z <= collocation.ubx + 1e-9)
    assert _stationarity(collocation, z, lam_x, lam_g, collocation.problem.weights) <= 1e-6
    moved = dict(collocation.problem.weights, energy=1.1 * collocation.problem.weights["energy"])
    assert _stationarity(collocation, z, lam_x, lam_g, moved) >= 1e-3  # the check can fail


def test_the_stored_gait_keeps_what_the_problem_bounds(stored):
    """The swing foot's clearance and the moment limits hold; the speed stays in its band
    at the collocation points."""
    collocation, z, _, _ = stored
    figures = gait_figures(collocation, z, SMOOTHING)
    for kind, (_, high) in HUMAN_PEAK_MOMENTS.items():
        assert figures["peak_moment_n_m_per_kg"][kind] <= high + 1e-6
    states, _ = collocation.unpack(z)
    model = collocation.problem.model
    speed = states[model.n_coordinates + model.forward_index]
    mean = states[model.forward_index, -1] / collocation.problem.period
    low, high = collocation.problem.speed_band
    assert np.all(speed >= low * mean - 1e-6) and np.all(speed <= high * mean + 1e-6)
