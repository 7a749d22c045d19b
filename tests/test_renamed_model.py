"""Roles, not names, drive the code: a copy of the shipped model file with every body,
joint, base coordinate and point renamed (its [roles] naming the new parts) walks under the
baseline controller (its file's joints renamed alike) and optimizes its gait with the
shipped model's results."""

from __future__ import annotations

import re
import tomllib

import numpy as np
import pytest

from biogait.codegen.emit import regenerate
from biogait.controller.evaluation import simulate_controller
from biogait.controller.parameters import BASELINE, load_controller
from biogait.controller.reference import model_gait
from biogait.controller.simulation import tracked_reference_and_start
from biogait.model import load, model_file

pytestmark = pytest.mark.slow  # two models generated, walked and optimized


def _renames() -> dict[str, str]:
    """Every body, coordinate and point name of the shipped model → a name that says
    nothing of its role."""
    data = tomllib.loads(model_file().read_text())
    names = [b["name"] for b in data["bodies"]] + data["model"]["coordinates"]
    names += [p["name"] for p in data["points"]]
    return {name: f"part{i:02d}" for i, name in enumerate(names)}


@pytest.fixture(scope="module")
def renamed_files(tmp_path_factory):
    """(the renamed model file, the baseline controller file for it, the renames)."""
    folder = tmp_path_factory.mktemp("renamed")
    renames = _renames()
    text = model_file().read_text().replace('name = "amini2025"', 'name = "renamed"', 1)
    text = re.sub(r'"(\w+)"', lambda m: f'"{renames.get(m.group(1), m.group(1))}"', text)
    path = folder / "renamed.toml"
    path.write_text(text)
    controller_text = BASELINE.read_text()
    for old in load().actuated:
        controller_text = re.sub(rf"\b{old}\b", renames[old], controller_text)
    controller_path = folder / "baseline.toml"
    controller_path.write_text(controller_text)
    return path, controller_path, renames


@pytest.fixture(scope="module")
def renamed(renamed_files, tmp_path_factory):
    """(the renamed model, the baseline controller for it, the renames)."""
    path, controller_path, renames = renamed_files
    root = tmp_path_factory.mktemp("generated")
    regenerate(path, root)
    model = load("renamed", root)
    assert not set(renames) & set(model.coordinates + model.point_names)
    return model, load_controller(controller_path, model), renames


def _flat(table: dict, prefix: str = "") -> dict:
    """A nested dict of numbers as one dict by dotted key."""
    flat = {}
    for key, value in table.items():
        if isinstance(value, dict):
            flat.update(_flat(value, f"{prefix}{key}."))
        else:
            flat[prefix + key] = value
    return flat


def _walk(model, controller, mode):
    reference, x0, _ = tracked_reference_and_start(model, controller)
    return simulate_controller(model, controller, reference, x0, 3, model_gait(model), mode)


@pytest.mark.parametrize("mode", ["held", "continuous"])
def test_the_renamed_model_walks_as_the_shipped_one(model, renamed, mode):
    other, controller, renames = renamed
    ours = _walk(model, load_controller(BASELINE, model), mode)
    theirs = _walk(other, controller, mode)
    assert ours.summary["status"] == theirs.summary["status"] == "walked"
    np.testing.assert_allclose(theirs.run["x"], ours.run["x"], rtol=0, atol=1e-9)
    np.testing.assert_allclose(theirs.run["f"], ours.run["f"], rtol=0, atol=1e-6)
    assert _flat(theirs.summary["contact_pattern"]) == pytest.approx(
        _flat(ours.summary["contact_pattern"])
    )
    assert {renames[j]: v for j, v in ours.summary["rmse_deg"].items()} == pytest.approx(
        theirs.summary["rmse_deg"], abs=1e-9
    )


def test_the_renamed_model_optimizes_as_the_shipped_one(model, renamed):
    """The gait collocation on 20 intervals, from each model's baseline walk: the same
    iterations, objective and motion."""
    from biogait.optimize.gait.problem import GaitProblem
    from biogait.optimize.gait.report import gait_figures
    from biogait.optimize.gait.solve import quiet_solve
    from biogait.optimize.gait.transcription import GaitCollocation
    from biogait.optimize.pipeline import OptimizeInputs, OptimizeSettings, gait_guess
    from biogait.optimize.weights import load_weights

    other, controller, _ = renamed
    settings = OptimizeSettings(mesh=20)
    solved = []
    for m, c in ((model, load_controller(BASELINE, model)), (other, controller)):
        inputs = OptimizeInputs(m, c, model_gait(m), load_weights())
        collocation = GaitCollocation(GaitProblem(m, inputs.data, weights=inputs.weights), 20)
        guess, _ = gait_guess(collocation, inputs, settings)
        solution, _ = quiet_solve(collocation, guess, settings.ipopt_options())
        figures = gait_figures(collocation, solution.scaled, solution.smoothing)
        solved.append((solution, figures))
    (ours, our_figures), (theirs, their_figures) = solved
    assert ours.success and theirs.success
    assert theirs.iterations == ours.iterations
    assert their_figures["objective"] == pytest.approx(our_figures["objective"], rel=1e-8)
    np.testing.assert_allclose(theirs.states, ours.states, rtol=0, atol=1e-7)


def test_a_subject_scales_the_renamed_model_as_the_shipped_one(model, renamed):
    from biogait.anthropometry import Subject, subject_model

    other, _, renames = renamed
    subject = Subject(1.80, 80.0)
    ours = dict(zip(model.parameter_names, subject_model(model, subject).default_parameters))
    theirs = dict(zip(other.parameter_names, subject_model(other, subject).default_parameters))

    def renamed_parameter(name: str) -> str:
        part, _, field = name.partition(".")
        return f"{renames.get(part, part)}.{field}" if field else name

    assert {renamed_parameter(name): value for name, value in ours.items()} == theirs
    assert ours != dict(zip(model.parameter_names, model.default_parameters))


def test_the_command_line_takes_the_model_file(renamed_files, renamed, tmp_path):
    """`biogait simulate --model FILE` generates the file's model into the cache and walks
    it as the library does; `biogait animate` of that run needs the same --model (the run
    names a model generated/ does not hold) and refuses another model."""
    from biogait.cli import main
    from biogait.controller.results import read_simulation_metrics

    path, controller_path, _ = renamed_files
    out = tmp_path / "run"
    argv = ["--params", str(controller_path), "--cycles", "3", "--out", str(out)]
    assert main(["simulate", "--model", str(path), *argv]) == 0
    metrics = read_simulation_metrics(out)
    library = _walk(renamed[0], renamed[1], "held")
    assert metrics["model"] == "renamed" and metrics["status"] == "walked"
    assert metrics["rmse_deg"] == pytest.approx(library.summary["rmse_deg"], rel=1e-9)
    assert main(["animate", str(out), "--dry-run"]) == 2  # renamed is not in generated/
    assert main(["animate", str(out), "--model", "amini2025", "--dry-run"]) == 2
    assert main(["animate", str(out), "--model", str(path), "--dry-run"]) == 0
