"""`optimize --balance-gains`: the tilt reference that keeps the balance term's P_u on a
cycle for other tilt gains."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from biogait.controller.reference import fourier_basis, load_fourier_csv
from biogait.optimize.balance import gain_stages, rebalanced_controller, tilt_oscillation
from biogait.optimize.problem import GaitProblem
from biogait.optimize.solve import Solution


def test_tilt_oscillation_keeps_P_u_exactly_on_a_fourier_cycle():
    """For a tilt of a few harmonics, P_u = −Λd θ̇ − Λp (θ − θ_set) is reproduced to
    round-off by the new gains with (θ_set', θ̃), and θ̃ has zero mean."""
    period, harmonics = 1.12, 8
    times = np.linspace(0, period, 200, endpoint=False)
    coefficients = np.zeros(2 * harmonics + 1)
    coefficients[[0, 1, 3, harmonics + 1, harmonics + 2]] = [-0.13, 0.02, -0.01, 0.03, 0.005]
    basis = [np.array([fourier_basis(t, harmonics, period)[k] for t in times])
             for k in (0, 1)]
    tilt, tilt_rate = basis[0] @ coefficients, basis[1] @ coefficients
    P_u = -263.0 * tilt_rate - 209.0 * (tilt - 0.136)
    for kp, kd in ((10000.0, 1950.0), (500.0, 20.0)):
        target, oscillation = tilt_oscillation(times, tilt, tilt_rate, P_u, kp, kd,
                                               harmonics, period)
        assert oscillation[0] == 0.0
        again = (-kd * (tilt_rate - basis[1] @ oscillation)
                 - kp * (tilt - target - basis[0] @ oscillation))
        np.testing.assert_allclose(again, P_u, atol=1e-9 * np.abs(P_u).max())


def test_rebalanced_controller_walks_the_same_cycle(model, shipped_optimum):
    """The shipped optimum's cycle, simulated with its tilt gains replaced (θ_set and θ̃
    from :func:`rebalanced_controller` on that cycle at the NLP's points), stays within
    0.3° of the original over a cycle (joints and tilt); with the new gains alone (θ̃ = 0,
    θ_set kept) it does not (5.8°)."""
    shipped, start, loop = shipped_optimum.controller, shipped_optimum.start, shipped_optimum.loop
    period, walk = shipped.reference.period, shipped_optimum.walk
    problem = GaitProblem(model, load_fourier_csv(), mesh=50, compile_c=False)
    states = np.array([np.interp(problem.times, walk["t"], row) for row in walk["x"]])
    cycle = Solution("simulated", True, 0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, states,
                     problem.times, shipped, (np.zeros(0), np.zeros(0)))
    gains = (1000.0, 500.0)
    moved = rebalanced_controller(problem, cycle, *gains)
    assert (moved.kp_tilt, moved.kd_tilt) == gains
    angles = list(model.actuated_index) + [model.coordinates.index("pelvis_tilt")]

    def apart(controller):
        run = loop.run(start, period, controller.vector(), controller.reference,
                       model.default_parameters)
        steps = min(run["x"].shape[1], walk["x"].shape[1])
        return np.rad2deg(np.abs(run["x"][angles, :steps] - walk["x"][angles, :steps]).max())

    assert apart(moved) < 0.3  # measured 0.13°
    assert apart(replace(shipped, kp_tilt=gains[0], kd_tilt=gains[1])) > 1.0


def test_gain_stages_are_geometric_and_end_at_the_target():
    """From (209, 263) to (10⁴, 1950) by at most ×3 per stage: four stages, the last the
    target; a zero gain starts from 1; no change is one stage."""
    stages = gain_stages((209.0, 263.0), (1e4, 1950.0), ratio=3.0)
    assert len(stages) == 4 and stages[-1] == (1e4, 1950.0)
    ratios = np.diff(np.log(np.array([(209.0, 263.0)] + stages)), axis=0)
    assert np.all(ratios <= np.log(3.0) + 1e-12)
    np.testing.assert_allclose(ratios, np.broadcast_to(ratios[0], ratios.shape))  # evenly
    assert len(gain_stages((0.0, 263.0), (1e4, 1950.0), ratio=3.0)) == 9
    assert gain_stages((1e4, 1950.0), (1e4, 1950.0)) == [(1e4, 1950.0)]
