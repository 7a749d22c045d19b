"""Footfalls (controller/footfalls.py): on the robust controller's unpushed walk the heel
strikes alternate twice a cycle, two steps make the distance walked in a cycle, the COM
speed is the COM's own rate of change, and a forward push sends the extrapolated COM
farther ahead of the next heel; the push sweep reports them."""

from __future__ import annotations

import numpy as np
import pytest

from biogait.controller.footfalls import footfalls, pendulum_frequency
from biogait.controller.parameters import controller_path
from biogait.controller.robustness import (
    FOOTFALLS_SHOWN,
    PAPER_PUSHES,
    SweepSetup,
    paper_push_footfalls,
    paper_push_runs,
    pushed_runs,
    run_context,
)
from biogait.controller.simulation import Push

SETUP = SweepSetup(str(controller_path("robust")), "continuous", 4.0)


@pytest.fixture(scope="module")
def walk():
    context = run_context(SETUP)
    model, nominal, period = context["model"], context["nominal"], context["reference"].period
    omega0 = pendulum_frequency(model, nominal, period)
    return model, nominal, period, omega0


def test_an_unpushed_walk_strikes_each_heel_once_a_cycle_and_two_steps_make_a_stride(walk):
    model, nominal, period, omega0 = walk
    assert 3.0 < omega0 < 3.6  # √(g/l) of a COM about 0.75–1.1 m high
    falls = footfalls(model, nominal, omega0, after=period)
    sides = [f.side for f in falls]
    assert len(falls) >= 5 and all(a != b for a, b in zip(sides, sides[1:]))
    times = np.array([f.time for f in falls])
    np.testing.assert_allclose(np.diff(times[::2]), period, atol=2e-3)  # the cycle's period
    tx = nominal["x"][model.forward_index]
    for first, second in zip(falls, falls[1:]):
        stride = first.step + second.step  # the second heel's advance over a cycle
        k0, k1 = np.searchsorted(nominal["t"], [second.time - period, second.time])
        assert stride == pytest.approx(tx[k1] - tx[k0], abs=0.01)  # the pelvis's cycle
    for f in falls:  # level walking: the XCoM about 0.1 m ahead of the new heel
        assert 0.05 < f.xcom_ahead < 0.2 and 0.5 < f.step < 0.9


def test_the_speed_is_the_com_rate_and_the_xcom_its_pendulum_extrapolation(walk):
    model, nominal, period, omega0 = walk
    strike = footfalls(model, nominal, omega0, after=period)[0]
    k = int(np.searchsorted(nominal["t"], strike.time))
    n, p = model.n_coordinates, model.default_parameters
    position = [
        float(model["com"](nominal["x"][:n, i], nominal["x"][n:, i], p)[0][0])
        for i in (k - 1, k, k + 1)
    ]
    dt = nominal["t"][k + 1] - nominal["t"][k - 1]
    assert strike.speed == pytest.approx((position[2] - position[0]) / dt, abs=2e-3)
    heel = float(
        model["points"](nominal["x"][:n, k], nominal["x"][n:, k], p)[0][
            0, model.point_names.index(f"heel_{strike.side}")
        ]
    )
    assert strike.xcom_ahead == pytest.approx(position[1] + strike.speed / omega0 - heel, abs=1e-3)


def test_a_forward_push_sends_the_xcom_farther_ahead_of_the_next_heel(walk):
    model, nominal, period, omega0 = walk
    (pushed,) = pushed_runs(SETUP, [Push(150.0, 1.5, 0.2)])
    after = footfalls(model, pushed, omega0, after=1.5)[0]
    unpushed = footfalls(model, nominal, omega0, after=1.5)[0]
    assert after.side == unpushed.side
    assert after.speed > unpushed.speed + 0.3 and after.xcom_ahead > unpushed.xcom_ahead + 0.1


def test_the_sweep_reports_the_footfalls_of_the_paper_pushes_each_way():
    account = paper_push_footfalls(SETUP, paper_push_runs(SETUP, [1.0, -1.0]), [1.0, -1.0])
    forces = [row["force"] for row in account["runs"]]
    assert forces == [0.0, *PAPER_PUSHES, *(-f for f in PAPER_PUSHES)]
    for row in account["runs"]:
        assert 1 <= len(row["footfalls"]) <= FOOTFALLS_SHOWN
        assert all(f["time"] >= 1.5 for f in row["footfalls"])
    by_force = {row["force"]: row for row in account["runs"]}
    assert by_force[300.0]["fall_time"] is not None and by_force[0.0]["fall_time"] is None
