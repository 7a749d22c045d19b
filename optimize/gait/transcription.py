"""The gait problem transcribed: Radau IIA collocation of one periodic cycle, with the
accelerations as controls and the base's inverse dynamics as implicit constraints.

The decision vector z (:class:`GaitLayout`), in this order:

1. the states x = (q, q̇) at every point of the mesh, point by point (2n each): the
   cycle's start, then the d Radau points of each interval (the last one its end);
2. the accelerations q̈ at every collocation point (every point but the start), point by
   point (n each).

The constraints g, in this order (:attr:`GaitCollocation.rows`):

1. ``collocation``: Σ_l D[l, j] x_l = h (q̇_j, q̈_j) on every interval and Radau point j
   (linear);
2. ``periodic``: x(T) = x(0) for every state but pelvis tx, which starts at 0; on a slope
   pelvis ty ends raised by the grade times the cycle's advance (linear);
3. ``speed``: the pelvis's forward speed at every point within the problem's band around
   the cycle's mean speed, tx(T)/T (linear, two rows a point);
4. ``base``: the inverse dynamics' base rows Q_u/(m g) = 0 at every collocation point (the
   only nonlinear rows; :mod:`.points`).

Bounds: the pelvis tilt inside the fall limits, its height above the fall height.

The objective is the cycle mean of Σ_terms w · integrand by the Radau quadrature. Every
nonlinear part is a point function (:class:`~.points.PointFunctions`), so the constraint
Jacobian is the constant Jacobian of the linear rows above the mapped point Jacobians, and
the Lagrangian's Hessian is block diagonal, one block per collocation point: Ipopt gets
them exact (``jac_g``, ``hess_lag``, ``grad_f`` built here once), and its KKT matrix is
banded.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import casadi as ca
import numpy as np

from ...controller.limits import MIN_PELVIS_HEIGHT, TILT_LIMITS
from ...legs import foot_of, joint_kind
from ..collocation import radau
from .points import PointFunctions
from .problem import GaitProblem
from .terms import term_weights


@dataclass(frozen=True)
class GaitLayout:
    """Where each block of z lives (module docstring): ``n`` coordinates, ``points`` mesh
    points (the start and d per interval)."""

    n: int
    points: int

    @property
    def n_state(self) -> int:
        return 2 * self.n

    @property
    def states(self) -> slice:
        return slice(0, self.n_state * self.points)

    @property
    def accelerations(self) -> slice:
        return slice(self.states.stop, self.states.stop + self.n * (self.points - 1))

    @property
    def size(self) -> int:
        return self.accelerations.stop

    def state_index(self, point) -> np.ndarray:
        """z-index of every state at ``point`` (an int, or an array of them: one row each)."""
        point = np.asarray(point)
        return point[..., None] * self.n_state + np.arange(self.n_state)

    def acceleration_index(self, collocation_point) -> np.ndarray:
        """z-index of every acceleration at collocation point k (= mesh point k + 1)."""
        k = np.asarray(collocation_point)
        return self.accelerations.start + k[..., None] * self.n + np.arange(self.n)

    def point_variables(self) -> np.ndarray:
        """z-index of (x, q̈) at each collocation point, (points − 1) × 3n: the point
        functions' variables, in their order."""
        k = np.arange(self.points - 1)
        return np.hstack([self.state_index(k + 1), self.acceleration_index(k)])


# The unit of each kind of decision variable, (joints, base): Ipopt steps in these units,
# so that its Hessian regularization δ I weighs them alike. About one standard deviation of
# each over a walking cycle: joint rates of 2 rad/s, base rates of 0.2 rad/s or m/s, joint
# accelerations of 40 rad/s², base accelerations of 5. Angles and positions: 1 rad or m.
VARIABLE_SCALE = {"rate": (2.0, 0.2), "acceleration": (40.0, 5.0)}


@dataclass(frozen=True)
class PointRows:
    """Which of the mapped point functions' constraint rows (column-major over the points:
    point k's rows at k·per_point …) are NLP constraints, in g's order, with their bounds;
    ``blocks`` names each block of them with its size."""

    index: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    blocks: tuple[tuple[str, int], ...]
    per_point: int


def swing_window(pattern, side: str, margin: float) -> tuple[float, float]:
    """(start, end), fractions of the cycle (end may wrap past 1), of a foot's swing in
    ``pattern`` shortened by ``margin`` at both ends."""
    heel_strike, toe_off = pattern.stance_interval(side)
    return (toe_off + margin) % 1.0, (heel_strike + 1.0 - margin) % 1.0


class GaitCollocation:
    """``problem`` on ``mesh`` intervals of Radau ``degree`` (module docstring)."""

    def __init__(
        self,
        problem: GaitProblem,
        mesh: int = 50,
        degree: int = 3,
        point_functions: PointFunctions | None = None,
        compile_c: bool = True,
    ):
        self.problem, self.mesh, self.degree = problem, mesh, degree
        model = problem.model
        n = model.n_coordinates
        self.n = n
        tau, D, w = radau(degree)
        h = problem.period / mesh
        self.h = h
        self.times = np.concatenate(
            [[0.0], (h * np.arange(mesh)[:, None] + h * tau[None, 1:]).ravel()]
        )
        self.layout = GaitLayout(n, len(self.times))
        # each collocation point's weight in the cycle mean (1/T) ∫ · dt
        self.quadrature = np.tile(w, mesh) * h / problem.period
        self._D = D
        self.point_functions = point_functions or problem.point_functions(compile_c)
        self._build()

    # the NLP ---------------------------------------------------------------------------
    def _variable_scale(self) -> np.ndarray:
        """Each decision variable's unit (z = scale ⊙ z̃, Ipopt sees z̃): VARIABLE_SCALE by
        kind, joints and base apart."""
        L, model = self.layout, self.problem.model
        joint = np.isin(np.arange(self.n), model.actuated_index)
        per_point = np.concatenate([np.ones(self.n), np.where(joint, *VARIABLE_SCALE["rate"])])
        accelerations = np.where(joint, *VARIABLE_SCALE["acceleration"])
        return np.concatenate([np.tile(per_point, L.points), np.tile(accelerations, L.points - 1)])

    def _build(self) -> None:
        L, n, model, problem = self.layout, self.n, self.problem.model, self.problem
        self.scale = self._variable_scale()
        scaled = ca.MX.sym("z", L.size)  # what Ipopt sees
        z = scaled * ca.DM(self.scale)
        # the NLP's parameters p = (ε W, each term's weight): a stage changes them, not the NLP
        self.parameters = ca.MX.sym("p", 1 + len(problem.terms))
        self.smoothing, self._weights = self.parameters[0], self.parameters[1:]
        X = ca.reshape(z[L.states], L.n_state, L.points)
        A = ca.reshape(z[L.accelerations], n, L.points - 1)
        rows, linear = {}, []

        def add(name, expression):
            start = sum(e.numel() for e in linear)
            linear.append(expression)
            rows[name] = slice(start, start + expression.numel())

        # collocation: X_interval D[:, 1:] = h (q̇, q̈) at its Radau points
        d = self.degree
        blocks = []
        for k in range(self.mesh):
            points = X[:, k * d : (k + 1) * d + 1]
            slopes = ca.mtimes(points, ca.DM(self._D[:, 1:]))
            rates = ca.vertcat(X[n:, k * d + 1 : (k + 1) * d + 1], A[:, k * d : (k + 1) * d])
            blocks.append(ca.vec(slopes - self.h * rates))
        add("collocation", ca.vertcat(*blocks))
        tx, ty = model.forward_index, model.height_index
        keep = [i for i in range(L.n_state) if i != tx]
        end = X[:, -1] - X[:, 0]
        grade = problem.ground.grade(0.0)
        end[ty] = end[ty] - grade * X[tx, -1]
        add("periodic", end[keep])
        mean_speed = X[tx, -1] / problem.period
        speed = X[n + tx, :].T
        low, high = problem.speed_band
        add("speed", ca.vertcat(speed - low * mean_speed, high * mean_speed - speed))
        linear_g = ca.vertcat(*linear)
        self.linear_rows = linear_g.numel()

        value = self.point_functions.value.map(L.points - 1)
        point_rows, integrands = value(X[:, 1:], A, ca.DM(self.times[None, 1:]), self.smoothing)
        self.point_rows = self._point_rows()  # which point rows are constraints, and bounds
        selected = ca.vec(point_rows)[self.point_rows.index.tolist()]
        start = self.linear_rows
        for name, size in self.point_rows.blocks:
            rows[name] = slice(start, start + size)
            start += size
        self.rows = rows
        self.objective_terms = ca.mtimes(integrands, ca.DM(self.quadrature))  # cycle means
        f = ca.dot(self._weights, self.objective_terms)
        g = ca.vertcat(linear_g, selected)
        self.nlp = {"x": scaled, "p": self.parameters, "f": f, "g": g}
        self._z, self._X, self._A = scaled, X, A
        self._linear_jacobian = ca.sparsify(
            ca.Function("linear", [scaled], [ca.jacobian(linear_g, scaled)])(np.zeros(L.size))
        )
        self.terms_function = ca.Function(
            "terms", [scaled, self.parameters], [self.objective_terms]
        )

        lo, hi = np.full(L.size, -np.inf), np.full(L.size, np.inf)
        states_lo = lo[L.states].reshape(L.points, L.n_state)
        states_hi = hi[L.states].reshape(L.points, L.n_state)
        states_lo[:, model.tilt_index], states_hi[:, model.tilt_index] = TILT_LIMITS
        states_lo[:, ty] = MIN_PELVIS_HEIGHT + problem.ground.height_at(0.0) - 1.0 * abs(grade)
        states_lo[0, tx] = states_hi[0, tx] = 0.0
        lo[L.states], hi[L.states] = states_lo.ravel(), states_hi.ravel()
        if grade == 0:
            lo[L.state_index(np.arange(L.points))[:, ty]] = MIN_PELVIS_HEIGHT
        self.lbx, self.ubx = lo / self.scale, hi / self.scale
        g_lo = np.zeros(g.numel())
        g_hi = np.zeros(g.numel())
        g_hi[rows["speed"]] = np.inf
        g_lo[self.linear_rows :], g_hi[self.linear_rows :] = (
            self.point_rows.lower,
            self.point_rows.upper,
        )
        self.g_bounds = (g_lo, g_hi)

    def _point_rows(self) -> PointRows:
        """The point function's constraint rows the NLP keeps, with their bounds: every
        point's base rows (= 0); the clearance of each sphere of a foot inside its swing
        window (the problem's contact pattern, ``swing_margin`` of the cycle in from each
        end; ≥ ``swing_clearance``); every point's joint moments (within the problem's
        ``moment_limits``)."""
        functions, problem, model = self.point_functions, self.problem, self.problem.model
        per_point = functions.constraint_rows.numel()
        k = np.arange(self.layout.points - 1)
        phase = self.times[1:] / problem.period
        index, lower, upper, names = [], [], [], []

        def keep(name, rows, low, high):
            index.append(rows)
            lower.append(np.broadcast_to(low, rows.shape).ravel())
            upper.append(np.broadcast_to(high, rows.shape).ravel())
            names.append((name, rows.size))

        keep("base", (k[:, None] * per_point + np.arange(functions.n_base)).ravel(), 0.0, 0.0)
        clearance = []
        for row, sphere in enumerate(functions.spheres):
            side = foot_of(model, sphere)
            start, end = swing_window(problem.contact_pattern, side, problem.swing_margin)
            swinging = ((phase - start) % 1.0) <= ((end - start) % 1.0)
            clearance.append(k[swinging] * per_point + functions.n_base + row)
        keep("clearance", np.sort(np.concatenate(clearance)), problem.swing_clearance, np.inf)
        first = functions.n_base + len(functions.spheres)
        limit = np.array([problem.moment_limits[joint_kind(model, j)] for j in model.actuated])
        keep(
            "moments",
            (k[:, None] * per_point + first + np.arange(len(limit))).ravel(),
            np.tile(-limit, len(k)),
            np.tile(limit, len(k)),
        )
        return PointRows(
            np.concatenate(index),
            np.concatenate(lower),
            np.concatenate(upper),
            tuple(names),
            per_point,
        )

    # exact derivatives, each built once --------------------------------------------------
    @cached_property
    def gradient_function(self) -> ca.Function:
        """grad_f(z, p) → (f, ∇f)."""
        L = self.layout
        sigma = ca.mtimes(self._weights, ca.DM(self.quadrature[None, :]))
        first = self.point_functions.first.map(L.points - 1)
        _, gradients = first(
            self._X[:, 1:], self._A, ca.DM(self.times[None, 1:]), self.smoothing, sigma
        )
        variables = L.point_variables().ravel()
        gradient = _scattered(
            (L.size, 1),
            variables,
            np.zeros(variables.size, dtype=int),
            ca.vec(gradients) * ca.DM(self.scale[variables]),
        )
        # dense: CasADi's Ipopt interface copies this output's nonzeros as a dense vector
        return ca.Function(
            "grad_f",
            [self._z, self.parameters],
            [self.nlp["f"], ca.densify(gradient)],
            ["x", "p"],
            ["f", "grad_f_x"],
        )

    @cached_property
    def jacobian_function(self) -> ca.Function:
        """jac_g(z, p) → (g, ∂g/∂z): the linear rows' constant Jacobian, then the base
        rows' point Jacobians."""
        L = self.layout
        first = self.point_functions.first.map(L.points - 1)
        sigma = ca.DM.zeros(len(self.problem.terms), L.points - 1)
        blocks, _ = first(
            self._X[:, 1:], self._A, ca.DM(self.times[None, 1:]), self.smoothing, sigma
        )
        per_point = self.point_rows.per_point
        variables = L.point_variables()  # (points − 1) × 3n
        # the g row of each point row (−1: not a constraint)
        g_row = np.full((L.points - 1) * per_point, -1)
        g_row[self.point_rows.index] = self.linear_rows + np.arange(len(self.point_rows.index))
        row = np.broadcast_to(
            g_row.reshape(L.points - 1, per_point)[:, :, None],
            (L.points - 1, per_point, variables.shape[1]),
        )
        col = np.broadcast_to(variables[:, None, :], row.shape)
        # the mapped blocks are per_point × 3n each, side by side, column-major: point, then
        # column, then row
        rows, cols = row.transpose(0, 2, 1).ravel(), col.transpose(0, 2, 1).ravel()
        kept = np.flatnonzero(rows >= 0)
        values = ca.vec(blocks)[kept.tolist()] * ca.DM(self.scale[cols[kept]])
        base = _scattered((self.nlp["g"].numel(), L.size), rows[kept], cols[kept], values)
        linear = ca.vertcat(
            self._linear_jacobian, ca.DM(self.nlp["g"].numel() - self.linear_rows, L.size)
        )
        return ca.Function(
            "jac_g",
            [self._z, self.parameters],
            [self.nlp["g"], ca.sparsify(linear) + base],
            ["x", "p"],
            ["g", "jac_g_x"],
        )

    @cached_property
    def hessian_function(self) -> ca.Function:
        """hess_lag(z, p, σ_f, λ_g) → triu ∇²(σ_f f + λ_g·g): the point blocks."""
        L = self.layout
        lam_f, lam_g = ca.MX.sym("lam_f"), ca.MX.sym("lam_g", self.nlp["g"].numel())
        # each point row's multiplier: its g row's, zero where it is no constraint
        rows = self.point_rows
        pick = ca.DM(
            ca.Sparsity.triplet(
                (L.points - 1) * rows.per_point,
                lam_g.numel(),
                rows.index.tolist(),
                list(range(self.linear_rows, self.linear_rows + len(rows.index))),
            ),
            1.0,
        )
        lam = ca.reshape(ca.mtimes(pick, lam_g), rows.per_point, L.points - 1)
        sigma = lam_f * ca.mtimes(self._weights, ca.DM(self.quadrature[None, :]))
        second = self.point_functions.second
        blocks = second.map(L.points - 1)(
            self._X[:, 1:], self._A, ca.DM(self.times[None, 1:]), self.smoothing, lam, sigma
        )
        local_rows, local_cols = (np.array(v) for v in second.sparsity_out(0).get_triplet())
        variables = L.point_variables()
        first, other = variables[:, local_rows], variables[:, local_cols]
        hessian = _scattered(
            (L.size, L.size),
            np.minimum(first, other).ravel(),
            np.maximum(first, other).ravel(),
            blocks.nz[:] * ca.DM((self.scale[first] * self.scale[other]).ravel()),
        )
        return ca.Function(
            "hess_lag",
            [self._z, self.parameters, lam_f, lam_g],
            [hessian],
            ["x", "p", "lam_f", "lam_g"],
            ["triu_hess_gamma_x_x"],
        )

    # packing -----------------------------------------------------------------------------
    def pack(self, states: np.ndarray, accelerations: np.ndarray) -> np.ndarray:
        """Ipopt's z̃ from states (2n × points) and accelerations (n × points − 1)."""
        return (
            np.concatenate([np.asarray(states).T.ravel(), np.asarray(accelerations).T.ravel()])
            / self.scale
        )

    def unpack(self, scaled: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(states 2n × points, accelerations n × points − 1) of Ipopt's z̃."""
        L, z = self.layout, np.asarray(scaled) * self.scale
        return (
            z[L.states].reshape(L.points, L.n_state).T,
            z[L.accelerations].reshape(L.points - 1, self.n).T,
        )

    def parameter_values(self, smoothing: float, weights: dict[str, float]) -> np.ndarray:
        """p for a stage: ε (W) and the weights by key (:mod:`.terms`)."""
        return np.array([smoothing, *term_weights(weights, self.problem.terms)])

    def terms(self, z: np.ndarray, smoothing: float) -> dict[str, float]:
        """Each term's cycle mean at Ipopt's z̃ (in its unit), by name."""
        values = np.array(
            self.terms_function(z, self.parameter_values(smoothing, self.problem.weights))
        ).ravel()
        return {term.name: float(v) for term, v in zip(self.problem.terms, values)}

    def interpolate(self, states: np.ndarray, times: np.ndarray) -> np.ndarray:
        """The collocated states (2n × points) at other times (s), by the interval
        polynomials (degree d), each later cycle advanced: pelvis tx by the cycle's advance,
        pelvis ty by the ground's grade times it."""
        tau, _, _ = radau(self.degree)
        times = np.asarray(times, dtype=float)
        period, tx = self.problem.period, self.problem.model.forward_index
        cycles = np.floor(times / period)
        local = times - cycles * period
        k = np.minimum((local // self.h).astype(int), self.mesh - 1)
        s = (local - k * self.h) / self.h
        basis = np.array(
            [
                np.prod(
                    [(s - tau[m]) / (tau[j] - tau[m]) for m in range(self.degree + 1) if m != j],
                    axis=0,
                )
                for j in range(self.degree + 1)
            ]
        )  # (d+1) × len(times)
        out = np.zeros((states.shape[0], len(times)))
        for j in range(self.degree + 1):
            out += states[:, k * self.degree + j] * basis[j]
        out[tx] += cycles * states[tx, -1]
        out[self.problem.model.height_index] += (
            cycles * states[tx, -1] * self.problem.ground.grade(0.0)
        )
        return out


def _scattered(shape: tuple[int, int], rows: np.ndarray, cols: np.ndarray, values) -> ca.MX:
    """The sparse MX matrix with ``values[m]`` added at (rows[m], cols[m]); entries landing on
    one element are summed. The pattern and the summing matrix are built once, here."""
    rows, cols = np.asarray(rows).ravel(), np.asarray(cols).ravel()
    n_rows = shape[0]
    keys, target = np.unique(cols * n_rows + rows, return_inverse=True)
    pattern = ca.Sparsity.triplet(*shape, (keys % n_rows).tolist(), (keys // n_rows).tolist())
    summation = ca.DM(
        ca.Sparsity.triplet(len(keys), len(rows), target.ravel().tolist(), list(range(len(rows)))),
        1.0,
    )
    return ca.MX(pattern, ca.mtimes(summation, values))
