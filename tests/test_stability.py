"""Floquet multipliers: the differentiable one-cycle map equals the compiled simulation,
and its monodromy matrix (CasADi sensitivities) equals finite differences of it."""

from __future__ import annotations

import numpy as np
import pytest

from biogait.controller.parameters import BASELINE, load_controller
from biogait.controller.reference import CONSISTENT_REFERENCE, load_fourier_csv
from biogait.controller.simulation import ClosedLoop, Push, reference_state
from biogait.controller.stability import (PushSensitivity, floquet, gait_sensitivity_norm,
                                          periodic_orbit)


def test_monodromy_matches_finite_differences_of_the_simulation(model):
    reference = load_fourier_csv(CONSISTENT_REFERENCE)
    c = load_controller(BASELINE, tuple(model.actuated)).vector()
    x0 = reference_state(model, reference)
    result = floquet(model, x0, c, reference)
    loop = ClosedLoop(model, mode="continuous", updates_per_chunk=112)

    def end(x):
        run = loop.run(x, 1.121, c, reference, model.default_parameters)
        return run["x"][:, np.argmin(np.abs(run["t"] - 1.12))]

    np.testing.assert_allclose(end(x0), result.end_state, atol=1e-10)
    tx = model.coordinates.index("pelvis_tx")
    keep = [i for i in range(len(x0)) if i != tx]
    eps = 1e-6
    columns = []
    for i in keep:
        step = np.zeros_like(x0)
        step[i] = eps
        columns.append((end(x0 + step) - end(x0 - step))[keep] / (2 * eps))
    finite = np.array(columns).T
    assert np.abs(finite - result.monodromy).max() <= 1e-3 * np.abs(result.monodromy).max()
    moduli = np.abs(result.multipliers)
    assert np.all(np.diff(moduli) <= 1e-12) and len(moduli) == len(keep)


@pytest.fixture(scope="module")
def baseline_orbit(model):
    """The baseline's periodic orbit by Newton, and its Floquet multipliers."""
    reference = load_fourier_csv(CONSISTENT_REFERENCE)
    c = load_controller(BASELINE, tuple(model.actuated)).vector()
    x_star, _, residual, multipliers = periodic_orbit(model, reference_state(model, reference),
                                                      c, reference)
    return reference, c, x_star, residual, multipliers


def test_multipliers_predict_the_decay_of_a_perturbation(model, baseline_orbit):
    """Newton finds the baseline's periodic orbit; a small perturbation of it then shrinks
    per cycle, over 7 cycles, as the largest Floquet multiplier says (within 10 %)."""
    reference, c, x_star, residual, result = baseline_orbit
    assert residual < 1e-9
    largest = np.abs(result.multipliers[0])
    assert largest < 1  # the baseline's gait is locally stable
    loop = ClosedLoop(model, mode="continuous", updates_per_chunk=112)
    keep = [i for i in range(len(x_star)) if i != model.coordinates.index("pelvis_tx")]
    delta = np.zeros_like(x_star)
    delta[keep] = np.random.default_rng(0).normal(size=len(keep))
    delta *= 1e-4 / np.linalg.norm(delta)
    cycles = 8
    nominal = loop.run(x_star, cycles * 1.12 + 1e-3, c, reference, model.default_parameters)
    pushed = loop.run(x_star + delta, cycles * 1.12 + 1e-3, c, reference,
                      model.default_parameters)
    at = [int(round(k * 1.12 / 1e-3)) for k in (1, cycles)]
    deviation = [np.linalg.norm((pushed["x"][:, i] - nominal["x"][:, i])[keep]) for i in at]
    measured = (deviation[1] / deviation[0]) ** (1 / (cycles - 1))
    assert abs(measured / largest - 1) < 0.10


# Onsets off the 1 ms step grid (a push starting on a step is on or off by rounding);
# the second push spans two cycles.
@pytest.mark.parametrize("onset_phase", [0.38025, 1.00025])
def test_gait_sensitivity_indicators_match_a_simulated_small_push(model, baseline_orbit,
                                                                  onset_phase):
    """The linearised push response behind the gait sensitivity norm equals the tilt and
    speed deviations of ±0.1 mN pushes in the simulation (central difference), cycle after
    cycle. (Contact makes the response nonlinear early: at ±0.01 N it is 0.25 % off.)"""
    reference, c, x_star, _, result = baseline_orbit
    sensitivity = gait_sensitivity_norm(PushSensitivity(model, reference), x_star, c,
                                        onset_phase, 0.2, result.monodromy)
    loop = ClosedLoop(model, mode="continuous", updates_per_chunk=112)
    cycles = 4
    forward, backward = (loop.run(x_star, cycles * 1.12 + 1e-3, c, reference,
                                  model.default_parameters, Push(force, onset_phase, 0.2))
                         for force in (1e-4, -1e-4))
    first = int(np.ceil((onset_phase + 0.2) / 1.12 - 1e-9))
    tilt = model.coordinates.index("pelvis_tilt")
    speed = model.n_coordinates + model.coordinates.index("pelvis_tx")
    simulated = []
    for k in range(first, cycles + 1):
        i = int(round(k * 1.12 / 1e-3))
        d = (forward["x"][:, i] - backward["x"][:, i]) / 2e-4  # per newton, central
        simulated.append([np.rad2deg(d[tilt]), 10 * d[speed]])
    expected = sensitivity.indicators[:len(simulated)]
    np.testing.assert_allclose(simulated, expected, rtol=0, atol=1e-3 * np.abs(expected).max())
    assert sensitivity.norm >= np.linalg.norm(expected)
