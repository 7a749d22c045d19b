"""Where an Ipopt iteration of the default gait solve spends its time, and the size and fill
of the KKT matrix it factors: the first ``iterations`` iterations of ``biogait optimize``'s
first smoothing stage (its problem, guess and options), with Ipopt's own timing statistics
(``print_timing_statistics``) and MUMPS's report of its factor (Ipopt's print level 6), read
from what Ipopt prints.

The KKT matrix is Ipopt's augmented system: one row per variable, per inequality's slack and
per constraint. Its nonzeros here are those of its lower triangle as the problem states
them: the constraint Jacobians, the Lagrangian Hessian and one diagonal per block. The fill
is MUMPS's factor entries (INFO(9)) over those nonzeros.
"""

from __future__ import annotations

import re

# Ipopt's timing statistics taken (wall seconds), by the name Ipopt prints
TIMERS = {
    "overall": "OverallAlgorithm",
    "barrier_update": "UpdateBarrierParameter",  # the adaptive mu oracle's KKT solves
    "search_direction": "ComputeSearchDirection",
    "kkt_solves": "StdAugSystemSolverMultiSolve",  # factorizations and back-solves
    "back_solves": "LinearSystemBackSolve",
    "hessian_update": "UpdateHessian",
    "functions": "Function Evaluations",
}
_COUNTS = {
    "variables": r"Total number of variables\.*:\s*(\d+)",
    "equalities": r"Total number of equality constraints\.*:\s*(\d+)",
    "inequalities": r"Total number of inequality constraints\.*:\s*(\d+)",
    "equality_jacobian_nonzeros": r"Number of nonzeros in equality constraint Jacobian\.*:\s*(\d+)",
    "inequality_jacobian_nonzeros": (
        r"Number of nonzeros in inequality constraint Jacobian\.*:\s*(\d+)"
    ),
    "hessian_nonzeros": r"Number of nonzeros in Lagrangian Hessian\.*:\s*(\d+)",
}
_FACTOR = r"Number of doubles for MUMPS to hold factorization \(INFO\(9\)\) = (\d+)"


def read_ipopt_output(printed: str) -> dict:
    """The problem's sizes, MUMPS's factor entries (the largest reported) and the timers'
    wall seconds from Ipopt's printout; raises ValueError naming what is missing."""
    figures = {}
    for key, pattern in _COUNTS.items():
        found = re.search(pattern, printed)
        if found is None:
            raise ValueError(f"Ipopt's output has no {key.replace('_', ' ')}")
        figures[key] = int(found.group(1))
    factors = [int(v) for v in re.findall(_FACTOR, printed)]
    if not factors:
        raise ValueError("Ipopt's output has no MUMPS factor size (print level 6 or more)")
    figures["factor_entries"] = max(factors)
    for key, name in TIMERS.items():
        found = re.search(rf"^ *{re.escape(name)}\.*:.*wall: *([0-9.]+)\)", printed, re.M)
        if found is None:
            raise ValueError(f"Ipopt's output has no timer {name} (print_timing_statistics)")
        figures[f"{key}_seconds"] = float(found.group(1))
    n, m_e, m_i = figures["variables"], figures["equalities"], figures["inequalities"]
    figures["kkt_order"] = n + 2 * m_i + m_e
    figures["kkt_nonzeros"] = (
        figures["equality_jacobian_nonzeros"]
        + figures["inequality_jacobian_nonzeros"]
        + figures["hessian_nonzeros"]
        + figures["kkt_order"]
        + m_i
    )
    figures["fill"] = figures["factor_entries"] / figures["kkt_nonzeros"]
    return figures


def profile_gait_solve(iterations: int = 60, mesh: int | None = None) -> dict:
    """The figures of :func:`read_ipopt_output` for the first ``iterations`` iterations of
    the default gait solve's first stage (on ``mesh`` intervals, default the command's),
    with the iterations run and the seconds per iteration of each timer."""
    from ..optimize.gait.problem import GaitProblem
    from ..optimize.gait.solve import quiet_solve
    from ..optimize.gait.transcription import GaitCollocation
    from ..optimize.pipeline import OptimizeSettings, gait_guess, load_inputs

    settings = OptimizeSettings() if mesh is None else OptimizeSettings(mesh=mesh)
    inputs = load_inputs(settings)
    problem = GaitProblem(inputs.model, inputs.data, settings.ground, inputs.weights)
    collocation = GaitCollocation(problem, settings.mesh)
    guess, _ = gait_guess(collocation, inputs, settings)
    options = {
        "ipopt.max_iter": iterations,
        "ipopt.print_timing_statistics": "yes",
        "ipopt.print_frequency_iter": iterations,
    }
    solution, printed = quiet_solve(
        collocation, guess, options, print_level=6, stages=problem.smoothing_stages[:1]
    )
    figures = read_ipopt_output(printed)
    figures["iterations"] = solution.iterations
    figures["mesh"] = settings.mesh
    for key in TIMERS:
        figures[f"{key}_per_iteration"] = figures[f"{key}_seconds"] / max(solution.iterations, 1)
    return figures
