"""The shipped refit controller (controller/data/refit.toml: gains tuned for pushes by
`biogait robustify`, BDCs, tilt set point and reference refit to them by `biogait optimize
--hold-gains`): it walks, and survives the paper's 150 N push both ways, in both modes."""

from __future__ import annotations

import numpy as np
import pytest

from biogait.controller.parameters import controller_path, load_controller
from biogait.controller.simulation import ClosedLoop, Push

PERIOD = 1.12  # s


@pytest.mark.parametrize("mode", ["held", "continuous"])
def test_shipped_refit_survives_the_papers_push_both_ways(model, mode):
    controller = load_controller(controller_path("refit"), tuple(model.actuated))
    x0 = controller.start_state(model.coordinates)
    loop = ClosedLoop(model, mode=mode)
    c, reference = controller.vector(), controller.reference
    unpushed = loop.run(x0, 6 * PERIOD, c, reference, model.default_parameters)
    assert unpushed["fall_time"] is None
    for force in (150.0, -150.0):
        run = loop.run(x0, 6 * PERIOD, c, reference, model.default_parameters, Push(force=force))
        assert run["fall_time"] is None, (mode, force, run["fall_time"])
        # back on the gait: the last cycle's pelvis tilt within 1 deg of the unpushed one's
        tilt = model.coordinates.index("pelvis_tilt")
        last = run["t"] >= 5 * PERIOD
        assert np.rad2deg(np.abs(run["x"][tilt, last] - unpushed["x"][tilt, last])).max() < 1.0
