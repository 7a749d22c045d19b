"""The exported OpenSim model against our equations: Simbody's M, bias, point kinematics
and contact forces at random states (OpenSim runs in a worker process)."""

from __future__ import annotations

import importlib.util

import numpy as np
import pytest

from biogait.cli import main
from biogait.controller.contact import contact_constants, sphere_wrench
from biogait.opensim_worker import run_task

# only the worker imports OpenSim (it cannot share a process with CasADi); CI installs it
pytestmark = pytest.mark.skipif(importlib.util.find_spec("opensim") is None,
                                reason="opensim is not installed")

STATES = 30


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    out = tmp_path_factory.mktemp("osim") / "model.osim"
    assert main(["export-osim", "--out", str(out)]) == 0
    return out


def _states(model):
    """Random states, half with the feet near the ground (so contact forces act)."""
    rng = np.random.default_rng(7)
    y = model.coordinates.index("pelvis_ty")
    states = []
    for k in range(STATES):
        q, qd = rng.uniform(-0.6, 0.6, model.n_coordinates), rng.uniform(-2, 2, model.n_coordinates)
        q[y] = rng.uniform(0.80, 0.92) if k % 2 else rng.uniform(0.95, 1.2)
        states.append((q, qd))
    return states


def test_export_loads_without_warnings(model, tmp_path, capsys):
    out = tmp_path / "m.osim"
    assert main(["export-osim", "--out", str(out)]) == 0
    printed = capsys.readouterr()
    assert "loads without warnings" in printed.out and "[warning]" not in printed.err
    text = out.read_text()
    for name in model.coordinates:
        assert f'<Coordinate name="{name}">' in text
    assert text.count("<SmoothSphereHalfSpaceForce") == 6
    assert text.count("<CoordinateActuator") == len(model.actuated)


def test_simbody_agrees_with_the_generated_model(model, exported):
    p = model.default_parameters
    points = [{"body": pt["body"], "radius": pt["radius"],
               "position": [p[model.parameter_names.index(f"{pt['name']}.x")],
                            p[model.parameter_names.index(f"{pt['name']}.y")]]}
              for pt in model.manifest["points"]]
    states = _states(model)
    answer = run_task("osim_dynamics", {
        "osim": str(exported), "coordinates": model.coordinates, "points": points,
        "states": [(q.tolist(), qd.tolist()) for q, qd in states]})
    constants = contact_constants(model.manifest)
    in_contact = 0
    for (q, qd), theirs in zip(states, answer["states"]):
        M = np.array(model["mass_matrix"](q, p))
        h = np.array(model["bias"](q, qd, p)).ravel()
        assert np.abs(M - theirs["M"]).max() <= 1e-9 * np.abs(M).max()
        assert np.abs(h - theirs["bias"]).max() <= 1e-9 * np.abs(h).max()
        pos, vel, _, omega = (np.array(v) for v in model["points"](q, qd, p))
        np.testing.assert_allclose(pos.T, theirs["positions"], atol=1e-12)
        np.testing.assert_allclose(vel.T, theirs["velocities"], atol=1e-12)
        ours = np.array([[float(v) for v in sphere_wrench(pos[:, i], vel[:, i],
                                                          omega.ravel()[i], pt["radius"],
                                                          constants)]
                         for i, pt in enumerate(model.manifest["points"]) if pt["radius"]])
        scale = max(np.abs(ours).max(), 1.0)
        assert np.abs(ours - np.array(theirs["wrenches"])).max() <= 1e-9 * scale
        in_contact += np.abs(ours[:, 1]).max() > 10
    assert in_contact >= 5  # the contact forces were really compared
