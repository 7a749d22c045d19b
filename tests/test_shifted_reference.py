"""The simulation sums the reference on a fixed grid with coefficients turned to each
chunk's start: that is the series at the shifted times."""

import numpy as np

from biogait.controller.reference import CONSISTENT_REFERENCE, load_fourier_csv, \
    shifted_coefficients
from biogait.controller.simulation import reference_samples


def test_shifted_coefficients_give_the_series_at_the_shifted_time():
    """Values and both derivatives, for starts over several periods, to 1e-12 of each
    row's largest value."""
    reference = load_fourier_csv(CONSISTENT_REFERENCE)
    r, period = reference.coefficients, reference.period
    grid = np.linspace(0.0, 0.3, 31)
    for start in (0.0, 0.37, 1.12, 7.9, 123.456):
        shifted = reference_samples(shifted_coefficients(r, start, period), grid,
                                    reference.harmonics, period)
        direct = reference_samples(r, start + grid, reference.harmonics, period)
        scale = np.abs(direct).max(axis=1, keepdims=True)
        assert np.all(np.abs(shifted - direct) <= 1e-12 * scale)
