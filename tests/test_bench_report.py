"""`biogait bench --out DIR`: each benchmark in its own process, one markdown and one JSON
report with its peak memory."""

from __future__ import annotations

import json

from biogait.cli import main


def test_report_of_the_model_benchmark(tmp_path, capsys):
    out = tmp_path / "bench"
    assert main(["bench", "--only", "model", "--repeats", "1", "--out", str(out)]) == 0
    report = json.loads((out / "bench.json").read_text())
    model = report["benchmarks"]["model"]
    assert model["peak_memory_mb"] > 10 and model["wall_seconds"] > 0
    assert set(model["figures"]["c_ns"]) == {"mass_matrix", "bias", "forward_dynamics"}
    assert all(v > 0 for v in model["figures"]["c_ns"].values())
    text = (out / "bench.md").read_text()
    assert "## model" in text and "forward_dynamics" in text and "peak memory" in text
