"""Bad model files: one clear line naming file, field and value, exit code 2, and no file
in the generated folder touched."""

from __future__ import annotations

import pytest

from biogait.cli import main
from biogait.model import model_file

SHIPPED = model_file().read_text()


def edited(old: str, new: str, count: int = 1) -> str:
    assert old in SHIPPED, old
    return SHIPPED.replace(old, new, count)


CASES = {
    "toml syntax error": (edited('name = "amini2025"', 'name = "amini2025'), "toml", None),
    "unknown parent": (
        edited('parent = "thigh_r"', 'parent = "thigh_x"'),
        "bodies[2].parent",
        "thigh_x",
    ),
    "cycle": (
        edited(
            'parent = "hat"\njoint = "hip_flexion_r"', 'parent = "shank_r"\njoint = "hip_flexion_r"'
        ),
        "bodies[1].parent",
        "cycle",
    ),
    "duplicate body": (edited('name = "shank_l"', 'name = "shank_r"'), "name", "shank_r"),
    "duplicate coordinate": (
        edited('"pelvis_tx", "pelvis_ty"]', '"pelvis_tx", "pelvis_tx"]'),
        "model.coordinates",
        "pelvis_tx",
    ),
    "zero mass": (edited("mass = 8.25393044065955", "mass = 0.0"), "bodies[1].mass", "0.0"),
    "negative inertia": (
        edited("inertia = 0.0414317", "inertia = -0.0414317"),
        "bodies[2].inertia",
        "-0.0414317",
    ),
    "nan": (edited("mass = 3.28998291749041", "mass = nan"), "bodies[2].mass", "nan"),
    "infinity": (edited("gravity = 9.81", "gravity = inf"), "model.gravity", "inf"),
    "wrong vector length": (
        edited("com = [0.0, -0.187014]", "com = [0.0, -0.187014, 0.0]"),
        "bodies[1].com",
        "0.187014",
    ),
    "point on unknown body": (
        edited('body = "foot_r"', 'body = "foot_x"'),
        "points[0].body",
        "foot_x",
    ),
    "name with a quote": (
        edited('name = "heel_r"', 'name = "heel\\"r"'),
        "points[0].name",
        'heel"r',
    ),
    "name with a space": (edited('name = "toe_l"', 'name = "toe l"'), "points[5].name", "toe l"),
    "name with comment end": (
        edited('name = "push"', 'name = "push*/"'),
        "points[6].name",
        "push*/",
    ),
    "unknown field": (
        edited("radius = 0.05", "radius = 0.05\nradios = 0.05"),
        "points[0].radios",
        "0.05",
    ),
    "negative radius": (edited("radius = 0.05", "radius = -0.05"), "points[0].radius", "-0.05"),
    "missing mass": (edited("mass = 1.3014400395931052\n", "", 1), "bodies[6].mass", "missing"),
}


@pytest.fixture
def generated_root(tmp_path):
    """A generated root with a sentinel model folder that must stay untouched."""
    root = tmp_path / "generated"
    (root / "amini2025").mkdir(parents=True)
    (root / "amini2025" / "manifest.json").write_text("sentinel")
    return root


def snapshot(root):
    return {
        str(p.relative_to(root)): p.read_bytes() for p in sorted(root.rglob("*")) if p.is_file()
    }


def run_bad(path, root, capsys):
    before = snapshot(root)
    code = main(["regenerate", "--model", str(path), "--out", str(root)])
    err = capsys.readouterr().err.strip()
    assert code == 2
    assert len(err.splitlines()) == 1, err
    assert snapshot(root) == before
    assert not [p for p in root.iterdir() if p.name.startswith(".")]
    return err


@pytest.mark.parametrize("case", sorted(CASES))
def test_bad_model_file(case, tmp_path, generated_root, capsys):
    text, field, value = CASES[case]
    path = tmp_path / "bad.toml"
    path.write_text(text)
    err = run_bad(path, generated_root, capsys)
    assert str(path) in err
    assert field in err
    if value is not None:
        assert value in err


def test_missing_model_file(tmp_path, generated_root, capsys):
    missing = tmp_path / "nowhere.toml"
    err = run_bad(missing, generated_root, capsys)
    assert str(missing) in err and "no such file" in err


def test_shipped_model_is_valid(model_description):
    assert len(model_description.coordinates) == 9
    assert model_description.actuated[0] == "ankle_angle_r"
    assert [b.name for b in model_description.bodies][0] == "hat"
    assert abs(sum(b.mass for b in model_description.bodies) - 66.52) < 0.01
