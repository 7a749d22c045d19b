"""The derived reference (controller/derived_reference.py) on the exact gait
(controller/exact_gait.py): for any gains and balance coefficients the continuous closed
loop walks the gait it was derived from; without the balance correction it strays. On the
stored default gait (tests/test_gait_optimum.py), the first cycle, the baseline's gains and
the robust controller's, which differ by factors of up to 36 (and in every BDC and θ_set)."""

from __future__ import annotations

import numpy as np
import pytest
from store_gait_optimum import stored_exact_gait

from biogait.controller.derived_reference import (
    derived_reference,
    following_error,
    fourier_coefficients,
    knot_count,
)
from biogait.controller.parameters import controller_path, load_controller
from biogait.controller.reference import FourierGait, SplineGait

# deg, the largest distance from the gait over its first cycle, any joint, continuous mode:
# the gains' balance term is followed to the integration's accuracy ...
FOLLOWS = 0.1
# ... except where the gait's toe-off switches the phase weights: the right toe's force
# dips under the load threshold and returns within 30 ms, and a state a few µm away
# stays loaded; balance coefficients that differ between the two phases (the baseline's,
# at the hips) then move the joints by up to half a degree (docs/collocation.md)
FOLLOWS_THROUGH_PHASE_SWITCH = 0.6
STRAYS = 2.5  # deg, the least of the largest distances without the balance correction
EXACT_RESIDUAL = 1e-10  # the periodicity residual Newton's method reaches


@pytest.fixture(scope="module")
def gait():
    exact = stored_exact_gait()
    return exact.model, exact, knot_count(exact.period)


def test_the_exact_gait_is_periodic_with_the_joints_on_their_spline(gait):
    """The base's start closes the cycle (tx advanced), the joints stay on the prescribed
    spline to the integration's accuracy, and the base's own cycle map is stable here."""
    model, exact, _ = gait
    assert exact.residual <= EXACT_RESIDUAL
    a = model.actuated_index
    assert np.rad2deg(np.abs(exact.states[a] - exact.joints.sample(exact.times)).max()) < 0.02
    next_cycle = exact.at(exact.times + exact.period)
    n, tx = model.n_coordinates, model.forward_index
    base = [
        model.tilt_index,
        model.height_index,
        n + model.tilt_index,
        n + tx,
        n + model.height_index,
    ]
    np.testing.assert_allclose(next_cycle[base, 0], exact.states[base, -1], atol=1e-9)
    # the joints periodic to the integration's accuracy (RK4 at 1 ms with Λd up to 1,940/s)
    np.testing.assert_allclose(next_cycle[a, 0], exact.states[a, -1], atol=1e-4)
    rates = [n + i for i in a]
    np.testing.assert_allclose(next_cycle[rates, 0], exact.states[rates, -1], atol=0.05)
    assert next_cycle[tx, 0] == pytest.approx(exact.states[tx, -1])
    assert exact.states[tx, -1] - exact.states[tx, 0] > 1.0  # m: a stride
    assert max(exact.base_multipliers) < 1


@pytest.mark.parametrize(
    "name, bound", [("baseline", FOLLOWS_THROUGH_PHASE_SWITCH), ("robust", FOLLOWS)]
)
def test_any_gains_walk_the_gait_under_its_derived_reference(gait, name, bound):
    model, exact, knots = gait
    controller = load_controller(controller_path(name), model)
    samples = exact.knot_states(knots)
    derived = derived_reference(model, samples, exact.period, controller)
    plain = SplineGait.through(model.actuated, samples[model.actuated_index], exact.period)
    follows = following_error(model, controller, derived, exact.at, exact.period, "continuous")
    strays = following_error(model, controller, plain, exact.at, exact.period, "continuous")
    assert follows["fall_time"] is None
    assert follows["max"].max() <= bound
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
    E = Fh / (kp - k**2 + 1j * k * kd)
    e = FourierGait(("e",), np.r_[E.real, -E[1:].imag][None, :], period)
    value, rate, acceleration = (e.samples(t)[i] for i in range(3))
    np.testing.assert_allclose(acceleration + kd * rate + kp * value, forcing, atol=1e-9)
