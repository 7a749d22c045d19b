"""Runs in lockstep (controller/batch_loop.py, biogait/lane_codegen.py): the lane code of
an SX function gives CasADi's values in every lane; a batch of runs, each with its own start,
controller and push, is each run alone to round-off, with the same falls; the sweep's batched
pushes and lockstep bisection give the single runs' outcomes."""

from __future__ import annotations

import ctypes

import casadi as ca
import numpy as np
import pytest

from biogait.clib import compile_casadi
from biogait.controller.batch_loop import LANES
from biogait.controller.parameters import BASELINE, SHIPPED, load_controller
from biogait.controller.reference import CONSISTENT_REFERENCE, load_fourier_csv
from biogait.controller.robustness import (
    MAX_PUSH,
    SweepSetup,
    bisect_between,
    largest_survivable,
    run_push,
    run_pushes,
)
from biogait.controller.simulation import (
    ClosedLoop,
    Push,
    reference_state,
    tracked_reference_and_start,
)
from biogait.controller.step_halving import FALL_LIMIT, PELVIS_X_LIMIT
from biogait.lane_codegen import lane_source


def test_every_lane_is_casadis_value_of_every_operation():
    """Each operation the emitter knows, on 8 lanes of different inputs, within 4 units in
    the last place of CasADi's own evaluation (glibc's vector exp, sin and cos are within
    4 ulp of the scalar ones)."""
    x, y = ca.SX.sym("x"), ca.SX.sym("y")
    outputs = [
        x + y,
        x - y,
        x * y,
        x / y,
        -x,
        x**2,
        2 * x,
        1 / x,
        ca.sqrt(ca.fabs(x)),
        ca.sin(x),
        ca.cos(x),
        ca.exp(x),
        ca.tanh(x),
        ca.tanh(30 * x),
        ca.tanh(x / 40),
        ca.log(ca.fabs(x)),
        ca.fabs(x) ** 0.75,
        ca.fabs(x) ** -0.25,
        ca.fabs(x) ** 1.5,
        ca.power(ca.fabs(x), y),
        ca.fmax(x, y),
        ca.fmin(x, y),
        ca.atan2(x, y),
        ca.if_else(x < y, x, y),
        ca.if_else(x <= y, 1.0, 0.0),
        ca.if_else(x == y, 1.0, 0.0) + ca.if_else(x != y, 2.0, 0.0),
        ca.logic_and(x > 0, y > 0) + 2 * ca.logic_or(x > 0, y > 0) + 4 * ca.logic_not(x > 0),
        ca.sign(x),
        ca.floor(3 * x) + ca.ceil(3 * y),
    ]
    function = ca.Function("every_op", [x, y], [ca.vertcat(*outputs)])
    library = compile_casadi(
        [function],
        "lane_every_op_test",
        extra_source=lane_source(function, LANES),
        libraries=("-lmvec",),
    )
    lanes = ctypes.CDLL(str(library)).every_op_lanes
    rng = np.random.default_rng(3)
    xs = np.r_[rng.uniform(-3, 3, LANES - 2), 0.01, -0.02]
    ys = rng.uniform(-3, 3, LANES)
    ys[0] = xs[0]  # the equality branch
    result = np.zeros((len(outputs), LANES))
    inputs = [np.ascontiguousarray(v) for v in (xs, ys)]
    double_p = ctypes.POINTER(ctypes.c_double)
    arg = (double_p * 2)(*[v.ctypes.data_as(double_p) for v in inputs])
    res = (double_p * 1)(result.ctypes.data_as(double_p))
    assert lanes(arg, res) == 0
    for lane in range(LANES):
        expected = np.array(function(xs[lane], ys[lane])).ravel()
        np.testing.assert_allclose(result[:, lane], expected, rtol=1e-15, atol=1e-15)


@pytest.fixture(scope="module")
def walk(model):
    reference = load_fourier_csv(CONSISTENT_REFERENCE)
    return reference, reference_state(model, reference)


@pytest.mark.parametrize("mode", ["held", "continuous"])
def test_a_batch_is_each_run_alone(model, walk, mode):
    """LANES + 2 runs (two groups, the second filled up) of 3 gait cycles, differing in
    controller, reference, start and push, some falling: each is its single run, the states
    within 1e-8 until its push; after it as two runs of the same case agree under any change
    of round-off (controller/step_halving.py's criterion): the same fall or none, the fall
    within 5 ms, the final pelvis x within 2 mm."""
    reference, x0 = walk
    loop = ClosedLoop(model, mode=mode)
    files = [load_controller(path, model) for path in (BASELINE, SHIPPED["robust"])]
    pushes = [
        Push(force, onset) for force in (0.0, 150.0, -150.0, 300.0, -300.0) for onset in (1.5, 2.2)
    ]
    assert len(pushes) == LANES + 2
    # each controller's runs track its own reference from its own start, as simulate runs it
    walks = [tracked_reference_and_start(model, file)[:2] for file in files]
    assert walks[1][0] is files[1].reference is not None
    kick = 1e-3 * np.eye(len(x0))[model.n_coordinates]  # forward speed, m/s
    starts = [walks[i % 2][1] + (i % 3) * kick for i in range(len(pushes))]
    cs = [files[i % 2].vector() for i in range(len(pushes))]
    references = [walks[i % 2][0] for i in range(len(pushes))]
    duration = 3 * reference.period
    p = model.default_parameters
    batch = loop.run_batch(starts, duration, cs, references, p, pushes)
    falls = 0
    for start, c, tracked, push, together in zip(starts, cs, references, pushes, batch):
        alone = loop.run(start, duration, c, tracked, p, push)
        before = round(push.start / loop.control_period) if push.force else alone["t"].size
        for key in ("x", "tau", "f", "P_u", "phase"):
            scale = max(1.0, np.abs(alone[key]).max())
            np.testing.assert_allclose(
                together[key][..., :before], alone[key][..., :before], rtol=0, atol=1e-8 * scale
            )
        if alone["fall_time"] is None:
            assert together["fall_time"] is None, push
            end = together["x"][model.forward_index, -1] - alone["x"][model.forward_index, -1]
            assert abs(end) <= PELVIS_X_LIMIT, push
        else:
            falls += 1
            assert abs(together["fall_time"] - alone["fall_time"]) <= FALL_LIMIT, push
    assert 0 < falls < len(pushes)


def test_a_batch_refuses_runs_that_do_not_pair_up(model, walk):
    reference, x0 = walk
    loop = ClosedLoop(model)
    c = load_controller(BASELINE, model).vector()
    with pytest.raises(ValueError, match="2 start states but 2 references and 1 pushes"):
        loop.run_batch([x0, x0], 0.01, c, reference, model.default_parameters, [Push()])


def test_batched_pushes_and_lockstep_bisection_are_the_single_runs():
    """run_pushes over many cases is run_push case by case; largest_survivable for several
    (onset, direction) pairs at once is the bisection of each pair alone."""
    setup = SweepSetup(str(BASELINE), "held", 2.5)
    cases = [(force, 1.5) for force in (0.0, 60.0, 200.0, -120.0)] + [(250.0, 1.26)]
    for together, case in zip(run_pushes(setup, cases), cases, strict=True):
        alone = run_push(setup, *case)
        assert together["fell"] == alone["fell"] and together["fall_time"] == alone["fall_time"]
        assert together["rmse_deg"] == pytest.approx(alone["rmse_deg"], abs=1e-9)
        assert together["mean_speed"] == pytest.approx(alone["mean_speed"], rel=1e-9)
    pairs = [(1.5, 1.0), (1.5, -1.0), (1.26, 1.0)]
    together = largest_survivable(setup, pairs, resolution=20.0)
    for (onset, direction), limit in zip(pairs, together):

        def fails(size, onset=onset, direction=direction):
            return run_push(setup, direction * size, onset)["fell"]

        alone = MAX_PUSH if not fails(MAX_PUSH) else bisect_between(fails, 0.0, MAX_PUSH, 20.0)
        assert limit == alone
    assert len(set(together)) > 1
