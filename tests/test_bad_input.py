"""Bad numbers and bad input files are refused in one line with exit 2, before anything is
computed or written; good ones leave strict JSON with its provenance."""

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from biogait.cli import main
from biogait.controller.parameters import (
    BASELINE,
    ControllerFileError,
    controller_path,
    load_controller,
)
from biogait.controller.reference import CONSISTENT_REFERENCE, RAW_REFERENCE, load_fourier_csv
from biogait.controller.simulation import DEFAULT_STEPS
from biogait.input_files import InputFileError
from biogait.model import load, model_file
from biogait.provenance import write_json

MODEL = load()
JOINTS = tuple(MODEL.actuated)


def _refused(capsys, tmp_path, argv) -> str:
    """Run ``argv`` with --out in tmp_path; it must exit 2 with one line, writing nothing."""
    before = sorted(tmp_path.rglob("*"))
    assert main(argv) == 2, argv
    err = capsys.readouterr().err
    assert err.count("\n") == 1, err
    assert sorted(tmp_path.rglob("*")) == before
    return err


SIMULATE_REFUSALS = [
    (["--cycles", "nan"], "finite"),
    (["--cycles", "inf"], "finite"),
    (["--cycles", "1e9"], "outside"),
    (["--cycles", "1e-9"], "outside"),
    (["--push", "nan"], "finite"),
    (["--push", "inf"], "finite"),
    (["--push", "100", "--push-start", "nan"], "finite"),
    (["--push", "100", "--push-start", "100"], "after the run"),
    (["--push", "100", "--push-start", "-5"], "outside"),
    (["--push", "100", "--push-duration", "nan"], "finite"),
    (["--push", "100", "--push-duration", "0"], "outside"),
    (["--cycles", "1", "--push", "100"], "after the run"),
    (["--reference", "raw", "--speed", "nan"], "finite"),
    (["--reference", "raw", "--speed", "inf"], "finite"),
    (["--reference", "raw", "--speed", "1e6"], "outside"),
    (["--reference", "raw", "--sinkage", "nan"], "finite"),
    (["--reference", "raw", "--sinkage", "1e6"], "outside"),
    (["--cycles", ""], "number"),
    (["--ground", "slope:90"], "outside"),
    (["--ground", "step:0.5@3"], "outside"),
    (["--ground", "hill"], "expected"),
    (["--ground", "slope:nan"], "not finite"),
    (["--ground", "slope:5", "--plant", "opensim"], "level ground"),
    (["--subject", "height=-1.7,mass=70"], "outside"),
    (["--subject", "height=1.7,mass=0"], "outside"),
    (["--subject", "height=1.7,weight=70"], "expected"),
]


@pytest.mark.parametrize("options, reason", SIMULATE_REFUSALS)
def test_simulate_refuses_bad_numbers(options, reason, tmp_path, capsys):
    err = _refused(capsys, tmp_path, ["simulate", *options, "--out", str(tmp_path / "o")])
    assert reason in err


ROBUSTNESS_REFUSALS = [
    (["--push-start", "nan,100"], "finite"),
    (["--push-start", "1.5,100"], "after the run"),
    (["--workers", "0"], "outside"),
    (["--cycles", "0"], "outside"),
    (["--push", "nan"], "finite"),
    (["--push", "-30"], "outside"),
    (["--push-directions", "sideways"], "forward"),
    (["--push-directions", "forward,forward"], "forward"),
]


@pytest.mark.parametrize("options, reason", ROBUSTNESS_REFUSALS)
def test_robustness_refuses_bad_numbers(options, reason, tmp_path, capsys):
    err = _refused(capsys, tmp_path, ["robustness", *options, "--out", str(tmp_path / "o")])
    assert reason in err


def test_robustness_takes_both_directions_as_its_message_offers(tmp_path, capsys):
    assert (
        main(["robustness", "--push-directions", "both", "--dry-run", "--out", str(tmp_path / "o")])
        == 0
    )
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize(
    "argv",
    [
        ["animate", "RUN", "--playback", "nan"],
        ["animate", "RUN", "--fps", "0"],
        ["optimize", "--mesh", "3"],
        ["optimize", "--trust-radius", "nan"],
        ["optimize", "--push", "10,inf"],
        ["optimize", "--ipopt", "tol=nan"],
        ["optimize", "--stable-target", "nan"],
        ["optimize", "--robust", "--evaluations", "0"],
        ["optimize", "--seed", "-1"],
        ["demo", "--refit-radius", "nan"],
        ["fit-reference", "--sinkage", "nan"],
        ["stability", "--push-start", "5"],
        ["bench", "--repeats", "0"],
        ["example", "--state", "nan"],
        ["optimize", "--subject", "height=-1.7,mass=70"],
        ["optimize", "--subject", "height=1.7"],
        ["optimize", "--reference", "RUN/missing.csv"],
        ["fit-reference", "--subject", "mass=0"],
        ["fit-reference", "--subject", "height=1.7,mass=0"],
        ["steps", "--cycles", "nan"],
        ["steps", "--params", "RUN/missing.toml"],
        ["optimize", "--ground", "step:0.01@3"],
        ["optimize", "--ground", "slope:40"],
    ],
)
def test_other_commands_refuse_bad_numbers(argv, tmp_path, capsys):
    argv = [
        str(tmp_path / "run") if a == "RUN" else a.replace("RUN/", f"{tmp_path}/run/") for a in argv
    ]
    (tmp_path / "run").mkdir()
    (tmp_path / "run" / "trajectory.npz").write_bytes(b"")
    _refused(capsys, tmp_path, argv)


def _controller_text(**changes) -> str:
    text = BASELINE.read_text()
    for old, new in changes.items():
        assert old in text
        text = text.replace(old, new)
    return text


@pytest.mark.parametrize(
    "content, problem",
    [
        (b"\x00\x01\x02\xff" * 10, "not UTF-8"),
        ("[gains]\n# caf\xe9\n".encode("latin-1"), "not UTF-8"),
    ],
)
def test_binary_and_latin1_controller_files_are_refused(tmp_path, content, problem):
    path = tmp_path / "c.toml"
    path.write_bytes(content)
    with pytest.raises(ControllerFileError, match=problem):
        load_controller(path, MODEL)


def test_a_folder_an_empty_name_and_a_device_are_refused(tmp_path):
    for path, problem in ((tmp_path, "folder"), ("/dev/zero", "regular file")):
        with pytest.raises(ControllerFileError, match=problem):
            load_controller(path, MODEL)
    with pytest.raises(ControllerFileError, match="empty"):
        controller_path("")


def test_a_fifo_is_refused_without_hanging(tmp_path):
    fifo = tmp_path / "fifo.toml"
    os.mkfifo(fifo)
    result = subprocess.run(
        [sys.executable, "-m", "biogait.cli", "simulate", "--params", str(fifo), "--dry-run"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert result.returncode == 2 and "regular file" in result.stderr


@pytest.mark.parametrize(
    "old, new, problem",
    [
        (
            "mid_stance      = { ankle_angle_r = 0.5606, hip_flexion_r = 0.4394 }",
            "mid_stance      = { ankle_angle_r = 0.5606, knee_angle_r = 0.4394 }",
            "knees",
        ),
        ("kp_tilt = 277.331957339034", "kp_tilt = 1e300", "paper's bounds"),
        ("ankle_angle_r = 1778.21967644131", "ankle_angle_r = -1.0", "paper's bounds"),
        ("ankle_angle_r = 1778.21967644131, ", "", "missing"),
        ("ankle_angle_r = 1778.21967644131", "ankle_angle_x = 1778.21967644131", "not an actuated"),
    ],
)
def test_controller_values_outside_the_paper_are_refused(tmp_path, old, new, problem):
    path = tmp_path / "c.toml"
    path.write_text(_controller_text(**{old: new}))
    with pytest.raises(ControllerFileError, match=problem):
        load_controller(path, MODEL)


def test_gains_as_a_positional_list_are_refused(tmp_path):
    text = BASELINE.read_text()
    start = text.index("kp = {")
    end = text.index("}", start) + 1
    path = tmp_path / "c.toml"
    path.write_text(text[:start] + "kp = [1, 2, 3, 4, 5, 6]" + text[end:])
    with pytest.raises(ControllerFileError, match="by position"):
        load_controller(path, MODEL)


def test_unknown_initial_state_coordinates_are_refused(tmp_path):
    optimized = controller_path("optimized")
    text = optimized.read_text().replace("pelvis_ty = ", "pelvis_tz = 0.0, pelvis_ty = ", 1)
    path = tmp_path / "c.toml"
    path.write_text(text)
    with pytest.raises(ControllerFileError, match="pelvis_tz"):
        load_controller(path, MODEL).start_state(MODEL.coordinates)


def test_gains_follow_their_joints_by_name_in_any_model_order():
    """A model whose joints come in another order (as after export-osim, import-osim,
    regenerate: hip, knee, ankle) gets each gain on its own joint."""
    from types import SimpleNamespace

    shipped = load_controller(BASELINE, MODEL)
    reordered = tuple(sorted(JOINTS, key=lambda j: ("hip" not in j, "knee" not in j, j)))
    assert reordered != JOINTS
    moved = load_controller(
        BASELINE, SimpleNamespace(name=MODEL.name, manifest=MODEL.manifest, actuated=reordered)
    )
    for joint in JOINTS:
        assert moved.kp[reordered.index(joint)] == shipped.kp[JOINTS.index(joint)]
        assert moved.kd[reordered.index(joint)] == shipped.kd[JOINTS.index(joint)]
        for phase in range(4):
            assert (
                moved.bdc[reordered.index(joint), phase] == shipped.bdc[JOINTS.index(joint), phase]
            )


def _reference_file(tmp_path, edit) -> Path:
    lines = CONSISTENT_REFERENCE.read_text().splitlines()
    path = tmp_path / "ref.csv"
    path.write_text("\n".join(edit(lines)) + "\n")
    return path


def _rows(lines):
    return [i for i, line in enumerate(lines) if not line.startswith("#")][1:]


@pytest.mark.parametrize(
    "edit, problem",
    [
        (lambda ls: ls + [ls[_rows(ls)[0]]], "named twice"),
        (
            lambda ls: [
                line.replace("ankle_angle_r,", "ankle_angle_r,nan,", 1).rsplit(",", 1)[0]
                if line.startswith("ankle_angle_r")
                else line
                for line in ls
            ],
            "not finite",
        ),
        (
            lambda ls: [
                line.replace("ankle_angle_r,", "ankle_angle_r,1e999,", 1).rsplit(",", 1)[0]
                if line.startswith("ankle_angle_r")
                else line
                for line in ls
            ],
            "not finite",
        ),
        (lambda ls: [line.replace(",a1,", ",x1,") for line in ls], "header"),
        (
            lambda ls: [line.replace("knee_angle_l", "knee_angel_l") for line in ls],
            "not a coordinate",
        ),
        (lambda ls: [line for line in ls if not line.startswith("hip_flexion_l")], "no row for"),
    ],
)
def test_bad_reference_files_are_refused(tmp_path, capsys, edit, problem):
    path = _reference_file(tmp_path, edit)
    err = _refused(
        capsys, tmp_path, ["simulate", "--reference", str(path), "--out", str(tmp_path / "o")]
    )
    assert problem in err


def test_a_reference_without_the_base_rows_says_where_the_start_state_comes_from(tmp_path, capsys):
    path = _reference_file(
        tmp_path, lambda ls: [line for line in ls if not line.startswith("pelvis_t")]
    )
    out = tmp_path / "run"
    assert main(["simulate", "--reference", str(path), "--cycles", "0.2", "--out", str(out)]) == 0
    said = json.loads((out / "metrics.json").read_text())["initial_state_from"]
    assert "geometry" in said and "pelvis_tilt, pelvis_tx, pelvis_ty" in said
    assert said in capsys.readouterr().out


def test_reference_rows_are_matched_by_name_not_position(tmp_path):
    def permute(lines):
        rows = _rows(lines)
        body = [lines[i] for i in rows][::-1]
        return lines[: rows[0]] + body

    shuffled = load_fourier_csv(_reference_file(tmp_path, permute))
    shipped = load_fourier_csv(CONSISTENT_REFERENCE)
    assert shuffled.coordinates != shipped.coordinates
    for name in shipped.coordinates:
        np.testing.assert_array_equal(
            shuffled.select([name]).coefficients, shipped.select([name]).coefficients
        )


def test_a_reference_file_that_is_not_a_table_is_refused(tmp_path):
    path = tmp_path / "ref.csv"
    path.write_text("# only a comment\n")
    with pytest.raises(InputFileError, match="header"):
        load_fourier_csv(path)


def _model_with_name(tmp_path, name: str) -> Path:
    text = model_file().read_text()
    path = tmp_path / "m.toml"
    path.write_text(text.replace('name = "amini2025"', f'name = "{name}"', 1))
    return path


@pytest.mark.parametrize(
    "name", ["_leading", "__init__", "jac", "null", "hess", "_Bool", "double__underscore", "lambda"]
)
def test_model_names_casadi_or_c_cannot_take_are_refused(tmp_path, capsys, name):
    path = _model_with_name(tmp_path, name)
    err = _refused(
        capsys, tmp_path, ["regenerate", "--model", str(path), "--out", str(tmp_path / "gen")]
    )
    assert "model.name" in err


def test_a_huge_model_is_refused_at_the_stated_limit(tmp_path, capsys):
    from biogait.codegen.model_file import MAX_BODIES

    bodies = "".join(
        f'\n[[bodies]]\nname = "b{i}"\nmass = 1.0\ncom = [0.0, 0.0]\n'
        f'inertia = 1.0\nparent = "b{i - 1}"\njoint = "q{i}"\n'
        "joint_in_parent = [0.0, -0.1]\n"
        for i in range(1, 2007)
    )
    path = tmp_path / "big.toml"
    path.write_text(
        '[model]\nname = "big"\ngravity = 9.81\ncoordinates = ["rz", "tx", "ty"]'
        '\n[base]\nbody = "b0"\nrotation = "rz"\nx = "tx"\ny = "ty"\n'
        '[[bodies]]\nname = "b0"\nmass = 1.0\ncom = [0.0, 0.0]\ninertia = 1.0\n' + bodies
    )
    err = _refused(
        capsys, tmp_path, ["regenerate", "--model", str(path), "--out", str(tmp_path / "gen")]
    )
    assert f"at most {MAX_BODIES}" in err


def test_metrics_json_is_strict_and_carries_its_provenance(tmp_path):
    out = tmp_path / "run"
    assert (
        main(
            [
                "simulate",
                "--cycles",
                "0.3",
                "--push",
                "50",
                "--push-start",
                "0.05",
                "--out",
                str(out),
            ]
        )
        == 0
    )

    def no_constants(name):
        raise AssertionError(f"{name} is not JSON")

    metrics = json.loads((out / "metrics.json").read_text(), parse_constant=no_constants)
    block = metrics["provenance"]
    assert block["biogait_version"] and block["command_line"][:2] == ["biogait", "simulate"]
    assert block["commit"] is None or len(block["commit"].split("+")[0]) == 40
    assert block["inputs"]["controller"]["path"] == str(BASELINE)
    assert len(block["inputs"]["controller"]["sha256"]) == 64
    assert block["inputs"]["data"]["path"] == str(RAW_REFERENCE)
    assert block["model_file_sha256"] == MODEL.manifest["model_file_sha256"]
    assert block["integration_step"] == DEFAULT_STEPS["held"] and block["mode"] == "held"


def test_write_json_turns_non_finite_numbers_into_null(tmp_path):
    path = tmp_path / "m.json"
    write_json(path, {"a": math.nan, "b": [np.float64(math.inf), 1.5], "c": np.array([1.0])})
    assert json.loads(path.read_text()) == {"a": None, "b": [None, 1.5], "c": [1.0]}


def test_robustness_metrics_name_the_model(tmp_path):
    out = tmp_path / "sweep"
    assert (
        main(
            [
                "robustness",
                "--push",
                "0,100",
                "--push-start",
                "0.4",
                "--cycles",
                "2",
                "--push-directions",
                "forward",
                "--no-stability",
                "--workers",
                "1",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    block = json.loads((out / "metrics.json").read_text())["provenance"]
    assert block["model"] == MODEL.name and block["mode"] == "held"
