"""The collocation's discretization error at an optimum: by refining the mesh, and against
the simulation.

The optimum's controller and reference are held fixed, and its periodic cycle is
collocated again on a mesh ``factor`` times finer, started from the cycle itself (a few
Ipopt iterations; the status says if the finer mesh has no cycle near it). How far the
refined cycle lies from the collocated one (deg, joints and pelvis tilt), and how much J
changes, say how well the mesh resolves the optimum: the simulation, whose RK4 step is
converged, follows the refined cycle. :func:`simulated_difference` compares the cycle with
the simulation itself.
"""

from __future__ import annotations

import numpy as np

from ..controller.simulation import ClosedLoop
from .defaults import HELD_PIVTOL
from .problem import GaitProblem
from .solve import Solution, solve

# The refined cycle starts next to the collocated one and converges in a few Newton-like
# steps (4-7 measured); not within this many, it is reported as not found.
MAX_ITERATIONS = 100
# The held controller's cycle is a square system: MUMPS pivots for accuracy (HELD_PIVTOL).
REFINE_OPTIONS = {"ipopt.max_iter": MAX_ITERATIONS, "ipopt.mumps_pivtol": HELD_PIVTOL}


def refined_cycle(problem: GaitProblem, solution: Solution, factor: int = 2) -> dict:
    """The check above for a nominal ``solution`` of ``problem`` (its scenarios are left
    out); a dict for metrics.json."""
    refined = problem.alike(mesh=factor * problem.mesh)
    c, reference = solution.controller.vector(), solution.controller.reference
    refined.hold_controller(c, reference)
    guess = refined.pack(problem.repeat_cycle(solution.states, refined.times), c, reference)
    result = solve(refined, guess, print_level=0, template=solution.controller,
                   options=REFINE_OPTIONS)
    model = problem.model
    tilt = model.tilt_index
    rows = list(model.actuated_index) + [tilt]
    apart = np.rad2deg(np.abs(refined.repeat_cycle(result.states, problem.times)
                              - solution.states)[rows]).max(axis=1)
    names = list(model.actuated) + [model.coordinates[tilt]]
    return {"mesh": refined.mesh, "status": result.status, "iterations": result.iterations,
            "objective": result.objective, "tracking_deg2": result.tracking,
            "energy_W": result.energy, "contact_bw2": result.contact,
            "objective_change": (result.objective - solution.objective) / solution.objective,
            "largest_difference_deg": dict(zip(names, apart.round(4).tolist()))}


def simulated_difference(problem: GaitProblem, solution: Solution, start: np.ndarray) -> dict:
    """Largest |simulated − collocated| angle (deg) per joint and in pelvis tilt over one
    cycle: the optimum's controller simulated in continuous mode from ``start`` (the
    state ``biogait simulate`` starts from), compared at the collocation points."""
    model, c = problem.model, solution.controller.vector()
    reference = solution.controller.reference
    loop = ClosedLoop(model, problem.harmonics, problem.period, mode="continuous",
                      ground=problem.ground)
    run = loop.run(start, problem.period + 2 * loop.control_period, c, reference,
                   model.default_parameters)
    if run["fall_time"] is not None:
        return {"fell_at": run["fall_time"]}
    simulated = np.array([np.interp(problem.times, run["t"], row) for row in run["x"]])
    tilt = model.tilt_index
    rows = list(model.actuated_index) + [tilt]
    apart = np.rad2deg(np.abs(simulated - solution.states)[rows]).max(axis=1)
    return dict(zip(list(model.actuated) + [model.coordinates[tilt]], apart.round(4).tolist()))
