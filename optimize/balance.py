"""Balance gains raised for pushes, the gait kept (``biogait optimize --balance-gains``).

The paper's balance term P_u = −Λd_u θ̇ − Λp_u (θ − θ_set) tracks a constant tilt set
point, but the gait's tilt swings by several degrees over a cycle, so on the nominal cycle
P_u is a forcing the optimizer shapes the gait with, and raising the tilt gains for pushes
moves the gait (and J). With the tilt reference θ_set + θ̃(t) (:mod:`~biogait.controller.
control_law`) any tilt gains (Λp', Λd') give the same P_u(t) on the cycle if θ̃ solves

    Λd' θ̃̇ + Λp' θ̃ = P_u(t) + Λd' θ̇(t) + Λp' (θ(t) − θ_set')

a linear ODE with a periodic right side, solved harmonic by harmonic once the right side
is fitted by the reference's Fourier series (least squares over the collocation points);
θ_set' is chosen so that θ̃ has zero mean. So :func:`rebalance` moves the optimum to the
given tilt gains without moving its cycle (up to that fit), then re-solves the NLP with the
gains held and θ̃ free (:class:`~.problem.GaitProblem` ``balance_gains``), which makes it
an exact optimum again. The gains themselves are the user's: the NLP knows nothing of
pushes, and J does not change with them.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from ..controller.reference import TILT_OSCILLATION, FourierGait, fourier_basis
from .problem import GaitProblem
from .solve import Solution, collocated_outputs, solve


def tilt_oscillation(times, tilt, tilt_rate, P_u, kp_tilt: float, kd_tilt: float,
                     harmonics: int, period: float) -> tuple[float, np.ndarray]:
    """(θ_set', θ̃'s Fourier coefficients a0 = 0, a1..aK, b1..bK) that give P_u (rad/s²) on
    the cycle sampled at ``times`` (s, one period, tilt in rad and rad/s) with the tilt
    gains ``kp_tilt`` (s⁻²), ``kd_tilt`` (s⁻¹)."""
    basis = np.array([fourier_basis(t, harmonics, period)[0] for t in times])
    right, *_ = np.linalg.lstsq(basis, P_u + kd_tilt * tilt_rate + kp_tilt * tilt, rcond=None)
    tilt_target = right[0] / kp_tilt  # the mean: θ̃ has none
    coefficients = np.zeros_like(right)
    omega = 2 * np.pi / period
    for k in range(1, harmonics + 1):  # a_k cos + b_k sin through Λd' d/dt + Λp'
        damping = kd_tilt * k * omega
        coefficients[[k, harmonics + k]] = np.linalg.solve(
            [[kp_tilt, damping], [-damping, kp_tilt]], right[[k, harmonics + k]])
    return tilt_target, coefficients


def rebalanced_controller(problem: GaitProblem, solution: Solution, kp_tilt: float,
                          kd_tilt: float):
    """The solution's controller with these tilt gains and the θ_set, θ̃ that keep its
    cycle's P_u (:func:`tilt_oscillation`)."""
    model = problem.model
    tilt = model.coordinates.index(model.manifest["base"]["rotation"])
    once = slice(0, -1)  # the last point is the first one again
    _, _, P_u, _ = collocated_outputs(problem, solution)
    target, row = tilt_oscillation(
        solution.times[once], solution.states[tilt, once],
        solution.states[model.n_coordinates + tilt, once], P_u.ravel()[once], kp_tilt,
        kd_tilt, problem.harmonics, problem.period)
    joints = solution.controller.reference.select(model.actuated)
    reference = FourierGait(joints.coordinates + (TILT_OSCILLATION,),
                            np.vstack([joints.coefficients, row]), joints.period)
    return replace(solution.controller, kp_tilt=float(kp_tilt), kd_tilt=float(kd_tilt),
                   tilt_target=float(target), reference=reference)


def rebalance(problem: GaitProblem, solution: Solution, kp_tilt: float, kd_tilt: float,
              **solve_options) -> tuple[GaitProblem, Solution]:
    """The optimum with the tilt gains held at (``kp_tilt``, ``kd_tilt``) and θ̃ free,
    solved from :func:`rebalanced_controller` of ``solution``; ``solve_options`` go to
    :func:`.solve.solve`."""
    held = problem.alike(scenarios=problem.scenarios, cuts=problem.cuts,
                         balance_gains=(kp_tilt, kd_tilt))
    controller = rebalanced_controller(problem, solution, kp_tilt, kd_tilt)
    guess = held.pack(solution.states, controller.vector(), controller.reference)
    return held, solve(held, guess, **solve_options)
