"""One benchmark report: every benchmark run in a child process of its own (so its peak
memory, max RSS from ``os.wait4``, is its own), its printed table and its figures collected
into ``DIR/bench.json`` and ``DIR/bench.md`` (tables rendered by ``bench_markdown``)."""

from __future__ import annotations

import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from .bench_markdown import render

BENCHMARKS = ("model", "simulation", "scaling", "optimize", "sweep")


def run_child(name: str, extra: list[str]) -> dict:
    with tempfile.TemporaryDirectory() as scratch:
        figures, stdout, stderr = (Path(scratch) / f for f in ("figures.json", "out", "err"))
        start = time.perf_counter()
        with open(stdout, "w") as out, open(stderr, "w") as err:
            child = subprocess.Popen([sys.executable, "-m", "biogait.cli", "bench", "--only",
                                      name, "--json", str(figures), *extra],
                                     stdout=out, stderr=err)
            _, status, usage = os.wait4(child.pid, 0)  # this child's own rusage
        wall = time.perf_counter() - start
        if os.waitstatus_to_exitcode(status) != 0:
            raise RuntimeError(f"benchmark {name} failed:\n{stderr.read_text().strip()}")
        table, result = stdout.read_text(), json.loads(figures.read_text())
    print(table, end="")
    return {"table": table, "figures": result, "wall_seconds": wall,
            "peak_memory_mb": usage.ru_maxrss / 1024}


def write_report(out: Path, names, extra: list[str], keep_others: bool = False) -> dict:
    """Run ``names`` into ``out``'s report. With ``keep_others`` an existing
    ``out/bench.json`` keeps its other benchmarks' entries (a rerun of some of them)."""
    report = {"machine": {"python": platform.python_version(), "system": platform.platform(),
                          "cpus": os.cpu_count()}, "benchmarks": {}}
    existing = Path(out) / "bench.json"
    if keep_others and existing.exists():
        report["benchmarks"] = json.loads(existing.read_text())["benchmarks"]
    for name in names:
        report["benchmarks"][name] = run_child(name, extra)
    write_report_files(Path(out), report)
    return report


def write_report_files(out: Path, report: dict) -> None:
    """``out/bench.json`` and ``out/bench.md`` of a report, each via a temporary name."""
    out.mkdir(parents=True, exist_ok=True)
    lines = ["# biogait benchmark report", "", render(report), "## Printed tables", ""]
    for name, entry in report["benchmarks"].items():
        lines += [f"### {name}", "", "```", entry["table"].rstrip(), "```", ""]
    for file, text in (("bench.json", json.dumps(report, indent=2, default=float) + "\n"),
                       ("bench.md", "\n".join(lines))):
        scratch = out / f".{file}.tmp"
        scratch.write_text(text)
        scratch.replace(out / file)
