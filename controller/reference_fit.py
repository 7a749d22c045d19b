"""A reference gait consistent with the model: the data's Fourier form, refitted so that
the feet meet level ground where and when the gait events say they do.

The data (healthy 3-D gait seen in the sagittal plane) does not fit this planar model on
level ground: with its joint angles the left foot cannot land when the data says it does
(docs/reference.md). ``fit_reference`` solves one small NLP (CasADi,
Ipopt) for the Fourier coefficients of all nine coordinates over one cycle:

    minimise   (1/N) Σ_k Σ_j w (q_j(t_k) − d_j(t_k))² + w_v (q̇_j(t_k) − ḋ_j(t_k))²
               over the six joints j, at N samples t_k of the cycle; d the data,
               w = 1 rad⁻², w_v = VELOCITY_WEIGHT s² rad⁻² (keeps the speeds of the data)

subject to, at every sample (sphere bottoms measured from the ground, + up):

* a *loaded* sphere has its bottom at −sinkage (the depth the contact law sinks a stance
  foot, 15 mm by default) within ``height_tolerance``, and rolls without slip: its contact
  point's horizontal speed is within ``slip_tolerance`` of zero;
* every other sphere of a stance foot is no deeper than −sinkage;
* a swing foot's spheres clear the ground: their bottoms are at least −sinkage + (sinkage +
  clearance) · ramp, ramp rising linearly from 0 at toe-off to 1 over the first
  SWING_RAMP of the swing and falling back to 0 over its last SWING_RAMP, so the swing
  foot clears the ground by ``clearance`` (1 cm) in between;
* the pelvis tilt is constant at the controller's set point (so that on the reference the
  balance term P_u is zero), pelvis ty periodic, pelvis tx a mean speed plus a periodic
  part.

Loading follows the stance of each foot, from its heel strike to its toe-off: the heel
sphere is loaded over the first HEEL_LOADED of stance, the toe-tip sphere from TOE_LOADED
of stance to toe-off (both, a flat foot, in between; the other spheres of the foot are
free above −sinkage). The events are read off the data by Zeni's method (Zeni et al. 2008,
Gait & Posture 27:710): heel strike where the heel is furthest ahead of the pelvis, toe-off
where the toe is furthest behind it, with the data's joint angles on this model; right
heel strike is t = 0 by the data's definition.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import casadi as ca
import numpy as np

from ..legs import SIDES, foot_of, foot_spheres, toe_sphere
from ..model import GeneratedModel
from .defaults import SINKAGE
from .reference import FourierGait, fourier_basis

HEEL_LOADED = 0.55  # fraction of stance the heel carries load from heel strike
TOE_LOADED = 0.12  # fraction of stance from which the toe carries load, to toe-off
SWING_RAMP = 0.15  # fraction of swing over which the clearance bound ramps up (and down)
VELOCITY_WEIGHT = 1e-3  # s² rad⁻², weight of joint-speed errors against angle errors


@dataclass(frozen=True)
class GaitEvents:
    """Times (s, within the cycle) of heel strike and toe-off of each foot."""

    heel_strike: dict[str, float]
    toe_off: dict[str, float]

    def stance_fraction(self, side: str, t: float, period: float):
        """Fraction of the side's stance at time t, or None during its swing."""
        hs, to = self.heel_strike[side], self.toe_off[side]
        stance = (to - hs) % period
        into = (t - hs) % period
        return into / stance if into <= stance else None

    def swing_fraction(self, side: str, t: float, period: float):
        """Fraction of the side's swing at time t, or None during its stance."""
        hs, to = self.heel_strike[side], self.toe_off[side]
        swing = (hs - to) % period
        into = (t - to) % period
        return into / swing if 0 < into < swing else None


@dataclass(frozen=True)
class FitSettings:
    """Targets and tolerances of the fit (m, m/s, rad)."""

    sinkage: float = SINKAGE
    clearance: float = 0.01
    tilt: float = np.deg2rad(-6.0)  # rad, the controller's tilt set point (baseline −6°)
    samples: int = 224
    height_tolerance: float = 0.001
    slip_tolerance: float = 0.01


@dataclass(frozen=True)
class FitResult:
    reference: FourierGait  # all coordinates of the model
    events: GaitEvents
    zeni_right_heel_strike: float  # s, Zeni's own reading (the data defines it as 0)
    settings: FitSettings
    status: str
    iterations: int
    rmse_deg: dict[str, float]
    max_deg: dict[str, float]
    speed: float  # m/s, mean forward speed of the fitted gait
    tilt: float  # rad


def _pose(model: GeneratedModel, joint_angles, tilt):
    q = np.zeros(model.n_coordinates)
    q[model.actuated_index] = joint_angles
    q[model.tilt_index] = tilt
    return q


def zeni_events(
    model: GeneratedModel, data: FourierGait, tilt: float, resolution: float = 1e-3
) -> tuple[GaitEvents, float]:
    """Gait events of the data on this model by Zeni's method, and Zeni's own right heel
    strike (the data's t = 0 is used for it)."""
    times = np.arange(0.0, data.period, resolution)
    joints = data.select(model.actuated)
    heel = {s: foot_spheres(model, s)[0] for s in SIDES}
    toe = {s: toe_sphere(model, s) for s in SIDES}
    q = np.zeros((model.n_coordinates, len(times)))  # the pelvis at the origin
    q[model.actuated_index] = joints.sample(times)
    q[model.tilt_index] = tilt
    points = model["points"].map(len(times))  # every time in one call
    x = np.array(points(q, np.zeros_like(q), model.default_parameters)[0])[0].reshape(
        len(times), len(model.point_names)
    )
    strike = {s: float(times[np.argmax(x[:, heel[s]])]) for s in SIDES}
    off = {s: float(times[np.argmin(x[:, toe[s]])]) for s in SIDES}
    zeni_right = strike["r"]
    strike["r"] = 0.0
    return GaitEvents(strike, off), zeni_right


def _sphere_bounds(
    model: GeneratedModel, events: GaitEvents, t: float, period: float, settings: FitSettings
):
    """Lower and upper bounds at time t of each sphere's bottom height and contact-point
    slip speed (NaN-free: unbounded entries are ±inf)."""
    s = settings
    lo_h, hi_h, lo_v, hi_v = [], [], [], []
    for i in model.sphere_indices:
        side = foot_of(model, i)
        stance = events.stance_fraction(side, t, period)
        loaded = stance is not None and (
            (i == foot_spheres(model, side)[0] and stance <= HEEL_LOADED)
            or (i == toe_sphere(model, side) and stance >= TOE_LOADED)
        )
        if loaded:
            lo_h.append(-s.sinkage - s.height_tolerance)
            hi_h.append(-s.sinkage + s.height_tolerance)
            lo_v.append(-s.slip_tolerance)
            hi_v.append(s.slip_tolerance)
            continue
        if stance is not None:
            lo_h.append(-s.sinkage)
        else:
            swing = events.swing_fraction(side, t, period)
            ramp = min(1.0, swing / SWING_RAMP, (1 - swing) / SWING_RAMP)
            lo_h.append(-s.sinkage + (s.sinkage + s.clearance) * ramp)
        hi_h.append(np.inf)
        lo_v.append(-np.inf)
        hi_v.append(np.inf)
    return lo_h + lo_v, hi_h + hi_v


def _sphere_rows(model: GeneratedModel):
    rows = list(model.sphere_indices)
    return rows, model.point_radii[rows]


def _sphere_kinematics(model: GeneratedModel, q, qd):
    """Bottom heights (m, + up) and contact-point slip speeds (m/s, + forward) of every
    contact sphere, as in the contact law (contact point midway into the overlap)."""
    rows, radii = _sphere_rows(model)
    pos, vel, _, omega = model["points"](q, qd, model.default_parameters)
    centre_y = pos[1, rows].T if isinstance(pos, ca.SX) else np.array(pos)[1, rows]
    spin = ca.vec(omega[rows]) if isinstance(pos, ca.SX) else np.array(omega).ravel()[rows]
    vx = vel[0, rows].T if isinstance(pos, ca.SX) else np.array(vel)[0, rows]
    depth = radii - centre_y
    return centre_y - radii, vx + spin * (radii - depth / 2)


def _guess(
    model: GeneratedModel,
    d: FourierGait,
    tilt: float,
    events: GaitEvents,
    times: np.ndarray,
    settings: FitSettings,
):
    """Initial guess: the data's joint angles, the given tilt, and the pelvis motion that
    puts the lowest loaded sphere at −sinkage (pelvis ty samples), at the pelvis speed that
    makes it roll without slip (m/s)."""
    n = model.n_coordinates
    y_i = model.height_index
    heights, speeds = [], []
    for t in times:
        angle, velocity, _ = d.evaluate(t)
        q, qd = _pose(model, angle, tilt), np.zeros(n)
        qd[model.actuated_index] = velocity
        bottoms, slips = _sphere_kinematics(model, q, qd)
        lo, _ = _sphere_bounds(model, events, t, d.period, settings)
        loaded = np.array(lo[: len(bottoms)]) < -settings.sinkage
        lowest = (
            np.argmin(np.where(loaded, bottoms, np.inf)) if loaded.any() else np.argmin(bottoms)
        )
        heights.append(-settings.sinkage - bottoms[lowest])
        speeds.append(-slips[lowest])
    # the data's stance feet slip against one another; the median is the robust speed
    return {y_i: np.array(heights)}, float(np.median(speeds))


def fit_reference(
    model: GeneratedModel,
    data: FourierGait,
    settings: FitSettings = FitSettings(),
    ipopt_options: dict | None = None,
    print_level: int = 0,
) -> FitResult:
    """Solve the fit (see the module docstring) from the data as the initial guess.

    Decision variables: the Fourier coefficients C (n × 2K+1) of every coordinate, the mean
    speed, and the coordinates and speeds at the samples, tied to C by linear equalities
    (so each sample's ground constraints depend on that sample's 2n values only: a sparse
    problem)."""
    s = settings
    n, K, period = model.n_coordinates, data.harmonics, data.period
    width = 2 * K + 1
    tilt_i, x_i = model.tilt_index, model.forward_index
    a = model.actuated_index
    events, zeni_right = zeni_events(model, data, s.tilt)
    d = data.select(model.actuated)
    times = period * np.arange(s.samples) / s.samples
    basis = np.array([fourier_basis(tk, K, period)[0] for tk in times]).T  # width × N
    basis_rate = np.array([fourier_basis(tk, K, period)[1] for tk in times]).T
    d_values, d_speeds = d.sample(times), np.array([d.evaluate(tk)[1] for tk in times]).T

    q, qd = ca.SX.sym("q", n), ca.SX.sym("qd", n)
    sample = ca.Function("sample", [q, qd], [ca.vertcat(*_sphere_kinematics(model, q, qd))])
    C, speed = ca.SX.sym("C", n, width), ca.SX.sym("speed")
    Q, Qd = ca.SX.sym("Q", n, s.samples), ca.SX.sym("Qd", n, s.samples)
    rates = ca.SX.zeros(n)
    rates[x_i] = speed
    ground = sample.map(s.samples)(Q, Qd)
    tie_angles = Q - ca.mtimes(C, basis) - ca.mtimes(rates, times[None, :])
    tie_speeds = Qd - ca.mtimes(C, basis_rate) - ca.repmat(rates, 1, s.samples)
    objective = (
        ca.sumsqr(Q[a, :] - d_values) + VELOCITY_WEIGHT * ca.sumsqr(Qd[a, :] - d_speeds)
    ) / s.samples
    g = ca.vertcat(ca.vec(tie_angles), ca.vec(tie_speeds), ca.vec(ground))
    lbg, ubg = [0.0] * (2 * n * s.samples), [0.0] * (2 * n * s.samples)
    for tk in times:
        lo, hi = _sphere_bounds(model, events, tk, period, s)
        lbg += lo
        ubg += hi

    x = ca.vertcat(ca.vec(C), speed, ca.vec(Q), ca.vec(Qd))
    lbx, ubx = -np.inf * np.ones(x.shape[0]), np.inf * np.ones(x.shape[0])

    def fix(row, col, value):  # an entry of C, column-major
        lbx[col * n + row] = ubx[col * n + row] = value

    fix(x_i, 0, 0.0)  # tx is free of a constant offset
    fix(tilt_i, 0, s.tilt)
    for col in range(1, width):
        fix(tilt_i, col, 0.0)  # the tilt is constant

    pelvis, speed0 = _guess(model, d, s.tilt, events, times, s)
    guess = np.zeros((n, width))
    guess[a] = d.coefficients
    guess[tilt_i, 0] = s.tilt
    for row, samples in pelvis.items():
        guess[row] = np.linalg.lstsq(basis.T, samples, rcond=None)[0]
    guess_rates = np.zeros((n, 1))
    guess_rates[x_i] = speed0
    Q0 = guess @ basis + guess_rates * times[None, :]
    Qd0 = guess @ basis_rate + guess_rates
    x0 = np.concatenate([guess.T.ravel(), [speed0], Q0.T.ravel(), Qd0.T.ravel()])

    options = {
        "ipopt.print_level": print_level,
        "print_time": False,
        "ipopt.tol": 1e-9,
        "ipopt.max_iter": 500,
    }
    options.update(ipopt_options or {})
    solver = ca.nlpsol("fit_reference", "ipopt", {"x": x, "f": objective, "g": g}, options)
    solution = solver(x0=x0, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg)
    stats = solver.stats()
    values = np.array(solution["x"]).ravel()
    coefficients = values[: n * width].reshape(width, n).T
    fitted_speed = float(values[n * width])
    fitted_rates = np.zeros(n)
    fitted_rates[x_i] = fitted_speed
    reference = FourierGait(tuple(model.coordinates), coefficients, period, fitted_rates)

    fine = np.linspace(0, period, 2241)[:-1]
    deviation = np.rad2deg(reference.select(model.actuated).sample(fine) - d.sample(fine))
    return FitResult(
        reference=reference,
        events=events,
        zeni_right_heel_strike=zeni_right,
        settings=s,
        status=stats["return_status"],
        iterations=int(stats["iter_count"]),
        rmse_deg=dict(zip(model.actuated, np.sqrt(np.mean(deviation**2, axis=1)).tolist())),
        max_deg=dict(zip(model.actuated, np.abs(deviation).max(axis=1).tolist())),
        speed=fitted_speed,
        tilt=float(coefficients[tilt_i, 0]),
    )


def ground_violations(
    model: GeneratedModel,
    reference: FourierGait,
    events: GaitEvents,
    settings: FitSettings,
    samples: int,
) -> np.ndarray:
    """Largest violation (m or m/s, ≥ 0) of the fit's bounds at each of ``samples`` times
    of the cycle: a check of a fitted reference between and beyond its fit samples."""
    full = reference.select(model.coordinates)
    worst = []
    for t in reference.period * np.arange(samples) / samples:
        q, qd, _ = full.evaluate(t)
        values = np.concatenate(_sphere_kinematics(model, q, qd))
        lo, hi = _sphere_bounds(model, events, t, reference.period, settings)
        worst.append(max(0.0, np.max(np.array(lo) - values), np.max(values - np.array(hi))))
    return np.array(worst)


def provenance(result: FitResult, model: GeneratedModel, data_path) -> list[str]:
    """The comment header of a fitted reference file: how it was made and how far it is
    from the data."""
    s, e = result.settings, result.events
    joints = model.actuated
    return [
        "Consistent reference gait for biogait: the data's 8-harmonic Fourier form refitted by",
        "`biogait fit-reference` (biogait/controller/reference_fit.py) so that on the model",
        f"{model.name} (model file sha256 {model.manifest['model_file_sha256'][:16]}...) "
        "the feet meet",
        "level ground where the gait events say they do. Rows: every model coordinate (rad, m);",
        "pelvis_tx has a rate (the mean speed, m/s). t = 0 is right heel strike; period "
        f"{result.reference.period} s.",
        f"Data: {Path(data_path).name} (Bovi et al. 2011 via the seed paper). Objective: mean over "
        f"{s.samples} samples of the squared joint-angle error (1/rad^2) + {VELOCITY_WEIGHT} s^2 x "
        "the squared joint-speed error.",
        "Gait events, Zeni's method on the data (s): right heel strike 0 (the data's definition; "
        f"Zeni reads {result.zeni_right_heel_strike:.3f}), "
        f"left toe-off {e.toe_off['l']:.3f}, left heel strike {e.heel_strike['l']:.3f}, "
        f"right toe-off {e.toe_off['r']:.3f}.",
        f"Loading: heel sphere to {HEEL_LOADED:.0%} of stance, toe sphere from {TOE_LOADED:.0%}; "
        f"loaded spheres at -{s.sinkage * 1e3:g} mm (+-{s.height_tolerance * 1e3:g} mm), rolling "
        f"(slip +-{s.slip_tolerance:g} m/s); swing clearance {s.clearance * 1e3:g} mm "
        f"(ramped over {SWING_RAMP:.0%} of swing); pelvis tilt {np.rad2deg(s.tilt):g} deg.",
        f"Ipopt: {result.status} in {result.iterations} iterations; mean speed "
        f"{result.speed:.4f} m/s.",
        "Distance from the data, deg (" + " ".join(joints) + "):",
        "  RMSE " + " ".join(f"{result.rmse_deg[j]:.2f}" for j in joints),
        "  max  " + " ".join(f"{result.max_deg[j]:.2f}" for j in joints),
    ]
