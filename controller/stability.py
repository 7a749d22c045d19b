"""Orbital stability of a periodic gait: Floquet multipliers of the one-cycle map.

The closed loop is periodic in time with the reference's period T, so the stroboscopic
map P: x(0) ↦ x(T) has the periodic gait as a fixed point (pelvis tx aside, which only
advances). Its Jacobian, the monodromy matrix Φ = ∂x(T)/∂x(0), comes from CasADi's
forward sensitivities of the same control periods the simulation runs, in either of its
modes (continuous: RK4 at 1 ms with the control law at every stage, the default; held:
torques held for 1 ms over one Rodas3 step, :mod:`.rosenbrock`); the row and column of
pelvis tx are removed (tx does not enter the dynamics: a neutral direction with
multiplier 1). The eigenvalues of the
rest are the Floquet multipliers: the gait is locally stable if all |λ| < 1, and a small
perturbation shrinks by about max |λ| per cycle.

The periodic orbit itself is found by Newton's method on Pᵏ(x) − x = 0 (tx excluded),
with the chain rule's Jacobian Φ_{k−1}···Φ_0: x ← x − α (Φ − I)⁻¹ (Pᵏ(x) − x), the step
length α halved until the residual falls. Newton converges to unstable orbits too. A gait
need not repeat every cycle: past a flip bifurcation (a multiplier below −1) the period-1
orbit is unstable and the gait settles on a period-2 orbit, alternating two slightly
different strides. :func:`periodic_orbit` therefore tries k = 1, then k = 2 from a state
the simulation has walked to, and keeps the first stable orbit. Its multipliers are those
of Pᵏ; a perturbation shrinks by about max |λ|^(1/k) per cycle.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..clib import compiled_function
from ..model import GeneratedModel
from .reference import Reference
from .simulation import (
    CONTROL_PERIOD,
    DEFAULT_STEPS,
    ClosedLoop,
    control_update,
    reference_samples,
    sample_times,
)

NEWTON_SHORTEST = 1 / 64  # the shortest fraction of a Newton step tried
# Newton gives up where it stalls: when the residual has not halved over the last
# NEWTON_STALL_ITERATIONS iterations. Near an orbit it converges quadratically (a residual of
# 0.1 to 1e-13 in three iterations); a search with no orbit nearby crawls, and each iteration
# costs a few simulated cycles with their Jacobians.
NEWTON_STALL_ITERATIONS = 3


@dataclass(frozen=True)
class Floquet:
    multipliers: np.ndarray  # complex, sorted by decreasing modulus
    monodromy: np.ndarray  # (2n − 1) square, pelvis tx removed
    end_state: np.ndarray  # x(T) from x(0)

    @property
    def stable(self) -> bool:
        return bool(np.abs(self.multipliers[0]) < 1)


# gcc's flags for the one-cycle derivatives, per mode. Continuous: -O1, 20-30 s to compile,
# then 5-11x faster than CasADi's virtual machine. Held: the derivatives run through Rodas3's
# Jacobian (second derivatives of the inverse dynamics), and -O1 took about 6 minutes on
# the monodromy alone; -O0 takes about 2 minutes, and a call then takes about 5 s.
SENSITIVITY_FLAGS = {"continuous": "-O1", "held": "-O0"}


def _integration(model: GeneratedModel, reference: Reference, cycles: int, mode: str):
    """Symbols (x0, c, r, push) and x(cycles·T) from t = 0: the simulation's own control
    periods (:func:`~.simulation.control_update`, at DEFAULT_STEPS[mode]) in ``mode``,
    mapped over the cycles (an MX graph; differentiable)."""
    step = DEFAULT_STEPS[mode]
    substeps = round(CONTROL_PERIOD / step)
    update = control_update(model, mode, step, substeps)
    n = model.n_coordinates
    c = ca.MX.sym("c", update.size1_in(2))
    form = reference.controller_rows(model.actuated)
    r = ca.MX.sym("r", *form.coefficients.shape)
    push = ca.MX.sym("push", 3)
    x, t = ca.MX.sym("x", 2 * n), ca.MX.sym("t")
    samples = ca.MX.sym("samples", update.size_in(3))
    period_end = ca.Function(
        "period_end",
        [x, t, c, samples, push],
        [update(x, t, c, samples, model.default_parameters, push)[0]],
    )
    updates = round(cycles * reference.period / CONTROL_PERIOD)
    integrate = period_end.mapaccum("cycles", updates, [0], [0])
    X0 = ca.MX.sym("x0", 2 * n)
    times = CONTROL_PERIOD * np.arange(updates)
    samples = reference_samples((r, form), sample_times(times, mode, step, substeps))
    states = integrate(X0, ca.DM(times).T, c, samples, push)
    return X0, c, r, push, states[:, -1]


def one_cycle_maps(
    model: GeneratedModel, reference: Reference, mode: str = "continuous"
) -> tuple[ca.Function, ca.Function]:
    """Two functions of one graph, without a push: x(0), c, r ↦ x(T), and x(0), c, r ↦
    x(T), ∂x(T)/∂x(0) (see the module docstring), the second compiled to C. The first is
    still cheaper: use it where the Jacobian is not needed."""
    X0, c, r, push, end = _integration(model, reference, 1, mode)
    end = ca.substitute(end, push, ca.DM.zeros(3))
    one_cycle = ca.Function("one_cycle", [X0, c, r], [end, ca.jacobian(end, X0)])
    return (
        ca.Function("cycle_end", [X0, c, r], [end]),
        compiled_function(one_cycle, f"biogait_one_cycle_{mode}", SENSITIVITY_FLAGS[mode]),
    )


def one_cycle_map(
    model: GeneratedModel, reference: Reference, mode: str = "continuous"
) -> ca.Function:
    """x(0), c, r ↦ x(T), ∂x(T)/∂x(0) without a push."""
    return one_cycle_maps(model, reference, mode)[1]


def push_map(model: GeneratedModel, reference: Reference, cycles: int) -> ca.Function:
    """x(0), c, r, onset (s), duration (s) ↦ ∂x(cycles·T)/∂F: how a horizontal push of
    F newtons on the push point, from ``onset`` for ``duration``, moves the state
    ``cycles`` periods later (at F = 0)."""
    X0, c, r, push, end = _integration(model, reference, cycles, "continuous")
    force, onset, duration = ca.MX.sym("force"), ca.MX.sym("onset"), ca.MX.sym("duration")
    end = ca.substitute(end, push, ca.vertcat(force, onset, onset + duration))
    sensitivity = ca.substitute(ca.jacobian(end, force), force, 0)
    return ca.Function("push_map", [X0, c, r, onset, duration], [sensitivity])


def _without_tx(model: GeneratedModel, size: int) -> list[int]:
    tx = model.forward_index
    return [i for i in range(size) if i != tx]


def _floquet_of(model: GeneratedModel, end, jacobian) -> Floquet:
    end = np.asarray(end).ravel()
    keep = _without_tx(model, len(end))
    reduced = np.asarray(jacobian)[np.ix_(keep, keep)]
    multipliers = np.linalg.eigvals(reduced)
    order = np.argsort(-np.abs(multipliers))
    return Floquet(multipliers[order], reduced, end)


@dataclass(frozen=True)
class PeriodicOrbit:
    """A period-k orbit of the one-cycle map: its k cycle-start states, the monodromy
    matrix of each of its cycles (pelvis tx removed), and how Newton found it."""

    states: np.ndarray  # (k, 2n), x*_0 .. x*_{k-1}; x*_0 is the one Newton solved for
    monodromies: tuple  # k matrices (2n − 1) square: Φ_j = ∂P/∂x at x*_j
    iterations: int
    residual: float  # max |Pᵏ(x*) − x*| (tx excluded)
    multipliers: np.ndarray  # of Pᵏ, complex, by decreasing modulus

    @property
    def cycles(self) -> int:
        return len(self.states)

    @property
    def largest_per_cycle(self) -> float:
        """max |λ|^(1/k): how much a perturbation grows or shrinks per cycle."""
        return float(np.abs(self.multipliers[0]) ** (1 / self.cycles))

    @property
    def stable(self) -> bool:
        return bool(np.abs(self.multipliers[0]) < 1)


def _cycles(cycle, x, c, r, period: int):
    """The k cycle-start states from x, their monodromies and the end state Pᵏ(x)."""
    states, jacobians, current = [], [], x
    for _ in range(period):
        end, jacobian = (np.array(v) for v in cycle(current, c, r))
        states.append(current)
        jacobians.append(jacobian)
        current = end.ravel()
    return states, jacobians, current


def _newton(model, cycle, x0, c, r, period: int, tolerance: float, max_iterations: int):
    """Damped Newton on Pᵏ(x) = x (tx excluded); a PeriodicOrbit (its residual above
    ``tolerance`` if it ran out of iterations or stalled, NEWTON_STALL_ITERATIONS), or None
    on a non-finite or singular step (a multiplier of exactly 1: no isolated orbit there). A
    step is halved (down to NEWTON_SHORTEST) until it lowers max |Pᵏ(x) − x|; the impacts
    make the map far from linear a few degrees off the orbit, where full steps overshoot."""
    keep = _without_tx(model, len(x0))
    x = np.array(x0, dtype=float)
    states, jacobians, end = _cycles(cycle, x, c, r, period)
    history = []  # the residual at each iteration
    for iteration in range(max_iterations + 1):
        residual = (end - x)[keep]
        if not np.all(np.isfinite(residual)):
            return None
        product = np.eye(len(x))
        for jacobian in jacobians:
            product = jacobian @ product
        reduced = product[np.ix_(keep, keep)]
        worst = float(np.abs(residual).max())
        history.append(worst)
        stalled = (
            len(history) > NEWTON_STALL_ITERATIONS
            and worst > 0.5 * history[-1 - NEWTON_STALL_ITERATIONS]
        )
        if worst < tolerance or iteration == max_iterations or stalled:
            multipliers = np.linalg.eigvals(reduced)
            return PeriodicOrbit(
                np.array(states),
                tuple(j[np.ix_(keep, keep)] for j in jacobians),
                iteration,
                worst,
                multipliers[np.argsort(-np.abs(multipliers))],
            )
        try:
            step = np.linalg.solve(reduced - np.eye(len(keep)), -residual)
        except np.linalg.LinAlgError:
            return None
        length = 1.0
        while True:
            trial = x.copy()
            trial[keep] += length * step
            states, jacobians, end = _cycles(cycle, trial, c, r, period)
            lower = np.abs(end - trial)[keep].max() < worst  # False if not finite
            if lower or length <= NEWTON_SHORTEST:
                break
            length *= 0.5
        x = trial


def orbit_of_period(
    model: GeneratedModel,
    x0,
    c,
    reference: Reference,
    period: int,
    tolerance: float = 1e-10,
    max_iterations: int = 20,
    mode: str = "continuous",
    cycle: ca.Function | None = None,
) -> PeriodicOrbit | None:
    """Newton on the ``period``-cycle map from x0 alone (no settling); None if a step goes
    non-finite. (A period-1 orbit is a period-k orbit too, with multipliers λᵏ.) ``cycle``:
    :func:`one_cycle_map` of this reference and mode, if the caller built it already."""
    r = reference.controller_rows(model.actuated).coefficients
    cycle = cycle if cycle is not None else one_cycle_map(model, reference, mode)
    return _newton(model, cycle, x0, c, r, period, tolerance, max_iterations)


def periodic_orbit(
    model: GeneratedModel,
    x0,
    c,
    reference: Reference,
    tolerance: float = 1e-10,
    max_iterations: int = 20,
    settle_cycles: int = 8,
    mode: str = "continuous",
) -> PeriodicOrbit | None:
    """The gait's periodic orbit near x0 in ``mode`` (see the module docstring): Newton for
    period 1 from x0; if that fails or is unstable, the simulation walks ``settle_cycles`` cycles
    from x0 and Newton starts again there, for period 1 and then period 2. Returns the
    first stable orbit found, else the best unstable one, else None; only orbits that the
    simulation walks (:func:`walks_orbit`) count. ``iterations`` counts the settling cycles
    too."""
    r = reference.controller_rows(model.actuated).coefficients
    cycle_end, cycle = one_cycle_maps(model, reference, mode)
    keep = _without_tx(model, len(x0))
    found = []

    def attempt(start, period, spent):
        orbit = _newton(model, cycle, start, c, r, period, tolerance, max_iterations)
        if (
            orbit is not None
            and orbit.residual < tolerance
            and walks_orbit(model, orbit, c, reference, mode)
        ):
            orbit = PeriodicOrbit(
                orbit.states,
                orbit.monodromies,
                orbit.iterations + spent,
                orbit.residual,
                orbit.multipliers,
            )
            found.append(orbit)
            return orbit.stable
        return False

    if attempt(x0, 1, 0):
        return found[-1]
    x, walked = np.array(x0, dtype=float), 0
    for _ in range(settle_cycles):
        end = np.array(cycle_end(x, c, r)).ravel()
        if not np.all(np.isfinite(end)):
            break
        x[keep], walked = end[keep], walked + 1
    for period in (1, 2):
        if attempt(x, period, walked):
            return found[-1]
    return min(found, key=lambda o: np.abs(o.multipliers[0])) if found else None


def walks_orbit(
    model: GeneratedModel, orbit: PeriodicOrbit, c, reference: Reference, mode: str = "continuous"
) -> bool:
    """Whether the simulation (in ``mode``, with its fall criteria) walks the orbit's k
    cycles from its first state without a fall: the one-cycle map knows no falls, and a
    fixed point of it with the pelvis past the tilt limits or under the ground is no gait."""
    loop = ClosedLoop(model, mode=mode)
    run = loop.run(
        orbit.states[0], orbit.cycles * reference.period, c, reference, model.default_parameters
    )
    return run["fall_time"] is None


def floquet(
    model: GeneratedModel, x0, c, reference: Reference, mode: str = "continuous"
) -> Floquet:
    """Floquet multipliers of the cycle started at x0 in ``mode`` (see the module
    docstring)."""
    r = reference.controller_rows(model.actuated).coefficients
    return _floquet_of(model, *one_cycle_map(model, reference, mode)(x0, c, r))


@dataclass(frozen=True)
class MultiplierGradient:
    """The largest Floquet multipliers of a period-1 orbit and how their moduli change with
    the controller: ``gradients[i] = ∂|λ_i|/∂p`` with p = (controller vector c, the
    reference coefficients r column by column), the orbit moving with p. A complex pair
    counts once."""

    moduli: np.ndarray  # |λ_i|, decreasing
    gradients: np.ndarray  # (len(moduli), len(c) + r.size)


class MultiplierSensitivity:
    """∂|λ|/∂p of the Floquet multipliers (see :class:`MultiplierGradient`), from second
    derivatives of the one-cycle map P (x, p) ↦ x(T), the RK4 integration above.

    For a simple multiplier λ with right and left eigenvectors v, w of Φ = ∂P/∂x at the
    orbit x*, dλ = wᵀ dΦ v / wᵀv, and Φ changes with p directly and through the orbit,
    dx* = (I − Φ)⁻¹ ∂P/∂p dp. So one reverse sweep of the scalar Re wᵀ (∂P/∂x) v gives its
    gradient in x and p (a second one Im of a complex pair), and one Jacobian ∂P/∂p the
    orbit's motion. The graph is built once per reference harmonics and period (about
    7 s) and evaluated for any c, r."""

    def __init__(self, model: GeneratedModel, reference: Reference, mode: str = "continuous"):
        self.model = model
        X0, c, r, push, end = _integration(model, reference, 1, mode)
        end = ca.substitute(end, push, ca.DM.zeros(3))
        V, W = ca.MX.sym("V", end.numel(), 2), ca.MX.sym("W", end.numel(), 2)
        curvature = ca.sum1(ca.sum2(W * ca.jtimes(end, X0, V)))  # Σ_k W_kᵀ (∂P/∂x) V_k
        self._curvature = compiled_function(
            ca.Function(
                "multiplier_curvature",
                [X0, c, r, V, W],
                [ca.gradient(curvature, X0), ca.gradient(curvature, c), ca.gradient(curvature, r)],
            ),
            f"biogait_multiplier_curvature_{mode}",
            SENSITIVITY_FLAGS[mode],
        )
        self._parameter_jacobian = compiled_function(
            ca.Function(
                "cycle_parameter_jacobian", [X0, c, r], [ca.jacobian(end, c), ca.jacobian(end, r)]
            ),
            f"biogait_cycle_parameter_jacobian_{mode}",
            SENSITIVITY_FLAGS[mode],
        )

    def __call__(self, orbit: PeriodicOrbit, c, r, lowest: float) -> MultiplierGradient:
        """The multipliers of ``orbit`` (period 1, tracking coefficients r) whose modulus
        is at least ``lowest``, and their gradients."""
        if orbit.cycles != 1:
            raise ValueError(f"multiplier gradients need a period-1 orbit, not {orbit.cycles}")
        c, r = np.asarray(c, dtype=float), np.asarray(r, dtype=float)
        x_star, monodromy = orbit.states[0], orbit.monodromies[0]
        keep = _without_tx(self.model, len(x_star))
        values, right = np.linalg.eig(monodromy)
        if np.abs(values).max() < lowest:  # nothing to differentiate
            return MultiplierGradient(np.zeros(0), np.zeros((0, len(c) + r.size)))
        left_values, left = np.linalg.eig(monodromy.T)
        jacobian_c, jacobian_r = (np.array(j) for j in self._parameter_jacobian(x_star, c, r))
        orbit_motion = np.linalg.solve(
            np.eye(len(keep)) - monodromy, np.hstack([jacobian_c, jacobian_r])[keep]
        )
        moduli, gradients, seen = [], [], []
        for k in np.argsort(-np.abs(values)):
            if np.abs(values[k]) < lowest:
                break
            if any(abs(values[k] - np.conj(s)) < 1e-9 for s in seen):
                continue  # the other of a complex pair
            seen.append(values[k])
            v = right[:, k]
            w = left[:, np.argmin(np.abs(left_values - values[k]))]
            # wᵀ dΦ v: real part Σ (w_re, v_re), (−w_im, v_im), imaginary part (w_re, v_im),
            # (w_im, v_re); a real λ has no imaginary part
            parts = [((v.real, v.imag), (w.real, -w.imag), 1.0)]
            if np.iscomplex(values[k]):
                parts.append(((v.imag, v.real), (w.real, w.imag), 1j))
            d_x, d_p = np.zeros(len(keep), complex), np.zeros(len(c) + r.size, complex)
            for v_parts, w_parts, factor in parts:
                V = np.column_stack([self._full(u, keep) for u in v_parts])
                W = np.column_stack([self._full(u, keep) for u in w_parts])
                g_x, g_c, g_r = (
                    np.array(g).ravel(order="F") for g in self._curvature(x_star, c, r, V, W)
                )
                d_x += factor * g_x[keep]
                d_p += factor * np.r_[g_c, g_r]
            d_value = (d_p + d_x @ orbit_motion) / (w @ v)
            moduli.append(np.abs(values[k]))
            gradients.append(np.real(np.conj(values[k]) * d_value) / np.abs(values[k]))
        return MultiplierGradient(
            np.array(moduli), np.array(gradients).reshape(len(moduli), len(c) + r.size)
        )

    @staticmethod
    def _full(reduced: np.ndarray, keep: list[int]) -> np.ndarray:
        """A vector over all states from one without pelvis tx (tx = 0)."""
        full = np.zeros(len(keep) + 1)
        full[keep] = reduced
        return full


# Gait indicators of the gait sensitivity norm: pelvis tilt and forward pelvis speed at
# each cycle boundary, the two quantities the paper's recovery watches (the fall test is
# on the tilt). Scaled so that 1° of tilt and 10 cm/s of speed (about 10 % of walking
# speed, the width of the recovery band) count alike: tilt in deg, speed in dm/s.
INDICATOR_SCALES = {"rotation": np.rad2deg(1.0), "x_speed": 10.0}


@dataclass(frozen=True)
class GaitSensitivity:
    onset_phase: float  # s into the cycle at which the push starts
    norm: float  # sqrt(Σ_k |g_k|²) per newton of push (deg/N and (dm/s)/N combined)
    indicators: np.ndarray  # g_k, (cycles, 2): tilt deg/N and speed (dm/s)/N per cycle


class PushSensitivity:
    """b = ∂x/∂F at the first cycle boundary after a push of F newtons (0.2 s or any
    duration) starting ``onset_phase`` s into a cycle, from a state at a cycle start. One
    :func:`push_map` per number of cycles a push spans, built on first use and reused for
    every onset (the onset is an input of the map)."""

    def __init__(self, model: GeneratedModel, reference: Reference):
        self.model, self.reference = model, reference
        self._maps: dict[int, ca.Function] = {}

    def cycles_spanned(self, onset_phase: float, duration: float) -> int:
        """Cycle boundaries from the cycle's start to the first one after the push ends."""
        return int(np.ceil((onset_phase + duration) / self.reference.period - 1e-9))

    def __call__(self, x_star, c, onset_phase: float, duration: float) -> np.ndarray:
        spanned = self.cycles_spanned(onset_phase, duration)
        if spanned not in self._maps:
            self._maps[spanned] = push_map(self.model, self.reference, spanned)
        r = self.reference.controller_rows(self.model.actuated).coefficients
        return np.array(self._maps[spanned](x_star, c, r, onset_phase, duration)).ravel()


def gait_sensitivity_norm(
    sensitivity: PushSensitivity,
    orbit: PeriodicOrbit,
    c,
    onset_phase: float,
    duration: float,
    cycles: int = 40,
) -> GaitSensitivity:
    """Hobbelen & Wisse's (2007) gait sensitivity norm of a periodic gait for a push of
    ``duration`` s starting ``onset_phase`` s into a cycle.

    Linearised on the orbit, a push of F newtons moves the state at the first cycle
    boundary after it by b F (:class:`PushSensitivity`); then each cycle maps the deviation
    by its monodromy matrix Φ_j (pelvis tx removed). The gait indicators g_k = C Φ···Φ b
    (pelvis tilt and forward speed, scaled by INDICATOR_SCALES) over ``cycles`` cycles
    give the norm sqrt(Σ_k |g_k|²): how much one newton of push disturbs the gait, summed
    until it has died out. On a period-k orbit the push may come in any of its k cycles;
    the norm is the largest of the k (and ``indicators`` those of that one). Floquet
    multipliers, one set per gait, cannot depend on when the push comes."""
    model = sensitivity.model
    keep = _without_tx(model, 2 * model.n_coordinates)
    rows = [keep.index(model.tilt_index), keep.index(model.n_coordinates + model.forward_index)]
    scales = np.array([INDICATOR_SCALES["rotation"], INDICATOR_SCALES["x_speed"]])
    spanned = sensitivity.cycles_spanned(onset_phase, duration)
    worst = None
    for pushed in range(orbit.cycles):
        deviation = sensitivity(orbit.states[pushed], c, onset_phase, duration)[keep]
        indicators = []
        for k in range(cycles):
            indicators.append(scales * deviation[rows])
            deviation = orbit.monodromies[(pushed + spanned + k) % orbit.cycles] @ deviation
        indicators = np.array(indicators)
        norm = float(np.sqrt(np.sum(indicators**2)))
        if worst is None or norm > worst.norm:
            worst = GaitSensitivity(onset_phase, norm, indicators)
    return worst
