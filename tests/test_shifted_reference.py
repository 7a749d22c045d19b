"""The simulation reads a reference on a fixed grid of offsets from each chunk's start
(:meth:`~biogait.controller.reference.Reference.sampler`): for a Fourier series, its
coefficients turned to the start; for a spline, the spline at the shifted times. Either is
the reference at the shifted times; and a spline through a series' samples is that series
to the sampling's accuracy."""

import numpy as np

from biogait.controller.reference import CONSISTENT_REFERENCE, SplineGait, load_fourier_csv


def test_a_sampler_gives_the_reference_at_the_shifted_times():
    """Values and both derivatives, for starts over several periods, to 1e-12 of each
    row's largest value, for both forms."""
    fourier = load_fourier_csv(CONSISTENT_REFERENCE)
    knots = np.arange(560) * fourier.period / 560
    periodic = fourier.select(
        [c for c, rate in zip(fourier.coordinates, fourier.rates) if rate == 0]
    )
    spline = SplineGait.through(periodic.coordinates, periodic.sample(knots), fourier.period)
    grid = np.linspace(0.0, 0.3, 31)
    for reference in (fourier, spline):
        sampler = reference.sampler(grid)
        for start in (0.0, 0.37, 1.12, 7.9, 123.456):
            direct = reference.samples(start + grid)
            scale = np.abs(direct).max(axis=1, keepdims=True)
            assert np.all(np.abs(sampler(start) - direct) <= 1e-12 * scale)


def test_a_spline_through_a_series_is_the_series():
    """At 2 ms knots a cubic spline holds the consistent reference's angles to 1e-7 rad and
    its accelerations to 0.5 % of their range; its basis times its control points is its
    samples."""
    import casadi as ca

    fourier = load_fourier_csv(CONSISTENT_REFERENCE)
    fourier = fourier.select(
        [c for c, rate in zip(fourier.coordinates, fourier.rates) if rate == 0]
    )  # the periodic rows
    period, rows = fourier.period, len(fourier.coordinates)
    knots = np.arange(560) * period / 560
    spline = SplineGait.through(fourier.coordinates, fourier.sample(knots), period)
    times = np.linspace(0.0, 2 * period, 997)
    exact, ours = fourier.samples(times), spline.samples(times)
    angles = slice(0, rows)
    assert np.abs(ours[angles] - exact[angles]).max() <= 1e-7
    second = slice(2 * rows, 3 * rows)
    span = np.ptp(exact[second], axis=1, keepdims=True)
    assert np.all(np.abs(ours[second] - exact[second]) <= 5e-3 * span + 1e-9)
    basis = spline.basis(times)
    for k in range(3):
        product = np.array(ca.mtimes(ca.DM(spline.coefficients), basis[k]))
        assert (
            np.abs(product - ours[k * rows : (k + 1) * rows]).max()
            <= 1e-9 * np.abs(ours[k * rows : (k + 1) * rows]).max()
        )


def test_a_spline_with_rates_adds_them_and_repeats_before_zero():
    """The compiled sampling (controller/spline.c) adds each row's rate × t to its values
    and the rate to its first derivatives, and a periodic spline takes the same values a
    period earlier, before t = 0 too."""
    period, knots = 1.1, 40
    values = np.vstack([np.sin(2 * np.pi * np.arange(knots) / knots), np.zeros(knots)])
    plain = SplineGait.through(("a", "b"), values, period)
    rates = np.array([0.5, -2.0])
    moving = SplineGait(plain.coordinates, plain.coefficients, period, rates)
    times = np.linspace(-2.3, 1.7, 401)
    base, shifted = moving.samples(times), moving.samples(times - period)
    expected = plain.samples(times)
    expected[:2] += rates[:, None] * times
    expected[2:4] += rates[:, None]
    assert np.allclose(base, expected, rtol=0, atol=1e-12)
    assert np.allclose(shifted[:2] + rates[:, None] * period, base[:2], rtol=0, atol=1e-12)
    assert np.allclose(shifted[2:], base[2:], rtol=0, atol=1e-9)
    assert np.allclose(moving.sample(times), base[:2], rtol=0, atol=0)
