"""The compiled loop's C driver (controller/update_loop.c): it runs exactly the updates
asked for, stops at the first one that starts from a fall, refuses inputs of the wrong
size, and a run cut into chunks is the run in one piece."""

import numpy as np
import pytest

from biogait.controller.parameters import BASELINE, load_controller
from biogait.controller.reference import CONSISTENT_REFERENCE, load_fourier_csv
from biogait.controller.simulation import (
    CONTROL_PERIOD,
    MIN_PELVIS_HEIGHT,
    TILT_LIMITS,
    ClosedLoop,
    reference_state,
)


@pytest.fixture(scope="module")
def walk(model):
    reference = load_fourier_csv(CONSISTENT_REFERENCE)
    c = load_controller(BASELINE, model).vector()
    return reference, c, reference_state(model, reference)


@pytest.mark.parametrize("mode", ["held", "continuous"])
def test_chunks_are_the_run_in_one_piece(model, walk, mode):
    """0.0505 s in chunks of 7 updates and in one: 51 records each (the last update starts
    before the end), the same to rounding (each chunk's reference is shifted to its own
    start)."""
    reference, c, x0 = walk
    runs = [
        ClosedLoop(model, mode=mode, updates_per_chunk=n).run(
            x0, 0.0505, c, reference, model.default_parameters
        )
        for n in (7, 1000)
    ]
    for run in runs:
        assert run["fall_time"] is None and run["x"].shape[1] == 51
        np.testing.assert_allclose(run["t"], CONTROL_PERIOD * np.arange(51), rtol=0, atol=1e-15)
    for key in ("x", "tau", "f", "P_u", "phase"):
        np.testing.assert_allclose(runs[0][key], runs[1][key], rtol=1e-9, atol=1e-9)


def test_a_start_in_a_fall_runs_no_update(model, walk):
    reference, c, x0 = walk
    loop = ClosedLoop(model, updates_per_chunk=50)
    for index, value in (
        (model.height_index, MIN_PELVIS_HEIGHT - 0.01),
        (model.tilt_index, TILT_LIMITS[0] - 0.01),
        (0, np.nan),
    ):
        start = x0.copy()
        start[index] = value
        run = loop.run(start, 0.2, c, reference, model.default_parameters, start_time=0.3)
        assert run["fall_time"] == 0.3 and run["x"].shape[1] == 0 and run["t"].size == 0


def test_inputs_of_the_wrong_size_are_refused_before_c_reads_them(model, walk):
    reference, c, x0 = walk
    loop = ClosedLoop(model, updates_per_chunk=50)
    with pytest.raises(ValueError, match="x0"):
        loop.run(x0[:-1], 0.01, c, reference, model.default_parameters)
    with pytest.raises(ValueError, match="^c:"):
        loop.run(x0, 0.01, c[:-1], reference, model.default_parameters)
    with pytest.raises(ValueError, match="^p:"):
        loop.run(x0, 0.01, c, reference, model.default_parameters[:-1])
