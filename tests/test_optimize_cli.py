"""`biogait optimize`: a failed solve exits non-zero with Ipopt's status in one line and
leaves earlier results untouched; the collocation of a simulated cycle is consistent."""

from __future__ import annotations

import numpy as np
import pytest

from biogait.atomic import MARKER, write_manifest
from biogait.cli import main
from biogait.controller.parameters import BASELINE, load_controller
from biogait.controller.reference import CONSISTENT_REFERENCE, load_fourier_csv
from biogait.controller.simulation import reference_state
from biogait.optimize.guess import simulated_cycle
from biogait.optimize.problem import GaitProblem


@pytest.fixture(scope="module")
def problem(model):
    return GaitProblem(model, load_fourier_csv(), mesh=50)


def test_failed_solve_exits_1_and_leaves_results_alone(tmp_path, capsys):
    out = tmp_path / "opt"
    out.mkdir()
    (out / "controller.toml").write_text("earlier result\n")
    write_manifest(out, "an earlier result folder", ["controller.toml"])
    assert main(["optimize", "--max-iter", "3", "--out", str(out)]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "Maximum_Iterations_Exceeded" in err[0]
    assert (out / "controller.toml").read_text() == "earlier result\n"
    assert sorted(p.name for p in out.iterdir()) == [MARKER, "controller.toml"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["opt"]


def test_the_workflow_is_a_library_call(tmp_path):
    """co_optimize returns the solution and its metrics without writing anything; an
    unfinished solve says so (success False) and runs no later stage; bad settings and gains
    outside the held-torque bound are refused before any solve."""
    from dataclasses import replace

    from biogait.controller.parameters import write_controller
    from biogait.optimize.pipeline import (OptimizeSettings, SettingsError, co_optimize,
                                           load_inputs)

    settings = OptimizeSettings(max_iter=3, print_every=1000)
    lines = []
    result = co_optimize(settings, load_inputs(settings), progress=lines.append)
    assert not result.solution.success
    assert result.solution.status == "Maximum_Iterations_Exceeded"
    assert result.metrics["nominal_solve"]["iterations"] == 3
    assert result.metrics["total_iterations"] == 3 and result.metrics["stabilize_steps"] == []
    assert result.comments == [] and result.start_cycle == 4
    # J without the regularization, which is ρ‖(c − c₀)/s‖² from the start controller
    from biogait.optimize.point_functions import controller_scale
    from biogait.optimize.terms import REGULARIZATION

    problem, solution = result.problem, result.solution
    assert solution.objective == pytest.approx(solution.tracking + 0.1 * solution.energy)
    scaled = solution.controller.vector() / controller_scale(problem.n_joints)
    np.testing.assert_allclose(problem.prior, load_controller(BASELINE, tuple(
        problem.model.actuated)).vector())
    assert solution.regularization == pytest.approx(REGULARIZATION * np.sum(
        (scaled - problem.prior / controller_scale(problem.n_joints)) ** 2), rel=1e-6)
    assert solution.regularization > 0
    assert len(lines) == 1 and lines[0].startswith("NLP: ")
    with pytest.raises(ValueError, match="guess 'random'"):
        OptimizeSettings(guess="random")
    baseline = load_inputs(OptimizeSettings(hold_gains=True)).start  # its gains: in bounds
    soft = tmp_path / "soft.toml"
    write_controller(soft, replace(baseline, kd=baseline.kd * 1e-3), ["test"])
    with pytest.raises(SettingsError, match=f"{soft}: gains outside the held-torque bound"):
        load_inputs(OptimizeSettings(params=soft, hold_gains=True))


def test_a_refit_from_its_own_optimum_converges_and_writes_its_results(model, tmp_path):
    """`optimize --hold-gains` from the shipped refit controller, its gains given by
    --gains (--params has the baseline's): Solve_Succeeded at the file's J with the gains
    held; the four result files; the controller file loads, and starts on the simulation's
    orbit, which follows the collocated cycle within 1 deg."""
    import json
    from dataclasses import replace

    from biogait.controller.parameters import controller_path, write_controller

    joints = tuple(model.actuated)
    shipped_refit = load_controller(controller_path("refit"), joints)
    baseline = load_controller(BASELINE, joints)
    other_gains = tmp_path / "refit-gait-baseline-gains.toml"
    write_controller(other_gains, replace(shipped_refit, kp=baseline.kp, kd=baseline.kd,
                                          kp_tilt=baseline.kp_tilt,
                                          kd_tilt=baseline.kd_tilt), ["test"])
    out = tmp_path / "refit"
    assert main(["optimize", "--hold-gains", "--params", str(other_gains), "--gains", "refit",
                 "--no-stabilize", "--print-every", "100", "--out", str(out)]) == 0
    assert sorted(p.name for p in out.iterdir()) == [MARKER, "bdc_phases.png",
                                                    "controller.toml", "metrics.json",
                                                    "solution.csv"]
    metrics = json.loads((out / "metrics.json").read_text())
    inputs = metrics["provenance"]["inputs"]
    assert inputs["controller"]["path"] == str(other_gains)
    assert inputs["gains"]["path"] == str(controller_path("refit"))
    assert metrics["provenance"]["integration_step"] == pytest.approx(1.12 / 50)
    assert metrics["status"] == "Solve_Succeeded" and metrics["hold_gains"]
    assert metrics["objective"] == pytest.approx(23.339, rel=2e-3)  # the file's header
    header = (out / "controller.toml").read_text()
    assert (f"started from {other_gains} with the gains of refit (default guess, cycle 0 of "
            "its walk)") in header
    assert "site-packages" not in header
    written = load_controller(out / "controller.toml", joints).vector()
    shipped = shipped_refit.vector()
    np.testing.assert_allclose(written[:14], shipped[:14], rtol=1e-12)
    assert metrics["initial_state"] == "orbit"
    assert max(metrics["simulation_vs_collocation_deg"].values()) <= 1.0


def test_a_trust_region_refit_stays_in_its_box(model, problem, tmp_path):
    """`optimize --hold-gains --trust-radius 0.1`: the shipped refit's gait refit to the
    shipped robust gains, whose own optimum lies farther off (J 21.59 with its reference
    over 0.01 rad away, README). The BDCs, tilt set point and reference coefficients end
    within the box of GaitProblem.confine at radius 0.1, on its edge somewhere, and the
    files say so."""
    import json

    from biogait.controller.parameters import controller_path
    from biogait.optimize.terms import CONFINE_BDC, CONFINE_COEFFICIENT, CONFINE_TILT

    joints, radius = tuple(model.actuated), 0.1
    start = load_controller(controller_path("refit"), joints)
    out = tmp_path / "near"
    assert main(["optimize", "--hold-gains", "--params", "refit", "--gains", "robust",
                 "--trust-radius", str(radius), "--no-stabilize", "--print-every", "100",
                 "--out", str(out)]) == 0
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["status"] == "Solve_Succeeded" and metrics["trust_radius"] == radius
    assert "within trust radius 0.1 of it" in (out / "controller.toml").read_text()
    written = load_controller(out / "controller.toml", joints)
    tilt_moved = abs(written.tilt_target - start.tilt_target) / (radius * CONFINE_TILT)
    bdc_moved = np.abs(written.bdc - start.bdc).max() / (radius * CONFINE_BDC)
    coefficients_moved = np.abs(problem.coefficients_of(written.reference)
                                - problem.coefficients_of(start.reference)).max() \
        / (radius * CONFINE_COEFFICIENT)
    moved = np.array([tilt_moved, bdc_moved, coefficients_moved])
    assert np.all(moved <= 1 + 1e-5)  # in the box, but for Ipopt's bound relaxation (1e-8)
    assert moved.max() >= 1 - 1e-3  # and held back by it


@pytest.mark.parametrize("option, value, shown", [
    ("--mesh", "2", "--mesh: 2 is outside [4, 1000]"),
    ("--trust-radius", "0", "--trust-radius: 0 is outside (0, 1000]"),
    ("--guess-cycle", "-1", "--guess-cycle: -1 is outside [0, 100]"),
    ("--push-amplitudes", "10,-5", "--push-amplitudes: '10,-5': -5 is outside (0, 5000]"),
    ("--push-amplitudes", "10,lots", "--push-amplitudes: '10,lots': 'lots' is not a number")])
def test_bad_optimize_numbers_are_one_line(tmp_path, capsys, option, value, shown):
    assert main(["optimize", option, value, "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and shown in err[0]
    assert not (tmp_path / "o").exists()


def test_bad_demo_rounds_is_one_line(tmp_path, capsys):
    assert main(["demo", "--rounds", "-1", "--out", str(tmp_path / "d")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--rounds: -1 is outside [0, 100]" in err[0]
    assert not (tmp_path / "d").exists()


@pytest.mark.parametrize("option, value, shown", [
    ("--guesses", "default,often", "--guesses = 'default,often'"),
    ("--refit-gains", "nowhere.toml", "nowhere.toml"),
    ("--refit-mesh", "3", "--refit-mesh: 3 is outside [4, 1000]"),
    ("--refit-radius", "-1", "--refit-radius: -1 is outside [0, 1000]")])
def test_bad_demo_choices_are_one_line_before_any_solve(tmp_path, capsys, option, value,
                                                        shown):
    assert main(["demo", option, value, "--out", str(tmp_path / "d")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and shown in err[0]
    assert not (tmp_path / "d").exists()


def test_bad_stable_modes_is_one_line(tmp_path, capsys):
    assert main(["optimize", "--stable-modes", "continuous,often", "--out",
                 str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--stable-modes = 'continuous,often'" in err[0]


def test_a_simulated_cycle_nearly_satisfies_the_collocation(model, problem):
    """The NLP's dynamics are the simulation's: a continuous-mode cycle sampled at the
    points leaves collocation defects far below its state changes per interval."""
    base = load_controller(BASELINE, tuple(model.actuated)).vector()
    reference = load_fourier_csv(CONSISTENT_REFERENCE)
    states = simulated_cycle(problem, base, reference, reference_state(model, reference))
    z = problem.pack(states, base, reference)
    import casadi as ca
    g = np.array(ca.Function("g", [problem.nlp["x"]], [problem.nlp["g"]])(z)).ravel()
    defects = g[:problem.n_dynamics].reshape(-1, problem.layout.n_state)
    change = np.abs(np.diff(states, axis=1)).T
    position = slice(0, model.n_coordinates)  # q̇ h against the change of q
    assert np.median(np.abs(defects[:, position])) < 0.02 * np.median(change[:, position])
    # the guess respects the controller bounds of the NLP
    controller = z[problem.layout.controller]
    lo, hi = problem.lbx[problem.layout.controller], problem.ubx[problem.layout.controller]
    assert np.all(controller >= lo - 1e-12) and np.all(controller <= hi + 1e-12)


def test_cli_defaults_are_the_libraries():
    """The optimize command's defaults, as the command line spells them, parse back to the
    library's (optimize/defaults.py); its Ipopt options parse to CasADi's names."""
    from biogait.cli import common
    from biogait.cli import optimize as optimize_command
    from biogait.optimize import defaults

    assert common.PUSH_FORCES(optimize_command.ROBUST_RAMP) == defaults.ROBUST_RAMP
    assert tuple(optimize_command.STABLE_MODES.split(",")) == defaults.STABLE_MODES
    parsed = optimize_command.ipopt_options(["mu_init=1e-4", "max_iter=5", "mu_strategy=monotone"])
    assert parsed == {"ipopt.mu_init": 1e-4, "ipopt.max_iter": 5, "ipopt.mu_strategy": "monotone"}
    with pytest.raises(common.UsageError, match="--ipopt 'mu_init': expected NAME=VALUE"):
        optimize_command.ipopt_options(["mu_init"])


def test_unknown_ipopt_option_is_one_line(tmp_path, capsys):
    assert main(["optimize", "--ipopt", "nosuchoption=1", "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["biogait: error: --ipopt nosuchoption=1: No such IPOPT option: nosuchoption"]
    assert not (tmp_path / "o").exists()


# An HSL solver from a library that cannot exist: the error Ipopt gives when it loads the
# solver, the same on a machine with HSL installed (its default library is not looked up).
MISSING_HSL = ("hsllib=/nonexistent/libhsl.so", "linear_solver=ma27")


@pytest.mark.parametrize("options, message", [
    (("mu_strategy=often",), '"often" is not a valid setting of mu_strategy '
                             '(valid: monotone, adaptive)'),
    (("tol=-1",), '"-1" is not a valid setting of tol (valid: 0 < tol <= +inf)'),
    (MISSING_HSL, "/nonexistent/libhsl.so: cannot open shared object file: "
                  "No such file or directory"),
])
def test_bad_ipopt_value_is_one_line_with_ipopts_reason(tmp_path, capfd, options, message):
    arguments = [word for option in options for word in ("--ipopt", option)]
    assert main(["optimize", *arguments, "--out", str(tmp_path / "o")]) == 2
    printed = capfd.readouterr()
    assert printed.err.strip().splitlines() == [
        f"biogait: error: --ipopt {' '.join(options)}: {message}"]
    assert "Check the option documentation" not in printed.out
    assert not (tmp_path / "o").exists()


def test_demo_line_gives_each_modes_multiplier():
    from biogait.cli.demo import _largest_multiplier

    assert _largest_multiplier({"stabilized_multipliers": {"continuous": 0.5431,
                                                           "held": float("inf")}}) == \
        "continuous 0.543, held (no orbit)"
    assert _largest_multiplier({"simulated_orbit": {"largest_floquet_multiplier": 3.41}}) \
        == "3.41"
    assert _largest_multiplier({}) == "(no orbit)"


def test_demo_line_says_how_far_the_orbit_is_from_the_collocated_cycle():
    from biogait.cli.demo import _orbit_agreement

    assert _orbit_agreement({"simulation_vs_collocation_deg": {"ankle_angle_l": 14.66,
                                                               "knee_angle_l": 0.2}}) == \
        "simulated cycle within 14.66 deg of the collocated one"
    assert _orbit_agreement({"simulation_vs_collocation_deg": {"fell_at": 0.061}}) == \
        "the simulation from its orbit falls at 0.06 s"
    assert _orbit_agreement({}) == "no periodic orbit of the simulation found"
