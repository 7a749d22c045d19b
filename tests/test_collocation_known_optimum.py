"""The collocation machinery of the gait problem (optimize/collocation.py's Radau IIA
coefficients, the interval layout of optimize/gait/transcription.py, its quadrature, and
Ipopt with the gait solve's options) on a problem whose optimum is known in closed form: the
minimum-effort double integrator.

    minimise ∫₀¹ u² dt   subject to  ẍ = u,  x(0) = ẋ(0) = 0,  x(1) = 1,  ẋ(1) = 0

has u*(t) = 6 − 12 t, x*(t) = 3t² − 2t³ and J* = 12 (the Euler–Lagrange equations give u
linear in t; the four boundary conditions fix it)."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from biogait.optimize.collocation import radau
from biogait.optimize.gait.solve import DEFAULT_OPTIONS


@pytest.mark.parametrize("intervals", [5, 20])
def test_the_double_integrator_reaches_its_known_optimum(intervals):
    degree = 3
    tau, D, w = radau(degree)
    h = 1.0 / intervals
    times = np.concatenate([[0.0], (h * np.arange(intervals)[:, None] + h * tau[None, 1:]).ravel()])
    points = len(times)
    X = ca.MX.sym("X", 2, points)  # (x, ẋ) at every point: the start, then d per interval
    U = ca.MX.sym("U", 1, points - 1)  # u at every collocation point
    rows = []
    for k in range(intervals):  # as the gait's: X_interval D[:, 1:] = h ẋ at its points
        block = X[:, k * degree : (k + 1) * degree + 1]
        rates = ca.vertcat(
            X[1, k * degree + 1 : (k + 1) * degree + 1], U[:, k * degree : (k + 1) * degree]
        )
        rows.append(ca.vec(ca.mtimes(block, ca.DM(D[:, 1:])) - h * rates))
    objective = ca.mtimes(U**2, ca.DM(np.tile(w, intervals) * h))
    boundary = ca.vertcat(X[:, 0], X[0, -1] - 1, X[1, -1])
    nlp = {"x": ca.vertcat(ca.vec(X), ca.vec(U)), "f": objective, "g": ca.vertcat(*rows, boundary)}
    options = {k: v for k, v in DEFAULT_OPTIONS.items() if k != "ipopt.mumps_pivot_order"}
    solver = ca.nlpsol(
        "double_integrator", "ipopt", nlp, {**options, "ipopt.print_level": 0, "print_time": False}
    )
    result = solver(x0=0, lbg=0, ubg=0)
    assert solver.stats()["return_status"] == "Solve_Succeeded"
    z = np.array(result["x"]).ravel()
    x, u = z[: 2 * points].reshape(points, 2).T, z[2 * points :]
    t = times[1:]
    assert float(result["f"]) == pytest.approx(12.0, rel=1e-6)
    np.testing.assert_allclose(u, 6 - 12 * t, atol=1e-5)  # degree 3 holds a cubic exactly
    np.testing.assert_allclose(x[0], 3 * times**2 - 2 * times**3, atol=1e-7)
