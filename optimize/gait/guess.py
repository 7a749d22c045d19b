"""Starting points for the gait problem: a cycle of a controller's own walk, or the data.

The default is cycle :data:`GUESS_CYCLE` of the baseline controller walking in continuous
mode on the problem's ground (the reference it tracks and its start state as ``biogait
simulate`` takes them): its states at the collocation's points, shifted to start at pelvis
tx = 0, and its accelerations there (the closed loop's own q̈). The walk is not exactly
periodic; the solve makes it so. The other start, :func:`data_cycle`, is the human data's
joint angles on the base motion of a reference of every coordinate: no dynamics in it.
"""

from __future__ import annotations

import numpy as np

from ...controller.parameters import ControllerParameters
from ...controller.reference import Reference
from ...controller.simulation import ClosedLoop, closed_loop_functions, reference_samples
from ..defaults import GUESS_CYCLE
from .problem import GaitProblem


class GuessError(ValueError):
    """The walk that should give the guess falls before the cycle."""


def walked_cycle(
    problem: GaitProblem,
    points: np.ndarray,
    controller: ControllerParameters,
    reference: Reference,
    start: np.ndarray,
    cycle: int = GUESS_CYCLE,
) -> tuple[np.ndarray, np.ndarray]:
    """(states 2n × points, accelerations n × points − 1): cycle ``cycle`` of
    ``controller``'s continuous-mode walk tracking ``reference`` from ``start``, on the
    problem's model and ground, at the collocation's ``points`` (s into the cycle)."""
    model, period = problem.model, problem.period
    loop = ClosedLoop(model, mode="continuous", ground=problem.ground)
    c, p = controller.vector(), model.default_parameters
    run = loop.run(start, (cycle + 1) * period + 1e-3, c, reference, p)
    if run["fall_time"] is not None:
        raise GuessError(
            f"the guess's walk fell at {run['fall_time']:.3f} s, before its cycle {cycle}"
        )
    times = cycle * period + np.asarray(points)
    states = np.array([np.interp(times, run["t"], row) for row in run["x"]])
    rate = closed_loop_functions(model, problem.ground)["rate_sampled"]
    samples = reference_samples(reference.controller_rows(model.actuated), times[1:])
    n = model.n_coordinates
    accelerations = np.array(
        rate.map(len(times) - 1)(states[:, 1:], times[None, 1:], c, samples, p, np.zeros(3))
    )[n:]
    states[model.forward_index] -= states[model.forward_index, 0]
    return states, accelerations


def data_cycle(
    problem: GaitProblem, points: np.ndarray, base: Reference
) -> tuple[np.ndarray, np.ndarray]:
    """(states 2n × points, accelerations n × points − 1): the problem's human data for the
    actuated joints and ``base`` (a reference of every coordinate, the shipped model's
    consistent one) for the pelvis, with their time derivatives, at ``points`` (s into the
    cycle), pelvis tx from 0."""
    model = problem.model
    rows = {
        coordinate: (problem.data if coordinate in model.actuated else base)
        for coordinate in model.coordinates
    }
    # each coordinate's value, rate and acceleration at the points: n × 3 × points
    samples = np.array([rows[c].select([c]).samples(points) for c in model.coordinates])
    q, qd, qdd = (samples[:, k].copy() for k in range(3))
    q[model.forward_index] -= q[model.forward_index, 0]
    return np.vstack([q, qd]), qdd[:, 1:]


def perturbed(
    states: np.ndarray, accelerations: np.ndarray, size: float = 0.02, seed: int = 0
) -> tuple[np.ndarray, np.ndarray]:
    """A guess with every joint angle and rate moved by a smooth periodic random wave of
    about ``size`` (rad, rad/s ×10) — another start for the same problem."""
    rng = np.random.default_rng(seed)
    points = states.shape[1]
    phase = np.linspace(0, 2 * np.pi, points)
    waves = (
        sum(
            rng.normal(size=(states.shape[0], 1))
            * np.sin(k * phase[None, :] + rng.uniform(0, 2 * np.pi))
            for k in (1, 2, 3)
        )
        / 3
    )
    moved = (
        states
        + size
        * waves
        * np.where(np.arange(states.shape[0]) < states.shape[0] // 2, 1.0, 10.0)[:, None]
    )
    return moved, accelerations
