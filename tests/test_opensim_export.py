"""The exported OpenSim model against our equations: Simbody's M, bias, point kinematics
and contact forces at random states (OpenSim runs in a worker process)."""

from __future__ import annotations

import importlib.util

import numpy as np
import pytest
from opensim_contact import agrees_with_opensim

from biogait.cli import main
from biogait.contact import model_contact
from biogait.controller.ground import LEVEL
from biogait.interop.opensim_worker import run_task

# only the worker imports OpenSim (it cannot share a process with CasADi); CI installs it
pytestmark = pytest.mark.skipif(
    importlib.util.find_spec("opensim") is None, reason="opensim is not installed"
)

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
    points = [
        {
            "body": pt["body"],
            "radius": pt["radius"],
            "position": [
                p[model.parameter_names.index(f"{pt['name']}.x")],
                p[model.parameter_names.index(f"{pt['name']}.y")],
            ],
        }
        for pt in model.manifest["points"]
    ]
    states = _states(model)
    answer = run_task(
        "osim_dynamics",
        {
            "osim": str(exported),
            "coordinates": model.coordinates,
            "points": points,
            "states": [(q.tolist(), qd.tolist()) for q, qd in states],
        },
    )
    contact_law, constants = model_contact(model.manifest)
    in_contact = 0
    for (q, qd), theirs in zip(states, answer["states"]):
        M = np.array(model["mass_matrix"](q, p))
        h = np.array(model["bias"](q, qd, p)).ravel()
        assert np.abs(M - theirs["M"]).max() <= 1e-9 * np.abs(M).max()
        assert np.abs(h - theirs["bias"]).max() <= 1e-9 * np.abs(h).max()
        pos, vel, _, omega = (np.array(v) for v in model["points"](q, qd, p))
        np.testing.assert_allclose(pos.T, theirs["positions"], atol=1e-12)
        np.testing.assert_allclose(vel.T, theirs["velocities"], atol=1e-12)
        laws = [
            contact_law.sphere(
                pos[:, i], vel[:, i], omega.ravel()[i], pt["radius"], constants, LEVEL
            )
            for i, pt in enumerate(model.manifest["points"])
            if pt["radius"]
        ]
        for law, wrench in zip(laws, theirs["wrenches"]):
            assert agrees_with_opensim(law, wrench, constants, tolerance=1e-9)
        in_contact += max(abs(float(law.fy)) for law in laws) > 10
    assert in_contact >= 5  # the contact forces were really compared


def test_round_trip_export_import_regenerate(model, exported, tmp_path):
    """export-osim, import-osim, regenerate: the same dynamics to 1e-12 (coordinates
    matched by name; the imported file orders them from the tree)."""
    from biogait.model import load

    toml = tmp_path / "round_trip.toml"
    assert main(["import-osim", str(exported), "--out", str(toml)]) == 0
    assert main(["regenerate", "--model", str(toml), "--out", str(tmp_path / "gen")]) == 0
    again = load(model.name, tmp_path / "gen")
    order = [again.coordinates.index(c) for c in model.coordinates]
    rng = np.random.default_rng(11)
    for _ in range(20):
        q, qd = rng.uniform(-1, 1, model.n_coordinates), rng.uniform(-2, 2, model.n_coordinates)
        q2, qd2 = np.zeros_like(q), np.zeros_like(qd)
        q2[order], qd2[order] = q, qd
        M = np.array(model["mass_matrix"](q, model.default_parameters))
        M2 = np.array(again["mass_matrix"](q2, again.default_parameters))[np.ix_(order, order)]
        h = np.array(model["bias"](q, qd, model.default_parameters)).ravel()
        h2 = np.array(again["bias"](q2, qd2, again.default_parameters)).ravel()[order]
        np.testing.assert_allclose(M2, M, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(h2, h, rtol=1e-12, atol=1e-11)
    assert sorted(again.point_names) == sorted(model.point_names)


def test_welded_body_is_merged_by_the_parallel_axis_theorem(model, exported, tmp_path):
    """Locking the right ankle welds the foot to the shank: one body fewer, same total
    mass, and the merged inertia about the merged centre of mass."""
    text = exported.read_text().replace(
        '<Coordinate name="ankle_angle_r">',
        '<Coordinate name="ankle_angle_r"><locked>true</locked>',
    )
    locked = tmp_path / "locked.osim"
    locked.write_text(text)
    toml = tmp_path / "locked.toml"
    assert main(["import-osim", str(locked), "--out", str(toml)]) == 0
    from biogait.codegen.model_file import load_model
    from biogait.model import model_file

    merged = load_model(toml)
    original = load_model(model_file())
    assert len(merged.bodies) == len(original.bodies) - 1
    assert "ankle_angle_r" not in merged.coordinates
    assert sum(b.mass for b in merged.bodies) == pytest.approx(sum(b.mass for b in original.bodies))
    shank = next(b for b in merged.bodies if b.name == "shank_r")
    s, f = (next(b for b in original.bodies if b.name == n) for n in ("shank_r", "foot_r"))
    ox, oy = f.joint_in_parent
    com = (s.mass * np.array(s.com) + f.mass * (np.array(f.com) + [ox, oy])) / (s.mass + f.mass)
    np.testing.assert_allclose(shank.com, com, atol=1e-12)
    expected = (
        s.inertia
        + s.mass * np.sum((np.array(s.com) - com) ** 2)
        + f.inertia
        + f.mass * np.sum((np.array(f.com) + [ox, oy] - com) ** 2)
    )
    assert shank.inertia == pytest.approx(expected, rel=1e-12)


def test_unrepresentable_joint_fails_naming_it(exported, tmp_path, capsys):
    text = exported.read_text()
    start = text.index('<PinJoint name="knee_angle_l_joint">')
    end = text.index("</PinJoint>", start) + len("</PinJoint>")
    ball = text[start:end].replace("PinJoint", "BallJoint")
    bad = tmp_path / "ball.osim"
    bad.write_text(text[:start] + ball + text[end:])
    out = tmp_path / "ball.toml"
    assert main(["import-osim", str(bad), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert "joint knee_angle_l_joint" in err and "BallJoint" in err
    assert len(err.splitlines()) == 1 and not out.exists()


def test_opensim_as_the_plant_agrees_with_ours(model):
    """Two gait cycles of the baseline on the consistent reference, through every heel
    strike and toe-off, our controller at 1 kHz (held) driving OpenSim's plant and
    integrator, and driving our compiled plant at a converged step of 0.05 ms (the plants
    are compared here, not the integrators: the default step's accuracy is
    tests/test_simulation_convergence.py's): the same contact onsets, the joints within
    0.01°, the distance within 0.05 %."""
    from biogait.controller.body import foot_forces
    from biogait.controller.parameters import BASELINE, load_controller
    from biogait.controller.reference import CONSISTENT_REFERENCE, load_fourier_csv
    from biogait.controller.simulation import ClosedLoop, reference_state
    from biogait.interop.opensim_plant import run_opensim_plant
    from biogait.legs import SIDES

    reference = load_fourier_csv(CONSISTENT_REFERENCE)
    c = load_controller(BASELINE, model).vector()
    x0 = reference_state(model, reference)
    duration = 2 * reference.period
    theirs = run_opensim_plant(model, x0, duration, c, reference)
    ours = ClosedLoop(model, step=5e-5).run(x0, duration, c, reference, model.default_parameters)
    assert theirs["fall_time"] is None and theirs["x"].shape == ours["x"].shape
    for side in SIDES:  # each foot's onsets of load (> 50 N), the same updates
        onsets = [
            np.flatnonzero(np.diff((foot_forces(model, run, side)[1] > 50).astype(int)) == 1)
            for run in (ours, theirs)
        ]
        assert len(onsets[0]) >= 3 and len(onsets[0]) == len(onsets[1]), side
        assert np.abs(onsets[0] - onsets[1]).max() <= 2, side
    a = model.actuated_index
    assert np.rad2deg(np.abs(theirs["x"][a] - ours["x"][a])).max() < 0.01
    tx = model.forward_index
    assert abs(theirs["x"][tx, -1] / ours["x"][tx, -1] - 1) < 5e-4
    # the torques: within 5 N m but at the few updates where a sphere's slip crosses the
    # friction's transition, where OpenSim's law has its kink and ours its smooth window
    apart = np.abs(theirs["tau"] - ours["tau"])
    assert np.mean(apart <= 5.0) >= 0.995 and apart.max() <= 15.0


def test_kinematic_constraint_fails_naming_it(exported, tmp_path, capsys):
    text = exported.read_text()
    at = text.index("<ForceSet")  # a ConstraintSet is a child of Model, like ForceSet
    constrained = (
        text[:at] + '<ConstraintSet name="constraintset"><objects>'
        '<PointOnLineConstraint name="rail" /></objects></ConstraintSet>' + text[at:]
    )
    bad = tmp_path / "rail.osim"
    bad.write_text(constrained)
    assert main(["import-osim", str(bad), "--out", str(tmp_path / "rail.toml")]) == 2
    err = capsys.readouterr().err.strip()
    assert "constraint rail" in err and "PointOnLineConstraint" in err
