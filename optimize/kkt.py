"""The first-order optimality (KKT) conditions of a gait NLP at a point, measured much as
Ipopt measures them: to check a stored optimum against today's problem.

At a local optimum z with multipliers (λ_g, λ_x) (CasADi's signs: the Lagrangian is
f + λ_gᵀ g + λ_xᵀ z, a multiplier positive on an upper bound and negative on a lower one):

* stationarity: ∇f(z) + ∂g/∂zᵀ λ_g + λ_x = 0;
* feasibility: g and z within their bounds;
* complementarity: a multiplier is non-zero only on its own bound.

Stationarity is reported relative to the objective's gradient, ‖∇f‖∞, so that it does not
depend on how the variables are scaled; complementarity divided by Ipopt's s_d = max(100,
mean |multiplier|) / 100. (Ipopt's own ``tol`` is on its gradient-scaled problem, with the
scale factors taken at the guess, so its figures are of the same order, not equal.)
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from .problem import GaitProblem

MULTIPLIER_SCALE = 100.0  # Ipopt's s_max


@dataclass(frozen=True)
class KKTResidual:
    stationarity: float  # ‖∇f + ∂g/∂zᵀ λ_g + λ_x‖∞ / max(1, ‖∇f‖∞), relative
    infeasibility: float  # largest distance of g or z outside its bounds (the rows' units)
    complementarity: float  # largest |multiplier| × distance to the bound its sign names
    # (|multiplier| where that bound is infinite), / s_d
    objective: float  # J (:meth:`~.terms.Weights.objective`) at z, without the regularization


def kkt_residual(problem: GaitProblem, z: np.ndarray, lam_g: np.ndarray,
                 lam_x: np.ndarray) -> KKTResidual:
    """The KKT residuals of ``problem`` at the decision vector ``z`` (the order of
    :class:`~.layout.Layout`) with the multipliers ``lam_g`` (one per constraint) and
    ``lam_x`` (one per variable)."""
    z, lam_g, lam_x = (np.asarray(v, dtype=float).ravel() for v in (z, lam_g, lam_x))
    if z.size != problem.layout.size or lam_x.size != z.size or \
            lam_g.size != problem.nlp["g"].shape[0]:
        raise ValueError(f"a point of {z.size} variables and {lam_g.size} constraint "
                         f"multipliers; this problem has {problem.layout.size} and "
                         f"{problem.nlp['g'].shape[0]}")
    x = problem.nlp["x"]
    gradient = ca.Function("gradient", [x], [ca.gradient(problem.nlp["f"], x)])
    g, jacobian = problem.jacobian_function()(z, [])
    g, jacobian = np.array(g).ravel(), ca.sparsify(jacobian)
    objective_gradient = np.array(gradient(z)).ravel()
    dual = objective_gradient + np.array(ca.mtimes(jacobian.T, lam_g)).ravel() + lam_x
    s_d = max(MULTIPLIER_SCALE, (np.abs(lam_g).sum() + np.abs(lam_x).sum())
              / (lam_g.size + lam_x.size)) / MULTIPLIER_SCALE
    (g_low, g_high), x_low, x_high = problem.g_bounds, problem.lbx, problem.ubx
    infeasibility = max(0.0, np.max(g_low - g), np.max(g - g_high), np.max(x_low - z),
                        np.max(z - x_high))
    terms = (float(v) for v in problem.terms(z))
    return KKTResidual(
        stationarity=float(np.abs(dual).max() / max(1.0, np.abs(objective_gradient).max())),
        infeasibility=float(infeasibility),
        complementarity=max(_complementarity(g, g_low, g_high, lam_g),
                            _complementarity(z, x_low, x_high, lam_x)) / s_d,
        objective=problem.weights.objective(*terms))


def _complementarity(value, low, high, multiplier) -> float:
    """Largest |λ| × the distance to the bound λ's sign names (upper for λ > 0), or |λ|
    itself where that bound is infinite (a multiplier of the wrong sign)."""
    distance = np.maximum(np.where(multiplier > 0, high - value, value - low), 0.0)
    products, finite = np.abs(multiplier), np.isfinite(distance)
    products[finite] *= distance[finite]
    return float(products.max(initial=0.0))
