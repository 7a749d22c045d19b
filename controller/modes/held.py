"""The paper's controller mode: the torques computed at each 1 ms update are held over the
period, and the plant between updates is integrated by Rodas3 (:mod:`..rosenbrock`).

The default step is the control period, the longest a period takes: halving it changes
nothing a user of the results sees (tests/test_simulation_convergence.py,
docs/performance.md). RK4 would need 0.2 ms here: with torques held, the stiff contact is
not cancelled between updates.
"""

from __future__ import annotations

import numpy as np

from ..rosenbrock import rodas3_period
from . import ControllerMode, PeriodInputs


def _held_period(i: PeriodInputs):
    """Rodas3 steps under the torques of the update, from its ẋ."""
    return rodas3_period(i.model, i.functions["rate_held"], i.wrenches, i.step, i.substeps)(
        i.X, i.T, i.tau_now, i.P, i.PUSH, i.rate_now
    )


MODE = ControllerMode("held", "Rodas3", 1e-3, lambda step, substeps: np.zeros(1), _held_period)
