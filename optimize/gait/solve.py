"""Solving the gait problem: Ipopt with exact derivatives, one solve per smoothing stage.

Each stage fixes ε of the energy measure (:class:`~.problem.GaitProblem`:
``smoothing_stages``) and starts from the last stage's solution and multipliers, the barrier
small (:data:`WARM_START_OPTIONS`). Every stage must end at Solve_Succeeded (a scaled
optimality error of 1e-6, no acceptable-level exit); the first that does not ends the solve.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from ..defaults import MAX_ITER
from ..ipopt import captured_stdout
from .transcription import GaitCollocation

# MUMPS's pivot tolerance: its default (1e-6) lets the steps near an optimum lose accuracy
# (the dual infeasibility stalls at 1e-2 for tens of iterations); 1e-4 does not
DEFAULT_OPTIONS = {
    "ipopt.tol": 1e-6,
    "ipopt.constr_viol_tol": 1e-6,
    "ipopt.acceptable_iter": 0,  # no "acceptable" exit
    "ipopt.hessian_approximation": "exact",
    "ipopt.nlp_scaling_method": "gradient-based",
    "ipopt.mu_strategy": "adaptive",
    "ipopt.mumps_pivot_order": 5,  # METIS
    "ipopt.mumps_pivtol": 1e-4,
    "ipopt.max_iter": MAX_ITER,
}
WARM_START_OPTIONS = {
    "ipopt.warm_start_init_point": "yes",
    "ipopt.mu_init": 1e-4,
    "ipopt.warm_start_bound_push": 1e-9,
    "ipopt.warm_start_mult_bound_push": 1e-9,
}


@dataclass
class Stage:
    """One solve: ε (W), Ipopt's status, iterations, seconds (Ipopt's wall time, of which
    ``function_time`` in the NLP's functions and derivatives), and the objective there."""

    smoothing: float
    status: str
    success: bool
    iterations: int
    wall_time: float
    function_time: float
    objective: float


@dataclass
class GaitSolution:
    """The result of the stages: Ipopt's z̃ at the end, the motion it is, and the stages."""

    scaled: np.ndarray
    states: np.ndarray  # 2n × points
    accelerations: np.ndarray  # n × points − 1
    times: np.ndarray  # s, the points
    stages: list[Stage] = field(default_factory=list)
    multipliers: tuple[np.ndarray, np.ndarray] | None = None  # (λ_g, λ_x) at the end

    @property
    def success(self) -> bool:
        return bool(self.stages) and all(stage.success for stage in self.stages)

    @property
    def status(self) -> str:
        return self.stages[-1].status if self.stages else "not solved"

    @property
    def iterations(self) -> int:
        return sum(stage.iterations for stage in self.stages)

    @property
    def wall_time(self) -> float:
        return sum(stage.wall_time for stage in self.stages)

    @property
    def smoothing(self) -> float:
        return self.stages[-1].smoothing


def solve_gait(
    collocation: GaitCollocation,
    guess: np.ndarray,
    options: dict | None = None,
    print_level: int = 0,
    stages: tuple[float, ...] | None = None,
    progress=None,
    multipliers: tuple[np.ndarray, np.ndarray] | None = None,
) -> GaitSolution:
    """Solve ``collocation`` from ``guess`` (Ipopt's z̃, :meth:`GaitCollocation.pack`) over
    ``stages`` (default the problem's smoothing stages); ``options`` are more Ipopt
    options ("ipopt.NAME": value), over the defaults; ``progress(text)`` hears of each
    stage. With ``multipliers`` (λ_g, λ_x) the first stage is a warm start too. Each
    stage's Ipopt printout (``print_level``) goes to the process's stdout."""
    problem = collocation.problem
    stages = problem.smoothing_stages if stages is None else stages
    base = dict(
        DEFAULT_OPTIONS,
        grad_f=collocation.gradient_function,
        jac_g=collocation.jacobian_function,
        hess_lag=collocation.hessian_function,
    )
    base.update({"ipopt.print_level": print_level, "print_time": False, "ipopt.sb": "yes"})
    base.update(options or {})
    z, lam = np.asarray(guess, dtype=float), multipliers
    result = GaitSolution(z, *collocation.unpack(z), collocation.times)
    for smoothing in stages:
        opts = dict(base)
        start = {}
        if lam is not None:
            opts.update({k: v for k, v in WARM_START_OPTIONS.items() if k not in (options or {})})
            start = {"lam_g0": lam[0], "lam_x0": lam[1]}
        solver = ca.nlpsol("gait", "ipopt", collocation.nlp, opts)
        clock = time.perf_counter()
        answer = solver(
            x0=z,
            p=collocation.parameter_values(smoothing, problem.weights),
            lbx=collocation.lbx,
            ubx=collocation.ubx,
            lbg=collocation.g_bounds[0],
            ubg=collocation.g_bounds[1],
            **start,
        )
        wall = time.perf_counter() - clock
        stats = solver.stats()
        z = np.array(answer["x"]).ravel()
        lam = (np.array(answer["lam_g"]).ravel(), np.array(answer["lam_x"]).ravel())
        stage = Stage(
            smoothing,
            stats["return_status"],
            bool(stats["success"]),
            int(stats["iter_count"]),
            wall,
            sum(v for k, v in stats.items() if k.startswith("t_wall_nlp_")),
            float(answer["f"]),
        )
        result.stages.append(stage)
        if progress:
            progress(
                f"ε = {smoothing:g} W: {stage.status} in {stage.iterations} iterations, "
                f"{stage.wall_time:.1f} s, J = {stage.objective:.4f}"
            )
        if not stage.success:
            break
    result.scaled = z
    result.states, result.accelerations = collocation.unpack(z)
    result.multipliers = lam
    return result


def quiet_solve(*args, **kwargs) -> tuple[GaitSolution, str]:
    """:func:`solve_gait` with Ipopt's printout captured: (solution, the printout)."""
    with captured_stdout() as printed:
        solution = solve_gait(*args, **kwargs)
    return solution, printed[0]
