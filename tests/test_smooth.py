"""The cheap forms of the smooth switches and of the shifted Fourier series are the
textbook functions they stand for."""

import casadi as ca
import numpy as np

from biogait.controller.reference import CONSISTENT_REFERENCE, load_fourier_csv, \
    shifted_coefficients
from biogait.controller.simulation import reference_samples
from biogait.controller.smooth import half_tanh_step, three_quarter_power


def test_half_tanh_step_is_half_plus_half_tanh_with_finite_slopes():
    z = np.r_[np.linspace(-40, 40, 2001), -1e4, -400.0, 400.0, 1e4]
    values = np.array([float(half_tanh_step(v)) for v in z])
    np.testing.assert_allclose(values, 0.5 + 0.5 * np.tanh(z), rtol=0, atol=4.5e-16)  # 2 ulp of 1
    symbol = ca.SX.sym("z")
    slope = ca.Function("slope", [symbol], [ca.jacobian(half_tanh_step(symbol), symbol)])
    slopes = np.array([float(slope(v)) for v in z])
    assert np.isfinite(slopes).all()
    inside = np.abs(z) < 20
    np.testing.assert_allclose(slopes[inside], 0.5 / np.cosh(z[inside]) ** 2, rtol=1e-12,
                               atol=1e-300)


def test_three_quarter_power_is_the_power():
    s = np.r_[0.0, np.logspace(-12, 6, 400)]
    values = np.array([float(three_quarter_power(v)) for v in s])
    np.testing.assert_allclose(values, s ** 0.75, rtol=4e-16, atol=0)


def test_shifted_coefficients_give_the_series_at_the_shifted_time():
    """Samples from coefficients turned to a start time on a fixed grid equal the series
    at start + grid, values and both derivatives, for starts over several periods."""
    reference = load_fourier_csv(CONSISTENT_REFERENCE)
    r, period = reference.coefficients, reference.period
    grid = np.linspace(0.0, 0.3, 31)
    for start in (0.0, 0.37, 1.12, 7.9, 123.456):
        shifted = reference_samples(shifted_coefficients(r, start, period), grid,
                                    reference.harmonics, period)
        direct = reference_samples(r, start + grid, reference.harmonics, period)
        scale = np.abs(direct).max(axis=1, keepdims=True)
        assert np.all(np.abs(shifted - direct) <= 1e-12 * scale)
