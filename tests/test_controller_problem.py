"""The controller problem on the fixed gait (optimize/controller_problem.py) and its search
(optimize/controller_search.py), on the stored default gait's exact gait: the decision
vector's order and bounds, every candidate walking the gait, the pushes started from the
unpushed run, the cost's terms, and the search."""

from __future__ import annotations

import numpy as np
import pytest
from store_gait_optimum import stored_exact_gait
from test_derived_reference import FOLLOWS_THROUGH_PHASE_SWITCH

from biogait.controller.derived_reference import derived_reference, knot_count
from biogait.controller.parameters import PHASES, carries_balance, controller_path, load_controller
from biogait.controller.simulation import CONTROL_PERIOD, MODES, Push
from biogait.optimize import controller_problem
from biogait.optimize.controller_problem import (
    FALL_COST,
    FOLLOW_COST,
    FOLLOWING_LIMITS,
    MULTIPLIER_COST,
    MULTIPLIER_LIMIT,
    ControllerLayout,
    ControllerProblem,
    Scenarios,
    falls,
)
from biogait.optimize.controller_search import search_controller
from biogait.optimize.held_bound import HELD_DAMPING_LIMIT

# two pushes at 1.5 s and one at 1.2 s, in both modes, to 2.5 cycles
SHORT = Scenarios(
    pushes=(150.0, -300.0),
    onsets=(1.2,),
    horizon_cycles=2.5,
    drift_cycles=2.0,
    held_cycles=2.0,
    push_modes=MODES,
)
HORIZON = 2.5 * 1.12  # s


@pytest.fixture(scope="module")
def problem():
    gait = stored_exact_gait()
    baseline = load_controller(controller_path("baseline"), gait.model)
    return ControllerProblem(gait, baseline, SHORT), baseline


def test_the_decision_vector_has_the_documented_order_and_bounds(problem):
    """23 entries for the six joints: 12 joint gains, 2 tilt gains, 8 BDC logits (the knees
    and the swing leg carry none; one logit a phase is fixed), θ_set last; every decoded z
    has BDCs in [0, 1] summing to 1 on the allowed joints and gains inside the held bound."""
    problem, baseline = problem
    layout, model = problem.layout, problem.gait.model
    joints = layout.joints
    assert layout.size == 23
    z = layout.encode(baseline)
    assert len(z) == layout.size
    decoded = layout.decode(z, baseline)
    np.testing.assert_allclose(decoded.kp, baseline.kp, rtol=1e-12)
    np.testing.assert_allclose(decoded.kd, baseline.kd, rtol=1e-12)
    np.testing.assert_allclose(decoded.bdc, baseline.bdc, atol=1e-3)  # logits floored
    assert decoded.tilt_target == baseline.tilt_target
    z = z.copy()
    z[len(joints)] = 50.0  # Λd of the first joint far above the held bound
    z[14:22] = np.random.default_rng(0).normal(0, 3, 8)
    z[-1] = 0.1
    wild = layout.decode(z, baseline)
    assert wild.kd[0] == pytest.approx(HELD_DAMPING_LIMIT / CONTROL_PERIOD)
    assert wild.tilt_target == 0.1
    for j, phase in enumerate(PHASES):
        allowed = [carries_balance(model, name, phase) for name in joints]
        assert wild.bdc[:, j].sum() == pytest.approx(1.0)
        assert np.all(wild.bdc[:, j] >= 0) and np.all(wild.bdc[~np.array(allowed), j] == 0)
    assert ControllerLayout(model).encode(wild)[len(joints)] == pytest.approx(
        np.log(HELD_DAMPING_LIMIT / CONTROL_PERIOD)
    )


def test_every_candidate_carries_its_own_derived_reference_and_pays_for_straying(problem):
    """The controller of any z tracks the reference derived for its own gains, BDCs and
    θ_set (the same as derived_reference's from scratch), and its cost holds FOLLOW_COST per
    degree its unpushed run strays beyond the mode's limit."""
    problem, baseline = problem
    gait, model = problem.gait, problem.gait.model
    z = problem.layout.encode(baseline)
    rng = np.random.default_rng(3)
    candidate = z + np.r_[rng.normal(0, 0.5, len(z) - 1), 0.01]
    controller = problem.controller(candidate)
    knots = knot_count(gait.period)
    scratch = derived_reference(
        model,
        gait.knot_states(knots),
        gait.period,
        problem.layout.decode(candidate, baseline),
        gait.ground,
    )
    times = np.linspace(0, gait.period, 97)
    np.testing.assert_allclose(
        controller.reference.sample(times), scratch.sample(times), atol=1e-12
    )
    evaluation = problem.evaluate(candidate)
    for mode, outcome in evaluation["modes"].items():
        assert outcome["fall_time"] is None
        assert (
            outcome["cost"]
            >= FOLLOW_COST * max(0.0, outcome["following_deg"] - FOLLOWING_LIMITS[mode]) - 1e-9
        )
    unchanged = problem.evaluate(z)["modes"]["continuous"]  # the baseline's gains
    assert unchanged["following_deg"] < FOLLOWS_THROUGH_PHASE_SWITCH


def test_a_push_run_from_the_unpushed_run_is_the_run_from_the_start(problem):
    """The scenario starts from the unpushed run's update before the onset: its fall time
    is that of the same push simulated from the gait's start, to the millisecond."""
    problem, baseline = problem
    evaluation = problem.evaluate(problem.layout.encode(baseline))
    controller = problem.controller(problem.layout.encode(baseline))
    gait, model = problem.gait, problem.gait.model
    for mode, outcome in evaluation["modes"].items():
        loop = problem._parts()["loops"][mode]
        for push in outcome["pushes"]:
            whole = loop.run(
                gait.start,
                HORIZON,
                controller.vector(),
                controller.reference,
                model.default_parameters,
                Push(push["force"], push["onset"], 0.2),
            )
            if whole["fall_time"] is None:
                assert push["fall_time"] is None
            else:
                assert push["fall_time"] == pytest.approx(whole["fall_time"], abs=2e-3)


def test_pushes_of_one_onset_in_lockstep_are_each_push_alone(problem):
    """The pushes of one onset run together (ClosedLoop.run_batch), segment by segment,
    those of different candidates too: each ends as it does run alone, to the bit."""
    from biogait.controller.results import nominal_bands

    problem, baseline = problem
    z0 = problem.layout.encode(baseline)
    softer = z0.copy()
    softer[: 2 * len(problem.layout.joints)] -= 0.3
    gait, model = problem.gait, problem.gait.model
    loop = problem._parts()["loops"]["continuous"]
    members = []
    for z in (z0, softer):
        controller = problem.controller(z)
        nominal = loop.run(
            gait.start, HORIZON, controller.vector(), controller.reference, model.default_parameters
        )
        bands = nominal_bands(model, nominal, gait.period)
        members += [
            (Push(force, 1.5, 0.2), controller, nominal, bands)
            for force in (30.0, 150.0, -150.0, -300.0)
        ]
    together = problem._pushed_runs(loop, members, HORIZON)
    alone = [problem._pushed_runs(loop, [member], HORIZON)[0] for member in members]
    assert together == alone  # a lane's arithmetic does not depend on its neighbours
    assert {fall is None for fall, *_ in alone} == {True, False}
    assert together[:4] != together[4:]  # the candidates' pushes end differently


def test_candidates_evaluated_together_are_each_evaluated_alone(problem):
    """evaluate_many runs the candidates' runs in lockstep, each with its own gains and
    derived reference: each candidate's evaluation is its own, to the bit, so that a search
    does not depend on how its generations are shared among the workers."""
    problem, baseline = problem
    z0 = problem.layout.encode(baseline)
    rng = np.random.default_rng(4)
    zs = [z0] + [
        z0 + 0.3 * rng.normal(size=z0.size) * (np.arange(z0.size) < z0.size - 1) for _ in range(3)
    ]
    together = problem.evaluate_many(zs)
    for z, evaluation in zip(zs, together, strict=True):
        assert evaluation == problem.evaluate(z)
    assert len({round(e["cost"], 3) for e in together}) == len(zs)


def test_the_cost_counts_each_fall_at_fall_cost_and_the_time_it_had_left(problem):
    """Each push that fells a mode costs FALL_COST and the seconds left of the run, and an
    unpushed run's following FOLLOW_COST per degree beyond its limit; the rest of the cost
    (recoveries) is smaller than one fall."""
    problem, baseline = problem
    evaluation = problem.evaluate(problem.layout.encode(baseline))
    fell = [
        push
        for m in evaluation["modes"].values()
        for push in m["pushes"]
        if push["fall_time"] is not None
    ]
    assert falls(evaluation) == len(fell) > 0
    lost = sum(FALL_COST + HORIZON - push["fall_time"] for push in fell)
    strayed = sum(
        FOLLOW_COST * max(0.0, m["following_deg"] - FOLLOWING_LIMITS[mode])
        for mode, m in evaluation["modes"].items()
    )
    assert strayed > 0  # the baseline's gains follow the gait to 0.5° (docs/collocation.md)
    assert lost + strayed <= evaluation["cost"] < lost + strayed + FALL_COST


def test_a_reference_no_file_may_hold_is_infeasible_and_theta_set_stays_inside(problem):
    """Soft gains turn the balance term into a correction of radians: such a candidate costs
    more than one that falls in every run, and its reference is what the file loader
    refuses; θ_set is clipped inside the fall limits, as a file's must be."""
    from biogait.controller.limits import MAX_ANGLE, TILT_LIMITS, angle_rows_problem

    problem, baseline = problem
    z = problem.layout.encode(baseline)
    z[:6] = 0.0  # Λp = 1/s² at every joint
    soft = problem.evaluate(z)
    assert "infeasible" in soft and falls(soft) == problem.run_count == 8
    assert soft["cost"] > FALL_COST * (problem.run_count + 1)
    assert angle_rows_problem(problem.controller(z).reference) is not None
    assert np.abs(problem.controller(z).reference.sample(np.linspace(0, 1.1, 50))).max() > MAX_ANGLE
    z = problem.layout.encode(baseline)
    z[-1] = -0.5  # rad: beyond the lower fall limit
    assert TILT_LIMITS[0] < problem.layout.decode(z, baseline).tilt_target < TILT_LIMITS[1]


def test_the_search_returns_its_best_and_is_repeatable(problem):
    """One generation on one worker and again on two: the same best, never worse than the
    start, and the controller written for it walks the gait under its derived reference."""
    problem, baseline = problem
    runs = [
        search_controller(problem, baseline, 14, workers, seed=5, progress=lambda _: None)
        for workers in (1, 2)
    ]
    assert runs[0].best == runs[1].best
    np.testing.assert_array_equal(runs[0].z, runs[1].z)
    best = runs[0]
    assert best.best["cost"] <= best.start["cost"]
    assert best.evaluations == 14 and len(best.history) == 1
    assert best.controller.reference is not None
    assert best.controller.kd[0] == problem.controller(best.z).kd[0]


def test_each_run_reports_its_peak_loads(problem):
    """Every run of an evaluation reports its peak vertical force on a foot (BW) and its
    peak joint moment (N m/kg): the unpushed run's are those of its simulation, and every
    push reports its own."""
    from biogait.controller.body import peak_loads

    problem, baseline = problem
    z = problem.layout.encode(baseline)
    evaluation = problem.evaluate(z)
    controller = problem.controller(z)
    gait, model = problem.gait, problem.gait.model
    nominal = problem._parts()["loops"]["held"].run(
        gait.start,
        problem._run_length("held"),
        controller.vector(),
        controller.reference,
        model.default_parameters,
    )
    held = evaluation["modes"]["held"]
    assert (held["peak_grf_bw"], held["peak_moment_nm_per_kg"]) == pytest.approx(
        peak_loads(model, nominal), rel=1e-12
    )
    assert 1.0 < held["peak_grf_bw"] < 2.0 and held["peak_moment_nm_per_kg"] > 1.0
    for push in held["pushes"]:
        assert push["peak_grf_bw"] > 0.5 and push["peak_moment_nm_per_kg"] > 0.5


@pytest.mark.parametrize("name, converged", [("baseline", True), ("robust", False)])
def test_the_multiplier_estimate_is_at_most_the_largest_floquet_multiplier_of_the_run(
    name, converged, monkeypatch
):
    """The perturbed twin's decay over the run's last two cycles against the per-cycle
    largest Floquet multiplier of those two cycles (controller/stability.py's monodromy
    matrices of each from the run's own states, multiplied): for the baseline's gains (its
    run alternates two strides) the same to 0.03; for the robust controller's, whose
    largest mode the twin's fixed direction excites weakly, lower (0.29 against 0.44), and
    never above it by more than 0.03: the estimate is in effect a lower bound. A multiplier
    above the limit costs MULTIPLIER_COST per unit (the limit lowered below both)."""
    from biogait.controller.stability import floquet

    gait = stored_exact_gait()
    start = load_controller(controller_path(name), gait.model)
    problem = ControllerProblem(gait, start)
    z = problem.layout.encode(start)
    controller = problem.controller(z)
    ((nominal, _),) = problem._nominal_runs("continuous", [controller])
    cycles = int(np.floor(nominal["t"][-1] / gait.period + 1e-9))
    maps = []
    for cycle in (cycles - 2, cycles - 1):
        k = int(np.searchsorted(nominal["t"], cycle * gait.period - 1e-9))
        maps.append(
            floquet(gait.model, nominal["x"][:, k], controller.vector(), controller.reference)
        )
    two_cycles = maps[1].monodromy @ maps[0].monodromy
    largest = float(np.sqrt(np.abs(np.linalg.eigvals(two_cycles)).max()))
    evaluation = problem.evaluate(z)["modes"]["continuous"]
    if converged:
        assert evaluation["largest_multiplier"] == pytest.approx(largest, abs=0.03)
    else:
        assert largest / 2 < evaluation["largest_multiplier"] <= largest + 0.03
    assert largest <= MULTIPLIER_LIMIT  # both are stable enough
    monkeypatch.setattr(controller_problem, "MULTIPLIER_LIMIT", 0.2)
    stricter = problem.evaluate(z)["modes"]["continuous"]
    assert stricter["cost"] - evaluation["cost"] == pytest.approx(
        MULTIPLIER_COST * (evaluation["largest_multiplier"] - 0.2), rel=1e-9
    )
