"""Solving the gait NLP with Ipopt: options, the stages, and the result.

Ipopt (CasADi's bundled build, MUMPS) with exact first derivatives. The Hessian of the
Lagrangian is, by default, first a limited-memory (L-BFGS) approximation, then exact (the
problem's assembled point Hessians, :meth:`GaitProblem.hessian_function`): L-BFGS steps are
cheap and robust far from the optimum but converge only linearly near it, where Newton
steps on the exact Hessian converge in tens of iterations (measured; see README).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..controller.parameters import ControllerParameters
from ..controller.reference import FourierGait
from .problem import GaitProblem

# L-BFGS alone drives the constraint violation to 1e-9 and the objective to a standstill,
# but its scaled dual infeasibility stays near 1e-1..1 (linear convergence; the exact
# Hessian takes the same point to 1e-10). Its acceptable-level stop therefore asks for
# feasibility (1e-6) and an objective that changed by less than 1e-6 (relative) for 15
# consecutive iterations; Ipopt then reports Solved_To_Acceptable_Level.
DEFAULT_OPTIONS = {
    "ipopt.tol": 1e-6,
    "ipopt.constr_viol_tol": 1e-6,
    "ipopt.acceptable_tol": 1e2,
    "ipopt.acceptable_constr_viol_tol": 1e-6,
    "ipopt.acceptable_obj_change_tol": 1e-6,
    "ipopt.acceptable_iter": 15,
    "ipopt.limited_memory_max_history": 30,
    "ipopt.max_iter": 3000,
    "ipopt.nlp_scaling_method": "gradient-based",
    "ipopt.mu_strategy": "adaptive",
}


@dataclass
class Solution:
    status: str
    success: bool
    iterations: int
    wall_time: float  # s, Ipopt's solve (the build excluded)
    build_time: float  # s
    objective: float
    tracking: float  # deg², summed mean-squared joint error from the data
    energy: float  # W, mean absolute joint power
    constraint_violation: float
    states: np.ndarray  # 2n × points
    times: np.ndarray  # s, the points
    controller: ControllerParameters
    stages: tuple  # of Stage, in order


HESSIANS = ("two-stage", "limited-memory", "exact")
# The exact-Hessian stage of "two-stage" starts next to the optimum: a small barrier
# parameter, decreased monotonically, and the first stage's multipliers; it stops at
# Ipopt's own tolerance only (no acceptable-level stop).
POLISH_OPTIONS = {
    "ipopt.acceptable_iter": 0,
    "ipopt.mu_strategy": "monotone",
    "ipopt.mu_init": 1e-4,
    "ipopt.warm_start_init_point": "yes",
}


@dataclass(frozen=True)
class Stage:
    """One Ipopt run of a solve."""

    hessian: str
    status: str
    iterations: int
    wall_time: float  # s


def solve(problem: GaitProblem, guess: np.ndarray, hessian: str = "two-stage",
          options: dict | None = None, print_level: int = 5, build_time: float = 0.0,
          template: ControllerParameters | None = None,
          first_stage_iterations: int | None = None) -> Solution:
    """Solve from ``guess`` (a decision vector, :meth:`GaitProblem.pack`). ``template``
    gives the joint names and the source for the controller returned.

    ``hessian``: "limited-memory" (L-BFGS, to the acceptable-level stop), "exact" (the
    problem's assembled point Hessians), or "two-stage": L-BFGS to its acceptable-level
    stop or ``first_stage_iterations``, which brings the gait from the guess to the
    optimum's neighbourhood, then the
    exact Hessian from there, warm-started with the first stage's multipliers, to Ipopt's
    own tolerance (Solve_Succeeded). ``options["ipopt.max_iter"]`` bounds the iterations
    of both together. Started earlier (after 200 or 400 L-BFGS iterations, J ≈ 52..62 of
    the optimum's 16.5), the exact stage crawls: its Hessian is far from convex there."""
    if hessian not in HESSIANS:
        raise ValueError(f"hessian must be one of {', '.join(HESSIANS)}, not {hessian!r}")
    opts = dict(DEFAULT_OPTIONS)
    opts.update({"ipopt.print_level": print_level, "print_time": False})
    opts.update(options or {})
    bounds = {"lbx": problem.lbx, "ubx": problem.ubx, "lbg": problem.g_bounds[0],
              "ubg": problem.g_bounds[1]}
    budget = opts["ipopt.max_iter"]
    stages, start = [], {"x0": guess}
    plan = ["limited-memory", "exact"] if hessian == "two-stage" else [hessian]
    for kind in plan:
        stage_opts = dict(opts, jac_g=problem.jacobian_function())
        if kind == "exact":  # built (and compiled, if not cached) once per problem
            clock = time.perf_counter()
            stage_opts["hess_lag"] = problem.hessian_function()
            build_time += time.perf_counter() - clock
        if stages:  # the second stage: polish what the first one reached
            stage_opts.update(POLISH_OPTIONS)
        left = budget - sum(s.iterations for s in stages)
        capped = (kind == "limited-memory" and hessian == "two-stage"
                  and first_stage_iterations is not None and first_stage_iterations < left)
        stage_opts.update({"ipopt.hessian_approximation": kind,
                           "ipopt.max_iter": first_stage_iterations if capped else left})
        solver = ca.nlpsol("gait", "ipopt", problem.nlp, stage_opts)
        clock = time.perf_counter()
        result = solver(**start, **bounds)
        stats = solver.stats()
        stages.append(Stage(kind, stats["return_status"], int(stats["iter_count"]),
                            time.perf_counter() - clock))
        start = {"x0": result["x"], "lam_g0": result["lam_g"], "lam_x0": result["lam_x"]}
        status = stats["return_status"]
        if status != "Solved_To_Acceptable_Level" and not (
                capped and status == "Maximum_Iterations_Exceeded"):
            break  # converged, or failed: the iteration limit ends both stages
    z = np.array(result["x"]).ravel()
    tracking, energy = (float(v) for v in problem.terms(z))
    g = np.array(result["g"]).ravel()
    violation = float(max(np.max(problem.g_bounds[0] - g), np.max(g - problem.g_bounds[1]), 0))
    states, c, reference = problem.unpack(z)
    final = stages[-1]
    return Solution(
        status=final.status, success=bool(stats["success"]),
        iterations=sum(s.iterations for s in stages),
        wall_time=sum(s.wall_time for s in stages), build_time=build_time,
        objective=float(result["f"]), tracking=tracking, energy=energy,
        constraint_violation=violation, states=states, times=problem.times,
        controller=controller_from_vector(problem, c, reference, states, template),
        stages=tuple(stages))


def controller_from_vector(problem: GaitProblem, c: np.ndarray, reference: FourierGait,
                           states: np.ndarray, template: ControllerParameters | None):
    """The controller parameters of an NLP point, with its reference and the cycle's
    initial state."""
    n_a, model = problem.n_joints, problem.model
    n = model.n_coordinates
    bdc = c[2 * n_a + 3:].reshape(len(c[2 * n_a + 3:]) // n_a, n_a).T
    initial = {"q": dict(zip(model.coordinates, states[:n, 0].tolist())),
               "qd": dict(zip(model.coordinates, states[n:, 0].tolist()))}
    return ControllerParameters(
        joints=tuple(model.actuated), kp=c[:n_a], kd=c[n_a:2 * n_a], kp_tilt=float(c[2 * n_a]),
        kd_tilt=float(c[2 * n_a + 1]), tilt_target=float(c[2 * n_a + 2]), bdc=bdc,
        source=template.source if template else "", reference=reference,
        initial_state=initial)
