"""Floquet multipliers: the differentiable one-cycle map equals the compiled simulation,
and its monodromy matrix (CasADi sensitivities) equals finite differences of it."""

from __future__ import annotations

import numpy as np

from biogait.controller.parameters import BASELINE, load_controller
from biogait.controller.reference import CONSISTENT_REFERENCE, load_fourier_csv
from biogait.controller.simulation import ClosedLoop, reference_state
from biogait.controller.stability import floquet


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


def test_multipliers_predict_the_decay_of_a_perturbation(model):
    """Newton finds the baseline's periodic orbit; a small perturbation of it then shrinks
    per cycle, over 7 cycles, as the largest Floquet multiplier says (within 10 %)."""
    from biogait.controller.stability import periodic_orbit

    reference = load_fourier_csv(CONSISTENT_REFERENCE)
    c = load_controller(BASELINE, tuple(model.actuated)).vector()
    x_star, _, residual = periodic_orbit(model, reference_state(model, reference), c, reference)
    assert residual < 1e-9
    largest = np.abs(floquet(model, x_star, c, reference).multipliers[0])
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
