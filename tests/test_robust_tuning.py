"""`biogait robustify`: CMA-ES over pushed simulations of the gains; the cost of a gain set,
the written controller file, and bad input."""

from __future__ import annotations

import json

import numpy as np
import pytest

from biogait.cli import main
from biogait.controller.parameters import (BASELINE, ParameterLayout, controller_path,
                                           load_controller)
from biogait.optimize.robust_tuning import (FALL_COST, ROBUST_PUSHES, TuningSetup, evaluate,
                                            held_feasible)

SHORT = dict(cycles=2.5, modes=("held",))


def test_cost_counts_falls_and_late_recoveries(model):
    setup = TuningSetup(str(BASELINE), pushes=(30.0, 150.0), **SHORT)
    gains = load_controller(BASELINE, tuple(model.actuated)).vector()[ParameterLayout(6).gains]
    result = evaluate(setup, gains)
    held = result["modes"]["held"]
    survived, fell = held["pushes"]
    assert survived["fall_time"] is None and fell["fall_time"] is not None  # 150 N topples
    late = max(0.0, (survived["recovery_time"] if survived["recovery_time"] is not None
                     else 2.5 * 1.12 - 1.7) - 2.0)
    expected = (held["objective"] + FALL_COST + 2.5 * 1.12 - fell["fall_time"] + late)
    assert result["cost"] == pytest.approx(expected)
    assert evaluate(setup, gains) == result  # a pure function


def test_robustify_writes_a_loadable_controller_with_the_cost_it_reports(model, tmp_path):
    out = tmp_path / "tuned"
    assert main(["robustify", "--pushes", "150", "--cycles", "2.5", "--evaluations", "12",
                 "--mode", "held", "--workers", "2", "--out", str(out)]) == 0
    metrics = json.loads((out / "metrics.json").read_text())
    tuned = load_controller(out / "controller.toml", tuple(model.actuated))
    # the written gains, evaluated again, cost what the report says (the start's J scales it)
    setup = TuningSetup(str(BASELINE), pushes=(150.0,), **SHORT)
    again = evaluate(setup, tuned.vector()[ParameterLayout(6).gains],
                     metrics["objective_scale"])
    assert again["cost"] == pytest.approx(metrics["tuned"]["cost"], rel=1e-9)
    gains = np.r_[tuned.kp, tuned.kd, tuned.kp_tilt, tuned.kd_tilt]
    np.testing.assert_allclose(gains, metrics["tuned"]["gains"], rtol=1e-12)
    assert np.all((gains >= 1) & (gains <= 10000))
    np.testing.assert_array_equal(held_feasible(gains), gains)  # inside the held bound
    baseline = load_controller(BASELINE, tuned.joints)
    np.testing.assert_array_equal(tuned.bdc, baseline.bdc)  # only the gains move
    assert (out / "tuning.png").stat().st_size > 5_000


@pytest.mark.parametrize("bad", [["--pushes", ""], ["--pushes", "a,b"],
                                 ["--evaluations", "0"], ["--params", "missing.toml"]])
def test_bad_input_is_one_line_and_writes_nothing(tmp_path, capsys, bad):
    out = tmp_path / "tuned"
    assert main(["robustify", *bad, "--out", str(out)]) != 0
    err = capsys.readouterr().err.strip()
    assert err and "\n" not in err and not out.exists()


def test_held_feasible_projects_onto_the_held_torque_bound():
    from biogait.controller.simulation import CONTROL_PERIOD
    from biogait.optimize.held_bound import HELD_DAMPING_LIMIT

    gains = np.r_[[9000.0, 50.0], [3000.0, 4.0], 20000.0, 5000.0]  # 2 joints, then tilt
    kp, kd, kp_tilt, kd_tilt = np.split(held_feasible(gains), [2, 4, 5])
    assert np.all(kd <= HELD_DAMPING_LIMIT / CONTROL_PERIOD)
    assert np.all(kp * CONTROL_PERIOD <= kd * (1 + 1e-12)) and kp[1] == 50.0
    assert kp_tilt[0] == 10000.0 and kd_tilt[0] == HELD_DAMPING_LIMIT / CONTROL_PERIOD


def test_shipped_robust_controller_survives_the_papers_pushes(model):
    """controller/data/robust.toml (from `biogait robustify`): in continuous mode the pushes
    it was tuned for at 1.5 s (the paper's 30, 150 and 300 N among them, and up to 150 N
    backward) are survived, with tilt and speed back in their bands within 2 s; the
    baseline falls under the paper's 150, −150 and 300 N. Its held-torque outcomes change
    with the integration step, so none is asserted (docs/robustness.md)."""
    gains = load_controller(controller_path("robust"),
                            tuple(model.actuated)).vector()[ParameterLayout(6).gains]
    robust = evaluate(TuningSetup(str(controller_path("robust")), modes=("continuous",)), gains)
    outcome = robust["modes"]["continuous"]
    assert outcome["objective"] is not None  # walks unpushed
    for push in outcome["pushes"]:
        assert push["fall_time"] is None, push
        assert push["recovery_time"] is not None and push["recovery_time"] <= 2.0, push
    assert [p["force"] for p in outcome["pushes"]] == list(ROBUST_PUSHES)
    baseline = evaluate(TuningSetup(str(controller_path("baseline")), modes=("continuous",),
                                    pushes=(150.0, -150.0, 300.0)),
                        load_controller(controller_path("baseline"),
                                        tuple(model.actuated)).vector()[ParameterLayout(6).gains])
    assert all(p["fall_time"] is not None for p in baseline["modes"]["continuous"]["pushes"])


def test_every_shipped_controller_is_there_and_named_in_the_help(capsys):
    from biogait.controller.parameters import SHIPPED

    assert all(path.exists() for path in SHIPPED.values())
    assert main(["simulate", "--help"]) == 0
    shown = " ".join(capsys.readouterr().out.split())
    assert ", ".join(SHIPPED) in shown
