"""The collocated gait as the paper's Fig. 4 draws a walk: the joint angles beside the human
data, the joint moments, each foot's ground reaction force beside the typical human one, and
the pelvis tilt, over the cycle (:func:`~biogait.controller.figures.gait_cycle_figure`)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ...controller.figures import gait_cycle_figure
from .report import SAMPLE, contact_function
from .solve import GaitSolution
from .transcription import GaitCollocation


def collocated_run(collocation: GaitCollocation, solution: GaitSolution) -> dict:
    """The collocated cycle as a run of the closed loop (``t``, ``x``, ``tau``, ``f`` every
    SAMPLE s): the states by the interval polynomials, the accelerations linearly between
    the collocation points, the wrenches by the contact law, the torques by the inverse
    dynamics."""
    problem, model = collocation.problem, collocation.problem.model
    period, n = problem.period, model.n_coordinates
    t = np.arange(0.0, period, SAMPLE)
    x = collocation.interpolate(solution.states, t)
    points = np.r_[collocation.times[1:] - period, collocation.times[1:]]
    doubled = np.hstack([solution.accelerations, solution.accelerations])
    qdd = np.array([np.interp(t, points, row) for row in doubled])
    f = np.array(contact_function(model, problem.ground).map(len(t))(x[:n], x[n:])[0])
    tau = np.array(model["inverse_dynamics"](x[:n], x[n:], qdd, f, model.default_parameters))
    return {"t": t, "x": x, "tau": tau[model.actuated_index], "f": f}


def gait_figure(path: Path, collocation: GaitCollocation, solution: GaitSolution) -> None:
    """gait.png (module docstring)."""
    data = collocation.problem.data
    gait_cycle_figure(
        path,
        collocation.problem.model,
        collocated_run(collocation, solution),
        data,
        data,
        f"the collocated gait (mesh {collocation.mesh})",
    )
