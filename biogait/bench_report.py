"""One benchmark report: every benchmark run in a child process of its own (so its peak
memory, max RSS from ``os.wait4``, is its own), its printed table and its figures collected
into ``DIR/bench.json`` and ``DIR/bench.md``."""

from __future__ import annotations

import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

BENCHMARKS = ("model", "simulation", "scaling", "optimize")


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


def write_report(out: Path, names, extra: list[str]) -> dict:
    report = {"machine": {"python": platform.python_version(), "system": platform.platform(),
                          "cpus": os.cpu_count()}, "benchmarks": {}}
    for name in names:
        report["benchmarks"][name] = run_child(name, extra)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    lines = ["# biogait benchmark report", "",
             f"`biogait bench --out {out}` on {report['machine']['system']}, "
             f"{report['machine']['cpus']} CPUs, Python {report['machine']['python']}. "
             "Each benchmark ran in its own process; every figure is a median of repeats "
             "with its spread where the table says so.", ""]
    for name, entry in report["benchmarks"].items():
        lines += [f"## {name}", "", f"wall time {entry['wall_seconds']:.1f} s, peak memory "
                  f"{entry['peak_memory_mb']:.0f} MB", "", "```",
                  entry["table"].rstrip(), "```", ""]
    for file, text in (("bench.json", json.dumps(report, indent=2, default=float) + "\n"),
                       ("bench.md", "\n".join(lines))):
        scratch = out / f".{file}.tmp"
        scratch.write_text(text)
        scratch.replace(out / file)
    return report
