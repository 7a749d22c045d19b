"""The contact law is a seam (biogait/contact/): a model file names its law, and a new law is
one new module. The linear spring–damper (biogait/contact/linear.py) shows it: the shipped
model with that law is read, generated, simulated and walks, its wrenches those of the law's
formula written here again in NumPy, and the OpenSim export refuses it."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from biogait.cli import main
from biogait.codegen.emit import regenerate
from biogait.codegen.model_file import ModelFileError, load_model
from biogait.contact import CONTACT_LAWS, DEFAULT_LAW, model_contact
from biogait.model import load, model_file

LINEAR = {
    "stiffness": 2e5,
    "damping": 2e3,
    "friction": 0.8,
    "transition_velocity": 0.05,
    "smoothing": 1e-3,
}


def _with_contact(tmp_path: Path, table: str, name: str = "amini2025_linear") -> Path:
    """The shipped model file with ``table`` as its [contact] table, renamed ``name``."""
    text = model_file().read_text()
    start = text.index("[contact]")
    end = text.index("\n\n", start)
    text = text[:start] + "[contact]\n" + table + text[end:]
    text = text.replace('name = "amini2025"', f'name = "{name}"', 1)
    path = tmp_path / f"{name}.toml"
    path.write_text(text)
    return path


def _linear_table(**changes) -> str:
    values = {**LINEAR, **changes}
    return 'law = "linear"\n' + "".join(f"{k} = {v!r}\n" for k, v in values.items())


@pytest.fixture(scope="module")
def linear_model(tmp_path_factory):
    folder = tmp_path_factory.mktemp("linear")
    path = _with_contact(folder, _linear_table())
    regenerate(path, folder / "generated")
    return load("amini2025_linear", folder / "generated")


def test_every_module_of_the_package_is_a_law():
    """The laws are found by file: each module's LAW, named as its module."""
    import biogait.contact

    folder = Path(biogait.contact.__file__).parent
    modules = sorted(p.stem for p in folder.glob("*.py") if p.stem != "__init__")
    assert list(CONTACT_LAWS) == modules == ["hunt_crossley", "linear"]
    assert CONTACT_LAWS[DEFAULT_LAW].opensim_force == "SmoothSphereHalfSpaceForce"
    assert CONTACT_LAWS["linear"].opensim_force is None


def test_the_shipped_model_names_its_law(model):
    law, constants = model_contact(model.manifest)
    assert law.name == "hunt_crossley" and set(constants) == set(law.constants)


@pytest.mark.parametrize(
    "table, field",
    [
        ('law = "spring"\nstiffness = 1.0\n', "contact.law"),
        ("law = 3\n", "contact.law"),
        (_linear_table() + "dissipation = 2.0\n", "contact.dissipation"),  # the other law's
        (_linear_table().replace("damping = 2000.0\n", ""), "contact.damping"),
        (_linear_table(stiffness=0.0), "contact.stiffness"),
        (_linear_table(friction=-0.1), "contact.friction"),
    ],
)
def test_the_reader_checks_the_named_laws_constants(tmp_path, table, field):
    with pytest.raises(ModelFileError, match=field):
        load_model(_with_contact(tmp_path, table))


def test_a_law_without_a_law_key_is_the_default(tmp_path):
    text = model_file().read_text()
    assert "law =" not in text[text.index("[contact]") :].split("\n\n")[0]
    assert load_model(model_file()).contact.law == DEFAULT_LAW


def _linear_wrench(center, velocity, omega, radius, c):
    """The linear law on level ground, from its docstring's formula (NumPy)."""
    k, d, mu, v_tr, w = (c[key] for key in LINEAR)
    depth = radius - center[1]
    vx, vy = velocity[0] + omega * radius, velocity[1]  # the lowest point: ω × (0, −R)
    v_in = -vy
    push = k * depth + d * v_in * 0.5 * (1 + np.tanh(depth / w))
    normal = 0.5 * (push + np.hypot(push, k * w))
    fx = -mu * normal * vx / np.hypot(vx, v_tr)
    return np.array([fx, normal, radius * fx])  # mz = r × f with r = (0, −R)


def test_the_simulation_uses_the_models_law(linear_model):
    """point_wrenches of the linear model at random states near the ground are the linear
    formula's on every sphere."""
    from biogait.controller.simulation import point_wrenches

    m, p = linear_model, linear_model.default_parameters
    _, constants = model_contact(m.manifest)
    rng = np.random.default_rng(3)
    touched = 0
    for _ in range(10):
        q = rng.normal(0, 0.3, m.n_coordinates)
        q[m.height_index] = rng.uniform(0.85, 0.95)
        qd = rng.normal(0, 1.0, m.n_coordinates)
        f = np.array(point_wrenches(m, q, qd, p, 0.0)).reshape(-1, 3)
        pos, vel, _, omega = (np.array(v) for v in m["points"](q, qd, p))
        for i in m.sphere_indices:
            radius = m.point_radii[i]
            expected = _linear_wrench(pos[:, i], vel[:, i], omega.ravel()[i], radius, constants)
            np.testing.assert_allclose(f[i], expected, rtol=1e-9, atol=1e-9)
            touched += pos[1, i] < radius
    assert touched >= 5


def test_the_model_with_the_linear_law_walks(linear_model):
    """The baseline controller walks the linear model 3 gait cycles in both modes; over
    the last two the spheres' mean vertical force is the body's weight (the mean vertical
    acceleration of a walk is zero)."""
    from biogait.controller.body import body_weight
    from biogait.controller.parameters import BASELINE, load_controller
    from biogait.controller.reference import CONSISTENT_REFERENCE, load_fourier_csv
    from biogait.controller.simulation import ClosedLoop, reference_state

    m = linear_model
    controller = load_controller(BASELINE, m)
    reference = load_fourier_csv(CONSISTENT_REFERENCE)
    weight = body_weight(m)
    for mode in ("held", "continuous"):
        run = ClosedLoop(m, mode=mode).run(
            reference_state(m, reference),
            3 * reference.period,
            controller.vector(),
            reference,
            m.default_parameters,
        )
        assert run["fall_time"] is None, mode
        assert run["x"][m.forward_index, -1] > 2.5, mode
        late = run["t"] >= run["t"][-1] - 2 * reference.period
        vertical = run["f"].reshape(-1, 3, run["f"].shape[1])[list(m.sphere_indices), 1]
        assert vertical[:, late].sum(axis=0).mean() == pytest.approx(weight, rel=0.03), mode


def test_the_opensim_export_refuses_a_law_opensim_lacks(tmp_path, capsys):
    path = _with_contact(tmp_path, _linear_table())
    out = tmp_path / "linear.osim"
    assert main(["export-osim", "--model", str(path), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "linear contact law" in err and str(path) in err and len(err.splitlines()) == 1
    assert not out.exists()
