"""The collocation NLP's parts: Radau coefficients, that its dynamics are the simulation's,
controller files carrying a reference and an initial state, objective-weight files."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from biogait.controller.parameters import (BASELINE, ControllerFileError, ParameterLayout,
                                           load_controller, write_controller)
from biogait.controller.contact_pattern import human_vertical_grf
from biogait.controller.control_law import reference_rows
from biogait.controller.phases import SIDES
from biogait.controller.reference import (CONSISTENT_REFERENCE, TILT_OSCILLATION, FourierGait,
                                          load_fourier_csv)
from biogait.controller.results import GRAVITY, body_mass, foot_forces
from biogait.controller.simulation import closed_loop_functions
from biogait.optimize.collocation import radau
from biogait.optimize.point_functions import PointFunctions, controller_scale
from biogait.optimize.problem import GaitProblem
from biogait.optimize.terms import ParameterCuts, PushScenario, Weights
from biogait.optimize.weights import load_weights
from conftest import random_states


@pytest.mark.parametrize("degree", [1, 2, 3])
def test_radau_differentiates_and_integrates_polynomials_exactly(degree):
    tau, D, w = radau(degree)
    assert tau[-1] == pytest.approx(1.0)
    for power in range(degree + 1):
        np.testing.assert_allclose(tau ** power @ D[:, 1:], power * tau[1:] ** max(power - 1, 0)
                                   if power else 0 * tau[1:], atol=1e-12)
    for power in range(2 * degree - 1):  # Radau: exact to degree 2d − 2
        assert w @ tau[1:] ** power == pytest.approx(1 / (power + 1), abs=1e-12)


@pytest.mark.parametrize("tilt_reference", [False, True])
def test_collocation_dynamics_are_the_simulations(model, tilt_reference):
    """The point function's rates are the simulation's, its contact integrand the feet's
    vertical GRF against the human one (with a tilt reference, or with
    θ̃ = 0 as the point function without one assumes), its integrands the squared errors
    from the data and from the joints' reference."""
    data = load_fourier_csv()
    reference = load_fourier_csv(CONSISTENT_REFERENCE).select(model.actuated)
    functions = closed_loop_functions(model, 8, 1.12)
    point = PointFunctions(model, data, 8, 1.12, compile_c=False,
                           tilt_reference=tilt_reference).point
    c = load_controller(BASELINE, tuple(model.actuated)).vector()
    tilt_oscillation = (np.r_[0.0, np.random.default_rng(4).normal(0, 0.01, 16)]
                        if tilt_reference else np.zeros(17))
    r = np.vstack([reference.coefficients, tilt_oscillation])  # the simulation's rows
    scaled = c / controller_scale(len(model.actuated))
    human, weight = human_vertical_grf(model, data), body_mass(model) * GRAVITY
    for (q, qd), t in zip(random_states(model.n_coordinates, 10, seed=3), np.linspace(0, 1.1, 10)):
        x = np.concatenate([q, qd])
        rate, track, power, own, contact = point(x, t, scaled, r if tilt_reference else r[:-1], 0)
        expected = functions["rate_continuous"](x, t, c, r, model.default_parameters, [0, 0, 0])
        np.testing.assert_allclose(np.array(rate), np.array(expected), rtol=1e-8, atol=1e-9)  # same expressions, reordered
        error = np.rad2deg(q[model.actuated_index] - data.select(model.actuated).evaluate(t)[0])
        assert float(track) == pytest.approx(np.sum(error ** 2), rel=1e-10)
        assert float(power) >= 0
        own_error = np.rad2deg(q[model.actuated_index] - reference.evaluate(t)[0])
        np.testing.assert_allclose(np.array(own).ravel(), own_error ** 2, rtol=1e-10)
        _, f, _, _ = functions["outputs"](x, t, c, r, model.default_parameters, [0, 0, 0])
        run = {"f": np.array(f)}
        vertical = np.array([foot_forces(model, run, side)[1][0] for side in SIDES])
        target = human.evaluate(t)[0]
        assert float(contact) == pytest.approx(np.sum((vertical / weight - target) ** 2),
                                               rel=1e-9, abs=1e-12)


@pytest.mark.parametrize("balance_gains", [None, (9000.0, 1500.0)])
def test_assembled_derivatives_are_casadis(model, balance_gains):
    """The hand-assembled ``jac_g`` and ``hess_lag`` (point derivatives mapped and
    scattered) equal CasADi's Jacobian of g and Hessian of the whole Lagrangian, on a
    small mesh with a push scenario, two parameter cuts, a prior (the regularization) and
    every objective term weighted, at a random point with random multipliers; without and with balance gains (θ̃ among
    the variables)."""
    import casadi as ca

    n_a = len(model.actuated)
    rows = n_a if balance_gains is None else reference_rows(n_a)  # θ̃ with balance gains
    n_p = len(controller_scale(n_a)) + rows * 17
    rng = np.random.default_rng(0)
    cuts = ParameterCuts(rng.normal(size=(2, n_p)), rng.normal(size=n_p), np.zeros(2))
    prior = load_controller(BASELINE, tuple(model.actuated)).vector() * rng.uniform(
        0.5, 1.5, len(controller_scale(n_a)))
    problem = GaitProblem(model, load_fourier_csv(), mesh=4, compile_c=False,
                          scenarios=(PushScenario(cycles=1),), cuts=cuts,
                          balance_gains=balance_gains, prior=prior,
                          weights=Weights(tracking=1.0, energy=0.1, contact=30.0))
    assert problem.layout.coefficient_shape == (rows, 17)
    z, g = problem.nlp["x"], problem.nlp["g"]
    lam_f, lam_g = ca.MX.sym("lam_f"), ca.MX.sym("lam_g", g.shape[0])
    whole = ca.Function("whole", [z, lam_f, lam_g], [ca.jacobian(g, z), ca.triu(ca.hessian(
        lam_f * problem.nlp["f"] + ca.dot(lam_g, g), z)[0])])
    point = 0.1 * rng.normal(size=problem.layout.size)
    c = load_controller(BASELINE, tuple(model.actuated)).vector()
    point[problem.layout.controller] = c / controller_scale(len(model.actuated))
    multipliers = rng.normal(size=g.shape[0])
    jacobian, hessian = (np.array(ca.densify(m)) for m in whole(point, 0.7, multipliers))
    g_value, assembled_jacobian = problem.jacobian_function()(point, [])
    np.testing.assert_allclose(np.array(ca.densify(assembled_jacobian)), jacobian,
                               rtol=1e-9, atol=1e-8)
    np.testing.assert_allclose(np.array(g_value).ravel(), np.array(
        ca.Function("g", [z], [g])(point)).ravel(), rtol=1e-12, atol=1e-12)
    assembled = np.array(ca.densify(problem.hessian_function()(point, [], 0.7, multipliers)))
    assert np.abs(hessian).max() > 1e3  # the test point exercises the dynamics
    np.testing.assert_allclose(assembled, hessian, rtol=1e-9, atol=1e-6)


def test_push_scenario_ends_within_its_band(model):
    """A scenario's end rows are bounded by its band (rad or m; ten times that per s),
    every other block keeps its bounds, and band 0 is an exact return."""
    data = load_fourier_csv()
    exact = GaitProblem(model, data, mesh=4, compile_c=False,
                        scenarios=(PushScenario(cycles=1),))
    banded = GaitProblem(model, data, mesh=4, compile_c=False,
                         scenarios=(PushScenario(cycles=1, band=0.02),))
    end = banded.rows[("end", 1)]
    assert end == exact.rows[("end", 1)]
    n = model.n_coordinates
    expected = np.r_[np.full(n - 1, 0.02), np.full(n, 0.2)]  # pelvis tx is free
    np.testing.assert_allclose(banded.g_bounds[1][end], expected)
    np.testing.assert_allclose(banded.g_bounds[0][end], -expected)
    assert not exact.g_bounds[0][end].any() and not exact.g_bounds[1][end].any()
    others = np.ones(len(banded.g_bounds[0]), dtype=bool)
    others[end] = False
    for bound in (0, 1):
        np.testing.assert_array_equal(banded.g_bounds[bound][others],
                                      exact.g_bounds[bound][others])
    assert np.isinf(exact.g_bounds[0][exact.rows["own"]]).all()


def test_tilt_band_bounds_the_nominal_cycle_only(model):
    """--tilt-band narrows the pelvis tilt's bounds at every point of the nominal cycle, the
    refined mesh keeps it, and push scenarios keep the fall limits; bad bands are refused
    in one line."""
    from biogait.cli.common import UsageError
    from biogait.cli.optimize import parse_tilt_band
    from biogait.controller.simulation import TILT_LIMITS

    band = parse_tilt_band("-6,4")
    np.testing.assert_allclose(band, np.deg2rad([-6.0, 4.0]))
    assert parse_tilt_band(None) == TILT_LIMITS
    for bad in ("-13,4", "4,-6", "5"):
        with pytest.raises(UsageError, match="--tilt-band"):
            parse_tilt_band(bad)
    problem = GaitProblem(model, load_fourier_csv(), mesh=4, compile_c=False,
                          scenarios=(PushScenario(cycles=1),), tilt_band=band)
    L, n = problem.layout, model.n_coordinates
    tilt = model.coordinates.index("pelvis_tilt")
    for refined in (problem, problem.alike(mesh=8)):
        lo = refined.lbx[refined.layout.states(0)].reshape(-1, 2 * n)
        hi = refined.ubx[refined.layout.states(0)].reshape(-1, 2 * n)
        assert len(lo) == refined.layout.segment_points[0]
        np.testing.assert_array_equal(lo[:, tilt], band[0])
        np.testing.assert_array_equal(hi[:, tilt], band[1])
    pushed = problem.lbx[L.states(1)].reshape(-1, 2 * n)[:, tilt]
    np.testing.assert_array_equal(pushed, TILT_LIMITS[0])


def test_held_gains_fix_the_gains_and_nothing_else(model, tmp_path, capsys):
    """--hold-gains fixes the 14 gains at the guess's (on every mesh of the problem), leaves
    θ_set and the BDCs free, and refuses gains the held-torque bound excludes in one line
    that names the file and the gain."""
    from biogait.cli import main
    from biogait.optimize.held_bound import held_bound_violations

    joints = tuple(model.actuated)
    c = load_controller(BASELINE, joints).vector()
    n_a, gains = len(joints), ParameterLayout(len(joints)).gains
    assert held_bound_violations(c[gains], joints) == []
    data = load_fourier_csv()
    free = GaitProblem(model, data, mesh=4, compile_c=False)
    problem = GaitProblem(model, data, mesh=4, compile_c=False, held_gains=c[gains])
    scale = controller_scale(n_a)
    for held in (problem, problem.alike(mesh=8)):
        L = held.layout
        lo, hi = held.lbx[L.controller] * scale, held.ubx[L.controller] * scale
        np.testing.assert_allclose(lo[gains], c[gains], rtol=1e-12)
        np.testing.assert_allclose(hi[gains], c[gains], rtol=1e-12)
        for bounds in ("lbx", "ubx"):
            np.testing.assert_array_equal(getattr(held, bounds)[L.controller][gains.stop:],
                                          getattr(free, bounds)[free.layout.controller]
                                          [gains.stop:])
    soft = load_controller(BASELINE, joints)
    kd = list(soft.kd)
    kd[0] = 0.5 * soft.kp[0] * 1e-3  # below Λp Δt
    path = tmp_path / "soft.toml"
    write_controller(path, replace(soft, kd=np.array(kd)), ["test"])
    assert held_bound_violations(load_controller(path, joints).vector()[gains],
                                 joints) == [f"{joints[0]} kd {kd[0]:g} < kp dt "
                                             f"{soft.kp[0] * 1e-3:g}"]
    assert main(["optimize", "--hold-gains", "--params", str(path), "--out",
                 str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and str(path) in err[0] and f"{joints[0]} kd" in err[0]


def test_parameter_cuts_and_the_trust_region(model):
    """A cut's rows are rows · (p − at) ≤ upper with p = (controller vector, reference
    coefficients column by column); confine boxes the controller and the reference around
    a point (gains relative, at least the floor) inside the paper's bounds, and radius 0
    fixes them. Balance gains hold the tilt gains and free θ̃ but its mean."""
    import casadi as ca

    from biogait.optimize.terms import CONFINE_BDC, CONFINE_COEFFICIENT, CONFINE_GAIN_FLOOR

    data = load_fourier_csv()
    controller = load_controller(BASELINE, tuple(model.actuated))
    c, reference = controller.vector(), load_fourier_csv(CONSISTENT_REFERENCE)
    r = reference.select(model.actuated).coefficients
    n_p, rng = len(c) + r.size, np.random.default_rng(1)
    cuts = ParameterCuts(rng.normal(size=(3, n_p)), rng.normal(size=n_p), np.arange(3.0))
    problem = GaitProblem(model, data, mesh=4, compile_c=False, cuts=cuts)
    states = rng.normal(size=(problem.layout.n_state, problem.layout.n_points))
    z = problem.pack(states, c, reference)
    g = np.array(ca.Function("g", [problem.nlp["x"]], [problem.nlp["g"]])(z)).ravel()
    rows = problem.rows["cuts"]
    np.testing.assert_allclose(g[rows], cuts.rows @ (np.r_[c, r.ravel(order="F")] - cuts.at),
                               rtol=1e-12)
    np.testing.assert_array_equal(problem.g_bounds[1][rows], cuts.upper)
    assert np.isinf(problem.g_bounds[0][rows]).all()

    wide = GaitProblem(model, data, mesh=4, compile_c=False)
    wide.confine(c, reference, 0.1)
    L, n_a = wide.layout, len(model.actuated)
    low, high = wide.unpack(wide.lbx)[1:], wide.unpack(wide.ubx)[1:]
    layout = ParameterLayout(n_a)
    gains = layout.gains
    np.testing.assert_allclose(high[0][gains] - c[gains], np.minimum(
        0.1 * np.maximum(c[gains], CONFINE_GAIN_FLOOR), 1e4 - c[gains]), rtol=1e-12)
    assert np.all(low[0][gains] >= 0)
    bdc = layout.bdc
    assert np.all(high[0][bdc] - low[0][bdc] <= 2 * 0.1 * CONFINE_BDC + 1e-12)
    np.testing.assert_allclose(high[1].coefficients - r, 0.1 * CONFINE_COEFFICIENT, rtol=1e-9)
    assert wide.layout.coefficient_shape == (n_a, 17)  # no θ̃ without balance gains
    columns = wide.parameter_columns()  # of (c, the controller's 7 rows) the NLP's
    assert len(columns) == n_p and columns[len(c) + n_a] == len(c) + n_a + 1
    balanced = GaitProblem(model, data, mesh=4, compile_c=False, balance_gains=(9000.0, 1500.0))
    low, high = balanced.unpack(balanced.lbx)[1:], balanced.unpack(balanced.ubx)[1:]
    for bound in (low, high):
        np.testing.assert_array_equal(bound[0][layout.tilt_gains], [9000.0, 1500.0])
    assert low[1].coefficients[n_a, 0] == high[1].coefficients[n_a, 0] == 0  # θ̃'s mean: θ_set
    assert np.all(low[1].coefficients[n_a, 1:] < 0) and np.all(high[1].coefficients[n_a, 1:] > 0)
    held = GaitProblem(model, data, mesh=4, compile_c=False)
    held.confine(c, reference, 0.0)
    shared = L.parameters
    np.testing.assert_array_equal(held.lbx[shared], held.ubx[shared])
    np.testing.assert_allclose(held.lbx[shared], z[shared])


def test_controller_file_round_trip_with_reference_and_state(model, tmp_path):
    """A controller file keeps the reference (θ̃ only where it is not zero) and the
    initial state; a bad period is a one-line error naming it."""
    base = load_controller(BASELINE, tuple(model.actuated))
    joints = load_fourier_csv(CONSISTENT_REFERENCE).select(model.actuated)
    path = tmp_path / "controller.toml"
    write_controller(path, replace(base, reference=joints), ["a test"])
    assert TILT_OSCILLATION not in path.read_text()
    reference = FourierGait(joints.coordinates + (TILT_OSCILLATION,), np.vstack(
        [joints.coefficients, np.r_[0.0, np.linspace(-0.005, 0.005, 16)]]), joints.period)
    state = {"q": dict(zip(model.coordinates, np.linspace(-0.5, 0.9, 9))),
             "qd": dict(zip(model.coordinates, np.linspace(-1, 1, 9)))}
    written = replace(base, reference=reference, initial_state=state)
    write_controller(path, written, ["a test"])
    again = load_controller(path, tuple(model.actuated))
    np.testing.assert_array_equal(again.vector(), base.vector())
    np.testing.assert_array_equal(again.reference.coefficients, reference.coefficients)
    assert again.reference.coordinates == reference.coordinates
    assert again.initial_state == state
    bad = path.read_text().replace("period = 1.12", "period = -1.0")
    path.write_text(bad)
    with pytest.raises(ControllerFileError, match=r"reference\.period = -1\.0"):
        load_controller(path, tuple(model.actuated))


def test_weight_files(tmp_path):
    assert load_weights() == Weights()  # the file and the code's default agree
    bad = tmp_path / "w.toml"
    bad.write_text("[objective]\ntracking = 1.0\nenergy = -2\n")
    with pytest.raises(ControllerFileError, match=r"w\.toml: objective\.energy = -2"):
        load_weights(bad)
    contact = tmp_path / "contact.toml"
    contact.write_text("[objective]\ntracking = 1.0\nenergy = 0.1\ncontact = 50\n")
    assert load_weights(contact) == Weights(1.0, 0.1, 50.0)
    bad.write_text("[objective]\ntracking = 1.0\nenergy = 0.1\ncontact = true\n")
    with pytest.raises(ControllerFileError, match=r"w\.toml: objective\.contact = True"):
        load_weights(bad)


def test_start_state_needs_every_coordinate(model, tmp_path):
    from dataclasses import replace

    base = load_controller(BASELINE, tuple(model.actuated))
    assert base.start_state(model.coordinates) is None
    full = {"q": dict(zip(model.coordinates, range(9))), "qd": dict(zip(model.coordinates,
                                                                        range(9, 18)))}
    np.testing.assert_array_equal(replace(base, initial_state=full).start_state(
        model.coordinates), np.arange(18.0))
    del full["qd"]["pelvis_ty"]
    with pytest.raises(ControllerFileError, match=r"initial_state\.qd\.pelvis_ty: missing"):
        replace(base, initial_state=full).start_state(model.coordinates)


def test_mesh_check_refines_towards_the_simulation(model, shipped_optimum, shipped_cycle):
    """The shipped optimum's controller held fixed: its periodic cycle collocated on 50
    intervals, then refined on 100 (optimize/mesh_check.py). The refined cycle is the
    closer one to the simulation's (RK4, converged step), and J moves by little."""
    from biogait.optimize.mesh_check import REFINE_OPTIONS, refined_cycle, simulated_difference
    from biogait.optimize.solve import solve

    shipped, loop = shipped_optimum.controller, shipped_optimum.loop
    c, reference, p = shipped_optimum.c, shipped_optimum.reference, model.default_parameters
    coarse, solution = shipped_cycle
    assert np.all(coarse.lbx[coarse.layout.controller] == coarse.ubx[coarse.layout.controller])
    assert solution.success
    check = refined_cycle(coarse, solution)
    assert check["status"] == "Solve_Succeeded" and check["mesh"] == 100
    assert abs(check["objective_change"]) < 0.05

    def distance_from_simulation(problem_times, cycle):
        run = loop.run(cycle[:, 0], reference.period + 0.002, c, reference, p)
        simulated = np.array([np.interp(problem_times, run["t"], row) for row in run["x"]])
        return np.abs(simulated - cycle)[model.actuated_index].max()

    fine = GaitProblem(model, load_fourier_csv(), mesh=100)
    fine.hold_controller(c, reference)
    refined = solve(fine, fine.pack(coarse.repeat_cycle(solution.states, fine.times), c,
                                    reference), print_level=0, options=REFINE_OPTIONS,
                    template=shipped)
    assert max(check["largest_difference_deg"].values()) == pytest.approx(np.rad2deg(np.abs(
        fine.repeat_cycle(refined.states, coarse.times) - solution.states)[
        list(model.actuated_index) + [model.coordinates.index("pelvis_tilt")]]).max(), abs=1e-4)
    assert distance_from_simulation(fine.times, refined.states) < \
        distance_from_simulation(coarse.times, solution.states)
    difference = simulated_difference(coarse, solution, solution.states[:, 0])
    joints = [difference[name] for name in model.actuated]
    assert max(joints) == pytest.approx(
        np.rad2deg(distance_from_simulation(coarse.times, solution.states)), abs=1e-3)
    assert max(difference.values()) < 1.0  # the bound, met by the shipped optimum


def test_warm_start_carries_the_shared_multipliers(model):
    """From a nominal problem to one with push scenarios: the blocks both have keep their
    multipliers (constraints by name, variables by block), the scenarios' start at 0."""
    from types import SimpleNamespace

    from biogait.optimize.solve import warm_start

    data = load_fourier_csv()
    nominal = GaitProblem(model, data, mesh=4, compile_c=False)
    pushed = GaitProblem(model, data, mesh=4, compile_c=False,
                         scenarios=(PushScenario(cycles=1, band=0.02),))
    rng = np.random.default_rng(2)
    old = SimpleNamespace(multipliers=(rng.normal(size=nominal.nlp["g"].shape[0]),
                                       rng.normal(size=nominal.layout.size)))
    lam_g, lam_x = warm_start(pushed, nominal, old)
    for name, rows in nominal.rows.items():
        np.testing.assert_array_equal(lam_g[pushed.rows[name]], old.multipliers[0][rows])
    for name in (("collocation", 1), ("start", 1), ("end", 1)):
        assert not lam_g[pushed.rows[name]].any()
    new, before = pushed.layout, nominal.layout
    for block, old_block in ((new.states(0), before.states(0)),
                             (new.controller, before.controller),
                             (new.coefficients, before.coefficients)):
        np.testing.assert_array_equal(lam_x[block], old.multipliers[1][old_block])
    assert not lam_x[new.states(1)].any()


def test_push_continuation_stops_at_the_first_failed_stage(model):
    from types import SimpleNamespace

    from biogait.controller.parameters import controller_path
    from biogait.optimize.push_continuation import solve_with_pushes

    shipped = load_controller(controller_path("optimized"), tuple(model.actuated))
    nominal = GaitProblem(model, load_fourier_csv(), mesh=4, compile_c=False)
    states = np.tile(shipped.start_state(model.coordinates)[:, None], nominal.layout.n_points)
    start = SimpleNamespace(controller=shipped, states=states, multipliers=(
        np.zeros(nominal.nlp["g"].shape[0]), np.zeros(nominal.layout.size)))
    said = []
    problem, solution, stages = solve_with_pushes(
        nominal, start, forces=(10.0, 30.0), progress=said.append, print_level=0,
        options={"ipopt.max_iter": 1}, template=shipped)
    assert [s["force"] for s in stages] == [10.0]  # 30 N never tried
    assert stages[0]["status"] == solution.status == "Maximum_Iterations_Exceeded"
    assert [s.force for s in problem.scenarios] == [10.0, -10.0]
    assert all(s.band == 0.02 for s in problem.scenarios)
    assert said[-1].startswith("push scenarios +10, -10 N: Maximum_Iterations_Exceeded")
    # a trust region on the nominal problem (--trust-radius) holds in every stage
    unconfined = nominal.alike()
    nominal.confine(shipped.vector(), shipped.reference or load_fourier_csv(CONSISTENT_REFERENCE),
                    0.1)
    forward, _, _ = solve_with_pushes(nominal, start, forces=(10.0,), directions=(1.0,),
                                      progress=said.append, print_level=0,
                                      options={"ipopt.max_iter": 1}, template=shipped)
    assert [s.force for s in forward.scenarios] == [10.0]
    shared = nominal.layout.parameters
    np.testing.assert_array_equal(forward.lbx[shared], nominal.lbx[shared])
    np.testing.assert_array_equal(forward.ubx[shared], nominal.ubx[shared])
    box, bounds = (p.ubx[shared] - p.lbx[shared] for p in (nominal, unconfined))
    assert np.all(box <= bounds) and box.sum() < 0.5 * bounds.sum()  # a box, not the bounds


def test_simulated_objective_is_the_collocations(model, shipped_optimum):
    """robustify's J of a simulated run has the collocation's integrands: along the shipped
    optimum's walk, the tracking and contact terms alone are the means of the point
    function's, and the energy term its unsmoothed |τ q̇| (at most ε per joint above)."""
    from biogait.optimize.point_functions import POWER_SMOOTHING
    from biogait.optimize.robust_tuning import simulated_objective

    data, walk = load_fourier_csv(), shipped_optimum.walk
    point = PointFunctions(model, data, 8, 1.12, compile_c=False).point
    scaled = shipped_optimum.c / controller_scale(len(model.actuated))
    r = shipped_optimum.reference.select(model.actuated).coefficients
    integrands = np.array([[float(v) for v in point(x, t, scaled, r, 0)[1:3]]
                           + [float(point(x, t, scaled, r, 0)[4])]
                           for x, t in zip(walk["x"].T, walk["t"])])
    tracking, energy, contact = (simulated_objective(model, walk, data, weights, 0.0) for
                                 weights in (Weights(1, 0, 0), Weights(0, 1, 0),
                                             Weights(0, 0, 1)))
    assert tracking == pytest.approx(integrands[:, 0].mean(), rel=1e-9)
    assert contact == pytest.approx(integrands[:, 2].mean(), rel=1e-9)
    assert contact > 0.1  # the shipped optimum's left foot is far from the human load
    smoothed = integrands[:, 1].mean()
    assert smoothed < energy < smoothed + len(model.actuated) * POWER_SMOOTHING
