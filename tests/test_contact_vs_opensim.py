"""The contact law against OpenSim 4.6's SmoothSphereHalfSpaceForce, computed in a worker
process (OpenSim and CasADi cannot share one): on level ground, and on slopes, where
OpenSim's ContactHalfSpace is rotated by the slope's angle."""

from __future__ import annotations

import importlib.util

import numpy as np
import pytest

from biogait.controller.contact import contact_constants, sphere_wrench_function
from biogait.controller.ground import Slope

pytestmark = pytest.mark.skipif(importlib.util.find_spec("opensim") is None,
                                reason="opensim is not installed")


def test_sphere_contact_matches_opensim(model):
    from biogait.interop.opensim_worker import run_task

    constants = contact_constants(model.manifest)
    wrench = sphere_wrench_function(constants)
    radii = sorted({pt["radius"] for pt in model.manifest["points"] if pt["radius"]})
    rng = np.random.default_rng(41)
    cases = []
    for i in range(60):
        radius = radii[i % len(radii)]
        cases.append({"radius": radius, "angle": rng.uniform(-1, 1),
                      "center": [rng.uniform(-1, 1), radius - rng.uniform(0.0, 0.03)],
                      # lifting faster than 2/(3 dissipation) = 0.33 m/s, the force is zero
                      "velocity": [rng.uniform(-1.5, 1.5), rng.uniform(-1.0, 0.25)],
                      "omega": rng.uniform(-6, 6)})
    expected = np.array(run_task("sphere_contact",
                                 {"constants": constants, "cases": cases})["wrenches"])
    ours = np.array([np.array(wrench(c["center"], c["velocity"], c["omega"], c["radius"]))
                     .ravel() for c in cases])
    assert np.abs(expected[:, 1]).min() > 1e-3  # every case is in contact
    relative = np.abs(ours - expected).max(axis=1) / np.abs(expected).max(axis=1)
    assert relative.max() <= 1e-8


@pytest.mark.parametrize("angle", [5.0, -5.0, 12.0])
def test_sphere_contact_on_a_slope_matches_opensim(model, angle):
    from biogait.interop.opensim_worker import run_task

    constants = contact_constants(model.manifest)
    wrench = sphere_wrench_function(constants, Slope(angle))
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
        cases.append({"radius": radius, "angle": rng.uniform(-1, 1), "center": list(center),
                      "velocity": list(velocity), "omega": rng.uniform(-6, 6)})
    expected = np.array(run_task("sphere_contact", {"constants": constants, "cases": cases,
                                                    "slope": angle})["wrenches"])
    ours = np.array([np.array(wrench(c["center"], c["velocity"], c["omega"], c["radius"]))
                     .ravel() for c in cases])
    assert np.abs(expected @ np.r_[normal, 0]).min() > 1e-3  # every case pushed off the plane
    relative = np.abs(ours - expected).max(axis=1) / np.abs(expected).max(axis=1)
    assert relative.max() <= 1e-8


def test_contact_pushes_up_and_opposes_slip(model):
    constants = contact_constants(model.manifest)
    wrench = sphere_wrench_function(constants)
    fx, fy, _ = np.array(wrench([0, 0.04], [0.5, 0], 0, 0.05)).ravel()
    assert fy > 0 and fx < 0
    assert np.allclose(np.array(wrench([0, 0.2], [0.5, -1], 3, 0.05)).ravel(), 0, atol=1e-9)
