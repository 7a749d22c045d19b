"""The co-optimization NLP: one periodic gait cycle of the closed loop by Radau collocation,
with the controller's gains, balance coefficients and reference as decision variables.

    minimise   J + ρ ‖(c − c₀) / s‖²,   J = w_track J_TE + w_energy J_ME
      J_TE = (1/T) ∫ Σ_j (q_j − d_j(t))² dt     deg², d the human data (not the reference)
      J_ME = (1/T) ∫ Σ_j |τ_j q̇_j| dt           W, |·| smoothed as √(·² + ε²) − ε
      ρ ‖(c − c₀) / s‖²: with a ``prior`` controller c₀ only (the start controller in
               ``biogait optimize``), ρ = REGULARIZATION, s = controller_scale (gains in
               units of 1000, θ_set of 0.1 rad, BDCs 1). The cycle leaves most joint gains
               and, with Λp_u = 0, the tilt set point undetermined: without the term the
               optimum is not isolated, and Ipopt crawls along those directions.
    over       the states at every mesh and collocation point, the controller vector c
               (Λp, Λd, Λp_u, Λd_u, θ_set, BDCs) and the reference coefficients r (the
               joints', and θ̃ of the tilt reference with ``balance_gains``; else θ̃ = 0)
    subject to the collocation equations of ẋ = rate_continuous(x, t, c, r) — the very
               function the simulation integrates in continuous mode, torques by the control
               law, contact by the Hunt–Crossley law, gait phases by the same smooth
               weights —; periodicity x(T) = x(0) except pelvis tx, which starts at 0;
               gains in [0, 10⁴]; BDCs in [0, 1], knees and swing legs 0, each phase's
               coefficients summing to 1; pelvis tilt inside the fall limits; every
               joint within REFERENCE_RMS_LIMIT (RMS over the cycle) of its reference, so
               the controller tracks what it is given; and the held-torque sampling
               bound (:mod:`.held_bound`), so the paper's 1 kHz controller is stable with
               the gains.

Held-torque bound: :mod:`.held_bound` (the Jury conditions of the gains sampled at 1 kHz).
The problem's terms, apart from their transcription here: :mod:`.terms` (the weights, the
push scenarios, the parameter cuts and the trust region's box).

Compiled parts. Everything nonlinear happens per collocation point, in three CasADi
functions built once (:class:`~.point_functions.PointFunctions`), generated to C, compiled
once (cached by hash) and mapped over the points: the point's (ẋ, integrands), with its
Jacobian for CasADi's objective gradient; the Jacobian of what the constraints use of it,
scattered into Ipopt's ``jac_g`` (:meth:`GaitProblem.jacobian_function`,
:mod:`.derivatives`); and the Hessian of the point's share of the Lagrangian (about 8 MB of
C, compiled at -O1), summed into Ipopt's ``hess_lag``
(:meth:`GaitProblem.hessian_function`). The NLP is built once.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from ..controller.control_law import reference_rows
from ..controller.parameters import GAIN_BOUNDS, PHASES, ParameterLayout, carries_balance
from ..controller.reference import RAW_PERIOD, TILT_OSCILLATION, FourierGait
from ..controller.ground import LEVEL, GroundModel
from ..controller.simulation import TILT_LIMITS, closed_loop_functions
from ..model import GeneratedModel
from .derivatives import assemble_hessian, assemble_jacobian
from .held_bound import held_bound_rows
from .layout import Layout, Segment, radau_mesh
from .point_functions import PointFunctions, controller_scale
from .terms import (CONFINE_BDC, CONFINE_COEFFICIENT, CONFINE_GAIN_FLOOR, CONFINE_TILT,
                    REFERENCE_RMS_LIMIT, REGULARIZATION, ParameterCuts, PushScenario, Weights)


class GaitProblem:
    """The NLP of one periodic gait cycle on ``mesh`` intervals of Radau ``degree``, with
    optional push-recovery ``scenarios`` sharing its controller and reference.
    ``balance_gains`` (Λp_u s⁻², Λd_u s⁻¹): the tilt gains held at these values and the
    tilt reference's oscillation θ̃ free (:mod:`.balance`); by default the tilt gains are
    free and θ̃ = 0, the paper's constant set point. ``tilt_band`` (rad): the range of
    the nominal cycle's pelvis tilt (default the fall limits; push scenarios keep those),
    a margin for pushes. ``held_gains``: the 14 gains (Λp, Λd of the joints, Λp_u, Λd_u;
    s⁻², s⁻¹) held at these values, e.g. gains tuned for pushes, so that only the BDCs,
    θ_set and the reference are optimized (``balance_gains`` still set the tilt gains).
    ``prior``: a controller vector (physical units) that the objective's regularization
    pulls towards (module docstring); None, no regularization. ``ground``: what the feet
    meet, level (the default) or a slope (:mod:`~biogait.controller.ground`), on which
    periodicity raises pelvis ty by the grade times the cycle's advance."""

    regularization = REGULARIZATION  # ρ of the objective's prior term

    def __init__(self, model: GeneratedModel, data: FourierGait, mesh: int = 50,
                 degree: int = 3, weights: Weights = Weights(), harmonics: int = 8,
                 period: float = RAW_PERIOD, compile_c: bool = True,
                 scenarios: tuple[PushScenario, ...] = (),
                 point_functions: PointFunctions | None = None,
                 cuts: ParameterCuts | None = None,
                 balance_gains: tuple[float, float] | None = None,
                 tilt_band: tuple[float, float] = TILT_LIMITS,
                 held_gains: np.ndarray | None = None, prior: np.ndarray | None = None,
                 ground: GroundModel = LEVEL):
        if not ground.periodic:
            raise ValueError(f"ground {ground.spec}: no periodic gait repeats on it (a "
                             "periodic cycle needs level ground or a slope)")
        self.model, self.data, self.mesh, self.degree = model, data, mesh, degree
        self.cuts, self.balance_gains = cuts, balance_gains
        self.tilt_band, self.held_gains, self.ground = tilt_band, held_gains, ground
        self.prior = None if prior is None else np.asarray(prior, dtype=float)
        self.weights, self.harmonics, self.period = weights, harmonics, period
        self.compile_c = compile_c
        n, n_a = model.n_coordinates, len(model.actuated)
        self.n_joints = n_a
        h = period / mesh
        self.scenarios = tuple(self._snap(s, h) for s in scenarios)
        self.segments = [self._segment(h * np.arange(mesh + 1), objective=True)] + [
            self._segment(self._scenario_boundaries(s, h), push=s) for s in self.scenarios]
        self.times = self.segments[0].times
        self.scenario_times = [segment.times for segment in self.segments[1:]]
        tilt_reference = balance_gains is not None
        self.reference_names = tuple(model.actuated) + ((TILT_OSCILLATION,) if tilt_reference
                                                        else ())
        self.layout = Layout(2 * n, ParameterLayout(n_a).size,
                             (len(self.reference_names), 2 * harmonics + 1),
                             tuple(segment.n_points for segment in self.segments))
        if point_functions is None or point_functions.tilt_reference != tilt_reference \
                or point_functions.ground != ground:
            point_functions = PointFunctions(model, data, harmonics, period, compile_c,
                                             tilt_reference, ground)
        self.point_functions = point_functions
        self.point = self.point_functions.point
        self.outputs = closed_loop_functions(model, harmonics, period, ground)["outputs"]
        self._hessian = self._jacobian = None

        L = self.layout
        z = ca.MX.sym("z", L.size)
        c, r = z[L.controller], ca.reshape(z[L.coefficients], *L.coefficient_shape)
        outputs = [self.point.map(segment.n_points - 1)(
            self.segment_states(z, i)[:, 1:], segment.times[None, 1:], c, r, segment.push[None, :])
            for i, segment in enumerate(self.segments)]
        quadrature = self.segments[0].quadrature
        self.tracking = ca.mtimes(outputs[0][1], quadrature)
        self.energy = ca.mtimes(outputs[0][2], quadrature)
        self.contact = ca.mtimes(outputs[0][4], quadrature)
        # g is linear in z and in the point outputs it uses (each segment's rates, the
        # nominal cycle's squared reference distances): built once over placeholders
        self.placeholders = [ca.MX.sym(f"rates_{i}", L.n_state, segment.n_points - 1)
                              for i, segment in enumerate(self.segments)] + [
            ca.MX.sym("own", n_a, self.segments[0].n_points - 1)]
        self.linear_g = self._constraints(z, self.placeholders[:-1], self.placeholders[-1])
        constraints = ca.Function("constraints", [z] + self.placeholders, [self.linear_g])
        g = constraints(z, *[output[0] for output in outputs], outputs[0][3])
        objective = weights.objective(self.tracking, self.energy, self.contact)
        if self.prior is not None:
            objective += REGULARIZATION * ca.sumsqr(
                z[L.controller] - self.prior / controller_scale(n_a))
        self.nlp = {"x": z, "f": objective, "g": g}
        self.terms = ca.Function("terms", [z], [self.tracking, self.energy, self.contact])
        self.lbx, self.ubx = self._variable_bounds()

    def _constraints(self, z, rates: list, own):
        """g from the decision vector and the point outputs (``rates`` per segment, ``own``
        of the nominal cycle); sets the bounds and the rows of each block."""
        L, model, n_a = self.layout, self.model, self.n_joints
        h = self.period / self.mesh
        c = z[L.controller] * controller_scale(n_a)
        rows = {}  # name → rows of g: the derivatives' and warm starts' multipliers
        blocks, lower, upper = [], [], []

        def add(name, expression, low=0.0, high=0.0):
            start = sum(block.numel() for block in blocks)
            rows[name] = slice(start, start + expression.numel())
            blocks.append(ca.vec(expression))
            lower.append(np.broadcast_to(low, (expression.numel(),)))
            upper.append(np.broadcast_to(high, (expression.numel(),)))

        tx, ty = model.forward_index, model.height_index
        periodic = [i for i in range(L.n_state) if i != tx]
        X = self.segment_states(z, 0)
        gap = X[periodic, -1] - X[periodic, 0]
        grade = self.ground.grade(0.0)
        if grade:  # on a slope the cycle repeats raised by grade × its step length
            row = periodic.index(ty)
            gap = ca.vertcat(gap[:row], gap[row] - grade * (X[tx, -1] - X[tx, 0]),
                             gap[row + 1:])
        for i, segment in enumerate(self.segments):
            Y = self.segment_states(z, i)
            # collocation: Σ_l D[l, j] Y_{k,l} = h_k ẋ_{k,j}, one sparse matrix for all
            add(("collocation", i), ca.mtimes(Y, segment.derivative)
                - ca.mtimes(rates[i], ca.diag(ca.DM(segment.steps))))
            if i == 0:
                add("periodic", gap)
            else:
                scenario = self.scenarios[i - 1]
                start = self._onset_point(scenario, h)
                band = self._recovery_band(scenario)[periodic]
                add(("start", i), Y[:, 0] - X[:, start])
                add(("end", i), Y[periodic, -1] - X[periodic, start], -band, band)
        add("bdc sums", self._bdc_sums(c))
        self.n_dynamics = rows[("collocation", 0)].stop
        add("own", ca.mtimes(own, self.segments[0].quadrature), -np.inf,
            REFERENCE_RMS_LIMIT ** 2)
        add("held", held_bound_rows(c, n_a), -np.inf)
        if self.cuts is not None:
            p = ca.vertcat(c, z[L.coefficients])
            add("cuts", ca.mtimes(ca.DM(self.cuts.rows), p - ca.DM(self.cuts.at)), -np.inf,
                self.cuts.upper)
        self.rows = rows
        self.g_bounds = (np.concatenate(lower), np.concatenate(upper))
        return ca.vertcat(*blocks)

    def _recovery_band(self, scenario: PushScenario) -> np.ndarray:
        """How far from the nominal cycle each state may end a scenario: the scenario's
        band for coordinates (rad, m) and ten times it for speeds (per s)."""
        n = self.model.n_coordinates
        return np.r_[np.full(n, scenario.band), np.full(n, 10 * scenario.band)]

    def jacobian_function(self) -> ca.Function:
        """Ipopt's ``jac_g`` (x, p) → (g, ∂g/∂x): the constant Jacobian of g's linear form
        plus its placeholders' Jacobian times the point Jacobians (generated C), mapped
        over the points and scattered into place. CasADi's own forward sweeps through the
        mapped points cost about half of each L-BFGS iteration (measured)."""
        if self._jacobian is None:
            self._jacobian = assemble_jacobian(self)
        return self._jacobian

    def segment_states(self, z, i: int):
        return ca.reshape(z[self.layout.states(i)], self.layout.n_state,
                          self.layout.segment_points[i])

    def _segment(self, boundaries: np.ndarray, objective: bool = False,
                 push: PushScenario | None = None) -> Segment:
        times, steps, derivative, w = radau_mesh(boundaries, self.degree)
        points = times[1:]
        force = np.zeros(len(points)) if push is None else push.force * (
            (points >= push.onset) & (points < push.onset + push.duration + 1e-9))
        return Segment(times, steps, derivative,
                       w * steps / self.period if objective else np.zeros(len(points)),
                       force)

    def hessian_function(self) -> ca.Function:
        """Ipopt's ``hess_lag`` (x, p, lam_f, lam_g) → triu ∇²(lam_f f + lam_g·g): the
        point Hessians (generated C, compiled once), mapped over every collocation point
        and summed into the NLP's sparsity; the other constraints are linear."""
        if self._hessian is None:
            self._hessian = assemble_hessian(self)
        return self._hessian

    def _bdc_sums(self, c):
        """Σ BDC − 1 for each phase (all four: the swing phase is the left leg's stance)."""
        n_a, layout = self.n_joints, ParameterLayout(self.n_joints)
        return ca.vertcat(*[sum(c[layout.bdc_index(i, j)] for i in range(n_a)) - 1
                            for j in range(len(PHASES))])

    def _onset_point(self, scenario: PushScenario, h: float) -> int:
        return round(scenario.onset / h) * self.degree

    @staticmethod
    def _snap(scenario: PushScenario, h: float) -> PushScenario:
        """The scenario with its onset moved onto the nominal mesh."""
        from dataclasses import replace

        return replace(scenario, onset=round(scenario.onset / h) * h)

    def _scenario_boundaries(self, scenario: PushScenario, h: float) -> np.ndarray:
        """Mesh of a scenario: the push on whole intervals of about h, then uniform
        intervals of about h to the end of the horizon."""
        horizon = scenario.cycles * self.period
        pushed = max(1, round(scenario.duration / h))
        after = max(1, round((horizon - scenario.duration) / h))
        return scenario.onset + np.concatenate([
            np.linspace(0, scenario.duration, pushed + 1),
            np.linspace(scenario.duration, horizon, after + 1)[1:]])

    def free_bdc(self) -> np.ndarray:
        """Mask of the BDC entries that may be nonzero: hips and ankles of a leg in stance."""
        joints = self.model.actuated
        free = np.zeros((self.n_joints, len(PHASES)), dtype=bool)
        for j, phase in enumerate(PHASES):
            for i, name in enumerate(joints):
                free[i, j] = carries_balance(name, phase)
        return free

    def _variable_bounds(self):
        L, model, n_a = self.layout, self.model, self.n_joints
        n = model.n_coordinates
        lo, hi = -np.inf * np.ones(L.size), np.inf * np.ones(L.size)
        state_lo = np.r_[-np.pi * np.ones(n), -50 * np.ones(n)]
        state_hi = np.r_[np.pi * np.ones(n), 50 * np.ones(n)]
        tilt, tx, ty = model.tilt_index, model.forward_index, model.height_index
        state_lo[tilt], state_hi[tilt] = TILT_LIMITS
        state_lo[tx], state_hi[tx] = -1.0, 5.0
        state_lo[ty], state_hi[ty] = 0.6, 1.2
        for i, points in enumerate(L.segment_points):
            lo[L.states(i)] = np.tile(state_lo, points)
            hi[L.states(i)] = np.tile(state_hi, points)
        lo[L.states(0)][tilt::2 * n] = self.tilt_band[0]
        hi[L.states(0)][tilt::2 * n] = self.tilt_band[1]
        lo[tx] = hi[tx] = 0.0  # the cycle starts at pelvis tx = 0
        scale = controller_scale(n_a)
        c_lo, c_hi = np.zeros(L.n_controller), np.zeros(L.n_controller)
        layout = ParameterLayout(n_a)
        c_lo[layout.gains], c_hi[layout.gains] = GAIN_BOUNDS
        c_lo[layout.tilt_target], c_hi[layout.tilt_target] = TILT_LIMITS
        if self.held_gains is not None:
            c_lo[layout.gains] = c_hi[layout.gains] = self.held_gains
        if self.balance_gains is not None:
            c_lo[layout.tilt_gains] = c_hi[layout.tilt_gains] = self.balance_gains
        free = self.free_bdc()
        for j in range(len(PHASES)):
            for i in range(n_a):
                c_hi[layout.bdc_index(i, j)] = 1.0 if free[i, j] else 0.0
        lo[L.controller], hi[L.controller] = c_lo / scale, c_hi / scale
        coefficient_lo = np.full(L.coefficient_shape, -2.0)
        coefficient_hi = np.full(L.coefficient_shape, 2.0)
        if self.balance_gains is not None:  # θ̃'s mean is θ_set's
            coefficient_lo[-1, 0] = coefficient_hi[-1, 0] = 0.0
        lo[L.coefficients] = coefficient_lo.T.ravel()
        hi[L.coefficients] = coefficient_hi.T.ravel()
        return lo, hi

    def alike(self, mesh: int | None = None, scenarios: tuple[PushScenario, ...] = (),
              cuts: ParameterCuts | None = None,
              balance_gains: tuple[float, float] | None = None) -> "GaitProblem":
        """The same problem on another ``mesh`` (default: this one), with other push
        ``scenarios`` and ``cuts`` (default: none) and held ``balance_gains`` (default:
        this one's), sharing this one's compiled point functions."""
        return GaitProblem(self.model, self.data, mesh=mesh or self.mesh, degree=self.degree,
                           weights=self.weights, harmonics=self.harmonics,
                           period=self.period, compile_c=self.compile_c,
                           scenarios=scenarios, point_functions=self.point_functions,
                           cuts=cuts, balance_gains=balance_gains or self.balance_gains,
                           tilt_band=self.tilt_band, held_gains=self.held_gains,
                           prior=self.prior, ground=self.ground)

    def confine(self, c: np.ndarray, reference: FourierGait, radius: float):
        """Narrow the bounds of the controller vector and the reference coefficients to a
        box around these values, ``radius`` times the CONFINE_* widths (a trust region;
        radius 0 fixes them)."""
        L, n_a = self.layout, self.n_joints
        layout = ParameterLayout(n_a)
        controller_width = np.r_[np.maximum(np.abs(c[layout.gains]), CONFINE_GAIN_FLOOR),
                                 CONFINE_TILT, np.full(len(c[layout.bdc]), CONFINE_BDC)]
        coefficient_width = np.full(L.coefficients.stop - L.coefficients.start,
                                    CONFINE_COEFFICIENT)
        width = radius * np.r_[controller_width / controller_scale(n_a), coefficient_width]
        centre = self.pack(np.zeros((L.n_state, L.n_points)), c, reference)
        shared = L.parameters
        self.lbx[shared] = np.minimum(np.maximum(self.lbx[shared], centre[shared] - width),
                                      centre[shared])
        self.ubx[shared] = np.maximum(np.minimum(self.ubx[shared], centre[shared] + width),
                                      centre[shared])

    def bound_parameters_as(self, other: "GaitProblem"):
        """Give the controller vector and the reference coefficients the bounds they have
        in ``other``, the same NLP but for its scenarios (a trust region set by
        :meth:`confine` carries over; the layouts agree up to the scenarios' states)."""
        shared = self.layout.parameters
        if shared != other.layout.parameters:
            raise ValueError("bound_parameters_as: another mesh or controller layout")
        self.lbx[shared], self.ubx[shared] = other.lbx[shared], other.ubx[shared]

    def hold_controller(self, c: np.ndarray, reference: FourierGait):
        """Fix the controller vector and the reference coefficients at these values (their
        bounds closed) and lift the bound on each joint's distance from its reference: the
        NLP becomes the periodic boundary-value problem of that one controller. The BDC
        sums, constant now, are no longer constraints."""
        self.confine(c, reference, 0.0)
        self.g_bounds[1][self.rows["own"]] = np.inf
        self.g_bounds[0][self.rows["bdc sums"]] = -np.inf
        self.g_bounds[1][self.rows["bdc sums"]] = np.inf

    def repeat_cycle(self, states: np.ndarray, times: np.ndarray) -> np.ndarray:
        """The cycle's states (at the points) at other times, pelvis tx advancing."""
        tx = self.model.forward_index
        repeated = np.array([np.interp(np.mod(times, self.period), self.times, row)
                             for row in states])
        repeated[tx] += np.floor(times / self.period) * (states[tx, -1] - states[tx, 0])
        return repeated

    def pack(self, states: np.ndarray, c: np.ndarray, reference: FourierGait,
             scenario_states: list[np.ndarray] | None = None) -> np.ndarray:
        """Decision vector from states at the points (2n × points), the controller vector,
        a reference (its rows of ``reference_names``; θ̃ zero if it has none) and each
        scenario's states (default: the cycle repeated over its horizon)."""
        r = self.coefficients_of(reference)
        if scenario_states is None:
            scenario_states = [self.repeat_cycle(states, t) for t in self.scenario_times]
        parts = [states.T.ravel(), c / controller_scale(self.n_joints), r.T.ravel()]
        return np.concatenate(parts + [y.T.ravel() for y in scenario_states])

    def unpack(self, z) -> tuple[np.ndarray, np.ndarray, FourierGait]:
        """(states 2n × points, controller vector, reference of ``reference_names``)."""
        L = self.layout
        z = np.asarray(z, dtype=float).ravel()
        states = z[L.states(0)].reshape(L.n_points, L.n_state).T
        c = z[L.controller] * controller_scale(self.n_joints)
        shape = L.coefficient_shape
        r = z[L.coefficients].reshape(shape[1], shape[0]).T
        return states, c, FourierGait(self.reference_names, r, self.period)

    def coefficients_of(self, reference: FourierGait) -> np.ndarray:
        """The reference coefficients this NLP optimizes, rows ``reference_names``."""
        return reference.controller_rows(self.model.actuated).coefficients[
            :len(self.reference_names)]

    def parameter_columns(self) -> np.ndarray:
        """Columns of (c, the controller's rows column by column), the order of
        :class:`~biogait.controller.stability.MultiplierGradient`, that are this NLP's
        (c, r): all but θ̃'s without balance gains."""
        rows, columns = reference_rows(self.n_joints), self.layout.coefficient_shape[1]
        kept = np.arange(rows * columns).reshape(columns, rows)[:, :len(self.reference_names)]
        return np.r_[np.arange(self.layout.n_controller),
                     self.layout.n_controller + kept.ravel()]
