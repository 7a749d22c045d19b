"""The search of the controller problem (:mod:`.controller_problem`): CMA-ES (the ``cma``
package) over the decision vector z, each candidate simulated by the problem.

CMA-ES starts at the encoded start controller with step SIGMA in every coordinate but θ_set,
whose step is TILT_SIGMA (rad); it stops after ``evaluations`` candidates (a count, not a
time, so that a search is a pure function of its inputs and seed on any machine), rounded up
to whole generations of POPULATION candidates, each generation spread over the workers in
one share per worker, whose unpushed runs go in lockstep.
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass

import numpy as np

from ..controller.parameters import ControllerParameters
from ..workers import process_pool
from .controller_problem import ControllerProblem, falls
from .defaults import EVALUATIONS, SEED

SIGMA = 0.5  # CMA-ES's first step in the log gains and the logits
TILT_SIGMA = 0.02  # rad, its first step in θ_set
POPULATION = 14


@dataclass
class ControllerSearch:
    """A finished search: the best ``controller`` (with its derived reference), its z and
    evaluation, the start's evaluation, the history (per generation: candidates simulated,
    best cost, runs that fall), the seed and the wall time (s)."""

    controller: ControllerParameters
    z: np.ndarray
    best: dict
    start: dict
    history: list[dict]
    seed: int
    wall_time: float

    @property
    def evaluations(self) -> int:
        return self.history[-1]["evaluations"] if self.history else 1


_PROBLEM: dict = {}


def _adopt(problem: ControllerProblem) -> None:
    """A worker's initializer: the problem it evaluates."""
    _PROBLEM["problem"] = problem


def _evaluate(zs: list[np.ndarray]) -> list[dict]:
    return _PROBLEM["problem"].evaluate_many(zs)


def search_controller(
    problem: ControllerProblem,
    start: ControllerParameters,
    evaluations: int = EVALUATIONS,
    workers: int | None = None,
    seed: int = SEED,
    progress=print,
    started=None,
) -> ControllerSearch:
    """CMA-ES on ``problem`` from ``start`` (module docstring) over ``evaluations``
    candidates on ``workers`` processes (default one per core); ``progress(text)`` hears of
    each generation; ``started()``, if given, is called once the workers are up (work
    started there in a thread runs beside the search without being forked into it)."""
    import cma

    begin = time.perf_counter()
    z0 = problem.layout.encode(start)
    first = problem.evaluate(z0)
    total = problem.run_count
    stds = np.ones(problem.layout.size)
    stds[-1] = TILT_SIGMA / SIGMA
    search = cma.CMAEvolutionStrategy(
        z0, SIGMA, {"seed": seed, "verbose": -9, "popsize": POPULATION, "CMA_stds": stds}
    )
    best, best_z, history = first, z0, []
    pool_size = workers or os.cpu_count() or 1
    with process_pool(pool_size, initializer=_adopt, initargs=(problem,)) as pool:
        while search.countevals < evaluations and not search.stop():
            candidates = search.ask()
            # one share of the generation per worker, its unpushed runs in lockstep
            pending = pool.map(_evaluate, np.array_split(np.asarray(candidates), pool_size))
            if started is not None:  # submitted: the workers are up
                started()
                started = None
            results = [result for share in pending for result in share]
            search.tell(candidates, [r["cost"] for r in results])
            for z, result in zip(candidates, results):
                if result["cost"] < best["cost"]:
                    best, best_z = result, np.asarray(z)
            history.append(
                {
                    "evaluations": int(search.result.evaluations),
                    "best_cost": best["cost"],
                    "falls": falls(best),
                }
            )
            progress(
                f"  {history[-1]['evaluations']:>5} controllers simulated: best cost "
                f"{best['cost']:.4g}, {falls(best)} of {total} runs fall "
                f"({time.perf_counter() - begin:.0f} s)"
            )
    return ControllerSearch(
        problem.controller(best_z), best_z, best, first, history, seed, time.perf_counter() - begin
    )
