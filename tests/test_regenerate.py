"""The regenerate command: generated/ is fresh, deterministic, atomically written, and the
generator works for any planar tree, not just the 9-coordinate default."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from conftest import random_states
from oracles import PinocchioModel

from biogait.cli import main
from biogait.codegen import emit
from biogait.codegen.model_file import load_model
from biogait.model import GENERATED_ROOT, GeneratedModel, model_file

# A floating base with a 2-link arm and a 1-link branch, coordinates in an unusual order.
SMALL_MODEL = """
[model]
name = "small_tree"
gravity = 9.81
coordinates = ["base_y", "shoulder", "base_angle", "elbow", "tail", "base_x"]

[base]
body = "torso"
rotation = "base_angle"
x = "base_x"
y = "base_y"

[[bodies]]
name = "forearm"
parent = "upper_arm"
joint = "elbow"
joint_in_parent = [0.0, -0.3]
mass = 1.5
com = [0.02, -0.12]
inertia = 0.01

[[bodies]]
name = "torso"
mass = 20.0
com = [0.0, 0.25]
inertia = 0.8

[[bodies]]
name = "upper_arm"
parent = "torso"
joint = "shoulder"
joint_in_parent = [0.1, 0.45]
mass = 2.5
com = [0.0, -0.15]
inertia = 0.02

[[bodies]]
name = "tail"
parent = "torso"
joint = "tail"
joint_in_parent = [-0.1, 0.0]
mass = 0.7
com = [-0.2, 0.0]
inertia = 0.005

[[points]]
name = "hand"
body = "forearm"
position = [0.0, -0.28]
"""


def test_generated_folder_is_up_to_date(capsys):
    assert main(["regenerate", "--check"]) == 0


def test_check_detects_a_changed_byte(tmp_path, capsys):
    root = tmp_path / "generated"
    shutil.copytree(GENERATED_ROOT, root, ignore=shutil.ignore_patterns("__pycache__"))
    header = root / "amini2025" / "amini2025.h"
    header.write_bytes(header.read_bytes() + b" ")
    assert main(["regenerate", "--check", "--out", str(root)]) == 1
    assert "amini2025.h" in capsys.readouterr().err


def test_regeneration_is_deterministic_across_hash_seeds(tmp_path):
    """Two fresh runs with different hash seeds give the same bytes (manifest timing aside)."""
    outputs = []
    for seed in ("1", "4242"):
        root = tmp_path / f"seed{seed}"
        env = dict(os.environ, PYTHONHASHSEED=seed)
        subprocess.run(
            [sys.executable, "-m", "biogait.cli", "regenerate", "--out", str(root)],
            check=True,
            env=env,
            capture_output=True,
        )
        outputs.append(emit._comparable(root / "amini2025"))
    assert outputs[0] == outputs[1]
    assert outputs[0] == emit._comparable(GENERATED_ROOT / "amini2025")


def test_unchanged_model_is_not_rewritten(tmp_path, capsys):
    root = tmp_path / "generated"
    assert main(["regenerate", "--out", str(root)]) == 0
    stamp = (root / "amini2025" / "manifest.json").stat().st_mtime_ns
    assert main(["regenerate", "--out", str(root)]) == 0
    assert "unchanged" in capsys.readouterr().out
    assert (root / "amini2025" / "manifest.json").stat().st_mtime_ns == stamp


def test_failure_during_generation_leaves_old_files(tmp_path, monkeypatch):
    root = tmp_path / "generated"
    assert main(["regenerate", "--out", str(root)]) == 0
    before = {p.name: p.read_bytes() for p in (root / "amini2025").iterdir()}

    def broken(*args, **kwargs):
        raise RuntimeError("simulated failure in the middle of emission")

    monkeypatch.setattr(emit.ca.CodeGenerator, "generate", broken)
    with pytest.raises(RuntimeError):
        emit.regenerate(model_file(), root)
    assert {p.name: p.read_bytes() for p in (root / "amini2025").iterdir()} == before
    assert sorted(p.name for p in root.iterdir()) == ["__init__.py", "amini2025"]


def test_manifest_describes_the_contract(model):
    manifest = model.manifest
    assert manifest["coordinates"][-3:] == ["pelvis_tilt", "pelvis_tx", "pelvis_ty"]
    assert len(manifest["parameters"]) == len(model.default_parameters)
    fd = manifest["functions"]["forward_dynamics"]
    assert [io["name"] for io in fd["inputs"]] == ["q", "qd", "tau", "f", "p"]
    assert fd["inputs"][3]["shape"] == [3 * len(model.point_names), 1]
    assert manifest["functions"]["jacobians"]["outputs"][0]["shape"] == [
        3 * len(model.point_names),
        model.n_coordinates,
    ]
    assert manifest["model_file_sha256"] and manifest["generator_sha256"]
    assert manifest["timing"]["derive_seconds"] > 0


def generate_small_tree(folder: Path) -> tuple[Path, GeneratedModel]:
    """SMALL_MODEL's file in ``folder``, regenerated into ``folder/generated``."""
    path = folder / "small_tree.toml"
    path.write_text(SMALL_MODEL)
    root = folder / "generated"
    assert main(["regenerate", "--model", str(path), "--out", str(root)]) == 0
    return path, GeneratedModel(root / "small_tree")


def test_any_planar_tree_matches_pinocchio(tmp_path, capsys):
    path, small = generate_small_tree(tmp_path)
    root = tmp_path / "generated"
    assert small.coordinates == ["base_y", "shoulder", "base_angle", "elbow", "tail", "base_x"]
    assert small.actuated == ["shoulder", "elbow", "tail"]
    oracle = PinocchioModel(load_model(path))
    p = small.default_parameters
    rng = np.random.default_rng(31)
    for q, qd in random_states(6, 20, seed=32):
        tau = rng.normal(0, 10, 3)
        M = np.array(small["mass_matrix"](q, p))
        np.testing.assert_allclose(M, oracle.mass_matrix(q), atol=1e-12 * np.abs(M).max())
        qdd = np.array(small["forward_dynamics"](q, qd, tau, np.zeros(3), p)).ravel()
        full = np.zeros(6)
        full[[1, 3, 4]] = tau
        expected = oracle.forward_dynamics(q, qd, full)
        np.testing.assert_allclose(qdd, expected, atol=1e-10 * np.abs(expected).max())
    manifest = json.loads((root / "small_tree" / "manifest.json").read_text())
    assert [pt["name"] for pt in manifest["points"]] == ["hand"]
