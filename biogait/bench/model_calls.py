"""Benchmark of the generated model against Pinocchio, every figure measured in one run.

Rows: derivation + emission time of the generator; per-call time of mass_matrix, bias and
forward_dynamics compiled to C and called in a C loop; the same through CasADi from Python;
and Pinocchio's crba, nonLinearEffects and aba on the same model (from Python, so its time
includes the binding's call overhead). Ratios are against Pinocchio in the same run.
"""

from __future__ import annotations

import json
import subprocess
import tempfile
import time
import timeit
from pathlib import Path

import numpy as np

from ..clib import CFLAGS, compile_cached
from ..model import GeneratedModel, load, model_file

BENCH_SOURCE = Path(__file__).resolve().parent / "bench_calls.c"
PEERS = {"mass_matrix": "crba", "bias": "nonLinearEffects", "forward_dynamics": "aba"}


def time_generation(repeats: int) -> tuple[float, float]:
    """Median wall time (s) of a full regeneration into a scratch folder, and its spread."""
    from ..codegen.emit import regenerate

    times = []
    for _ in range(repeats):
        with tempfile.TemporaryDirectory() as scratch:
            start = time.perf_counter()
            regenerate(model_file(), Path(scratch))
            times.append(time.perf_counter() - start)
    return float(np.median(times)), float(np.max(times) - np.min(times))


def c_loop(model: GeneratedModel):
    """``run(calls)``: ns per call of each benchmarked function, called ``calls`` times in a
    C loop (one batch; the executable compiled once, cached)."""
    flags = tuple(f for f in CFLAGS if f not in ("-shared", "-fPIC")) + (
        f'-DMODEL_HEADER="{model.name}.h"',
        f"-DMODEL_RAW={model.name}_casadi_",
    )
    executable = compile_cached(
        [BENCH_SOURCE, model.c_source],
        f"{model.name}_bench",
        flags,
        include_dirs=(model.folder,),
        libraries=("-lm",),
    )

    def run(calls: int) -> dict:
        out = subprocess.run(
            [str(executable), str(calls), "1"], capture_output=True, text=True, check=True
        ).stdout
        return {r[0]: float(r[1]) for r in (line.split() for line in out.splitlines())}

    return run


def casadi_calls(model: GeneratedModel) -> dict:
    """The benchmarked functions through CasADi's Python interface (numpy in, DM out)."""
    rng = np.random.default_rng(0)
    n, k = model.n_coordinates, len(model.point_names)
    q, qd, p = rng.uniform(-1, 1, n), rng.uniform(-1, 1, n), model.default_parameters
    tau, f = rng.uniform(-1, 1, len(model.actuated)), np.zeros(3 * k)
    return {
        "mass_matrix": lambda: model["mass_matrix"](q, p),
        "bias": lambda: model["bias"](q, qd, p),
        "forward_dynamics": lambda: model["forward_dynamics"](q, qd, tau, f, p),
    }


def pinocchio_calls(path: Path) -> dict | None:
    """Pinocchio's crba, nonLinearEffects and aba on the model file at ``path`` (None if
    Pinocchio is absent)."""
    try:
        import pinocchio as pin
    except ImportError:
        return None
    from ..codegen.model_file import load_model
    from ..interop.pinocchio_model import build_pinocchio

    pm = build_pinocchio(load_model(path))
    data = pm.createData()
    rng = np.random.default_rng(0)
    q, v, tau = (rng.uniform(-1, 1, pm.nv) for _ in range(3))
    return {
        "crba": lambda: pin.crba(pm, data, q),
        "nonLinearEffects": lambda: pin.nonLinearEffects(pm, data, q, v),
        "aba": lambda: pin.aba(pm, data, q, v, tau),
    }


def interleaved_calls(
    model: GeneratedModel,
    repeats: int,
    path: Path | None = None,
    c_calls: int = 200_000,
    with_casadi: bool = True,
) -> tuple[dict, dict, dict | None]:
    """Per-call ns of the C loop (``c_calls`` per batch), CasADi from Python (if
    ``with_casadi``) and Pinocchio on the model file at ``path`` (default: the model's own),
    each a (median, spread) per function over ``repeats`` rounds that time one batch of
    every call in turn: a drift in the machine's speed reaches them alike, and their ratios
    hold. Pinocchio's is None when it is absent."""
    c_run = c_loop(model)
    python_calls = {
        "casadi": (casadi_calls(model) if with_casadi else {}, 2000),
        "pinocchio": (pinocchio_calls(path or model_file(model.name)), 20000),
    }
    batches = {"c": {}, "casadi": {}, "pinocchio": {}}
    for _ in range(repeats):
        for name, ns in c_run(c_calls).items():
            batches["c"].setdefault(name, []).append(ns)
        for group, (calls, number) in python_calls.items():
            for name, call in (calls or {}).items():
                batches[group].setdefault(name, []).append(
                    1e9 * timeit.timeit(call, number=number) / number
                )
    summary = {
        group: {name: (float(np.median(v)), float(np.ptp(v))) for name, v in b.items()}
        for group, b in batches.items()
    }
    return summary["c"], summary["casadi"], summary["pinocchio"] or None


def split_timings(timings: dict[str, tuple[float, float]]) -> tuple[dict, dict]:
    """(medians, spreads) from a dict of (median, spread)."""
    return ({k: v[0] for k, v in timings.items()}, {k: v[1] for k, v in timings.items()})


def run_model_benchmark(repeats: int = 7, out: Path | None = None) -> dict:
    """Run every row, print the table and return it (and write JSON to ``out``)."""
    model = load()
    generation, generation_spread = time_generation(max(3, repeats // 2))
    c_calls, casadi, pinocchio = interleaved_calls(model, repeats)
    c_ns, c_spread = split_timings(c_calls)
    casadi_ns, casadi_spread = split_timings(casadi)
    pin_ns, pin_spread = split_timings(pinocchio) if pinocchio else (None, None)
    result = {
        "model": model.name,
        "repeats": repeats,
        "regenerate_seconds": generation,
        "regenerate_spread_seconds": generation_spread,
        "c_ns": c_ns,
        "c_spread_ns": c_spread,
        "casadi_python_ns": casadi_ns,
        "casadi_python_spread_ns": casadi_spread,
        "pinocchio_python_ns": pin_ns,
        "pinocchio_python_spread_ns": pin_spread,
    }
    print(
        f"model {model.name}: regenerate (derive + emit) {generation:.2f} s "
        f"(spread {generation_spread:.2f} s over {max(3, repeats // 2)} runs)"
    )
    header = (
        f"{'function':<18}{'C loop ns':>11}{'CasADi/Python ns':>18}{'Pinocchio':>18}"
        f"{'Pinocchio ns':>14}{'Pinocchio / C':>15}"
    )
    print(header)
    print("-" * len(header))
    for name, peer in PEERS.items():
        peer_ns = pin_ns[peer] if pin_ns else float("nan")
        print(
            f"{name:<18}{c_ns[name]:>11.0f}{casadi_ns[name]:>18.0f}{peer:>18}"
            f"{peer_ns:>14.0f}{peer_ns / c_ns[name]:>14.1f}x"
        )
    print(
        f"(medians of {repeats} rounds, each timing every call in turn; Pinocchio is "
        "called from Python, its times include the binding's overhead)"
    )
    if out is not None:
        Path(out).write_text(json.dumps(result, indent=2) + "\n")
    return result
