"""Radau IIA collocation coefficients (stiffly accurate, L-stable: the closed loop with
gains up to 10⁴ s⁻² and stiff foot contact needs both).

On an interval of length h with points τ_0 = 0 (the interval's start) and the d Radau
points τ_1..τ_d (τ_d = 1, the interval's end), the state polynomial x(τ) through the d+1
points satisfies

    Σ_l D[l, j] x_l = h ẋ(τ_j)          j = 1..d          (collocation equations)
    ∫_0^1 g dτ ≈ Σ_j w_j g(τ_j)                            (quadrature, order 2d − 1)
"""

from __future__ import annotations

import casadi as ca
import numpy as np


def radau(degree: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(tau (d+1: 0 and the Radau points), D ((d+1) × (d+1), column j the derivative at
    τ_j of the Lagrange basis polynomials), w (d quadrature weights))."""
    tau = np.array([0.0] + list(ca.collocation_points(degree, "radau")))
    D = np.array([np.polyder(_lagrange(tau, j))(tau) for j in range(degree + 1)])
    # quadrature: the integrand is known at the Radau points only
    w = np.array([np.polyint(_lagrange(tau[1:], j))(1.0) for j in range(degree)])
    return tau, D, w


def _lagrange(points: np.ndarray, j: int) -> np.poly1d:
    """The Lagrange basis polynomial of ``points`` that is 1 at points[j]."""
    basis = np.poly1d([1.0])
    for m, point in enumerate(points):
        if m != j:
            basis *= np.poly1d([1.0, -point]) / (points[j] - point)
    return basis
