"""Ground models: their specifications, their surfaces, the start state lifted onto them,
and a controller meeting a step (the slope's contact law is checked against OpenSim in
test_contact_vs_opensim.py)."""

from __future__ import annotations

import numpy as np
import pytest

from biogait.contact import model_contact, sphere_wrench_function
from biogait.controller.ground import (
    LEVEL,
    MAX_RISE,
    STEP_EDGE,
    GroundError,
    LevelGround,
    Slope,
    Step,
    parse_ground,
)
from biogait.controller.parameters import controller_path
from biogait.controller.robustness import SweepSetup
from biogait.controller.simulation import lift_onto
from biogait.controller.step_survival import mid_stance_position, survives_step


@pytest.mark.parametrize(
    "spec, ground",
    [
        ("level", LEVEL),
        ("slope:5", Slope(5.0)),
        ("slope:-5", Slope(-5.0)),
        ("step:-0.02@3.0", Step(-0.02, 3.0)),
        (" step:0.01@2.5 ", Step(0.01, 2.5)),
        ("step:-0.02@3.1922025057726113", Step(-0.02, 3.1922025057726113)),
    ],
)
def test_specifications_parse_and_print_back(spec, ground):
    assert parse_ground(spec) == ground
    assert parse_ground(ground.spec) == ground


@pytest.mark.parametrize(
    "spec, reason",
    [
        ("slope:90", "outside"),
        ("slope:-31", "outside"),
        ("slope:nan", "not finite"),
        ("slope:", "expected"),
        ("slope:five", "not a number"),
        ("step:0.5@3", "outside"),
        ("step:-0.02", "expected"),
        ("step:0.01@inf", "not finite"),
        ("hill", "expected"),
        ("level:2", "expected"),
    ],
)
def test_bad_specifications_are_refused_by_name(spec, reason):
    with pytest.raises(GroundError, match=reason) as err:
        parse_ground(spec)
    assert repr(spec) in str(err.value)


def test_surfaces():
    slope = Slope(5.0)
    height, normal = slope.surface(2.0)
    assert height == pytest.approx(2.0 * np.tan(np.radians(5.0)))
    assert np.hypot(*normal) == pytest.approx(1.0)
    assert np.dot(normal, [np.cos(np.radians(5.0)), np.sin(np.radians(5.0))]) == pytest.approx(
        0.0, abs=1e-15
    )  # normal to the surface
    step = Step(-0.02, 3.0)
    assert float(step.height_at(3.0 - 20 * STEP_EDGE)) == pytest.approx(0.0, abs=1e-12)
    assert float(step.height_at(3.0 + 20 * STEP_EDGE)) == pytest.approx(-0.02, abs=1e-12)
    assert float(step.height_at(3.0)) == pytest.approx(-0.01)
    assert abs(MAX_RISE) > 0.02


def test_level_and_zero_slope_are_the_same_contact(model):
    law, constants = model_contact(model.manifest)
    level = sphere_wrench_function(law, constants, LevelGround())
    flat = sphere_wrench_function(law, constants, Slope(0.0))
    args = ([0.3, 0.03], [0.8, -0.2], 2.0, 0.035)
    assert np.array(level(*args)).ravel() == pytest.approx(np.array(flat(*args)).ravel(), rel=1e-14)
    assert np.array(level(*args)).ravel()[1] > 0


def test_lift_onto_a_slope_keeps_the_lowest_sphere_on_its_surface(model, shipped_optimum):
    x0 = shipped_optimum.start
    n = model.n_coordinates
    for ground in (Slope(5.0), Slope(-5.0), Step(0.01, 3.0)):
        lifted = lift_onto(model, x0, ground)
        moved = lifted - x0
        assert np.count_nonzero(moved) <= 1 and moved[n:].tolist() == [0.0] * n
        radii = np.array([pt["radius"] or np.nan for pt in model.manifest["points"]])
        depth = {}
        for name, state in (("level", x0), ("lifted", lifted)):
            pos = np.array(model["points"](state[:n], state[n:], model.default_parameters)[0])
            lowest = int(np.nanargmin(pos[1] - radii))
            surface = 0.0 if name == "level" else float(ground.height_at(pos[0, lowest]))
            depth[name] = pos[1, lowest] - radii[lowest] - surface
        assert depth["lifted"] == pytest.approx(depth["level"], abs=1e-12)
    assert moved[model.height_index] == 0.0  # the step is ahead of the start


def test_a_gait_meets_steps_in_mid_stance():
    """The shipped robust controller in continuous mode walks 6 cycles over a 2 cm step
    down met in mid-stance, and falls on a 20 cm step up; the edge lies under its right
    foot."""
    setup = SweepSetup(str(controller_path("robust")), "continuous", 6.0)
    at = mid_stance_position(setup)
    assert 1.0 < at < 6.0 * 1.12 * 1.5
    assert survives_step(setup, -0.02, at)
    assert not survives_step(setup, 0.2, at)


def test_a_start_state_records_its_ground(model, tmp_path, shipped_optimum):
    from dataclasses import replace

    from biogait.controller.parameters import ControllerFileError, load_controller, write_controller

    controller = shipped_optimum.controller
    assert controller.start_ground == LEVEL
    on_slope = replace(controller, initial_state={**controller.initial_state, "ground": "slope:-5"})
    path = tmp_path / "c.toml"
    write_controller(path, on_slope, ["a test"])
    back = load_controller(path, model)
    assert back.start_ground == Slope(-5.0)
    assert (
        back.start_state(list(controller.initial_state["q"])).tolist()
        == controller.start_state(list(controller.initial_state["q"])).tolist()
    )
    path.write_text(path.read_text().replace("'slope:-5'", "'slope:95'"))
    with pytest.raises(ControllerFileError, match="initial_state.ground"):
        load_controller(path, model)


def test_a_periodic_gait_needs_level_ground_or_a_slope(model):
    from biogait.controller.reference import load_fourier_csv
    from biogait.optimize.gait.problem import GaitProblem
    from biogait.optimize.pipeline import OptimizeSettings

    with pytest.raises(ValueError, match="periodic"):
        GaitProblem(model, load_fourier_csv(), ground=Step(0.01, 1.0))
    with pytest.raises(ValueError, match="periodic"):
        OptimizeSettings(ground=Step(-0.02, 3.0))
