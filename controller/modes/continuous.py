"""The continuous controller mode: the control law evaluated at every stage of RK4 steps
(the collocation's dynamics), the reference read at each stage's time.

The default step is the 1 ms control period: RK4 is stable there for the shipped
controllers' bandwidths, and halving it changes nothing a user of the results sees
(tests/test_simulation_convergence.py, docs/performance.md).
"""

from __future__ import annotations

import numpy as np

from . import ControllerMode, PeriodInputs


def _stage_offsets(step: float, substeps: int) -> np.ndarray:
    """Every RK4 stage's time from the update, t + j·step/2 for j = 0 … 2·substeps."""
    return step / 2 * np.arange(2 * substeps + 1)


def _continuous_period(i: PeriodInputs):
    """RK4 steps of the closed loop, its first stage the update's ẋ."""
    rate, state, h = i.functions["rate_sampled"], i.X, i.step
    for s in range(i.substeps):
        time = i.T + s * h
        start, middle, end = i.S[:, 2 * s], i.S[:, 2 * s + 1], i.S[:, 2 * s + 2]
        k1 = i.rate_now if s == 0 else rate(state, time, i.C, start, i.P, i.PUSH)
        k2 = rate(state + h / 2 * k1, time + h / 2, i.C, middle, i.P, i.PUSH)
        k3 = rate(state + h / 2 * k2, time + h / 2, i.C, middle, i.P, i.PUSH)
        k4 = rate(state + h * k3, time + h, i.C, end, i.P, i.PUSH)
        state = state + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return state


MODE = ControllerMode("continuous", "RK4", 1e-3, _stage_offsets, _continuous_period)
