"""`biogait bench --out DIR`: each benchmark in its own process, one markdown and one JSON
report with its peak memory, and the README section generated from the report."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from biogait.atomic import MARKER
from biogait.bench.markdown import BEGIN, END
from biogait.cli import main

COMMITTED = Path(__file__).resolve().parents[1] / "benchmarks" / "bench.json"


@pytest.fixture(scope="module")
def model_report(tmp_path_factory):
    """The model benchmark rerun into a copy of the committed report (a result folder:
    its marker file comes along)."""
    out = tmp_path_factory.mktemp("bench")
    for name in ("bench.json", MARKER):
        shutil.copy(COMMITTED.parent / name, out / name)
    assert main(["bench", "--only", "model", "--repeats", "1", "--out", str(out)]) == 0
    return out


def test_a_rerun_keeps_the_reports_other_benchmarks(model_report):
    committed = json.loads(COMMITTED.read_text())["benchmarks"]
    rerun = json.loads((model_report / "bench.json").read_text())["benchmarks"]
    assert set(rerun) == set(committed)
    assert all(rerun[name] == committed[name] for name in committed if name != "model")
    # measured again, with the rerun's settings (the committed report used more repeats)
    assert rerun["model"]["figures"]["repeats"] == 1 != committed["model"]["figures"]["repeats"]


def test_report_of_the_model_benchmark(model_report):
    """The figures are measurements that order as they must within the run (the compiled C
    call beats the same function through CasADi's Python call; the forward dynamics, M and
    the bias and a solve, costs more than M alone), and the markdown prints the JSON's."""
    report = json.loads((model_report / "bench.json").read_text())
    model = report["benchmarks"]["model"]
    figures = model["figures"]
    assert model["peak_memory_mb"] > 10 and model["wall_seconds"] > 0
    assert set(figures["c_ns"]) == {"mass_matrix", "bias", "forward_dynamics"}
    for name, ns in figures["c_ns"].items():
        assert 0 < ns < figures["casadi_python_ns"][name], name
    assert figures["c_ns"]["forward_dynamics"] > figures["c_ns"]["mass_matrix"]
    assert all(v >= 0 for v in figures["c_spread_ns"].values())
    text = (model_report / "bench.md").read_text()
    assert "#### model" in text and "forward_dynamics vs aba" in text and "peak memory" in text
    fd = figures["c_ns"]["forward_dynamics"]
    assert f"| forward_dynamics vs aba | {fd:,.0f} ± " in text


def test_readme_section_is_regenerated_from_the_report(model_report, tmp_path):
    readme = tmp_path / "README.md"
    readme.write_text(f"# title\n\nbefore\n{BEGIN}\nstale figures\n{END}\nafter\n")
    assert (
        main(["bench", "--from-report", str(model_report / "bench.json"), "--readme", str(readme)])
        == 0
    )
    text = readme.read_text()
    figures = json.loads((model_report / "bench.json").read_text())["benchmarks"]["model"]
    c_ns = figures["figures"]["c_ns"]["forward_dynamics"]
    assert "stale figures" not in text and text.startswith("# title\n\nbefore\n")
    assert text.endswith(f"{END}\nafter\n")
    assert f"| {c_ns:,.0f} ±" in text and "| function | C loop |" in text


def test_readme_without_markers_fails_in_one_line_and_is_left_alone(model_report, tmp_path, capsys):
    readme = tmp_path / "README.md"
    readme.write_text("# no markers\n")
    code = main(
        ["bench", "--from-report", str(model_report / "bench.json"), "--readme", str(readme)]
    )
    assert code != 0 and readme.read_text() == "# no markers\n"
    err = capsys.readouterr().err.strip()
    assert str(readme) in err and "bench-report:begin" in err and "\n" not in err


def test_the_collocation_benchmark_reads_the_library_not_the_output():
    """The optimize benchmark runs the default workflow in a child process and takes its
    figures from the result: an iteration limit of 3 ends unfinished after 3 iterations,
    inside a wall time that includes Ipopt's."""
    from biogait.bench.optimize import time_collocation

    figures = time_collocation(3)
    assert figures["status"] == "Maximum_Iterations_Exceeded" and figures["iterations"] == 3
    assert 0 < figures["solve_time"] < figures["wall_time"]
    assert 0 < figures["function_time"] < figures["solve_time"]
    assert figures["objective"] > 0 and figures["peak_memory_mb"] > 50
    assert figures["mesh_check"]["status"] is None  # an unfinished solve checks no mesh


def test_the_collocation_table_gives_the_ratio_to_the_published_peer():
    """The optimize table reports the workflow's wall time as a multiple of the peer's 21 s
    (Falisse et al. 2019), computed from the report, not written by hand, beside the
    formulation it replaced."""
    from biogait.bench.markdown import RENDERERS
    from biogait.bench.optimize import PEER_SOLVE_SECONDS, PREVIOUS_FORMULATION

    report = json.loads(COMMITTED.read_text())["benchmarks"]["optimize"]["figures"]
    report["collocation"]["wall_time"] = 3.5 * PEER_SOLVE_SECONDS
    table = "\n".join(RENDERERS["optimize"](report))
    assert f"÷ the peer's {PEER_SOLVE_SECONDS:g} s" in table
    row = next(line for line in table.splitlines() if line.startswith("| the gait first"))
    assert row.rstrip(" |").endswith("3.5")
    before = next(line for line in table.splitlines() if line.startswith("| the co-optim"))
    assert f"| {PREVIOUS_FORMULATION['iterations']} |" in before


def test_the_iteration_profile_is_read_from_ipopts_own_report():
    """The profile of the gait solve (on a short mesh here) reads Ipopt's sizes, timers and
    MUMPS's factor from what Ipopt prints: the counts are the problem's own, the KKT solves
    are part of Ipopt's time, and the factor holds at least the matrix's nonzeros."""
    from biogait.bench.ipopt_profile import profile_gait_solve
    from biogait.bench.markdown import RENDERERS
    from biogait.optimize.gait.problem import GaitProblem
    from biogait.optimize.gait.transcription import GaitCollocation
    from biogait.optimize.pipeline import OptimizeSettings, load_inputs

    profile = profile_gait_solve(iterations=4, mesh=10)
    inputs = load_inputs(OptimizeSettings(mesh=10))
    collocation = GaitCollocation(GaitProblem(inputs.model, inputs.data), 10)
    assert profile["iterations"] == 4 and profile["mesh"] == 10
    free = collocation.lbx < collocation.ubx  # Ipopt takes the fixed ones out
    assert profile["variables"] == int(free.sum()) < collocation.layout.size
    assert profile["equalities"] + profile["inequalities"] == collocation.nlp["g"].numel()
    assert profile["hessian_nonzeros"] > 0  # exact
    assert 0 < profile["back_solves_seconds"] <= profile["kkt_solves_seconds"]
    assert profile["kkt_solves_seconds"] < profile["overall_seconds"]
    assert 0 < profile["functions_seconds"] and profile["fill"] > 1
    report = json.loads(COMMITTED.read_text())["benchmarks"]["optimize"]["figures"]
    table = "\n".join(RENDERERS["optimize"](dict(report, profile=profile)))
    assert f"MUMPS's factor holds {profile['factor_entries']:,} entries" in table


def test_a_printout_without_the_factor_size_is_refused():
    from biogait.bench.ipopt_profile import read_ipopt_output

    with pytest.raises(ValueError, match="MUMPS factor size"):
        read_ipopt_output(
            "Total number of variables............: 3\n"
            "Total number of equality constraints.................: 1\n"
            "Total number of inequality constraints...............: 0\n"
            "Number of nonzeros in equality constraint Jacobian...: 3\n"
            "Number of nonzeros in inequality constraint Jacobian.: 0\n"
            "Number of nonzeros in Lagrangian Hessian.............: 0\n"
        )
