"""Typed result files (biogait/result_files.py): every JSON file a command writes names its
kind and schema version, and each kind's reader refuses another kind, another version or
something that is not a result file with one line naming the file and the field."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from biogait.atomic import written_by_biogait
from biogait.cli import main
from biogait.controller.results import read_simulation_metrics
from biogait.result_files import KINDS, ResultFileError, read_typed, write_typed


def test_a_typed_file_is_read_back_and_replaced_only_by_biogait(tmp_path):
    path = tmp_path / "figures.json"
    write_typed(path, "steps", {"cycles": 6.0})
    data = json.loads(path.read_text())
    assert list(data)[:3] == ["kind", "schema_version", "signature"]
    assert read_typed(path, "steps")["cycles"] == 6.0
    assert written_by_biogait(path)  # so that a later run may replace it


@pytest.mark.parametrize(
    "text, field",
    [
        ('{"kind": "robustness", "schema_version": 1}', "kind = 'robustness'"),
        ('{"kind": "steps", "schema_version": 99}', "schema_version = 99"),
        ('{"cycles": 6}', "kind = None"),
        ("[1, 2]", "not a JSON object"),
        ("{not json", "not a readable JSON file"),
    ],
)
def test_another_kind_or_version_is_refused_with_one_line(tmp_path, text, field):
    path = tmp_path / "figures.json"
    path.write_text(text)
    with pytest.raises(ResultFileError, match="^" + str(path)) as refused:
        read_typed(path, "steps")
    assert field in str(refused.value) and "\n" not in str(refused.value)


def test_every_kind_names_its_writer_and_reader():
    assert set(KINDS) == {
        "simulation",
        "optimization",
        "robustness",
        "steps",
        "stability",
        "benchmark",
        "bench_report",
    }
    for version, where in KINDS.values():
        assert version >= 1 and where.count(":") == 1


def test_a_simulation_folder_is_a_simulation_file_and_animate_refuses_another_kind(
    tmp_path, capsys
):
    run = tmp_path / "run"
    assert main(["simulate", "--cycles", "0.2", "--out", str(run)]) == 0
    assert read_simulation_metrics(run)["kind"] == "simulation"
    metrics = run / "metrics.json"
    data = json.loads(metrics.read_text())
    metrics.write_text(json.dumps({**data, "kind": "robustness"}))
    capsys.readouterr()
    assert main(["animate", str(run), "--out", str(tmp_path / "a.gif")]) == 2
    err = capsys.readouterr().err.strip()
    assert "kind = 'robustness': expected 'simulation'" in err and "\n" not in err


def test_the_steps_writer_and_reader_agree(tmp_path):
    from pathlib import Path

    from biogait.controller.step_survival import read_steps, write_steps

    modes = {"held": {"mode": "held", "largest_step_up_m": 0.0025, "wall_time": 12.0}}
    write_steps(tmp_path, Path("controller.toml"), 6.0, modes, {"biogait_version": "0"})
    figures = read_steps(tmp_path)
    assert figures["kind"] == "steps" and figures["modes"] == modes
    assert figures["controller_file"] == "controller.toml" and figures["cycles"] == 6.0
    with pytest.raises(ResultFileError, match="expected 'simulation'"):
        read_typed(tmp_path / "steps.json", "simulation")


def test_the_benchmark_files_round_trip(tmp_path):
    """`bench --json`'s figures and the committed report read back through their readers;
    one read as the other is refused."""
    from biogait.bench.report import read_benchmark, read_report, write_benchmark

    path = tmp_path / "figures.json"
    write_benchmark(path, {"c_ns": {"mass_matrix": 93.4}})
    assert read_benchmark(path) == {"c_ns": {"mass_matrix": 93.4}}
    committed = Path(__file__).resolve().parents[1] / "benchmarks" / "bench.json"
    report = read_report(committed)
    assert set(report) == {"machine", "benchmarks"} and "model" in report["benchmarks"]
    with pytest.raises(ResultFileError, match="expected 'bench_report'"):
        read_report(path)
