"""How the generator's cost grows with the model: planar serial chains of growing length
(a floating base link and N − 1 pin-jointed links, 1 kg and 0.3 m each) derived, emitted,
compiled and timed against Pinocchio on the same models, in the same run.

Per size: derivation + emission time (a ``biogait regenerate`` subprocess, stopped after
``timeout`` s), emitted instruction counts, C compile time of the model library, and the
per-call time of mass_matrix, bias and forward_dynamics (C loop) beside Pinocchio's crba,
nonLinearEffects and aba (from Python).
"""

from __future__ import annotations

import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from .bench import PEERS, time_c_calls, time_pinocchio
from .clib import CFLAGS, compiler
from .model import load

CHAIN_SIZES = (5, 10, 20, 40)
LINK_LENGTH, LINK_MASS = 0.3, 1.0


def chain_model(links: int) -> str:
    """Model file (TOML) of a planar serial chain of ``links`` bodies on a floating base."""
    joints = [f"q{i}" for i in range(1, links)]
    lines = ["[model]", f'name = "chain{links}"', "gravity = 9.81",
             "coordinates = [" + ", ".join(f'"{j}"' for j in joints)
             + ', "base_rotation", "base_x", "base_y"]', "",
             "[base]", 'body = "link0"', 'rotation = "base_rotation"', 'x = "base_x"',
             'y = "base_y"']
    inertia = LINK_MASS * LINK_LENGTH ** 2 / 12
    for i in range(links):
        lines += ["", "[[bodies]]", f'name = "link{i}"']
        if i:
            lines += [f'parent = "link{i - 1}"', f'joint = "q{i}"',
                      f"joint_in_parent = [0.0, {-LINK_LENGTH!r}]"]
        lines += [f"mass = {LINK_MASS!r}", f"com = [0.0, {-LINK_LENGTH / 2!r}]",
                  f"inertia = {inertia!r}"]
    lines += ["", "[[points]]", 'name = "tip"', f'body = "link{links - 1}"',
              f"position = [0.0, {-LINK_LENGTH!r}]"]
    return "\n".join(lines) + "\n"


def _regenerate(path: Path, out: Path, timeout: float):
    """(derivation + emission seconds, {function: instructions}) or None on timeout."""
    try:
        result = subprocess.run([sys.executable, "-m", "biogait.cli", "regenerate",
                                 "--model", str(path), "--out", str(out)],
                                capture_output=True, text=True, timeout=timeout, check=True)
    except subprocess.TimeoutExpired:
        return None
    seconds = sum(float(v) for v in re.findall(r"(?:derivation|emission) ([0-9.]+) s",
                                               result.stdout))
    counts = {m[0]: int(m[1]) for m in re.findall(r"^\s+(\w+)\s+(\d+) instructions",
                                                  result.stdout, re.M)}
    return seconds, counts


def _compile_seconds(source: Path) -> float:
    with tempfile.TemporaryDirectory() as scratch:
        start = time.perf_counter()
        subprocess.run([compiler(), *CFLAGS, str(source), "-o", f"{scratch}/lib.so", "-lm"],
                       check=True, capture_output=True)
        return time.perf_counter() - start


def run_scaling_benchmark(sizes=CHAIN_SIZES, repeats: int = 5, timeout: float = 120.0) -> list:
    rows = []
    header = (f"{'links':>5}{'dof':>5}{'derive s':>10}{'FD instr':>10}{'compile s':>11}"
              + "".join(f"{name + ' ns':>20}{peer + ' ns':>22}" for name, peer in PEERS.items()))
    print("generator scaling, planar serial chains (C loop vs Pinocchio from Python, "
          f"medians of {repeats}):")
    print(header)
    print("-" * len(header))
    with tempfile.TemporaryDirectory() as scratch:
        for links in sizes:
            path = Path(scratch) / f"chain{links}.toml"
            path.write_text(chain_model(links))
            generated = _regenerate(path, Path(scratch) / "generated", timeout)
            if generated is None:
                print(f"{links:>5}{links + 2:>5}  derivation over {timeout:.0f} s: stopped")
                rows.append({"links": links, "derive_seconds": None})
                break
            seconds, counts = generated
            model = load(f"chain{links}", Path(scratch) / "generated")
            compile_s = _compile_seconds(model.c_source)
            ours = time_c_calls(model, max(2000, 2_000_000 // counts["forward_dynamics"]),
                                repeats)
            peers = time_pinocchio(path, repeats) or {}
            row = {"links": links, "dof": links + 2, "derive_seconds": seconds,
                   "instructions": counts, "compile_seconds": compile_s, "ns": ours,
                   "pinocchio_ns": peers}
            rows.append(row)
            print(f"{links:>5}{links + 2:>5}{seconds:>10.2f}{counts['forward_dynamics']:>10}"
                  f"{compile_s:>11.2f}" + "".join(
                      f"{ours[name]:>20.0f}{peers.get(peer, float('nan')):>22.0f}"
                      for name, peer in PEERS.items()))
    return rows
