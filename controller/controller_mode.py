"""The seam for a controller mode: how one control period of the closed loop is integrated.

A mode names its integrator, its default step and two things the compiled loop asks of it:
the times in a period at which it reads the reference (``offsets``), and the state at the
period's end (``period``, an expression built from :class:`PeriodInputs`). The shipped
modes are :mod:`.held_mode` (the paper's: torques held over the period) and
:mod:`.continuous_mode` (the control law at every integration stage); a new mode is a new
file like those and one entry in :data:`~.simulation.CONTROLLER_MODES`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class PeriodInputs:
    """What a mode's period builder gets, symbolic (MX) where it varies: the model and its
    closed-loop SX functions (:func:`~.simulation.closed_loop_functions`), the point
    wrenches ``wrenches(q, q̇, p, push_force)``, the step (s) and steps per period, the
    state X (x = (q, q̇)) and time T at the update, the controller vector C, the reference
    samples S (3·rows × the mode's offsets), the parameters P, the push (force N, start s,
    stop s), and ẋ and τ at the update."""

    model: object
    functions: dict
    wrenches: Callable
    step: float
    substeps: int
    X: object
    T: object
    C: object
    S: object
    P: object
    PUSH: object
    rate_now: object
    tau_now: object


@dataclass(frozen=True)
class ControllerMode:
    """One controller mode (module docstring): ``offsets(step, substeps)`` → the reference
    sample times in a period (s from the update), ``period(inputs)`` → x at its end."""

    name: str
    integrator: str  # in words, for reports
    default_step: float  # s
    offsets: Callable[[float, int], np.ndarray]
    period: Callable[[PeriodInputs], object]
