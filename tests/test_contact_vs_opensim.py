"""The contact law against OpenSim 4.6's SmoothSphereHalfSpaceForce, computed in a worker
process (OpenSim and CasADi cannot share one): on level ground, and on slopes, where
OpenSim's ContactHalfSpace is rotated by the slope's angle. The two laws are one wherever the
slip ratio r = slip / v_tr lies FRICTION_SMOOTHING or more from 1 (to 1e-8); within that
window ours is C∞ where OpenSim's has a kink, and the friction force differs by at most
μ_d δ/2 of the normal force (biogait/contact/hunt_crossley.py), which the cases near r = 1 check."""

from __future__ import annotations

import importlib.util

import numpy as np
import pytest
from opensim_contact import agrees_with_opensim, in_window

from biogait.contact import model_contact, sphere_wrench_function
from biogait.contact.hunt_crossley import LAW, sphere_contact
from biogait.controller.ground import LEVEL, Slope

pytestmark = pytest.mark.skipif(
    importlib.util.find_spec("opensim") is None, reason="opensim is not installed"
)


def _compare(cases, expected, constants, ground) -> int:
    """Our wrenches against OpenSim's (tests/opensim_contact.py); the number of cases in the
    smoothing's window."""
    near = 0
    for case, theirs in zip(cases, expected):
        law = sphere_contact(
            case["center"], case["velocity"], case["omega"], case["radius"], constants, ground
        )
        assert agrees_with_opensim(law, theirs, constants)
        near += in_window(law, constants)
    return near


def _near_transition(rng, radius, along, normal, v_tr):
    """A case sliding at about the transition velocity along the plane."""
    return {
        "radius": radius,
        "angle": rng.uniform(-1, 1),
        "center": list(rng.uniform(-1, 1) * along + (radius - 0.01) * normal),
        "velocity": list(v_tr * rng.uniform(0.97, 1.03) * along),
        "omega": 0.0,
    }


def test_sphere_contact_matches_opensim(model):
    from biogait.interop.opensim_worker import run_task

    _, constants = model_contact(model.manifest)
    wrench = sphere_wrench_function(LAW, constants, LEVEL)
    radii = sorted({pt["radius"] for pt in model.manifest["points"] if pt["radius"]})
    rng = np.random.default_rng(41)
    cases = []
    for i in range(60):
        radius = radii[i % len(radii)]
        cases.append(
            {
                "radius": radius,
                "angle": rng.uniform(-1, 1),
                "center": [rng.uniform(-1, 1), radius - rng.uniform(0.0, 0.03)],
                # lifting faster than 2/(3 dissipation) = 0.33 m/s, the force is zero
                "velocity": [rng.uniform(-1.5, 1.5), rng.uniform(-1.0, 0.25)],
                "omega": rng.uniform(-6, 6),
            }
        )
    cases += [
        _near_transition(
            rng,
            radii[i % len(radii)],
            np.array([1.0, 0.0]),
            np.array([0.0, 1.0]),
            constants["transition_velocity"],
        )
        for i in range(10)
    ]
    expected = np.array(
        run_task("sphere_contact", {"constants": constants, "cases": cases})["wrenches"]
    )
    assert np.abs(expected[:, 1]).min() > 1e-3  # every case is in contact
    assert _compare(cases, expected, constants, LEVEL) >= 10
    ours = np.array(
        [
            np.array(wrench(c["center"], c["velocity"], c["omega"], c["radius"])).ravel()
            for c in cases
        ]
    )  # the compiled form is the same law
    assert np.all(np.isfinite(ours))


@pytest.mark.parametrize("angle", [5.0, -5.0, 12.0])
def test_sphere_contact_on_a_slope_matches_opensim(model, angle):
    from biogait.interop.opensim_worker import run_task

    _, constants = model_contact(model.manifest)
    wrench = sphere_wrench_function(LAW, constants, Slope(angle))
    a = np.radians(angle)
    along, normal = np.array([np.cos(a), np.sin(a)]), np.array([-np.sin(a), np.cos(a)])
    radii = sorted({pt["radius"] for pt in model.manifest["points"] if pt["radius"]})
    rng = np.random.default_rng(43)
    cases = []
    for i in range(40):
        radius = radii[i % len(radii)]
        # the centre (radius - depth) above the plane, the velocity mostly along it
        center = rng.uniform(-1, 1) * along + (radius - rng.uniform(0.0, 0.03)) * normal
        velocity = rng.uniform(-1.5, 1.5) * along + rng.uniform(-1.0, 0.25) * normal
        cases.append(
            {
                "radius": radius,
                "angle": rng.uniform(-1, 1),
                "center": list(center),
                "velocity": list(velocity),
                "omega": rng.uniform(-6, 6),
            }
        )
    cases += [
        _near_transition(
            rng, radii[i % len(radii)], along, normal, constants["transition_velocity"]
        )
        for i in range(6)
    ]
    expected = np.array(
        run_task("sphere_contact", {"constants": constants, "cases": cases, "slope": angle})[
            "wrenches"
        ]
    )
    assert np.abs(expected @ np.r_[normal, 0]).min() > 1e-3  # every case pushed off the plane
    assert _compare(cases, expected, constants, Slope(angle)) >= 6
    ours = np.array(
        [
            np.array(wrench(c["center"], c["velocity"], c["omega"], c["radius"])).ravel()
            for c in cases
        ]
    )
    assert np.all(np.isfinite(ours))


def test_contact_pushes_up_and_opposes_slip(model):
    _, constants = model_contact(model.manifest)
    wrench = sphere_wrench_function(LAW, constants, LEVEL)
    fx, fy, _ = np.array(wrench([0, 0.04], [0.5, 0], 0, 0.05)).ravel()
    assert fy > 0 and fx < 0
    assert np.allclose(np.array(wrench([0, 0.2], [0.5, -1], 3, 0.05)).ravel(), 0, atol=1e-9)
