"""The controller modes, one module each: how one control period of the closed loop is
integrated.

A mode names its integrator, its default step and two things the compiled loop asks of it:
the times in a period at which it reads the reference (``offsets``), and the state at the
period's end (``period``, an expression built from :class:`PeriodInputs`). Each module of
this package defines ``MODE``, a :class:`ControllerMode` named as the module, and
:data:`CONTROLLER_MODES` finds them: the shipped ones are :mod:`.held` (the paper's: torques
held over the period; listed first, the default) and :mod:`.continuous` (the control law at
every integration stage). A new mode is one new module here.
"""

from __future__ import annotations

import importlib
import pkgutil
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


PAPER_MODE = "held"  # the paper's mode, the default: listed first


def _discovered() -> dict[str, ControllerMode]:
    """Every module of this package's ``MODE``, by name: the paper's first, then the rest
    by name."""
    modes = {}
    for found in pkgutil.iter_modules(__path__):
        mode = importlib.import_module(f"{__name__}.{found.name}").MODE
        assert mode.name == found.name, f"{found.name}.MODE is named {mode.name!r}"
        modes[mode.name] = mode
    order = sorted(modes, key=lambda name: (name != PAPER_MODE, name))
    return {name: modes[name] for name in order}


CONTROLLER_MODES = _discovered()
