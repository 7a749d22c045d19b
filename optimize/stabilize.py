"""Orbital stability for the optimum: sequential linear cuts on the Floquet multipliers
(``biogait optimize --stabilize``).

The NLP knows nothing of stability: its periodic cycle may be an unstable orbit of the
simulation, and on mesh 50 the Radau discretization does not even see the instability
(for one optimum its multipliers were −0.95 ± 0.25i, the simulation's −4.69; mesh 100
gave −5.25). So stability is measured where it is true, on the simulation's own periodic
orbit (:func:`~biogait.controller.stability.orbit_of_period`, RK4 at 1 ms), and brought to
the NLP as linear constraints on the controller and the reference:

    |λ_i|(p₀) + ∇|λ_i|(p₀) · (p − p₀) ≤ goal        for every |λ_i| ≥ CONSIDERED × goal

(:class:`~biogait.controller.stability.MultiplierSensitivity`), with goal = max(target,
SHRINK × the largest |λ|), inside a trust region around p₀
(:meth:`~.problem.GaitProblem.confine`). The cut NLP is solved from the last optimum; the
step is kept if it succeeds and the simulation's largest multiplier fell; otherwise the
trust region halves. A step that meets its goal widens it. The optimum's J hardly moves
along the way (measured: 16.459 → 16.47 while the largest multiplier went from 4.69 to
below 1): the gains and the reference trade off with the orbit nearly unchanged, and the
multipliers vary along that trade.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..controller.stability import MultiplierSensitivity, orbit_of_period
from .guess import simulated_scenarios
from .problem import GaitProblem, ParameterCuts
from .solve import Solution, solve

STABLE_TARGET = 0.8  # the largest |λ| asked for: a perturbation shrinks to 0.8 per cycle
SHRINK = 0.75  # each step asks for this fraction of the current largest |λ|
CONSIDERED = 0.6  # multipliers above this fraction of the goal are cut too
RADIUS = (0.1, 0.01, 0.3)  # the trust region's start, smallest and largest radius
MAX_STEPS = 20
ORBIT_TOLERANCE = 1e-8  # max |P(x) − x| of an orbit found


@dataclass(frozen=True)
class Step:
    """One cut solve: the largest |λ| before and after, the goal, and the NLP's outcome."""

    before: float
    goal: float
    after: float  # inf if the simulation has no period-1 orbit there
    radius: float
    status: str
    iterations: int
    wall_time: float  # s, Ipopt
    objective: float
    kept: bool


def stabilize(problem: GaitProblem, solution: Solution, target: float = STABLE_TARGET,
              progress=print, **solve_options) -> tuple[GaitProblem, Solution, list[Step]]:
    """Cut steps (see the module docstring) from ``solution`` of ``problem`` until the
    simulation's largest Floquet multiplier is below ``target``, MAX_STEPS, or the trust
    region's smallest radius. Returns the last kept step's problem and solution (the input
    ones if none was kept) and every step. ``solve_options`` go to :func:`.solve.solve`."""
    model = problem.model
    c, reference = solution.controller.vector(), solution.controller.reference
    orbit = _orbit_near(model, solution)
    if orbit is None:
        progress("stabilize: the simulation has no period-1 orbit next to the collocated "
                 "cycle; nothing to cut")
        return problem, solution, []
    sensitivity = MultiplierSensitivity(model, reference)
    radius, steps = RADIUS[0], []
    while len(steps) < MAX_STEPS and radius >= RADIUS[1]:
        largest = float(np.abs(orbit.multipliers[0]))
        if largest <= target:
            break
        goal = max(target * 0.95, SHRINK * largest)
        r = reference.select(model.actuated).coefficients
        gradient = sensitivity(orbit, c, r, lowest=CONSIDERED * goal)
        cuts = ParameterCuts(gradient.gradients, np.r_[c, r.ravel(order="F")],
                             goal - gradient.moduli)
        staged = problem.alike(scenarios=problem.scenarios, cuts=cuts)
        staged.confine(c, reference, radius)
        scenario_guesses = (simulated_scenarios(staged, c, reference, solution.states)
                            if staged.scenarios else None)
        result = solve(staged, staged.pack(solution.states, c, reference, scenario_guesses),
                       **solve_options)
        moved = _orbit_near(model, result, orbit.states[0])
        after = float(np.abs(moved.multipliers[0])) if moved is not None else np.inf
        kept = result.success and after < largest
        steps.append(Step(largest, goal, after, radius, result.status, result.iterations,
                          result.wall_time, result.objective, kept))
        progress(f"stabilize step {len(steps)}: largest |multiplier| {largest:.3f} -> "
                 f"{after:.3f} (goal {goal:.3f}, trust radius {radius:.3g}); {result.status}, "
                 f"{result.iterations} iterations, J = {result.objective:.5g}"
                 + ("" if kept else "; step rejected"))
        if kept:
            problem, solution, orbit = staged, result, moved
            c, reference = result.controller.vector(), result.controller.reference
            if after <= goal * 1.1:
                radius = min(radius * 1.5, RADIUS[2])
        else:
            radius *= 0.5
    return problem, solution, steps


def _orbit_near(model, solution: Solution, *starts):
    """The simulation's period-1 orbit by Newton from the collocated cycle's start, else
    from each of ``starts``; None if none converges."""
    c, reference = solution.controller.vector(), solution.controller.reference
    for start in (solution.states[:, 0], *starts):
        orbit = orbit_of_period(model, start, c, reference, 1)
        if orbit is not None and orbit.residual <= ORBIT_TOLERANCE:
            return orbit
    return None
