"""The reference that makes the closed loop walk a given gait, for any gains and balance
coefficients.

In continuous mode the control law realizes its commanded accelerations exactly on its own
model (q̈_a = P, :mod:`.control_law`). With the reference r and the gait q* (a periodic
motion the model can walk: its base rows hold), q̈*_a = P along q* if and only if e = r − q*_a
is the periodic solution of

    ë + Λd ė + Λp e = −s Π(t) P_u(t)        per actuated joint

with Π(t) and P_u(t) the balance distribution and the balance term along q* (s =
BALANCE_SIGN; θ̃ = 0, the paper's constant set point). Each harmonic k of the right side F
gives one of e by one complex division,

    Ê_k = F̂_k / (Λp − (kω)² + i kω Λd),     ω = 2π / T

so r = q*_a + e is an explicit function of the controller. The reference is a periodic
cubic spline (:class:`~.reference.SplineGait`) through r at knots every :data:`KNOT_SPACING`:
the gait is a collocated motion, C¹ with sharp turns at heel strike and toe-off, which no
Fourier series of a few dozen harmonics holds to a hundredth of a degree, while the spline
holds it to its sampling; e, the response of a damped filter, is smooth, and its series is
taken to the knots' Nyquist rate.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from ..model import GeneratedModel
from .control_law import BALANCE_SIGN
from .ground import LEVEL, GroundModel
from .parameters import MIN_KNOTS, ControllerParameters
from .phases import phase_weights
from .reference import FourierGait, SplineGait, fourier_basis
from .simulation import point_wrenches

KNOT_SPACING = 0.002  # s, between the derived reference's knots


class DerivedReferenceError(ValueError):
    """No periodic reference exists for these gains (a joint's Λp is 0 while its balance
    term has a mean)."""


def fourier_coefficients(samples: np.ndarray, harmonics: int) -> np.ndarray:
    """Rows × (2K+1) coefficients a0, a1..aK, b1..bK of periodic ``samples`` (rows × m,
    uniform over one period, the end left out; m > 2K)."""
    samples = np.atleast_2d(samples)
    m = samples.shape[1]
    if m <= 2 * harmonics:
        raise ValueError(f"{m} samples cannot resolve {harmonics} harmonics")
    spectrum = np.fft.rfft(samples, axis=1) / m
    return np.hstack(
        [
            spectrum[:, :1].real,
            2 * spectrum[:, 1 : harmonics + 1].real,
            -2 * spectrum[:, 1 : harmonics + 1].imag,
        ]
    )


class GaitBalance:
    """What the derived reference needs of a gait, computed once: the gait's actuated
    angles, pelvis tilt and its rate, and the four phase weights Π's columns multiply, at
    its samples. :meth:`reference` then derives any controller's reference with no CasADi
    graph built (a search over controllers calls it once a candidate)."""

    def __init__(
        self, model: GeneratedModel, states: np.ndarray, period: float, ground: GroundModel = LEVEL
    ):
        """``states``: 2n × N, uniform over one ``period`` (s) from its start, the end left
        out (the knots)."""
        n = model.n_coordinates
        q, qd = ca.SX.sym("q", n), ca.SX.sym("qd", n)
        f = point_wrenches(model, q, qd, model.default_parameters, 0.0, ground)
        weights = ca.Function("weights", [q, qd], [phase_weights(model, f)])
        self.model, self.period = model, period
        self.joints = states[model.actuated_index]  # rad, actuated joints × N
        self.tilt, self.tilt_rate = states[model.tilt_index], states[n + model.tilt_index]
        self.phases = np.array(weights.map(states.shape[1])(states[:n], states[n:]))  # 4 × N
        samples = states.shape[1]
        # the Fourier basis of the correction at the knots, 2K + 1 × N
        self._knot_basis = fourier_basis(
            np.arange(samples) * period / samples, (samples - 1) // 2, period
        )[0]

    def forcing(self, controller: ControllerParameters) -> np.ndarray:
        """F(t) = −s Π(t) P_u(t) (rad/s², actuated joints × samples): the balance term the
        reference must cancel."""
        P_u = -controller.kd_tilt * self.tilt_rate - controller.kp_tilt * (
            self.tilt - controller.tilt_target
        )
        return -BALANCE_SIGN * (controller.bdc @ self.phases) * P_u

    def reference(self, controller: ControllerParameters) -> SplineGait:
        """The reference (the actuated joints' rows, a spline on the samples' times) under
        which ``controller``'s continuous closed loop walks the gait (module docstring)."""
        model, period = self.model, self.period
        samples = self.joints.shape[1]
        harmonics = (samples - 1) // 2
        forcing = fourier_coefficients(self.forcing(controller), harmonics)
        k = np.arange(harmonics + 1)[None, :] * (2 * np.pi / period)
        kp, kd = controller.kp[:, None], controller.kd[:, None]
        response = kp - k**2 + 1j * k * kd  # joints × harmonics + 1
        singular = (response[:, 0] == 0) & (forcing[:, 0] != 0)
        if np.any(singular):
            joint = model.actuated[int(np.flatnonzero(singular)[0])]
            raise DerivedReferenceError(
                f"{joint}: Λp = 0 and its balance term has a mean; "
                "no periodic reference holds the gait"
            )
        F = np.hstack(
            [forcing[:, :1], forcing[:, 1 : harmonics + 1] - 1j * forcing[:, harmonics + 1 :]]
        )
        E = np.divide(F, response, out=np.zeros_like(F), where=response != 0)
        correction = np.hstack([E[:, :1].real, E[:, 1:].real, -E[:, 1:].imag]) @ self._knot_basis
        return SplineGait.through(model.actuated, self.joints + correction, period)


def derived_reference(
    model: GeneratedModel,
    states: np.ndarray,
    period: float,
    controller: ControllerParameters,
    ground: GroundModel = LEVEL,
) -> SplineGait:
    """The reference under which ``controller``'s continuous closed loop walks the periodic
    gait sampled by ``states`` (2n × N, uniform over one ``period`` from its start, the end
    left out: the knots), on ``ground`` (:class:`GaitBalance`)."""
    return GaitBalance(model, states, period, ground).reference(controller)


def knot_count(period: float) -> int:
    """The derived reference's knots over a cycle of ``period`` s: every KNOT_SPACING."""
    return max(MIN_KNOTS, int(round(period / KNOT_SPACING)))


def truncation_error(samples: np.ndarray, harmonics: int) -> np.ndarray:
    """Each row's largest distance (same unit) between periodic ``samples`` (rows × m,
    uniform) and their Fourier series of ``harmonics`` harmonics: what a reference of that
    many harmonics cannot follow."""
    coefficients = fourier_coefficients(samples, harmonics)
    m = samples.shape[1]
    series = FourierGait(tuple(str(i) for i in range(len(samples))), coefficients, 1.0)
    return np.max(np.abs(series.sample(np.arange(m) / m) - samples), axis=1)


def following_error(
    model: GeneratedModel,
    controller: ControllerParameters,
    reference,
    gait,
    period: float,
    mode: str = "continuous",
    ground: GroundModel = LEVEL,
) -> dict[str, np.ndarray]:
    """How far ``controller``'s closed loop in ``mode``, tracking ``reference`` from the
    gait's start, strays from the gait over its first cycle: {"max", "rms"} per actuated
    joint (deg) and the fall time (None if it walked the cycle). ``gait(times)`` gives the
    gait's states (2n × len(times)) at times (s) of its cycle."""
    from .simulation import ClosedLoop

    loop = ClosedLoop(model, mode=mode, ground=ground)
    run = loop.run(
        gait(np.zeros(1))[:, 0],
        period + 1e-3,
        controller.vector(),
        reference,
        model.default_parameters,
    )
    keep = run["t"] <= period
    a = model.actuated_index
    error = np.rad2deg(np.abs(run["x"][a][:, keep] - gait(run["t"][keep])[a]))
    return {
        "max": error.max(axis=1),
        "rms": np.sqrt(np.mean(error**2, axis=1)),
        "fall_time": run["fall_time"],
    }
