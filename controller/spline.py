"""Periodic uniform cubic B-splines: N control points c_j on knots t_j = j h, h = T/N.

On [t_i, t_i + h), with s = (t − t_i)/h, four control points act:

    r(t) = c_{i−1} (1−s)³/6 + c_i (3s³ − 6s² + 4)/6 + c_{i+1} (−3s³ + 3s² + 3s + 1)/6 + c_{i+2} s³/6

(indices mod N). The curve is C²; at a knot r(t_i) = (c_{i−1} + 4 c_i + c_{i+1})/6, so the
spline through given knot values solves one circulant system (by FFT). The closed loop
samples a spline through each interval's cubic in s (:func:`cubic_pieces`), compiled
(``spline.c``); the optimizer, through its basis functions as CasADi matrices.
"""

from __future__ import annotations

import ctypes
from pathlib import Path

import casadi as ca
import numpy as np

from .. import clib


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


# each knot interval's cubic in s from its four control points c_{i−1}, c_i, c_{i+1}, c_{i+2}
# (columns): the rows are the coefficients of 1, s, s², s³ (the weights above, expanded)
_POWERS = np.array([[1, 4, 1, 0], [-3, 0, 3, 0], [3, -6, 3, 0], [-1, 3, -3, 1]]) / 6
_SAMPLES_SOURCE = Path(__file__).with_name("spline.c")
_DOUBLES = ctypes.POINTER(ctypes.c_double)
_COMPILED: dict = {}


def cubic_pieces(control: np.ndarray) -> np.ndarray:
    """(N × rows × 4): on knot interval i, the coefficients of 1, s, s², s³ of each row of
    ``control`` (rows × N)."""
    points = np.stack([np.roll(control, -shift, axis=1) for shift in (-1, 0, 1, 2)])
    return np.ascontiguousarray(np.einsum("pk,krn->nrp", _POWERS, points))


def spline_samples(pieces: np.ndarray, rates: np.ndarray, times, period: float) -> np.ndarray:
    """Values, first and second time derivatives at ``times`` (s) of each row of the spline
    of :func:`cubic_pieces` ``pieces`` plus ``rates`` (per s) times t, stacked: (3·rows ×
    len(times)), column-major. Horner's rule on each time's interval, compiled
    (``spline.c``): the closed loop samples its reference for every chunk of updates."""
    if "samples" not in _COMPILED:
        library = clib.compile_cached([_SAMPLES_SOURCE], "libbiogait_spline.so", clib.CFLAGS)
        function = ctypes.CDLL(str(library)).biogait_spline_samples
        function.restype = None
        function.argtypes = [_DOUBLES, ctypes.c_longlong, ctypes.c_longlong, ctypes.c_double]
        function.argtypes += [_DOUBLES, _DOUBLES, ctypes.c_longlong, _DOUBLES]
        _COMPILED["samples"] = function
    knots, rows, _ = pieces.shape
    pieces = np.ascontiguousarray(pieces, dtype=float)
    rates = np.ascontiguousarray(rates, dtype=float)
    times = np.ascontiguousarray(np.atleast_1d(times), dtype=float)
    out = np.empty((times.size, 3 * rows))
    _COMPILED["samples"](
        pieces.ctypes.data_as(_DOUBLES),
        knots,
        rows,
        period,
        rates.ctypes.data_as(_DOUBLES),
        times.ctypes.data_as(_DOUBLES),
        times.size,
        out.ctypes.data_as(_DOUBLES),
    )
    return out.T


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
