"""How the generator's cost grows with the model: planar serial chains of growing length
(a floating base link and N − 1 pin-jointed links, 1 kg and 0.3 m each) and a planar
humanoid tree with arms, each generated with both forward-dynamics methods, compiled and
timed against Pinocchio on the same models, in the same run.

Per model and method (``model.forward_dynamics``): derivation + emission time (a
``biogait regenerate`` subprocess, stopped after ``timeout`` s), emitted instruction
counts, C compile time of the model library, and the per-call time of mass_matrix, bias
and forward_dynamics (C loop) beside Pinocchio's crba, nonLinearEffects and aba (from
Python).
"""

from __future__ import annotations

import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from ..clib import CFLAGS, compiler
from ..model import load
from .model_calls import PEERS, interleaved_calls, split_timings

CHAIN_SIZES = (5, 10, 20, 40)
METHODS = ("articulated-body", "mass-matrix-ldl")  # both measured on every model
LINK_LENGTH, LINK_MASS = 0.3, 1.0


def tree_model(name: str, parents: dict[str, str | None], method: str) -> str:
    """Model file (TOML) of a planar tree on a floating base: ``parents`` maps each body
    (in order, the base first with parent None) to its parent. Every body is a 1 kg,
    0.3 m rod hanging from its joint, with a point at its far end."""
    bodies = list(parents)
    joints = [f"q_{b}" for b in bodies[1:]]
    lines = [
        "[model]",
        f'name = "{name}"',
        "gravity = 9.81",
        f'forward_dynamics = "{method}"',
        "coordinates = ["
        + ", ".join(f'"{j}"' for j in joints)
        + ', "base_rotation", "base_x", "base_y"]',
        "",
        "[base]",
        f'body = "{bodies[0]}"',
        'rotation = "base_rotation"',
        'x = "base_x"',
        'y = "base_y"',
    ]
    inertia = LINK_MASS * LINK_LENGTH**2 / 12
    for body, parent in parents.items():
        lines += ["", "[[bodies]]", f'name = "{body}"']
        if parent is not None:
            lines += [
                f'parent = "{parent}"',
                f'joint = "q_{body}"',
                f"joint_in_parent = [0.0, {-LINK_LENGTH!r}]",
            ]
        lines += [
            f"mass = {LINK_MASS!r}",
            f"com = [0.0, {-LINK_LENGTH / 2!r}]",
            f"inertia = {inertia!r}",
        ]
    leaves = [b for b in bodies if b not in parents.values()]
    for body in leaves:
        lines += [
            "",
            "[[points]]",
            f'name = "tip_{body}"',
            f'body = "{body}"',
            f"position = [0.0, {-LINK_LENGTH!r}]",
        ]
    return "\n".join(lines) + "\n"


def chain_model(links: int, method: str = "auto") -> str:
    """Model file of a planar serial chain of ``links`` bodies on a floating base."""
    parents = {f"link{i}": (f"link{i - 1}" if i else None) for i in range(links)}
    return tree_model(f"chain{links}", parents, method)


def humanoid_model(method: str = "auto") -> str:
    """Model file of a planar humanoid tree with arms: a trunk base carrying a head, two
    arms (upper arm, forearm, hand) and two legs (thigh, shank, foot); 14 bodies."""
    parents = {"trunk": None, "head": "trunk"}
    for side in ("r", "l"):
        parents |= {
            f"upper_arm_{side}": "trunk",
            f"forearm_{side}": f"upper_arm_{side}",
            f"hand_{side}": f"forearm_{side}",
            f"thigh_{side}": "trunk",
            f"shank_{side}": f"thigh_{side}",
            f"foot_{side}": f"shank_{side}",
        }
    return tree_model("humanoid", parents, method)


def scaling_models(sizes=CHAIN_SIZES) -> list[tuple[str, int, object]]:
    """(label, body count, model-file factory of the method) for every benchmarked model."""
    models = [("humanoid", 14, humanoid_model)]
    models += [(f"chain {n}", n, lambda method, n=n: chain_model(n, method)) for n in sizes]
    return models


def _regenerate(path: Path, out: Path, timeout: float):
    """(derivation + emission seconds, {function: instructions}) or None on timeout."""
    try:
        result = subprocess.run(
            [
                sys.executable,
                "-m",
                "biogait.cli",
                "regenerate",
                "--model",
                str(path),
                "--out",
                str(out),
            ],
            capture_output=True,
            text=True,
            timeout=timeout,
            check=True,
        )
    except subprocess.TimeoutExpired:
        return None
    seconds = sum(
        float(v) for v in re.findall(r"(?:derivation|emission) ([0-9.]+) s", result.stdout)
    )
    counts = {
        m[0]: int(m[1]) for m in re.findall(r"^\s+(\w+)\s+(\d+) instructions", result.stdout, re.M)
    }
    return seconds, counts


def _compile_seconds(source: Path) -> float:
    with tempfile.TemporaryDirectory() as scratch:
        start = time.perf_counter()
        subprocess.run(
            [compiler(), *CFLAGS, str(source), "-o", f"{scratch}/lib.so", "-lm"],
            check=True,
            capture_output=True,
        )
        return time.perf_counter() - start


def run_scaling_benchmark(sizes=CHAIN_SIZES, repeats: int = 5, timeout: float = 120.0) -> dict:
    """Derive, compile and time every model of ``scaling_models`` with each method; print
    the table and return its rows under ``"models"``. A model whose derivation exceeds
    ``timeout`` is recorded as stopped, and larger models of that method are skipped."""
    rows = []
    header = (
        f"{'model':<10}{'dof':>5}  {'forward dynamics':<18}{'derive s':>9}"
        f"{'FD instr':>10}{'compile s':>10}"
        + "".join(f"{name + ' ns':>20}{peer + ' ns':>22}" for name, peer in PEERS.items())
    )
    print(
        "generator scaling, planar chains and a humanoid tree (C loop vs Pinocchio from "
        f"Python, medians of {repeats}):"
    )
    print(header)
    print("-" * len(header))
    stopped = set()
    with tempfile.TemporaryDirectory() as scratch:
        for label, bodies, factory in scaling_models(sizes):
            for method in METHODS:
                if method in stopped:
                    continue
                row = _measure(factory(method), Path(scratch) / method, timeout, repeats)
                row |= {"model": label, "bodies": bodies, "dof": bodies + 2, "method": method}
                rows.append(row)
                if row["derive_seconds"] is None:
                    print(
                        f"{label:<10}{bodies + 2:>5}  {method:<18}derivation over "
                        f"{timeout:.0f} s: stopped"
                    )
                    stopped.add(method)
                    continue
                ours, peers = row["ns"], row["pinocchio_ns"]
                print(
                    f"{label:<10}{bodies + 2:>5}  {method:<18}{row['derive_seconds']:>9.2f}"
                    f"{row['instructions']['forward_dynamics']:>10}"
                    f"{row['compile_seconds']:>10.2f}"
                    + "".join(
                        f"{ours[name]:>20.0f}{peers.get(peer, float('nan')):>22.0f}"
                        for name, peer in PEERS.items()
                    )
                )
    return {"models": rows}


def _measure(model_text: str, scratch: Path, timeout: float, repeats: int) -> dict:
    """Regenerate, compile and time one model file's text."""
    scratch.mkdir(parents=True, exist_ok=True)
    name = re.search(r'^name = "(\w+)"', model_text, re.M)[1]
    path = scratch / f"{name}.toml"
    path.write_text(model_text)
    generated = _regenerate(path, scratch / "generated", timeout)
    if generated is None:
        return {"derive_seconds": None}
    seconds, counts = generated
    model = load(name, scratch / "generated")
    compile_s = _compile_seconds(model.c_source)
    c_calls, _, pinocchio = interleaved_calls(
        model, repeats, path, max(2000, 2_000_000 // counts["forward_dynamics"]), with_casadi=False
    )
    ours, spread = split_timings(c_calls)
    peers, peer_spread = split_timings(pinocchio) if pinocchio else ({}, {})
    return {
        "derive_seconds": seconds,
        "instructions": counts,
        "compile_seconds": compile_s,
        "ns": ours,
        "spread_ns": spread,
        "pinocchio_ns": peers,
        "pinocchio_spread_ns": peer_spread,
    }
