"""Benchmark of the tuning: the collocation solve against a derivative-free search over
whole simulations (the paper's approach, here CMA-ES from the ``cma`` package), measured
in the same run.

Collocation: ``biogait optimize``'s workflow with the defaults (its default iteration budget
and stages: the default solve; :func:`..optimize.pipeline.co_optimize`),
run in a child process of its own, so that its wall time includes the interpreter's start
and the imports, and its peak memory (max RSS) is its own. CMA-ES: the same variables
(the free gains, BDCs, tilt set point and the reference coefficients), started from the
same baseline and consistent reference, the same objective J = w_track J_TE + w_energy J_ME
measured on the second of two simulated cycles (continuous mode; a fall costs
FALL_PENALTY plus the time it left), for a fixed number of simulations.
"""

from __future__ import annotations

import resource
import time

import numpy as np

FALL_PENALTY = 1e4
# The closest published peer of the collocation, and its Ipopt time from a data-based guess
PEER = ("2-D predictive walking with 10 degrees of freedom and 18 muscles on the same 50 "
        "intervals of 3-point Radau (Falisse et al. 2019, PLOS ONE 14(10): e0217730)")
PEER_SOLVE_SECONDS = 21.0


def _co_optimize_quietly(max_iter: int) -> dict:
    """In a child process: the default workflow, Ipopt's printing sent to /dev/null; its
    status, J, iterations, Ipopt's time (of its nominal solve: the part in the NLP's
    functions) and the process's peak memory."""
    import os

    from ..optimize.pipeline import OptimizeSettings, co_optimize, load_inputs

    quiet = os.open(os.devnull, os.O_WRONLY)
    os.dup2(quiet, 1)
    settings = OptimizeSettings(max_iter=max_iter, print_every=1000)
    result = co_optimize(settings, load_inputs(settings), progress=lambda line: None)
    return {"status": result.solution.status, "objective": result.solution.objective,
            "iterations": result.metrics["total_iterations"],
            "nominal_iterations": result.metrics["nominal_solve"]["iterations"],
            "solve_time": result.metrics["total_ipopt_time"],
            "nominal_solve_time": result.metrics["nominal_solve"]["wall_time"],
            "nominal_function_time": result.metrics["nominal_solve"]["function_time"],
            "peak_memory_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}


def time_collocation(max_iter: int) -> dict:
    import multiprocessing

    from ..workers import process_pool

    start = time.perf_counter()
    with process_pool(1, multiprocessing.get_context("spawn")) as child:
        figures = child.submit(_co_optimize_quietly, max_iter).result()
    return {"wall_time": time.perf_counter() - start, **figures}


def time_cma(evaluations: int, seed: int = 1) -> dict:
    import cma

    from ..controller.parameters import BASELINE, ParameterLayout, load_controller
    from ..controller.reference import CONSISTENT_REFERENCE, FourierGait, load_fourier_csv
    from ..controller.simulation import ClosedLoop, reference_state
    from ..model import load
    from ..optimize.point_functions import controller_scale
    from ..optimize.problem import GaitProblem
    from ..optimize.robust_tuning import simulated_objective
    from ..optimize.weights import load_weights

    model, data = load(), load_fourier_csv()
    reference = load_fourier_csv(CONSISTENT_REFERENCE)
    weights = load_weights()
    base = load_controller(BASELINE, tuple(model.actuated)).vector()
    problem = GaitProblem(model, data, mesh=8)  # for its bounds and layout only
    L = problem.layout
    lo = np.r_[problem.lbx[L.controller], problem.lbx[L.coefficients]]
    hi = np.r_[problem.ubx[L.controller], problem.ubx[L.coefficients]]
    free = lo < hi
    scale = controller_scale(problem.n_joints)
    r0 = problem.coefficients_of(reference)
    x_start = np.r_[base / scale, r0.T.ravel()]
    loop = ClosedLoop(model, mode="continuous")
    x0 = reference_state(model, reference)
    period = reference.period

    def objective(values):
        x = x_start.copy()
        x[free] = np.clip(values, lo[free], hi[free])
        c = x[:L.n_controller] * scale
        layout = ParameterLayout(problem.n_joints)
        bdc = c[layout.bdc].reshape(-1, problem.n_joints)  # one row per phase
        bdc /= np.maximum(bdc.sum(axis=1, keepdims=True), 1e-9)  # sum to one per phase
        c[layout.bdc] = bdc.ravel()
        r = x[L.controller.stop - L.controller.start:].reshape(-1, L.coefficient_shape[0]).T
        run = loop.run(x0, 2 * period, c, FourierGait(problem.reference_names, r, period),
                       model.default_parameters)
        if run["fall_time"] is not None:
            return FALL_PENALTY + 2 * period - run["fall_time"]
        return simulated_objective(model, run, data, weights, after=period)

    start = time.perf_counter()
    first = objective(x_start[free])
    # steps: 100 s⁻² on gains (scaled by 1000), 0.05 on BDCs, 0.3° on reference coefficients
    steps = np.r_[np.full(L.n_controller, 0.05), np.full(x_start.size - L.n_controller, 0.005)]
    steps[:2 * problem.n_joints + 2] = 0.1
    search = cma.CMAEvolutionStrategy(x_start[free], 1.0, {
        "bounds": [lo[free], hi[free]], "seed": seed, "verbose": -9,
        "maxfevals": evaluations, "CMA_stds": steps[free]})
    while not search.stop():
        candidates = search.ask()
        search.tell(candidates, [objective(v) for v in candidates])
    wall = time.perf_counter() - start
    return {"wall_time": wall, "objective": float(search.result.fbest),
            "start_objective": float(first), "evaluations": int(search.result.evaluations),
            "peak_memory_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}


def _repeated(run, repeats: int) -> dict:
    """The first run's figures, with the median wall time of ``repeats`` runs and their
    spread (max − min; the objective is deterministic)."""
    runs = [run() for _ in range(repeats)]
    walls = [r["wall_time"] for r in runs]
    return {**runs[0], "wall_time": float(np.median(walls)),
            "wall_time_spread": float(np.ptp(walls)), "repeats": repeats,
            "peak_memory_mb": max(r["peak_memory_mb"] for r in runs)}


def run_optimize_benchmark(max_iter: int = 3000, evaluations: int = 600,
                           repeats: int = 3, solve_repeats: int = 1,
                           profile_iterations: int = 60) -> dict:
    """The collocation solve (``solve_repeats`` runs of about 3 minutes) against CMA-ES
    (``repeats`` runs), wall time including the process start and the problem's build; and
    the profile of the nominal solve's first ``profile_iterations`` iterations
    (:func:`.ipopt_profile.profile_nominal_solve`)."""
    from .ipopt_profile import profile_nominal_solve

    colloc = _repeated(lambda: time_collocation(max_iter), solve_repeats)
    search = _repeated(lambda: time_cma(evaluations), repeats)
    profile = profile_nominal_solve(profile_iterations)
    print("tuning benchmark (same objective J, same variables, started from the baseline; "
          f"median wall time of {solve_repeats} solves and {repeats} searches):")
    header = f"{'method':<44}{'wall s':>9}{'spread':>8}{'peak MB':>9}{'final J':>11}"
    print(header)
    print("-" * len(header))
    print(f"{'collocation + Ipopt, ' + str(colloc['iterations']) + ' iterations':<44}"
          f"{colloc['wall_time']:>9.1f}{colloc['wall_time_spread']:>8.1f}"
          f"{colloc['peak_memory_mb']:>9.0f}{colloc['objective']:>11.4g}   ({colloc['status']})")
    print(f"{'CMA-ES over simulations, ' + str(search['evaluations']) + ' runs':<44}"
          f"{search['wall_time']:>9.1f}{search['wall_time_spread']:>8.1f}"
          f"{search['peak_memory_mb']:>9.0f}{search['objective']:>11.4g}   "
          f"(start J {search['start_objective']:.4g})")
    print(f"(the collocation's wall time is {colloc['wall_time'] / PEER_SOLVE_SECONDS:.1f} times "
          f"the {PEER_SOLVE_SECONDS:g} s of the peer, {PEER}; the paper: about 24 h of genetic "
          "algorithm; CMA-ES's J is measured on a simulated second cycle, the collocation's on "
          "its periodic cycle)")
    print(f"an iteration of the nominal solve (its first {profile['iterations']}): "
          f"{profile['overall_per_iteration']:.3f} s, {profile['kkt_solves_per_iteration']:.3f} s "
          f"of it in KKT solves, {profile['functions_per_iteration']:.3f} s in the NLP's "
          f"functions; the KKT matrix of order {profile['kkt_order']:,} with "
          f"{profile['kkt_nonzeros']:,} nonzeros, its factor {profile['factor_entries']:,} "
          f"entries (fill {profile['fill']:.1f})")
    return {"collocation": colloc, "cma": search, "profile": profile}
