"""What a collocated gait is like, beside the human targets: the objective's terms, the
paper's exact energy, each joint's distance from the data, the contact pattern, the ground
reaction forces, the pelvis's speed swing, the joint moments and the feet's slip.

The contact pattern and forces are those of the collocated motion sampled every
:data:`SAMPLE` s (the interval polynomials between the points, the contact law at every
sample) and laid end to end over three cycles, so that :func:`~biogait.controller.
contact_pattern.contact_pattern` reads it as it reads a simulation. The joint moments are
the inverse dynamics' at the collocation points.
"""

from __future__ import annotations

from functools import cache

import casadi as ca
import numpy as np

from ...controller.body import body_mass, body_weight
from ...controller.contact_pattern import HUMAN_PEAK_MOMENTS, STANCE_LOAD, contact_pattern
from ...controller.ground import GroundModel
from ...controller.simulation import point_wrenches, sphere_contacts
from ...legs import SIDES, foot_spheres, joint_kind
from ...model import GeneratedModel
from .terms import term_weights

SAMPLE = 1e-3  # s


@cache
def contact_function(model: GeneratedModel, ground: GroundModel) -> ca.Function:
    """(q, q̇) ↦ (point wrenches (3k), each sphere's normal force, slip speed |v_t|): the
    contact law of the simulation, one sphere after another in model order."""
    n, p = model.n_coordinates, model.default_parameters
    q, qd = ca.SX.sym("q", n), ca.SX.sym("qd", n)
    contacts = sphere_contacts(model, q, qd, p, ground)
    f = point_wrenches(model, q, qd, p, 0.0, ground, contacts)
    normal = ca.vertcat(*[c.normal for c in contacts.values()])
    slip = ca.vertcat(*[ca.sqrt(c.slip_x**2 + c.slip_y**2) for c in contacts.values()])
    return ca.Function("contact", [q, qd], [f, normal, slip])


def gait_figures(collocation, scaled: np.ndarray, smoothing: float) -> dict:
    """The figures of Ipopt's z̃ (module docstring), JSON-ready."""
    problem, model = collocation.problem, collocation.problem.model
    states, accelerations = collocation.unpack(scaled)
    n, a = model.n_coordinates, model.actuated_index
    period, mass = problem.period, body_mass(model)
    terms = collocation.terms(scaled, smoothing)
    weights = dict(
        zip((term.name for term in problem.terms), term_weights(problem.weights, problem.terms))
    )
    objective = sum(weights[name] * value for name, value in terms.items())

    points = collocation.times[1:]
    q, qd = states[:n, 1:], states[n:, 1:]
    tau = np.array(
        model["inverse_dynamics"](
            q,
            qd,
            accelerations,
            np.array(contact_function(model, problem.ground).map(len(points))(q, qd)[0]),
            model.default_parameters,
        )
    )[a]
    quadrature = collocation.quadrature
    exact_energy = float(np.sum(np.abs(tau * qd[a]), axis=0) @ quadrature)
    data = problem.data.select(model.actuated).sample(points)
    rmse = np.rad2deg(np.sqrt(((q[a] - data) ** 2) @ quadrature))

    times = np.arange(0.0, 3 * period, SAMPLE)
    dense = collocation.interpolate(states, times)
    contact = contact_function(model, problem.ground).map(len(times))
    f, normal, slip = (np.array(v) for v in contact(dense[:n], dense[n:]))
    run = {"t": times, "f": f}
    pattern = contact_pattern(model, run, settle=0)
    weight = body_weight(model)
    one = times < period
    vertical = {
        s: f[[3 * i + 1 for i in foot_spheres(model, s)[1]]].sum(axis=0)[one] / weight
        for s in SIDES
    }
    speed = dense[n + model.forward_index, one]
    mean_speed = float(states[model.forward_index, -1] / period)
    loaded = normal[:, one] > STANCE_LOAD  # a sphere carrying what makes a foot loaded
    moments = {}
    for kind in HUMAN_PEAK_MOMENTS:
        rows = [i for i, j in enumerate(model.actuated) if joint_kind(model, j) == kind]
        moments[kind] = float(np.abs(tau[rows]).max() / mass)
    return {
        "objective": objective,
        "terms": terms,
        "weights": weights,
        "exact_energy_W": exact_energy,
        "smoothing_W": smoothing,
        "rmse_deg": dict(zip(model.actuated, rmse.tolist())),
        "contact_pattern": None if pattern is None else pattern.as_dict(),
        "vertical_grf_bw": {
            s: {"peak": float(v.max()), "humps": _humps(v)} for s, v in vertical.items()
        },
        "mean_speed": mean_speed,
        "speed_swing": float(np.max(np.abs(speed - mean_speed)) / mean_speed),
        "peak_moment_n_m_per_kg": moments,
        "peak_torque_n_m": dict(zip(model.actuated, np.abs(tau).max(axis=1).tolist())),
        "max_loaded_slip_m_per_s": float(slip[:, one][loaded].max()) if loaded.any() else 0.0,
    }


def _humps(force: np.ndarray, prominence: float = 0.05) -> list[float]:
    """The peaks of a foot's vertical force along the cycle (periodic) over 0.5 BW that
    stand ``prominence`` BW above the lowest force between them and any higher peak, in
    body weights: two for a human stance."""
    m = len(force)
    order = np.argsort(-force)
    peaks = []
    for i in order:
        if force[i] <= 0.5:
            break
        if not (force[i] >= force[(i - 1) % m] and force[i] >= force[(i + 1) % m]):
            continue
        # the lowest force on the way to the nearest higher sample, each way round
        lowest = []
        for step in (1, -1):
            j, low = i, force[i]
            while True:
                j = (j + step) % m
                if j == i or force[j] > force[i]:
                    break
                low = min(low, force[j])
            lowest.append(low if j != i else force.min())
        if force[i] - max(lowest) >= prominence:
            peaks.append(float(force[i]))
    return sorted(peaks, reverse=True)
