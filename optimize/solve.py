"""Solving the gait NLP with Ipopt: options, the initial guess, and the result.

Ipopt (CasADi's bundled build, MUMPS) with exact first derivatives, assembled from the
compiled point Jacobians (:meth:`GaitProblem.jacobian_function`). The Hessian of the
Lagrangian is a limited-memory (L-BFGS) approximation by default, or exact (the assembled
point Hessians, :meth:`GaitProblem.hessian_function`); L-BFGS solves faster here (measured;
see docs/collocation.md).
"""

from __future__ import annotations

import contextlib
import io
import os
import re
import sys
import tempfile
import time
from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..controller.parameters import ControllerParameters
from ..controller.reference import FourierGait
from .defaults import HESSIANS, MAX_ITER
from .problem import GaitProblem

# Convergence: Ipopt's scaled optimality error (tol) 1e-4 and a constraint violation of 1e-6
# (absolute), with no acceptable-level stop: a solve ends at Solve_Succeeded or fails. The
# regularization of the controller (problem.py: REGULARIZATION) is what lets L-BFGS get
# there; without it, the scaled dual infeasibility levelled off near 1e-3 along the
# undetermined gains.
DEFAULT_OPTIONS = {
    "ipopt.tol": 1e-4,
    "ipopt.constr_viol_tol": 1e-6,
    "ipopt.acceptable_iter": 0,  # no "acceptable" exit
    "ipopt.limited_memory_max_history": 30,
    "ipopt.max_iter": MAX_ITER,
    "ipopt.nlp_scaling_method": "gradient-based",
    "ipopt.mu_strategy": "adaptive",
    # MUMPS's fill-reducing ordering: METIS. Its automatic choice orders the KKT matrix of
    # this NLP badly: the first 40 iterations of the default solve take about 3 times as
    # long with it as with METIS, AMD or QAMD (docs/collocation.md).
    "ipopt.mumps_pivot_order": 5,
}


@dataclass
class Solution:
    status: str
    success: bool
    iterations: int
    wall_time: float  # s, Ipopt's solve (the build excluded)
    function_time: float  # s of wall_time in the NLP's functions and derivatives; the rest
    # is Ipopt's own work, mostly the linear algebra of its KKT systems
    build_time: float  # s
    objective: float  # J = w_track J_TE + w_energy J_ME + w_contact J_GRF, without the
    # regularization
    regularization: float  # the NLP's objective minus J (0 without a prior)
    tracking: float  # deg², summed mean-squared joint error from the data
    energy: float  # W, mean absolute joint power
    contact: float  # BW², summed mean-squared error of the feet's vertical GRF from the human's
    constraint_violation: float
    states: np.ndarray  # 2n × points
    times: np.ndarray  # s, the points
    controller: ControllerParameters
    multipliers: tuple[np.ndarray, np.ndarray]  # Ipopt's (λ_g, λ_x) at the end


def check_options(options: dict) -> str | None:
    """Ipopt's complaint about ``options`` in one line (an unknown name, a bad value, a
    linear solver that does not load), or None: a one-variable problem is built and solved
    with them, before the real one is. Ipopt prints why a value is bad, with the option's
    documentation, to the process's stdout; that is captured, and its first line and the
    valid settings or range make the complaint."""
    x = ca.SX.sym("x")
    with captured_stdout() as printed:  # print level 1: errors only
        try:
            check = ca.nlpsol("check", "ipopt", {"x": x, "f": x ** 2},
                              {**options, "ipopt.print_level": 1, "ipopt.sb": "yes",
                               "print_time": False})
            check(x0=1.0)  # a linear solver loads only now; an iteration limit is no error
            status = check.stats()["return_status"]
            failure = status if status == "Invalid_Option" else None
        except RuntimeError as err:
            failure = str(err).strip().splitlines()[-1].split(": ", 1)[-1]
    if failure is None:
        return None
    lines = [line.strip() for line in printed[0].splitlines() if line.strip()]
    exception = [line for line in lines if line.startswith("Exception message: ")]
    if exception:
        return exception[0].removeprefix("Exception message: ")
    if not lines or not lines[0].startswith("Setting: "):
        return failure
    name = lines[0].rsplit("Option: ", 1)[-1].removesuffix(" Check the option documentation.")
    name = name.rstrip(".")
    if "Valid Settings:" in lines:
        valid = ", ".join(line.split(" (")[0] for line in
                          lines[lines.index("Valid Settings:") + 1:]
                          if not line.startswith("Default"))
    else:  # a number's range, "0 < (default) <= +inf"
        ranges = [line for line in lines if "<" in line and "(" in line]
        valid = re.sub(r"\(.*?\)", name, ranges[0]) if ranges else ""
    shown = f" (valid: {valid})" if valid else ""
    value = lines[0].split('"')[1]
    return f'"{value}" is not a valid setting of {name}{shown}'


@contextlib.contextmanager
def captured_stdout():
    """A one-element list: after the block, what was printed to stdout inside it, by C
    code (file descriptor 1) or through Python's sys.stdout (where CasADi sends its
    output when sys.stdout is not the terminal's, as under pytest)."""
    sys.stdout.flush()
    saved, printed, python = os.dup(1), [], io.StringIO()
    with tempfile.TemporaryFile(mode="w+") as scratch:
        os.dup2(scratch.fileno(), 1)
        try:
            with contextlib.redirect_stdout(python):
                yield printed
        finally:
            os.dup2(saved, 1)
            os.close(saved)
            scratch.seek(0)
            printed.append(scratch.read() + python.getvalue())


# Options of a solve started from a neighbouring solution and its multipliers (see
# :func:`warm_start`): the barrier starts small and nothing is pushed off its bounds, so
# gains and BDCs that sit on a bound stay there.
WARM_START_OPTIONS = {
    "ipopt.warm_start_init_point": "yes", "ipopt.mu_init": 1e-6,
    "ipopt.warm_start_bound_push": 1e-9, "ipopt.warm_start_mult_bound_push": 1e-9,
    "ipopt.warm_start_slack_bound_push": 1e-9,
}


def solve(problem: GaitProblem, guess: np.ndarray, hessian: str = "limited-memory",
          options: dict | None = None, print_level: int = 5, build_time: float = 0.0,
          template: ControllerParameters | None = None,
          multipliers: tuple[np.ndarray, np.ndarray] | None = None) -> Solution:
    """Solve from ``guess`` (a decision vector, :meth:`GaitProblem.pack`). ``template``
    gives the joint names and the source for the controller returned. ``hessian``:
    "limited-memory" (L-BFGS) or "exact" (the problem's assembled point Hessians).
    ``multipliers`` (λ_g, λ_x), from :func:`warm_start`, make it a warm start
    (WARM_START_OPTIONS, under ``options``)."""
    if hessian not in HESSIANS:
        raise ValueError(f"hessian must be one of {', '.join(HESSIANS)}, not {hessian!r}")
    clock = time.perf_counter()  # the derivatives: built (compiled if not cached) once
    opts = dict(DEFAULT_OPTIONS, jac_g=problem.jacobian_function())
    if hessian == "exact":
        opts["hess_lag"] = problem.hessian_function()
    build_time += time.perf_counter() - clock
    opts.update({"ipopt.hessian_approximation": hessian, "ipopt.print_level": print_level,
                 "print_time": False})
    start_values = {}
    if multipliers is not None:
        opts.update(WARM_START_OPTIONS)
        start_values = {"lam_g0": multipliers[0], "lam_x0": multipliers[1]}
    opts.update(options or {})
    solver = ca.nlpsol("gait", "ipopt", problem.nlp, opts)
    start = time.perf_counter()
    result = solver(x0=guess, lbx=problem.lbx, ubx=problem.ubx, lbg=problem.g_bounds[0],
                    ubg=problem.g_bounds[1], **start_values)
    wall = time.perf_counter() - start
    stats = solver.stats()
    z = np.array(result["x"]).ravel()
    tracking, energy, contact = (float(v) for v in problem.terms(z))
    objective = problem.weights.objective(tracking, energy, contact)
    g = np.array(result["g"]).ravel()
    violation = float(max(np.max(problem.g_bounds[0] - g), np.max(g - problem.g_bounds[1]), 0))
    states, c, reference = problem.unpack(z)
    return Solution(
        status=stats["return_status"], success=bool(stats["success"]),
        iterations=int(stats["iter_count"]), wall_time=wall, build_time=build_time,
        function_time=sum(value for key, value in stats.items()
                          if key.startswith("t_wall_nlp_")),
        objective=objective, regularization=float(result["f"]) - objective,
        tracking=tracking, energy=energy, contact=contact,
        constraint_violation=violation, states=states, times=problem.times,
        controller=controller_from_vector(problem, c, reference, states, template),
        multipliers=(np.array(result["lam_g"]).ravel(), np.array(result["lam_x"]).ravel()))


def warm_start(problem: GaitProblem, previous: GaitProblem, solution: Solution):
    """Multipliers (λ_g, λ_x) for ``problem`` from a ``solution`` of ``previous``, the same
    cycle with other push scenarios: each block of constraints the two share by name and
    size (and each shared block of variables) keeps its multipliers, the rest start at 0."""
    lam_g, lam_x = np.zeros(problem.nlp["g"].shape[0]), np.zeros(problem.layout.size)
    old_g, old_x = solution.multipliers
    for name, rows in problem.rows.items():
        before = previous.rows.get(name)
        if before is not None and before.stop - before.start == rows.stop - rows.start:
            lam_g[rows] = old_g[before]
    new, old = problem.layout, previous.layout
    for i in range(min(len(new.segment_points), len(old.segment_points))):
        if new.segment_points[i] == old.segment_points[i]:
            lam_x[new.states(i)] = old_x[old.states(i)]
    lam_x[new.controller], lam_x[new.coefficients] = (old_x[old.controller],
                                                      old_x[old.coefficients])
    return lam_g, lam_x


def collocated_outputs(problem: GaitProblem, solution: Solution):
    """Torques (N m), point wrenches (N, N m), P_u (rad/s²) and phase weights at every point
    of the solution, each an array with one column per point."""
    c = solution.controller.vector()
    r = solution.controller.reference.controller_rows(problem.model.actuated).coefficients
    p = problem.model.default_parameters
    rows = [problem.outputs(x, t, c, r, p, [0, 0, 0]) for x, t in
            zip(solution.states.T, solution.times)]
    return [np.hstack([np.array(row[k]) for row in rows]) for k in range(4)]


def controller_from_vector(problem: GaitProblem, c: np.ndarray, reference: FourierGait,
                           states: np.ndarray, template: ControllerParameters | None):
    """The controller parameters of an NLP point, with its reference and the cycle's
    initial state."""
    model = problem.model
    n = model.n_coordinates
    initial = {"q": dict(zip(model.coordinates, states[:n, 0].tolist())),
               "qd": dict(zip(model.coordinates, states[n:, 0].tolist()))}
    return ControllerParameters.from_vector(
        tuple(model.actuated), c, source=template.source if template else "",
        reference=reference, initial_state=initial)
