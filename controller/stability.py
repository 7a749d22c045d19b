"""Orbital stability of a periodic gait: Floquet multipliers of the one-cycle map.

The closed loop in continuous mode is periodic in time with the reference's period T, so
the stroboscopic map P: x(0) ↦ x(T) has the periodic gait as a fixed point (pelvis tx
aside, which only advances). Its Jacobian, the monodromy matrix Φ = ∂x(T)/∂x(0), comes
from CasADi's forward sensitivities of the same RK4 integration the simulation runs
(1 ms steps of ``rate_continuous``); the row and column of pelvis tx are removed (tx does
not enter the dynamics: a neutral direction with multiplier 1). The eigenvalues of the
rest are the Floquet multipliers: the gait is locally stable if all |λ| < 1, and a small
perturbation shrinks by about max |λ| per cycle.

The periodic orbit itself is found by Newton's method on P(x) − x = 0 (tx excluded), with
the same Jacobian: x ← x − (Φ − I)⁻¹ (P(x) − x). It converges to unstable orbits too.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..model import GeneratedModel
from .reference import FourierGait
from .simulation import DEFAULT_STEPS, closed_loop_functions


@dataclass(frozen=True)
class Floquet:
    multipliers: np.ndarray  # complex, sorted by decreasing modulus
    monodromy: np.ndarray  # (2n − 1) square, pelvis tx removed
    end_state: np.ndarray  # x(T) from x(0)

    @property
    def stable(self) -> bool:
        return bool(np.abs(self.multipliers[0]) < 1)


def one_cycle_map(model: GeneratedModel, reference: FourierGait,
                  step: float = DEFAULT_STEPS["continuous"]) -> ca.Function:
    """x(0), c, r ↦ x(T): RK4 over one period in continuous mode (an MX graph of the SX
    rate function, built once; differentiable)."""
    functions = closed_loop_functions(model, reference.harmonics, reference.period)
    rate = functions["rate_continuous"]
    n, n_a = model.n_coordinates, len(model.actuated)
    x, t = ca.MX.sym("x", 2 * n), ca.MX.sym("t")
    c = ca.MX.sym("c", rate.size1_in(2))
    r = ca.MX.sym("r", n_a, 2 * reference.harmonics + 1)
    p, push = model.default_parameters, ca.DM.zeros(3)
    h = step
    k1 = rate(x, t, c, r, p, push)
    k2 = rate(x + h / 2 * k1, t + h / 2, c, r, p, push)
    k3 = rate(x + h / 2 * k2, t + h / 2, c, r, p, push)
    k4 = rate(x + h * k3, t + h, c, r, p, push)
    rk4 = ca.Function("rk4", [x, t, c, r], [x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)])
    steps = round(reference.period / step)
    cycle = rk4.mapaccum("cycle", steps, [0], [0])
    X0 = ca.MX.sym("x0", 2 * n)
    states = cycle(X0, ca.DM(step * np.arange(steps)).T, c, r)
    end = states[:, -1]
    return ca.Function("one_cycle", [X0, c, r], [end, ca.jacobian(end, X0)])


def _without_tx(model: GeneratedModel, size: int) -> list[int]:
    tx = model.coordinates.index(model.manifest["base"]["x"])
    return [i for i in range(size) if i != tx]


def periodic_orbit(model: GeneratedModel, x0, c, reference: FourierGait,
                   tolerance: float = 1e-10, max_iterations: int = 12):
    """(x*, iterations, residual): a state whose cycle returns to it (every state but tx,
    to ``tolerance``), by Newton's method from x0; residual is max |P(x*) − x*|."""
    r = reference.select(model.actuated).coefficients
    cycle = one_cycle_map(model, reference)
    x = np.array(x0, dtype=float)
    keep = _without_tx(model, len(x))
    for iteration in range(max_iterations + 1):
        end, jacobian = (np.array(v) for v in cycle(x, c, r))
        residual = (end.ravel() - x)[keep]
        if np.abs(residual).max() < tolerance or iteration == max_iterations:
            return x, iteration, float(np.abs(residual).max())
        step = np.linalg.solve(jacobian[np.ix_(keep, keep)] - np.eye(len(keep)), -residual)
        x[keep] += step


def floquet(model: GeneratedModel, x0, c, reference: FourierGait) -> Floquet:
    """Floquet multipliers of the cycle started at x0 (see the module docstring)."""
    r = reference.select(model.actuated).coefficients
    end, jacobian = (np.array(v) for v in one_cycle_map(model, reference)(x0, c, r))
    end = end.ravel()
    keep = _without_tx(model, len(end))
    reduced = jacobian[np.ix_(keep, keep)]
    multipliers = np.linalg.eigvals(reduced)
    order = np.argsort(-np.abs(multipliers))
    return Floquet(multipliers[order], reduced, end)
