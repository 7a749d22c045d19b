"""Benchmark of ``biogait optimize``: the gait collocation's whole workflow with the defaults
(:func:`..optimize.pipeline.optimize_gait`: the smoothing stages, the derived reference, the
mesh check and the walks), run in a child process of its own, so that its wall time includes
the interpreter's start and the imports and its peak memory (max RSS) is its own; and where
an iteration of its solve goes (:mod:`.ipopt_profile`). Beside it, the figures of the
formulation it replaced, from the report committed before (:data:`PREVIOUS_FORMULATION`).
"""

from __future__ import annotations

import resource
import time

# The closest published peer of the collocation, and its Ipopt time from a data-based guess
PEER = (
    "2-D predictive walking with 10 degrees of freedom and 18 muscles on the same 50 "
    "intervals of 3-point Radau (Falisse et al. 2019, PLOS ONE 14(10): e0217730)"
)
PEER_SOLVE_SECONDS = 21.0
# The co-optimization of the controller's gains, balance coefficients and reference that
# `biogait optimize` ran before the gait came first: its default solve as the committed
# benchmarks/bench.json of commit c431d28 measured it (L-BFGS, mesh 50; J there weighed the
# joints and the smoothed energy only, so it is not this J)
PREVIOUS_FORMULATION = {
    "iterations": 962,
    "wall_time": 211.1,
    "solve_time": 191.6,
    "objective": 17.02,
    "seconds_per_iteration": 0.154,
    "kkt_order": 5605,
    "kkt_nonzeros": 119188,
    "factor_entries": 1095495,
    "fill": 9.19,
    "functions_share": 0.05,
    "mesh_check_objective_change": 0.416,
    "contact": {"stance_r": 0.738, "stance_l": 0.367, "double_support": 0.129},
}


def _optimize_quietly(max_iter: int) -> dict:
    """In a child process: the default workflow, Ipopt's printing sent to /dev/null; its
    figures and the process's peak memory."""
    import os

    from ..optimize.pipeline import OptimizeSettings, load_inputs, optimize_gait

    quiet = os.open(os.devnull, os.O_WRONLY)
    os.dup2(quiet, 1)
    settings = OptimizeSettings(max_iter=max_iter, print_every=0)
    result = optimize_gait(settings, load_inputs(settings), progress=lambda line: None)
    solution, figures = result.solution, result.figures
    check = result.metrics.get("mesh_check", {})
    return {
        "status": solution.status,
        "iterations": solution.iterations,
        "stages": [vars(stage) for stage in solution.stages],
        "solve_time": solution.wall_time,
        "function_time": sum(stage.function_time for stage in solution.stages),
        "objective": figures["objective"],
        "terms": figures["terms"],
        "exact_energy_W": figures["exact_energy_W"],
        "contact_pattern": figures["contact_pattern"],
        "rmse_deg": figures["rmse_deg"],
        "mesh_check": {
            k: check.get(k)
            for k in ("mesh", "status", "iterations", "wall_time", "objective_change")
        },
        "workflow_time": result.metrics.get("wall_time"),
        "peak_memory_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
    }


def time_collocation(max_iter: int) -> dict:
    import multiprocessing

    from ..workers import process_pool

    start = time.perf_counter()
    with process_pool(1, multiprocessing.get_context("spawn")) as child:
        figures = child.submit(_optimize_quietly, max_iter).result()
    return {"wall_time": time.perf_counter() - start, **figures}


def run_optimize_benchmark(max_iter: int | None = None, profile_iterations: int = 60) -> dict:
    """The default workflow and the profile of its solve's first ``profile_iterations``
    iterations (:func:`.ipopt_profile.profile_gait_solve`)."""
    from ..optimize.defaults import MAX_ITER
    from .ipopt_profile import profile_gait_solve

    colloc = time_collocation(max_iter or MAX_ITER)
    profile = profile_gait_solve(profile_iterations)
    previous = PREVIOUS_FORMULATION
    print("biogait optimize, the defaults, in a process of its own:")
    header = (
        f"{'formulation':<40}{'iterations':>11}{'wall s':>9}{'Ipopt s':>9}{'s/it':>8}{'fill':>7}"
    )
    print(header)
    print("-" * len(header))
    print(
        f"{'the gait first (exact Hessian)':<40}{colloc['iterations']:>11}"
        f"{colloc['wall_time']:>9.1f}{colloc['solve_time']:>9.1f}"
        f"{colloc['solve_time'] / max(colloc['iterations'], 1):>8.3f}{profile['fill']:>7.1f}"
        f"   ({colloc['status']})"
    )
    print(
        f"{'the co-optimization before (L-BFGS)':<40}{previous['iterations']:>11}"
        f"{previous['wall_time']:>9.1f}{previous['solve_time']:>9.1f}"
        f"{previous['seconds_per_iteration']:>8.3f}{previous['fill']:>7.1f}"
        "   (the committed report's)"
    )
    print(
        f"(the whole workflow is {colloc['wall_time'] / PEER_SOLVE_SECONDS:.1f} times the "
        f"{PEER_SOLVE_SECONDS:g} s of the peer, {PEER})"
    )
    print(
        f"an iteration of the solve (its first {profile['iterations']}): "
        f"{profile['overall_per_iteration']:.3f} s, {profile['kkt_solves_per_iteration']:.3f} s "
        f"of it in KKT solves, {profile['functions_per_iteration']:.3f} s in the NLP's "
        f"functions; the KKT matrix of order {profile['kkt_order']:,} with "
        f"{profile['kkt_nonzeros']:,} nonzeros, its factor {profile['factor_entries']:,} "
        f"entries (fill {profile['fill']:.1f})"
    )
    return {"collocation": colloc, "profile": profile, "previous_formulation": previous}
