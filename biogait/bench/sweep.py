"""Throughput of push sweeps (``biogait robustness``): simulations per second on process
pools of 1 and 2 workers, in one run.

Each sweep is the same fixed set of 96 pushed runs of the baseline controller (6 held-torque
gait cycles each: 12 pushes at each of the default sweep's 8 onsets), mapped over the pool
as :func:`biogait.controller.robustness.sweep` maps them: in batches of
:data:`~biogait.controller.batch_loop.LANES` runs in lockstep
(:func:`~biogait.controller.robustness.run_pushes`). Every pool is warmed up
first (each worker builds its compiled loop and unpushed run once, which is timed apart), so
the figure is the steady rate of a long sweep.
Figures are medians of ``repeats`` sweeps with their spread (max − min).
"""

from __future__ import annotations

import time

import numpy as np

from ..controller.batch_loop import LANES
from ..controller.parameters import BASELINE
from ..controller.reference import RAW_PERIOD
from ..controller.robustness import PAPER_ONSET, SWEEP_ONSETS, SweepSetup, run_pushes
from ..workers import process_pool

PUSHES = tuple(float(f) for f in (30, 60, 90, 120, 150, 180, -30, -60, -90, -120, -150, -180))
CASES = tuple((force, onset) for onset in SWEEP_ONSETS for force in PUSHES)  # (N, s)
BATCHES = tuple(CASES[i : i + LANES] for i in range(0, len(CASES), LANES))
WORKER_COUNTS = (1, 2)


def time_sweeps(workers: int, repeats: int) -> dict:
    """Warm-up seconds, and the median and spread of simulations per second; the median
    of simulated gait cycles per second (a run that falls stops at its fall)."""
    setup = SweepSetup(str(BASELINE))
    with process_pool(workers) as pool:
        start = time.perf_counter()
        warm = [[(force, PAPER_ONSET)] * LANES for force in PUSHES[:workers]]
        list(pool.map(run_pushes, [setup] * workers, warm))
        warm_up = time.perf_counter() - start
        rates, cycle_rates = [], []
        for _ in range(repeats):
            start = time.perf_counter()
            outcomes = [
                run
                for batch in pool.map(run_pushes, [setup] * len(BATCHES), BATCHES)
                for run in batch
            ]
            seconds = time.perf_counter() - start
            rates.append(len(CASES) / seconds)
            simulated = sum(outcome["simulated_seconds"] for outcome in outcomes)
            cycle_rates.append(simulated / RAW_PERIOD / seconds)
    return {
        "warm_up_seconds": warm_up,
        "simulations_per_second": float(np.median(rates)),
        "spread": float(np.max(rates) - np.min(rates)),
        "cycles_per_second": float(np.median(cycle_rates)),
    }


def run_sweep_benchmark(repeats: int = 3) -> dict:
    """Time the sweep on each pool size, print the table and return its rows."""
    rows = {workers: time_sweeps(workers, repeats) for workers in WORKER_COUNTS}
    print(
        f"push-sweep throughput: {len(CASES)} pushed runs of 6 held-torque cycles per sweep, "
        f"median of {repeats} sweeps"
    )
    header = (
        f"{'workers':>8}{'simulations / s':>17}{'spread':>9}{'cycles / s':>12}"
        f"{'speed-up':>10}{'warm-up s':>11}"
    )
    print(header)
    print("-" * len(header))
    single = rows[WORKER_COUNTS[0]]["simulations_per_second"]
    for workers, row in rows.items():
        print(
            f"{workers:>8}{row['simulations_per_second']:>17.2f}{row['spread']:>9.2f}"
            f"{row['cycles_per_second']:>12.1f}"
            f"{row['simulations_per_second'] / single:>9.2f}x{row['warm_up_seconds']:>11.2f}"
        )
    return {str(workers): row for workers, row in rows.items()}
