"""Initial guesses for the gait NLP: a cycle of the closed loop itself.

The baseline controller on the consistent reference walks, though not exactly periodically;
one of its later cycles, simulated in continuous mode (the NLP's dynamics), sampled at the
NLP's points and shifted to start at pelvis tx = 0, is the default guess.
"""

from __future__ import annotations

import numpy as np

from ..controller.ground import LEVEL, GroundModel
from ..controller.reference import FourierGait
from ..controller.simulation import ClosedLoop, Push
from .defaults import GUESS_CYCLE
from .problem import GaitProblem


def simulated_cycle(problem: GaitProblem, c: np.ndarray, reference: FourierGait,
                    start: np.ndarray, cycle: int = GUESS_CYCLE,
                    ground: GroundModel = LEVEL) -> np.ndarray:
    """States at the problem's points (2n × points): cycle ``cycle`` of a continuous-mode
    simulation tracking ``reference``, started from the state ``start`` at t = 0 on
    ``ground`` (the one ``start`` stands on), then raised along the problem's ground by
    the difference of their grades times the advance. Raises ValueError if the simulation
    falls first (then it is no guess)."""
    model, period = problem.model, problem.period
    loop = ClosedLoop(model, problem.harmonics, period, mode="continuous", ground=ground)
    run = loop.run(start, (cycle + 1) * period, c, reference, model.default_parameters)
    if run["fall_time"] is not None:
        raise ValueError(f"the guess's simulation fell at {run['fall_time']:.3f} s, before "
                         f"its cycle {cycle}")
    times = cycle * period + problem.times
    t, x = run["t"], run["x"]
    states = np.array([np.interp(times, t, row) for row in x])
    tx = model.forward_index
    states[tx] -= states[tx, 0]
    states[model.height_index] += (problem.ground.grade(0.0) - ground.grade(0.0)) * states[tx]
    return states


def simulated_scenarios(problem: GaitProblem, c: np.ndarray, reference: FourierGait,
                        states: np.ndarray) -> list[np.ndarray]:
    """A guess for each push scenario: the continuous-mode simulation of the push from the
    nominal cycle's state at the onset, sampled at the scenario's points; after a fall,
    the nominal cycle repeated (the simulation is then no guide)."""
    model, period = problem.model, problem.period
    loop = ClosedLoop(model, problem.harmonics, period, mode="continuous")
    guesses = []
    for scenario, times in zip(problem.scenarios, problem.scenario_times):
        start = int(np.argmin(np.abs(problem.times - scenario.onset)))
        repeated = problem.repeat_cycle(states, times)
        run = loop.run(states[:, start], times[-1] - times[0] + 1e-3, c, reference,
                       model.default_parameters,
                       Push(scenario.force, scenario.onset, scenario.duration),
                       start_time=times[0])
        t, x = run["t"], run["x"]
        simulated = np.array([np.interp(times, t, row) for row in x])
        valid = times <= (run["fall_time"] if run["fall_time"] is not None else np.inf) - 0.05
        guesses.append(np.where(valid[None, :], simulated, repeated))
    return guesses
