"""The gait the model walks with given joint motions: the base's periodic response to them.

A collocated gait satisfies the dynamics at its collocation points; between them, and most
at a contact event inside an interval (a toe leaving the ground within one of the mesh's
22 ms), the model's continuous dynamics move the base a little differently. A closed loop
that tracks the collocated gait therefore drifts from it by as much as the base does
(about half a degree at the joints for the default gait, docs/collocation.md).

Prescribing the joints' motion q_a(t) (a periodic spline) leaves the base, pelvis tilt, tx
and ty, a forced system of its own. Its periodic solution completes q_a to an exact
periodic motion of the model: the base's start (tx aside) x_u(0) such that the cycle ends
where it began, tx advanced by the cycle's stride and, on a slope, ty raised by the grade
times it. It is found by Newton's method on the simulation's one-cycle map with a
finite-difference Jacobian (five unknowns: tilt, ty and the three base rates).

The joints are prescribed through the closed loop itself (continuous mode): with the
reference q_a(t), no balance term (BDCs 0) and the start on the reference, the joint
error obeys ë + Λd ė + Λp e = 0 from e(0) = ė(0) = 0, so e ≡ 0 for any gains and the base
moves under the simulation's own integrator, contact law and ground. A controller whose
reference is derived from this gait (:mod:`.derived_reference`) then walks it to the
integration's accuracy.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ..model import GeneratedModel
from .ground import LEVEL, GroundModel
from .parameters import ControllerParameters
from .reference import SplineGait
from .simulation import CONTROL_PERIOD, ClosedLoop

NEWTON_TOLERANCE = 1e-10  # rad, m, rad/s, m/s: the largest periodicity residual accepted
NEWTON_ITERATIONS = 12
FINITE_DIFFERENCE = 1e-7  # the step of the Jacobian's columns (rad, m, rad/s, m/s)


class ExactGaitError(RuntimeError):
    """No periodic base motion was found near the start (the base falls within a cycle, or
    Newton's method did not converge)."""


@dataclass(frozen=True)
class ExactGait:
    """One cycle of an exact periodic motion: ``states`` (2n × updates + 1, SI, the model's
    coordinate order) at ``times`` = 0, Δ, ..., T (Δ = CONTROL_PERIOD); ``joints`` the
    prescribed joint motion; ``base_multipliers`` the moduli of the eigenvalues of the
    base's one-cycle map with the joints prescribed (tx excluded), ``iterations`` Newton's
    and ``residual`` its last periodicity residual."""

    model: GeneratedModel
    joints: SplineGait
    ground: GroundModel
    times: np.ndarray
    states: np.ndarray
    base_multipliers: np.ndarray
    iterations: int
    residual: float

    @property
    def period(self) -> float:
        return self.joints.period

    @property
    def start(self) -> np.ndarray:
        return self.states[:, 0].copy()

    def at(self, times) -> np.ndarray:
        """The states (2n × len(times)) at ``times`` (s) on the control grid, any cycle:
        tx advanced by the stride per cycle and ty by the grade times it."""
        times = np.asarray(times, dtype=float)
        steps = np.rint(times / CONTROL_PERIOD).astype(int)
        if np.any(np.abs(steps * CONTROL_PERIOD - times) > 1e-9):
            raise ValueError(
                f"the exact gait is sampled on the control grid only ({CONTROL_PERIOD * 1e3:g} ms)"
            )
        per_cycle = len(self.times) - 1
        cycles, index = np.divmod(steps, per_cycle)
        out = self.states[:, index].copy()
        tx, ty = self.model.forward_index, self.model.height_index
        stride = self.states[tx, -1] - self.states[tx, 0]
        out[tx] += cycles * stride
        out[ty] += cycles * stride * self.ground.grade(0.0)
        return out

    def knot_states(self, knots: int) -> np.ndarray:
        """The states at ``knots`` uniform times over the cycle from its start (2n ×
        knots), the samples :func:`~.derived_reference.derived_reference` takes."""
        return self.at(np.arange(knots) * self.period / knots)


def _base_unknowns(model: GeneratedModel) -> list[int]:
    n = model.n_coordinates
    return [
        model.tilt_index,
        model.height_index,
        n + model.tilt_index,
        n + model.forward_index,
        n + model.height_index,
    ]


def exact_gait(
    model: GeneratedModel,
    joints: SplineGait,
    base_start: np.ndarray,
    controller: ControllerParameters,
    ground: GroundModel = LEVEL,
) -> ExactGait:
    """The exact periodic motion with the joints moving as ``joints`` (a spline over the
    actuated joints, its period the cycle's, a multiple of 2 CONTROL_PERIOD) and the base
    starting near ``base_start`` (2n states, of which the base's are used). ``controller``
    gives the gains of the prescribing loop (any: the module docstring); raises
    :class:`ExactGaitError` if the base falls or Newton's method fails."""
    period = joints.period
    updates = int(round(period / CONTROL_PERIOD))
    if abs(updates * CONTROL_PERIOD - period) > 1e-9:
        raise ValueError(
            f"period {period} s is not a multiple of the control period {CONTROL_PERIOD} s"
        )
    a, n = model.actuated_index, model.n_coordinates
    loop = ClosedLoop(model, mode="continuous", ground=ground)
    prescribing = replace(controller, bdc=np.zeros_like(controller.bdc)).vector()
    start = np.asarray(base_start, dtype=float).copy()
    on_joints = joints.samples(np.zeros(1))[:, 0]
    start[a], start[[n + i for i in a]] = on_joints[: len(a)], on_joints[len(a) : 2 * len(a)]
    unknowns = _base_unknowns(model)
    tx = model.forward_index
    grade = ground.grade(0.0)

    def cycle(base: np.ndarray):
        x = start.copy()
        x[unknowns] = base
        run = loop.run(x, period + CONTROL_PERIOD, prescribing, joints, model.default_parameters)
        if run["fall_time"] is not None or run["x"].shape[1] <= updates:
            raise ExactGaitError(
                f"with the joints prescribed the base falls at {run['fall_time']} s"
            )
        states = run["x"][:, : updates + 1]
        end = states[unknowns, -1].copy()
        end[1] -= grade * (states[tx, -1] - states[tx, 0])  # ty: the rise along the slope
        return end - base, states

    base = start[unknowns].copy()
    for iteration in range(NEWTON_ITERATIONS + 1):
        residual, states = cycle(base)
        size = float(np.abs(residual).max())
        if size <= NEWTON_TOLERANCE:
            break
        if iteration == NEWTON_ITERATIONS:
            raise ExactGaitError(
                f"Newton's method left a periodicity residual of {size:.3g} "
                f"after {iteration} iterations"
            )
        jacobian = _jacobian(cycle, base, residual)
        base = base - np.linalg.solve(jacobian, residual)
    jacobian = _jacobian(cycle, base, residual)
    multipliers = np.sort(np.abs(np.linalg.eigvals(jacobian + np.eye(len(base)))))[::-1]
    return ExactGait(
        model,
        joints,
        ground,
        np.arange(updates + 1) * CONTROL_PERIOD,
        states,
        multipliers,
        iteration,
        size,
    )


def _jacobian(cycle, base: np.ndarray, residual: np.ndarray) -> np.ndarray:
    columns = []
    for j in range(len(base)):
        shifted = base.copy()
        shifted[j] += FINITE_DIFFERENCE
        columns.append((cycle(shifted)[0] - residual) / FINITE_DIFFERENCE)
    return np.column_stack(columns)
