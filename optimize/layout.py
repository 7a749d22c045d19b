"""The decision vector of the gait NLP and the segments it collocates.

The order of the decision vector z (:class:`Layout`):

1. the nominal cycle's states x = (q, q̇) at every point of its mesh, point by point
   (2n each; the first boundary, then d Radau points per interval);
2. the controller vector c, scaled (:func:`~.point_functions.controller_scale`; the order
   of :class:`~biogait.controller.parameters.ParameterLayout`);
3. the reference coefficients r, column-major (the controller's rows × 2K+1);
4. each push scenario's states, point by point, after the shared c and r.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from .collocation import radau


@dataclass(frozen=True)
class Segment:
    """One collocated trajectory, the nominal cycle or a push scenario, on a Radau mesh."""

    times: np.ndarray  # s, every point: the first boundary, then d points per interval
    steps: np.ndarray  # s, the length of each collocation point's interval
    derivative: ca.DM  # X D = (h ẋ at every collocation point) for states X at the points
    quadrature: np.ndarray  # weight of each collocation point in the cycle mean (0: none)
    push: np.ndarray  # N, the push force at each collocation point

    @property
    def n_points(self) -> int:
        return len(self.times)


@dataclass(frozen=True)
class Layout:
    """Where each block lives in the decision vector: the nominal cycle's states at every
    point, the controller vector, the reference coefficients, then each scenario's states."""

    n_state: int
    n_controller: int
    coefficient_shape: tuple[int, int]
    segment_points: tuple[int, ...]  # the nominal cycle's, then each scenario's

    def states(self, i: int = 0) -> slice:
        start = 0 if i == 0 else (self.coefficients.stop
                                  + self.n_state * sum(self.segment_points[1:i]))
        return slice(start, start + self.n_state * self.segment_points[i])

    @property
    def n_points(self) -> int:
        return self.segment_points[0]

    @property
    def controller(self) -> slice:
        start = self.n_state * self.n_points
        return slice(start, start + self.n_controller)

    @property
    def coefficients(self) -> slice:
        start = self.controller.stop
        return slice(start, start + self.coefficient_shape[0] * self.coefficient_shape[1])

    @property
    def parameters(self) -> slice:
        """The controller vector and the reference coefficients, which every segment shares."""
        return slice(self.controller.start, self.coefficients.stop)

    @property
    def size(self) -> int:
        return max(self.coefficients.stop, self.states(len(self.segment_points) - 1).stop)

    def point_variables(self, i: int) -> np.ndarray:
        """Decision-vector index of each entry of (x, c, vec r) at each collocation point of
        segment i, (points − 1) × (n_state + n_controller + coefficients): the variables
        of the point Hessian, in its order."""
        k = np.arange(self.segment_points[i] - 1)[:, None]
        states = self.states(i).start + (k + 1) * self.n_state + np.arange(self.n_state)
        shared = np.r_[self.parameters]
        return np.hstack([states, np.broadcast_to(shared, (len(k), len(shared)))])


def radau_mesh(boundaries: np.ndarray, degree: int):
    """Point times (the first boundary, then d Radau points per interval, the last being
    the interval's end), each collocation point's interval length, and the sparse matrix
    D such that X D = (h ẋ at every collocation point) for states X at the points."""
    tau, D, w = radau(degree)
    h = np.diff(boundaries)
    times = np.concatenate([[boundaries[0]], (boundaries[:-1, None] + h[:, None] * tau[None, 1:])
                            .ravel()])
    n_points = len(times)
    derivative = np.zeros((n_points, n_points - 1))
    for k in range(len(h)):
        derivative[k * degree:(k + 1) * degree + 1, k * degree:(k + 1) * degree] = D[:, 1:]
    return times, np.repeat(h, degree), ca.sparsify(ca.DM(derivative)), np.tile(w, len(h))
