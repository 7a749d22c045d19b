"""The compiled loop over control updates for a batch of runs in lockstep: one control
period (:func:`~.simulation.control_update`) emitted for :data:`LANES` runs side by side in
the lanes of the machine's vector registers (:mod:`biogait.lane_codegen`), and a C driver
(``batch_loop.c``) that calls it once per update and stops each run at its fall, as
:class:`~.update_loop.UpdateLoop` does for one.

The runs share the model, mode, step, ground, parameters and time and may differ in start
state, controller vector, reference and push: a push sweep's cases, a search's candidates.
A run's outputs agree with its single run's to round-off (the lanes call glibc's vector
exp, sin and cos, within a few units in the last place of the scalar ones), so a run that
ends at its threshold of falling may end either way, as under any change that small.

The library is cached by a fingerprint of everything it is built from, as the single
loop's is.
"""

from __future__ import annotations

import ctypes
import platform
from pathlib import Path

import numpy as np

from .. import clib
from ..lane_codegen import DEFAULT_LANES, LANES_HEADER, lane_source
from .update_loop import DRIVER_ARGUMENTS, sparsity_shape

DRIVER_SOURCE = Path(__file__).with_name("batch_loop.c")
LANES = DEFAULT_LANES  # runs per call of the compiled period
_DOUBLES = ctypes.POINTER(ctypes.c_double)


class BatchLoop:
    """``loop(x0s, times, cs, samples, p, pushes, fall)`` runs control periods for up to
    :data:`LANES` runs at once: their start states ``x0s`` (runs × 2n), controller vectors
    ``cs`` (runs × size), reference ``samples`` (runs × rows × S per update, each run's
    column-major as :class:`~.update_loop.UpdateLoop`'s) and pushes (runs × 3: force N,
    start s, stop s); the shared ``times`` (s, one per update) and parameters p; ``fall``
    as UpdateLoop's.
    Returns, per run, the updates done before its fall and the outputs of those (states
    after each update, τ, point wrenches, P_u and phase weights at each update's start),
    each (size × done): views into buffers the next call overwrites, copy what you keep."""

    def __init__(self, build, name: str, fingerprint: bytes):
        library = clib.compiled_library_by_inputs(
            build,
            name,
            fingerprint + LANES_HEADER.read_bytes() + repr(LANES).encode(),
            extra_source=DRIVER_SOURCE.read_text(),
            fast_libm=True,
            emit=lambda function: lane_source(function, LANES),
            libraries=("-lmvec",) if platform.machine() == "x86_64" else (),
        )
        self._library = ctypes.CDLL(str(library))
        self._run = self._library.biogait_run_batch
        self._run.restype = ctypes.c_longlong
        # the single loop's arguments, with whether the samples are shared after the samples
        # and the runs' update counts at the end
        arguments = list(DRIVER_ARGUMENTS)
        arguments.insert(5, ctypes.c_longlong)
        self._run.argtypes = arguments + [ctypes.POINTER(ctypes.c_longlong)]
        self._sizes = [int(np.prod(sparsity_shape(self._library, "out", i))) for i in range(5)]
        self._input_shapes = [sparsity_shape(self._library, "in", i) for i in range(6)]
        self._input_sizes = [int(np.prod(shape)) for shape in self._input_shapes]
        self._buffers = {}

    def _outputs(self, updates: int) -> list[np.ndarray]:
        """Output buffers for ``updates`` updates (lane × update × value), reused by calls of
        the same length."""
        if updates not in self._buffers:
            self._buffers = {updates: [np.empty((LANES, updates, size)) for size in self._sizes]}
        return self._buffers[updates]

    def __call__(self, x0s, times, cs, samples, p, pushes, fall):
        x0s, cs, pushes = (np.atleast_2d(np.asarray(a, dtype=float)) for a in (x0s, cs, pushes))
        runs = len(x0s)
        if not 1 <= runs <= LANES or len(cs) != runs or len(pushes) != runs:
            raise ValueError(
                f"1 to {LANES} runs, each with a start, controller and push: got "
                f"{len(x0s)}, {len(cs)}, {len(pushes)}"
            )
        times = np.ascontiguousarray(times, dtype=float)
        p = np.ascontiguousarray(p, dtype=float)
        count = len(times)
        if len(samples) != runs:
            raise ValueError(f"{runs} runs but {len(samples)} runs' samples")
        rows, per_update = self._input_shapes[3]
        for value in samples:
            if np.shape(value) != (rows, per_update * count):
                raise ValueError(
                    f"samples: {np.shape(value)}, expected {rows} x {per_update * count}"
                )
        for name, value, size in (
            ("x0", x0s[0], self._input_sizes[0]),
            ("c", cs[0], self._input_sizes[2]),
            ("p", p, self._input_sizes[4]),
            ("push", pushes[0], self._input_sizes[5]),
        ):
            if value.size != size:
                raise ValueError(f"{name}: {value.size} values, expected {size}")
        # a batch of fewer runs fills the other lanes with copies of its last run
        lanes = [min(i, runs - 1) for i in range(LANES)]
        inputs = [np.ascontiguousarray(a[lanes].T) for a in (x0s, cs, pushes)]
        shared = all(s is samples[0] for s in samples)
        if shared:  # one update's samples after another's, column-major each
            lane_samples = np.asfortranarray(samples[0], dtype=float)
        else:  # update × (one update's samples, column-major) × lane
            per_update = [np.asarray(samples[i]).T.reshape(count, -1) for i in lanes]
            lane_samples = np.ascontiguousarray(np.stack(per_update, axis=-1))
        outputs = self._outputs(count)
        done = np.empty(LANES, dtype=np.longlong)
        tilt_index, height_index, tilt_low, tilt_high, min_height = fall
        status = self._run(
            count,
            inputs[0].ctypes.data_as(_DOUBLES),
            times.ctypes.data_as(_DOUBLES),
            inputs[1].ctypes.data_as(_DOUBLES),
            lane_samples.ctypes.data_as(_DOUBLES),
            int(shared),
            p.ctypes.data_as(_DOUBLES),
            inputs[2].ctypes.data_as(_DOUBLES),
            tilt_index,
            height_index,
            tilt_low,
            tilt_high,
            min_height,
            *[o.ctypes.data_as(_DOUBLES) for o in outputs],
            done.ctypes.data_as(ctypes.POINTER(ctypes.c_longlong)),
        )
        if status < 0:
            raise RuntimeError(f"the compiled batch loop failed ({status})")
        return [
            (int(done[lane]), [o[lane, : done[lane]].T for o in outputs]) for lane in range(runs)
        ]
