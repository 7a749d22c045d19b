"""The compiled loop over control updates: CasADi's C for one control period
(:func:`~.simulation.control_update`) and a C driver (``update_loop.c``) in one library,
which calls it once per update and stops at the first update that starts from a fall, so
Python runs nothing between updates and no update past a fall.

The library is cached by a fingerprint of everything it is built from
(:func:`~biogait.clib.source_fingerprint`: this package's source, the driver's C, the
generated model, the settings), so a later process loads it without building the CasADi
graph.
"""

from __future__ import annotations

import ctypes
from pathlib import Path

import numpy as np

from .. import clib

DRIVER_SOURCE = Path(__file__).with_name("update_loop.c")
_DOUBLES = ctypes.POINTER(ctypes.c_double)
# the drivers' arguments (update_loop.c, batch_loop.c): the update count, six inputs, the
# fall's indices and limits, five outputs
DRIVER_ARGUMENTS = (
    [ctypes.c_longlong]
    + [_DOUBLES] * 6
    + [ctypes.c_longlong] * 2
    + [ctypes.c_double] * 3
    + [_DOUBLES] * 5
)


def sparsity_shape(library: ctypes.CDLL, kind: str, index: int) -> tuple[int, int]:
    """(rows, columns) of the compiled control period's input or output (``kind`` "in" or
    "out") ``index``."""
    pattern_of = getattr(library, f"control_period_sparsity_{kind}")
    pattern_of.restype = ctypes.POINTER(ctypes.c_longlong)
    pattern = pattern_of(index)
    return pattern[0], pattern[1]


class UpdateLoop:
    """``loop(x0, times, c, samples, p, push, fall)`` runs control periods from x0 (2n) at
    ``times`` (s, one per update) with the controller vector c, the reference's
    ``samples`` (rows × S per update, column-major: S columns per update), the model
    parameters p and push (force N, start s, stop s); ``fall`` = (tilt index, height
    index, tilt low, tilt high (rad), minimum height (m)). Returns the number of updates
    done before a fall and the outputs of those: states after each update (2n × done),
    τ, point wrenches, P_u and phase weights at each update's start (views into buffers
    the next call overwrites: copy what you keep)."""

    def __init__(self, build, name: str, fingerprint: bytes):
        source = DRIVER_SOURCE.read_text()
        library = clib.compiled_library_by_inputs(
            build, name, fingerprint, extra_source=source, fast_libm=True
        )
        self._library = ctypes.CDLL(str(library))
        self._run = self._library.biogait_run_updates
        self._run.restype = ctypes.c_longlong
        self._run.argtypes = DRIVER_ARGUMENTS
        self._sizes = [int(np.prod(sparsity_shape(self._library, "out", i))) for i in range(5)]
        self._input_shapes = [sparsity_shape(self._library, "in", i) for i in range(6)]
        self._buffers = {}

    def _outputs(self, updates: int) -> list[np.ndarray]:
        """Output buffers for ``updates`` updates, one row per update (C's column-major
        columns), reused by calls of the same length."""
        if updates not in self._buffers:
            self._buffers = {updates: [np.empty((updates, size)) for size in self._sizes]}
        return self._buffers[updates]

    def __call__(self, x0, times, c, samples, p, push, fall) -> tuple[int, list[np.ndarray]]:
        times = np.ascontiguousarray(times, dtype=float)
        inputs = [
            np.ascontiguousarray(x0, dtype=float),
            times,
            np.ascontiguousarray(c, dtype=float),
            np.asfortranarray(samples, dtype=float),
            np.ascontiguousarray(p, dtype=float),
            np.ascontiguousarray(push, dtype=float),
        ]
        count = len(times)
        expected = [
            self._input_shapes[0],
            (1, count),
            self._input_shapes[2],
            (self._input_shapes[3][0], self._input_shapes[3][1] * count),
            self._input_shapes[4],
            self._input_shapes[5],
        ]
        for name, value, shape in zip(
            ("x0", "times", "c", "samples", "p", "push"), inputs, expected
        ):
            if value.size != shape[0] * shape[1] or (name == "samples" and value.shape != shape):
                raise ValueError(f"{name}: {value.shape}, expected {shape[0]} x {shape[1]}")
        outputs = self._outputs(count)
        tilt_index, height_index, tilt_low, tilt_high, min_height = fall
        done = self._run(
            count,
            *[a.ctypes.data_as(_DOUBLES) for a in inputs],
            tilt_index,
            height_index,
            tilt_low,
            tilt_high,
            min_height,
            *[o.ctypes.data_as(_DOUBLES) for o in outputs],
        )
        if done < 0:
            raise RuntimeError(f"the compiled control loop failed ({done})")
        return int(done), [o[:done].T for o in outputs]
