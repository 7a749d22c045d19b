"""The derived reference (controller/derived_reference.py): for any gains and balance
coefficients, the continuous closed loop walks the gait it was derived from; without the
balance correction it strays. On the stored default gait (tests/test_gait_optimum.py), the
first cycle, three gain sets that differ by factors of up to 10."""

from __future__ import annotations

import numpy as np
import pytest

from biogait.controller.derived_reference import (derived_reference, fourier_coefficients,
                                                  following_error, knot_count)
from biogait.controller.parameters import controller_path, load_controller
from biogait.controller.reference import FourierGait, SplineGait
from store_gait_optimum import STORED, default_collocation

# deg, the largest distance from the gait over its first cycle, any joint, continuous mode.
# What remains is the mesh's: the base of the collocated gait is the discretized dynamics',
# and the simulated base, a little off it, moves the balance term (docs/collocation.md)
FOLLOWS = 0.6
STRAYS = 2.5  # deg, the least of the largest distances without the balance correction


@pytest.fixture(scope="module")
def gait():
    table = np.loadtxt(STORED, delimiter=",")
    collocation, _ = default_collocation()
    states, _ = collocation.unpack(table[:collocation.layout.size, 0])
    period = collocation.problem.period
    knots = knot_count(period)
    return (collocation.problem.model, period,
            lambda t: collocation.interpolate(states, np.asarray(t, dtype=float)),
            np.arange(knots) * period / knots)


@pytest.mark.parametrize("name", ["baseline", "refit", "robust"])
def test_any_gains_walk_the_gait_under_its_derived_reference(gait, name):
    model, period, at, knots = gait
    controller = load_controller(controller_path(name), tuple(model.actuated))
    samples = at(knots)
    derived = derived_reference(model, samples, period, controller)
    plain = SplineGait.through(model.actuated, samples[model.actuated_index], period)
    follows = following_error(model, controller, derived, at, period, "continuous")
    strays = following_error(model, controller, plain, at, period, "continuous")
    assert follows["fall_time"] is None
    assert follows["max"].max() <= FOLLOWS
    assert strays["max"].max() >= STRAYS


def test_the_correction_solves_the_balance_filter_per_harmonic():
    """e = Σ_k Ê_k e^{ikωt} with Ê_k = F̂_k / (Λp − (kω)² + ikωΛd) satisfies ë + Λd ė + Λp e =
    F on the samples (a forcing of a few harmonics, so that the series is exact)."""
    period, m = 1.12, 224
    t = np.arange(m) * period / m
    omega = 2 * np.pi / period
    forcing = 3.0 + 40 * np.cos(omega * t) - 25 * np.sin(3 * omega * t)
    kp, kd = 1800.0, 900.0
    F = fourier_coefficients(forcing[None, :], 5)
    k = np.arange(6) * omega
    Fh = np.r_[F[0, 0], F[0, 1:6] - 1j * F[0, 6:]]
    E = Fh / (kp - k ** 2 + 1j * k * kd)
    e = FourierGait(("e",), np.r_[E.real, -E[1:].imag][None, :], period)
    value, rate, acceleration = (e.samples(t)[i] for i in range(3))
    np.testing.assert_allclose(acceleration + kd * rate + kp * value, forcing, atol=1e-9)
