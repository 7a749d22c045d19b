"""One benchmark report: every benchmark run in a child process of its own (so its peak
memory, max RSS from ``os.wait4``, is its own), its printed table and its figures collected
into ``DIR/bench.json`` and ``DIR/bench.md`` (tables rendered by ``markdown``)."""

from __future__ import annotations

import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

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
        table, result = stdout.read_text(), json.loads(figures.read_text())
        result.pop("written_by", None)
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
        report["benchmarks"] = json.loads(existing.read_text())["benchmarks"]
    for name in names:
        report["benchmarks"][name] = run_child(name, extra)
    write_report_files(Path(out), report)
    return report


def write_report_files(out: Path, report: dict) -> None:
    """``bench.json`` and ``bench.md`` of a report into the existing folder ``out``."""
    lines = ["# biogait benchmark report", "", render(report), "## Printed tables", ""]
    for name, entry in report["benchmarks"].items():
        lines += [f"### {name}", "", "```", entry["table"].rstrip(), "```", ""]
    for file, text in (
        ("bench.json", json.dumps(report, indent=2, default=float) + "\n"),
        ("bench.md", "\n".join(lines)),
    ):
        (out / file).write_text(text)
