"""Periodic uniform cubic B-splines: N control points c_j on knots t_j = j h, h = T/N.

On [t_i, t_i + h), with s = (t − t_i)/h, four control points act:

    r(t) = c_{i−1} (1−s)³/6 + c_i (3s³ − 6s² + 4)/6 + c_{i+1} (−3s³ + 3s² + 3s + 1)/6 + c_{i+2} s³/6

(indices mod N). The curve is C²; at a knot r(t_i) = (c_{i−1} + 4 c_i + c_{i+1})/6, so the
spline through given knot values solves one circulant system (by FFT).
"""

from __future__ import annotations

import casadi as ca
import numpy as np


def _weights(s: np.ndarray):
    """The four B-spline weights and their first and second derivatives in s."""
    value = [
        (1 - s) ** 3 / 6,
        (3 * s**3 - 6 * s**2 + 4) / 6,
        (-3 * s**3 + 3 * s**2 + 3 * s + 1) / 6,
        s**3 / 6,
    ]
    first = [-((1 - s) ** 2) / 2, (3 * s**2 - 4 * s) / 2, (-3 * s**2 + 2 * s + 1) / 2, s**2 / 2]
    second = [1 - s, 3 * s - 2, 1 - 3 * s, s]
    return value, first, second


def _locate(times: np.ndarray, knots: int, period: float):
    h = period / knots
    u = np.mod(times, period) / h
    i = np.minimum(np.floor(u).astype(int), knots - 1)
    s = u - i
    return h, s, [(i + j) % knots for j in (-1, 0, 1, 2)]


def spline_values(control: np.ndarray, times: np.ndarray, period: float):
    """(value, first, second time derivative) of each row of ``control`` (rows × N) at
    ``times`` (s), each rows × len(times)."""
    h, s, index = _locate(times, control.shape[1], period)
    weights = _weights(s)
    return tuple(
        sum(control[:, i] * w for i, w in zip(index, ws)) / h**order
        for order, ws in enumerate(weights)
    )


def spline_basis(times: np.ndarray, knots: int, period: float):
    """(value, first, second): the N basis functions at ``times`` as sparse CasADi matrices
    (N × len(times), four entries a column), so that C @ basis is the spline of C."""
    h, s, index = _locate(times, knots, period)
    columns = np.tile(np.arange(len(times)), 4)
    rows = np.concatenate(index)
    out = []
    for order, ws in enumerate(_weights(s)):
        values = np.concatenate(ws) / h**order
        out.append(
            ca.DM.triplet(rows.tolist(), columns.tolist(), values.tolist(), knots, len(times))
        )
    return tuple(out)


def interpolating_control_points(values: np.ndarray) -> np.ndarray:
    """The control points (rows × N) of the periodic spline through ``values`` at its
    knots."""
    values = np.atleast_2d(values)
    knots = values.shape[1]
    kernel = np.zeros(knots)
    kernel[0], kernel[1], kernel[-1] = 4 / 6, 1 / 6, 1 / 6
    return np.real(np.fft.ifft(np.fft.fft(values, axis=1) / np.fft.fft(kernel), axis=1))
