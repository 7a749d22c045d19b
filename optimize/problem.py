"""The co-optimization NLP: one periodic gait cycle of the closed loop by Radau collocation,
with the controller's gains, balance coefficients and reference as decision variables.

    minimise   J = w_track J_TE + w_energy J_ME
      J_TE = (1/T) ∫ Σ_j (q_j − d_j(t))² dt     deg², d the human data (not the reference)
      J_ME = (1/T) ∫ Σ_j |τ_j q̇_j| dt           W, |·| smoothed as √(·² + ε²) − ε
    over       the states at every mesh and collocation point, the controller vector c
               (Λp, Λd, Λp_u, Λd_u, θ_set, BDCs) and the reference coefficients r
    subject to the collocation equations of ẋ = rate_continuous(x, t, c, r) — the very
               function the simulation integrates in continuous mode, torques by the control
               law, contact by the Hunt–Crossley law, gait phases by the same smooth
               weights —; periodicity x(T) = x(0) except pelvis tx, which starts at 0;
               gains in [0, 10⁴]; BDCs in [0, 1], knees and swing legs 0, each phase's
               coefficients summing to 1; pelvis tilt inside the fall limits; every
               joint within REFERENCE_RMS_LIMIT (RMS over the cycle) of its reference, so
               the controller tracks what it is given; and the held-torque sampling
               bound below, so the paper's 1 kHz controller is stable with the gains.

Held-torque bound. With torques held for Δt = 1 ms, a joint under q̈ = −Λp e − Λd ė is
stable only if Λp Δt / 2 < Λd < 2 / Δt (the Jury conditions of the sampled double
integrator). The NLP keeps Λp Δt ≤ Λd ≤ HELD_DAMPING_LIMIT / Δt, and Λd_u likewise (its
balance term reaches the joints through BDCs ≤ 1); the baseline's largest Λd Δt is 1.94.

Everything that runs per collocation point is one CasADi function (state, time, c, r) →
(ẋ, integrands), generated to C with its Jacobian, compiled once (cached) and mapped over
the points; the NLP is built once from it.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..clib import compile_casadi
from ..controller.parameters import PHASES, SWING_LEG, parameter_count
from ..controller.reference import FourierGait, fourier_basis
from ..controller.simulation import TILT_LIMITS, closed_loop_functions
from ..model import GeneratedModel
from .collocation import radau

POWER_SMOOTHING = 1.0  # W, ε of the smoothed |τ q̇|
GAIN_BOUNDS = (0.0, 1e4)  # the paper's bounds on every gain
GAIN_SCALE = 1e3  # gains are optimized in units of 1000 s⁻² or s⁻¹
CONTROL_PERIOD = 1e-3  # s, the held-torque controller's period
HELD_DAMPING_LIMIT = 1.95  # largest Λd Δt (2 is the edge of stability)
REFERENCE_RMS_LIMIT = 0.8  # deg, largest RMS distance of a joint from its reference


@dataclass(frozen=True)
class Weights:
    """Objective weights: per deg² of summed mean-squared joint error, per W of mean
    absolute joint power."""

    tracking: float = 1.0
    energy: float = 0.1


@dataclass(frozen=True)
class PushScenario:
    """A push the gait must recover from: the trajectory starts on the nominal cycle at
    ``onset`` (s into the cycle, snapped to the nominal mesh), takes ``force`` (N, +
    forward, on the push point) for ``duration`` s, and must be back on the nominal cycle
    (every state but pelvis tx) ``cycles`` gait cycles later. Defaults: the paper's 150 N
    from 1.5 s (0.38 s into the second cycle) for 0.2 s."""

    force: float = 150.0
    onset: float = 0.38
    duration: float = 0.2
    cycles: int = 2


@dataclass(frozen=True)
class Layout:
    """Where each block lives in the decision vector."""

    n_state: int
    n_points: int  # mesh and collocation points, N·d + 1
    n_controller: int
    reference_shape: tuple[int, int]
    scenario_points: tuple[int, ...] = ()

    @property
    def states(self) -> slice:
        return slice(0, self.n_state * self.n_points)

    @property
    def controller(self) -> slice:
        start = self.states.stop
        return slice(start, start + self.n_controller)

    @property
    def reference(self) -> slice:
        start = self.controller.stop
        return slice(start, start + self.reference_shape[0] * self.reference_shape[1])

    def scenario(self, i: int) -> slice:
        start = self.reference.stop + self.n_state * sum(self.scenario_points[:i])
        return slice(start, start + self.n_state * self.scenario_points[i])

    @property
    def size(self) -> int:
        return self.reference.stop + self.n_state * sum(self.scenario_points)


def controller_scale(n_joints: int) -> np.ndarray:
    """Scale of each controller-vector entry (its value = scale × decision variable)."""
    scale = np.ones(parameter_count(n_joints))
    scale[:2 * n_joints + 2] = GAIN_SCALE
    scale[2 * n_joints + 2] = 0.1  # tilt set point, rad
    return scale


def bdc_index(n_joints: int, joint: int, phase: int) -> int:
    return 2 * n_joints + 3 + phase * n_joints + joint


def point_function(model: GeneratedModel, data: FourierGait, harmonics: int, period: float,
                   functions: dict[str, ca.Function]) -> ca.Function:
    """(x, t, c, r, push) → (ẋ, tracking integrand deg², power integrand W, squared
    distance of each joint from its reference deg²) at one point; push = (force N, start s,
    stop s) as in the simulation."""
    n, n_a = model.n_coordinates, len(model.actuated)
    x, t = ca.SX.sym("x", 2 * n), ca.SX.sym("t")
    c, r = ca.SX.sym("c", parameter_count(n_a)), ca.SX.sym("r", n_a, 2 * harmonics + 1)
    push = ca.SX.sym("push", 3)
    p = model.default_parameters
    rate = functions["rate_continuous"](x, t, c, r, p, push)
    tau = functions["outputs"](x, t, c, r, p, push)[0]
    d = ca.mtimes(data.select(model.actuated).coefficients,
                  fourier_basis(t, data.harmonics, data.period, ca)[0])
    error = (x[model.actuated_index] - d) * (180 / np.pi)
    own = (x[model.actuated_index] - ca.mtimes(r, fourier_basis(t, harmonics, period, ca)[0])) \
        * (180 / np.pi)
    power = tau * x[n + model.actuated_index]
    smooth_abs = ca.sqrt(power ** 2 + POWER_SMOOTHING ** 2) - POWER_SMOOTHING
    return ca.Function("collocation_point", [x, t, c, r, push],
                       [rate, ca.sumsqr(error), ca.sum1(smooth_abs), own ** 2], {"cse": True})


def compiled(function: ca.Function) -> ca.Function:
    """``function`` and its Jacobian generated to C, compiled (cached by hash), loaded."""
    library = compile_casadi([function, function.jacobian()], f"biogait_{function.name()}")
    return ca.external(function.name(), str(library))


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


class GaitProblem:
    """The NLP of one periodic gait cycle on ``mesh`` intervals of Radau ``degree``, with
    optional push-recovery ``scenarios`` sharing its controller and reference."""

    def __init__(self, model: GeneratedModel, data: FourierGait, mesh: int = 50,
                 degree: int = 3, weights: Weights = Weights(), harmonics: int = 8,
                 period: float = 1.12, compile_c: bool = True,
                 scenarios: tuple[PushScenario, ...] = ()):
        self.model, self.data, self.mesh, self.degree = model, data, mesh, degree
        self.weights, self.harmonics, self.period = weights, harmonics, period
        n, n_a = model.n_coordinates, len(model.actuated)
        self.n_joints = n_a
        h = period / mesh
        self.times, steps, derivative, w = radau_mesh(h * np.arange(mesh + 1), degree)
        self.scenarios = tuple(self._snap(s, h) for s in scenarios)
        meshes = [self._scenario_mesh(s, h) for s in self.scenarios]
        self.layout = Layout(2 * n, mesh * degree + 1, parameter_count(n_a),
                             (n_a, 2 * harmonics + 1), tuple(len(m[0]) for m in meshes))
        functions = closed_loop_functions(model, harmonics, period)
        point = point_function(model, data, harmonics, period, functions)
        self.point = compiled(point) if compile_c else point
        self.outputs = functions["outputs"]

        L = self.layout
        z = ca.MX.sym("z", L.size)
        X = ca.reshape(z[L.states], L.n_state, L.n_points)
        c = z[L.controller] * controller_scale(n_a)
        r = ca.reshape(z[L.reference], *L.reference_shape)
        no_push = ca.DM.zeros(3)
        rates, track, power, own = self.point.map(L.n_points - 1)(
            X[:, 1:], self.times[None, 1:], c, r, no_push)
        # collocation: Σ_l D[l, j] X_{k,l} = h_k ẋ_{k,j}, one sparse matrix for all intervals
        collocation = ca.mtimes(X, derivative) - ca.mtimes(rates, ca.diag(ca.DM(steps)))
        quadrature = w * steps / period  # mean over the cycle
        self.tracking = ca.mtimes(track, quadrature)
        self.energy = ca.mtimes(power, quadrature)
        objective = weights.tracking * self.tracking + weights.energy * self.energy

        tx = model.coordinates.index(model.manifest["base"]["x"])
        periodic = [i for i in range(L.n_state) if i != tx]
        equalities = [ca.vec(collocation), X[periodic, -1] - X[periodic, 0], self._bdc_sums(c)]
        self.scenario_times = []
        for i, (scenario, (times, scenario_steps, scenario_derivative)) in enumerate(
                zip(self.scenarios, meshes)):
            Y = ca.reshape(z[L.scenario(i)], L.n_state, len(times))
            push = ca.DM([scenario.force, scenario.onset,
                          scenario.onset + scenario.duration + 1e-9])
            y_rates = self.point.map(len(times) - 1)(Y[:, 1:], times[None, 1:], c, r, push)[0]
            start = self._onset_point(scenario, h)
            equalities += [ca.vec(ca.mtimes(Y, scenario_derivative)
                                  - ca.mtimes(y_rates, ca.diag(ca.DM(scenario_steps)))),
                           Y[:, 0] - X[:, start], Y[periodic, -1] - X[periodic, start]]
            self.scenario_times.append(times)
        equalities = ca.vertcat(*equalities)
        inequalities = ca.vertcat(ca.mtimes(own, quadrature), self._held_bounds(c))
        g = ca.vertcat(equalities, inequalities)
        self.n_dynamics = collocation.numel()
        n_eq, n_in = equalities.shape[0], inequalities.shape[0]
        self.g_bounds = (np.r_[np.zeros(n_eq), -np.inf * np.ones(n_in)],
                         np.r_[np.zeros(n_eq), REFERENCE_RMS_LIMIT ** 2 * np.ones(n_a),
                               np.zeros(n_in - n_a)])
        self.nlp = {"x": z, "f": objective, "g": g}
        self.terms = ca.Function("terms", [z], [self.tracking, self.energy])
        self.lbx, self.ubx = self._variable_bounds()

    def _bdc_sums(self, c):
        """Σ BDC − 1 for each phase (all four: the swing phase is the left leg's stance)."""
        n_a = self.n_joints
        return ca.vertcat(*[sum(c[bdc_index(n_a, i, j)] for i in range(n_a)) - 1
                            for j in range(len(PHASES))])

    def _onset_point(self, scenario: PushScenario, h: float) -> int:
        return round(scenario.onset / h) * self.degree

    @staticmethod
    def _snap(scenario: PushScenario, h: float) -> PushScenario:
        """The scenario with its onset moved onto the nominal mesh."""
        from dataclasses import replace

        return replace(scenario, onset=round(scenario.onset / h) * h)

    def _scenario_mesh(self, scenario: PushScenario, h: float):
        """Points, step lengths and D of a scenario: the push on whole intervals of about
        h, then uniform intervals of about h to the end of the horizon."""
        horizon = scenario.cycles * self.period
        pushed = max(1, round(scenario.duration / h))
        after = max(1, round((horizon - scenario.duration) / h))
        boundaries = scenario.onset + np.concatenate([
            np.linspace(0, scenario.duration, pushed + 1),
            np.linspace(scenario.duration, horizon, after + 1)[1:]])
        times, steps, derivative, _ = radau_mesh(boundaries, self.degree)
        return times, steps, derivative

    def _held_bounds(self, c):
        """≤ 0 rows: Λp Δt − Λd and Λd Δt − HELD_DAMPING_LIMIT per joint, and the latter
        for Λd_u."""
        n_a = self.n_joints
        kp, kd, kd_tilt = c[:n_a], c[n_a:2 * n_a], c[2 * n_a + 1]
        return ca.vertcat(kp * CONTROL_PERIOD - kd, kd * CONTROL_PERIOD - HELD_DAMPING_LIMIT,
                          kd_tilt * CONTROL_PERIOD - HELD_DAMPING_LIMIT)

    def free_bdc(self) -> np.ndarray:
        """Mask of the BDC entries that may be nonzero: hips and ankles of a leg in stance."""
        joints = self.model.actuated
        free = np.zeros((self.n_joints, len(PHASES)), dtype=bool)
        for j, phase in enumerate(PHASES):
            for i, name in enumerate(joints):
                knee = name.startswith("knee")
                swinging = phase in SWING_LEG and name.endswith(SWING_LEG[phase])
                free[i, j] = not knee and not swinging
        return free

    def _variable_bounds(self):
        L, model, n_a = self.layout, self.model, self.n_joints
        n = model.n_coordinates
        lo, hi = -np.inf * np.ones(L.size), np.inf * np.ones(L.size)
        state_lo = np.r_[-np.pi * np.ones(n), -50 * np.ones(n)]
        state_hi = np.r_[np.pi * np.ones(n), 50 * np.ones(n)]
        base = model.manifest["base"]
        tilt, tx, ty = (model.coordinates.index(base[k]) for k in ("rotation", "x", "y"))
        state_lo[tilt], state_hi[tilt] = TILT_LIMITS
        state_lo[tx], state_hi[tx] = -1.0, 5.0
        state_lo[ty], state_hi[ty] = 0.6, 1.2
        lo[L.states] = np.tile(state_lo, L.n_points)
        hi[L.states] = np.tile(state_hi, L.n_points)
        lo[tx] = hi[tx] = 0.0  # the cycle starts at pelvis tx = 0
        scale = controller_scale(n_a)
        c_lo, c_hi = np.zeros(L.n_controller), np.zeros(L.n_controller)
        c_lo[:2 * n_a + 2], c_hi[:2 * n_a + 2] = GAIN_BOUNDS
        c_lo[2 * n_a + 2], c_hi[2 * n_a + 2] = TILT_LIMITS
        free = self.free_bdc()
        for j in range(len(PHASES)):
            for i in range(n_a):
                c_hi[bdc_index(n_a, i, j)] = 1.0 if free[i, j] else 0.0
        lo[L.controller], hi[L.controller] = c_lo / scale, c_hi / scale
        lo[L.reference], hi[L.reference] = -2.0, 2.0
        for i, points in enumerate(L.scenario_points):
            lo[L.scenario(i)] = np.tile(state_lo, points)
            hi[L.scenario(i)] = np.tile(state_hi, points)
        return lo, hi

    def repeat_cycle(self, states: np.ndarray, times: np.ndarray) -> np.ndarray:
        """The cycle's states (at the points) at other times, pelvis tx advancing."""
        tx = self.model.coordinates.index(self.model.manifest["base"]["x"])
        repeated = np.array([np.interp(np.mod(times, self.period), self.times, row)
                             for row in states])
        repeated[tx] += np.floor(times / self.period) * (states[tx, -1] - states[tx, 0])
        return repeated

    def pack(self, states: np.ndarray, c: np.ndarray, reference: FourierGait,
             scenario_states: list[np.ndarray] | None = None) -> np.ndarray:
        """Decision vector from states at the points (2n × points), the controller vector,
        a reference (its actuated rows) and each scenario's states (default: the cycle
        repeated over its horizon)."""
        r = reference.select(self.model.actuated).coefficients
        if scenario_states is None:
            scenario_states = [self.repeat_cycle(states, t) for t in self.scenario_times]
        parts = [states.T.ravel(), c / controller_scale(self.n_joints), r.T.ravel()]
        return np.concatenate(parts + [y.T.ravel() for y in scenario_states])

    def unpack(self, z) -> tuple[np.ndarray, np.ndarray, FourierGait]:
        """(states 2n × points, controller vector, reference of the actuated joints)."""
        L = self.layout
        z = np.asarray(z, dtype=float).ravel()
        states = z[L.states].reshape(L.n_points, L.n_state).T
        c = z[L.controller] * controller_scale(self.n_joints)
        r = z[L.reference].reshape(L.reference_shape[1], L.reference_shape[0]).T
        return states, c, FourierGait(tuple(self.model.actuated), r, self.period)
