"""The integrator's step, justified by what a user of the results sees
(controller/step_halving.py): halving each mode's shipped step (Rodas3 held, RK4
continuous, both at the 1 ms control period) moves no joint's RMSE against the data by
0.01°, no fall by 5 ms and no walking run's final pelvis x by 2 mm over 6 gait cycles,
unpushed and under ±150 N, for the baseline in both modes and the robust controller in
continuous mode; and, for the baseline, it keeps the survival of every case of the default
push sweep but those at their threshold (the robust controller misses the criterion with
held torques, and some of its sweep cases flip in both modes: docs/performance.md). The
shipped steps are the control period, the longest a loop takes: doubling one is refused."""

from __future__ import annotations

import pytest

from biogait.controller.parameters import BASELINE, SHIPPED
from biogait.controller.simulation import DEFAULT_STEPS, ClosedLoop
from biogait.controller.step_halving import FALL_LIMIT, step_halving


@pytest.mark.parametrize("mode", sorted(DEFAULT_STEPS))
def test_halving_the_baseline_step_changes_nothing_a_user_sees(mode):
    result = step_halving(str(BASELINE), mode)
    assert result.sweep_cases == 128
    for run in result.runs:
        assert run.meets, run
    assert set(result.flips) == set(result.threshold_flips), result
    pushed_back = next(run for run in result.runs if run.force < 0)
    assert pushed_back.fall_time is not None and pushed_back.fall_change <= FALL_LIMIT


def test_halving_the_robust_controllers_continuous_step_keeps_its_runs():
    result = step_halving(str(SHIPPED["robust"]), "continuous", sweep=False)
    assert result.sweep_cases == 0
    for run in result.runs:
        assert run.meets, run


@pytest.mark.parametrize("mode", sorted(DEFAULT_STEPS))
def test_a_step_past_the_control_period_is_refused(model, mode):
    with pytest.raises(ValueError, match="not a multiple of the step"):
        ClosedLoop(model, step=2 * DEFAULT_STEPS[mode], mode=mode)


def test_only_a_push_at_its_threshold_is_exempt():
    """The exemption is narrow: the baseline's −120 N at 1.5 s (held) sits between a −115 N
    push it survives and a −125 N one that fells it at both steps, and is exempt; the robust
    controller's +150 N at 1.12 s (continuous) falls with 145 and 155 N at both steps, and
    is not."""
    from biogait.controller.robustness import SweepSetup
    from biogait.controller.step_halving import CYCLES, at_threshold

    def setups(params, mode):
        return [
            SweepSetup(str(params), mode, CYCLES, step=h)
            for h in (DEFAULT_STEPS[mode], DEFAULT_STEPS[mode] / 2)
        ]

    assert at_threshold(setups(BASELINE, "held"), -120.0, 1.5)
    assert not at_threshold(setups(SHIPPED["robust"], "continuous"), 150.0, 1.12)
