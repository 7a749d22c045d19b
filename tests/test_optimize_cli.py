"""`biogait optimize`: a whole run writes a controller that walks, the workflow is a library
call, a failed solve exits 1 with Ipopt's status in one line and leaves earlier results
untouched, bad options are one line, and a cycle of the baseline's walk nearly satisfies
the gait problem."""

from __future__ import annotations

import numpy as np
import pytest

from biogait.atomic import MARKER, write_manifest
from biogait.cli import main
from biogait.controller.parameters import BASELINE, load_controller
from biogait.controller.reference import CONSISTENT_REFERENCE, SplineGait, load_fourier_csv
from biogait.controller.simulation import reference_state
from biogait.optimize import defaults
from biogait.optimize.gait.guess import data_cycle, walked_cycle
from biogait.optimize.gait.problem import GaitProblem
from biogait.optimize.gait.transcription import GaitCollocation
from biogait.optimize.output import read_optimize_metrics


@pytest.mark.slow  # a gait solve (and a controller search)
def test_a_run_writes_a_controller_that_walks_the_gait(model, tmp_path):
    """The defaults without the mesh check: every file, the provenance, a spline
    reference, and the written controller walking 10 cycles in both modes."""
    out = tmp_path / "gait"
    assert main(["optimize", "--check-mesh", "0", "--print-every", "0", "--out", str(out)]) == 0
    assert sorted(p.name for p in out.iterdir()) == [
        MARKER,
        "controller.toml",
        "gait.png",
        "metrics.json",
        "solution.csv",
    ]
    metrics = read_optimize_metrics(out)
    assert metrics["solve"]["status"] == "Solve_Succeeded"
    assert metrics["solve"]["iterations"] == sum(
        s["iterations"] for s in metrics["solve"]["stages"]
    )
    assert metrics["provenance"]["inputs"]["controller"]["path"] == str(BASELINE)
    assert "mesh_check" not in metrics
    assert all(walk["fall_time"] is None for walk in metrics["walks"].values())
    controller = load_controller(out / "controller.toml", model)
    assert isinstance(controller.reference, SplineGait)
    np.testing.assert_array_equal(controller.vector(), load_controller(BASELINE, model).vector())
    rows = np.genfromtxt(out / "solution.csv", delimiter=",", skip_header=2)
    assert rows.shape == (1 + 3 * defaults.MESH, 1 + 3 * model.n_coordinates)


@pytest.mark.slow  # a gait solve (and a controller search)
def test_a_robust_run_writes_the_searched_controller_and_its_figure(model, tmp_path):
    """--robust on one generation, the mesh check (on 60 intervals) in a thread beside it:
    the search's account in metrics.json, its figure, the check's result, and a controller
    file that loads (the best candidate's gains, BDCs and θ_set, its derived reference) and
    walks the gait."""
    out = tmp_path / "robust"
    assert (
        main(
            [
                "optimize",
                "--robust",
                "--evaluations",
                "14",
                "--workers",
                "1",
                "--check-mesh",
                "60",
                "--print-every",
                "0",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    assert sorted(p.name for p in out.iterdir()) == [
        MARKER,
        "controller.toml",
        "gait.png",
        "metrics.json",
        "search.png",
        "solution.csv",
    ]
    metrics = read_optimize_metrics(out)
    search = metrics["controller_search"]
    assert search["evaluations"] == 14 and len(search["history"]) == 1
    assert metrics["mesh_check"]["mesh"] == 60
    assert metrics["mesh_check"]["status"] == "Solve_Succeeded"
    assert abs(metrics["mesh_check"]["objective_change"]) < 0.05
    apart, rms = (
        metrics["mesh_check"][key] for key in ("joints_apart_deg", "joints_apart_rms_deg")
    )
    assert set(rms) == set(apart) and all(0 <= rms[j] <= apart[j] for j in apart)
    assert search["best"]["cost"] < search["start"]["cost"]  # the search improved on it
    controller = load_controller(out / "controller.toml", model)
    baseline = load_controller(BASELINE, model)
    assert not np.array_equal(controller.vector(), baseline.vector())
    assert np.allclose(controller.bdc.sum(axis=0), 1.0)
    assert all(walk["fall_time"] is None for walk in metrics["walks"].values())
    # its first cycle strays no more than the search saw over eight
    first = max(metrics["derived_reference"]["following_cycle_deg"]["continuous"]["max"])
    assert first <= search["best"]["modes"]["continuous"]["following_deg"] + 1e-9


def test_the_workflow_is_a_library_call():
    """optimize_gait returns the solution and its figures without writing anything; an
    unfinished solve says so (success False) and runs no later step."""
    from biogait.optimize.pipeline import OptimizeSettings, load_inputs, optimize_gait

    settings = OptimizeSettings(max_iter=3, print_every=0)
    lines = []
    result = optimize_gait(settings, load_inputs(settings), progress=lines.append)
    assert not result.solution.success
    assert result.solution.status == "Maximum_Iterations_Exceeded"
    assert result.solution.iterations == 3 and len(result.solution.stages) == 1
    assert result.controller is None and result.mesh_check is None
    assert result.failure == "Ipopt Maximum_Iterations_Exceeded after 3 iterations"
    assert "walks" not in result.metrics and len(lines) == 2  # the start and the stage


def test_failed_solve_exits_1_and_leaves_results_alone(tmp_path, capsys):
    out = tmp_path / "opt"
    out.mkdir()
    (out / "controller.toml").write_text("earlier result\n")
    write_manifest(out, "an earlier result folder", ["controller.toml"])
    assert main(["optimize", "--max-iter", "3", "--print-every", "0", "--out", str(out)]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "Maximum_Iterations_Exceeded" in err[0]
    assert (out / "controller.toml").read_text() == "earlier result\n"
    assert sorted(p.name for p in out.iterdir()) == [MARKER, "controller.toml"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["opt"]


@pytest.mark.parametrize(
    "option, value, shown",
    [
        ("--mesh", "2", "--mesh: 2 is outside [4, 1000]"),
        ("--check-mesh", "50", "--check-mesh = 50: more intervals than --mesh (50)"),
        ("--check-mesh", "-1", "--check-mesh: -1 is outside [0, 4000]"),
        ("--guess-cycle", "-1", "--guess-cycle: -1 is outside [0, 100]"),
        ("--guess", "random", "--guess: invalid choice: 'random'"),
        ("--ground", "step:0.01@1", "a periodic gait needs level ground or a slope"),
        ("--weights", "nowhere.toml", "nowhere.toml: file: no such file"),
    ],
)
def test_bad_optimize_options_are_one_line(tmp_path, capsys, option, value, shown):
    assert main(["optimize", option, value, "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and shown in err[0]
    assert not (tmp_path / "o").exists()


def test_unknown_ipopt_option_is_one_line(tmp_path, capsys):
    assert main(["optimize", "--ipopt", "no_such_option=3", "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no_such_option" in err[0]


def test_cli_defaults_are_the_libraries():
    """The command's defaults are those of optimize/defaults.py, where the library takes
    them from."""
    from biogait.cli import build_parser
    from biogait.optimize.pipeline import OptimizeSettings

    args = build_parser().parse_args(["optimize"])
    settings = OptimizeSettings()
    assert (args.mesh, args.check_mesh, args.guess, args.guess_cycle, args.max_iter) == (
        settings.mesh,
        settings.check_mesh,
        settings.guess,
        settings.guess_cycle,
        settings.max_iter,
    )


def test_a_walked_cycle_nearly_satisfies_the_gait_problem(model):
    """The problem's dynamics are the simulation's: a cycle of the baseline's walk at the
    collocation's points leaves base rows (the inverse dynamics' force on the free base, in
    body weights) and collocation defects far below the motion's own scale."""
    import casadi as ca

    collocation = GaitCollocation(GaitProblem(model, load_fourier_csv()), mesh=50)
    reference = load_fourier_csv(CONSISTENT_REFERENCE)
    controller = load_controller(BASELINE, model)
    states, accelerations = walked_cycle(
        collocation.problem,
        collocation.times,
        controller,
        reference,
        reference_state(model, reference),
    )
    z = collocation.pack(states, accelerations)
    g = np.array(
        ca.Function("g", [collocation.nlp["x"], collocation.nlp["p"]], [collocation.nlp["g"]])(z, 0)
    ).ravel()
    base = g[collocation.rows["base"]]
    assert np.median(np.abs(base)) < 1e-3  # body weights
    defects = np.abs(g[collocation.rows["collocation"]])
    assert np.median(defects) < 0.02 * np.median(np.abs(np.diff(states, axis=1)))


def test_the_data_guess_is_the_data_on_the_consistent_references_base(model):
    """--guess data: the actuated joints are the human data's, the pelvis the consistent
    reference's, tx from 0, and the rates and accelerations are the series' own (the
    collocation equations nearly hold; the base rows need not)."""
    import casadi as ca

    collocation = GaitCollocation(GaitProblem(model, load_fourier_csv()), mesh=50)
    base = load_fourier_csv(CONSISTENT_REFERENCE)
    times = collocation.times
    states, accelerations = data_cycle(collocation.problem, times, base)
    data = collocation.problem.data.select(model.actuated)
    assert np.allclose(states[model.actuated_index], data.sample(times))
    joints = len(model.actuated)  # accelerations at the collocation points, after the start
    assert np.allclose(accelerations[model.actuated_index], data.samples(times[1:])[2 * joints :])
    assert np.allclose(states[model.tilt_index], base.select(["pelvis_tilt"]).sample(times)[0])
    assert states[model.forward_index, 0] == 0.0
    assert np.allclose(
        np.diff(states[model.forward_index]), np.diff(base.select(["pelvis_tx"]).sample(times)[0])
    )
    z = collocation.pack(states, accelerations)
    g = np.array(
        ca.Function("g", [collocation.nlp["x"], collocation.nlp["p"]], [collocation.nlp["g"]])(z, 0)
    ).ravel()
    defects = np.abs(g[collocation.rows["collocation"]])
    assert np.median(defects) < 0.01 * np.median(np.abs(np.diff(states, axis=1)))
