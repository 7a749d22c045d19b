"""One benchmark report: every benchmark run in a child process of its own (so its peak
memory, max RSS from ``os.wait4``, is its own), its printed table and its figures collected
into ``DIR/bench.json`` and ``DIR/bench.md`` (tables rendered by ``markdown``)."""

from __future__ import annotations

import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from ..result_files import read_typed, write_typed
from .markdown import render

BENCHMARKS = ("model", "simulation", "scaling", "optimize", "sweep")


def run_child(name: str, extra: list[str]) -> dict:
    with tempfile.TemporaryDirectory() as scratch:
        figures, stdout, stderr = (Path(scratch) / f for f in ("figures.json", "out", "err"))
        start = time.perf_counter()
        with open(stdout, "w") as out, open(stderr, "w") as err:
            child = subprocess.Popen(
                [
                    sys.executable,
                    "-m",
                    "biogait.cli",
                    "bench",
                    "--only",
                    name,
                    "--json",
                    str(figures),
                    *extra,
                ],
                stdout=out,
                stderr=err,
            )
            _, status, usage = os.wait4(child.pid, 0)  # this child's own rusage
        wall = time.perf_counter() - start
        if os.waitstatus_to_exitcode(status) != 0:
            raise RuntimeError(f"benchmark {name} failed:\n{stderr.read_text().strip()}")
        table, result = stdout.read_text(), read_benchmark(figures)
    print(table, end="")
    return {
        "table": table,
        "figures": result,
        "wall_seconds": wall,
        "peak_memory_mb": usage.ru_maxrss / 1024,
    }


def write_report(out: Path, names, extra: list[str], previous: Path | None = None) -> dict:
    """Run ``names`` into a report written into the existing folder ``out`` (a
    :class:`~biogait.atomic.ResultFolder`'s scratch). With ``previous``, a report folder,
    its bench.json's other benchmarks' entries are kept (a rerun of some of them)."""
    report = {
        "machine": {
            "python": platform.python_version(),
            "system": platform.platform(),
            "cpus": os.cpu_count(),
        },
        "benchmarks": {},
    }
    existing = None if previous is None else Path(previous) / "bench.json"
    if existing is not None and existing.is_file():
        report["benchmarks"] = read_report(existing)["benchmarks"]
    for name in names:
        report["benchmarks"][name] = run_child(name, extra)
    write_report_files(Path(out), report)
    return report


def write_report_files(out: Path, report: dict) -> None:
    """``bench.json`` and ``bench.md`` of a report into the existing folder ``out``."""
    lines = ["# biogait benchmark report", "", render(report), "## Printed tables", ""]
    for name, entry in report["benchmarks"].items():
        lines += [f"### {name}", "", "```", entry["table"].rstrip(), "```", ""]
    write_typed(out / "bench.json", "bench_report", report)
    (out / "bench.md").write_text("\n".join(lines))


def read_report(path: Path) -> dict:
    """A bench.json's report (:func:`write_report_files`): its machine and benchmarks."""
    data = read_typed(path, "bench_report")
    return {key: data[key] for key in ("machine", "benchmarks")}


def write_benchmark(path: Path, figures: dict) -> None:
    """One benchmark run's figures (``biogait bench --json``)."""
    write_typed(path, "benchmark", figures)


def read_benchmark(path: Path) -> dict:
    """The figures :func:`write_benchmark` wrote, without the file's type fields."""
    data = read_typed(path, "benchmark")
    return {k: v for k, v in data.items() if k not in ("kind", "schema_version", "signature")}
