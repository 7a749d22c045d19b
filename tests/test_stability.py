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
