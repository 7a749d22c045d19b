"""The smooth gait-phase weights (controller/phases.py) in each contact configuration: single
stance on either leg, both kinds of double support, swing, flight, the load threshold and
the heel logic, and the phases of a simulated gait."""

from __future__ import annotations

import numpy as np
import pytest

from biogait.controller.contact_pattern import MIN_SWING
from biogait.controller.parameters import BASELINE, load_controller
from biogait.controller.phases import LOAD_THRESHOLD, LOAD_WIDTH, phase_weights
from biogait.controller.reference import CONSISTENT_REFERENCE, load_fourier_csv
from biogait.controller.simulation import CONTROL_PERIOD, ClosedLoop, reference_state
from biogait.legs import foot_spheres

ES, MS, TS, S = range(4)


def wrenches(model, loads: dict[str, float]) -> np.ndarray:
    """Point wrenches with the given vertical force (N) on the named spheres, 0 elsewhere."""
    f = np.zeros(3 * len(model.point_names))
    for name, force in loads.items():
        f[3 * model.point_names.index(name) + 1] = force
    return f


def weights(model, **loads) -> np.ndarray:
    return np.array(phase_weights(model, wrenches(model, loads))).ravel()


def a_toe(model, side: str) -> str:
    heel, spheres = foot_spheres(model, side)
    return next(model.point_names[i] for i in spheres if i != heel)


@pytest.fixture(scope="module")
def names(model):
    return {
        "heel_r": "heel_r",
        "heel_l": "heel_l",
        "toe_r": a_toe(model, "r"),
        "toe_l": a_toe(model, "l"),
    }


def test_each_contact_configuration_gives_its_phase(model, names):
    heavy = 400.0
    cases = {  # loaded spheres -> the phase that must carry (nearly) all the weight
        MS: {names["heel_r"]: heavy, names["toe_r"]: heavy},  # right single stance
        S: {names["heel_l"]: heavy, names["toe_l"]: heavy},  # right swing
        ES: {names["heel_r"]: heavy, names["toe_l"]: heavy},  # right heel down, left toe
        TS: {names["toe_r"]: heavy, names["heel_l"]: heavy},  # right toe, left heel down
    }
    for phase, loads in cases.items():
        w = weights(model, **loads)
        assert w[phase] > 0.99 and w.sum() == pytest.approx(1.0, abs=0.01), (phase, w)
        # what is left is the logistic's tail of the unloaded spheres (0 N: sigma 3.4e-4)
        assert np.delete(w, phase).max() < 0.01


def test_flight_has_no_phase_and_both_heels_split_double_support(model, names):
    assert weights(model).max() < 0.01 and weights(model).sum() < 0.01  # flight
    w = weights(model, **{names["heel_r"]: 400.0, names["heel_l"]: 400.0})
    assert w == pytest.approx([0.5, 0.0, 0.5, 0.0], abs=0.01)  # both heels: half each
    assert w[ES] == pytest.approx(w[TS], abs=1e-12)


def test_the_load_threshold_is_the_logistic_midpoint(model, names):
    """MS = R (1 - L), a foot's load 1 - prod(1 - sigma_i) over its spheres, sigma the
    logistic of the vertical force: worked out here with every unloaded sphere's sigma."""

    def sigma(force):
        return 0.5 * (1 + np.tanh((force - LOAD_THRESHOLD) / LOAD_WIDTH))

    count = {side: len(foot_spheres(model, side)[1]) for side in ("r", "l")}
    left = 1 - (1 - sigma(0.0)) ** count["l"]

    def right_stance(*forces):
        unloaded = np.prod([1 - sigma(f) for f in forces])
        right = 1 - unloaded * (1 - sigma(0.0)) ** (count["r"] - len(forces))
        return right * (1 - left)

    for force in (LOAD_THRESHOLD - LOAD_WIDTH, LOAD_THRESHOLD, LOAD_THRESHOLD + LOAD_WIDTH):
        w = weights(model, **{names["toe_r"]: force})
        assert w[MS] == pytest.approx(right_stance(force), abs=1e-12)
    assert sigma(LOAD_THRESHOLD) == 0.5  # half loaded at the threshold
    # a foot is loaded when any of its spheres is: two half-loaded spheres make about 3/4
    two = weights(model, **{names["toe_r"]: LOAD_THRESHOLD, names["heel_r"]: LOAD_THRESHOLD})
    assert two[MS] == pytest.approx(right_stance(LOAD_THRESHOLD, LOAD_THRESHOLD), abs=1e-12)
    assert two[MS] == pytest.approx(0.75, abs=0.01)


def test_the_phases_of_a_simulated_gait(model):
    """The baseline's walk: the weights the compiled loop records are the formula's of its
    recorded forces, and the right leg swings (S above 1/2) once per cycle, for a quarter
    to two fifths of it (30 % measured; the data's swing: 36 %); any other lift of the
    right foot is a bounce shorter than the contact pattern's MIN_SWING (the baseline's
    heel bounces once, about 30 ms after heel strike)."""
    reference = load_fourier_csv(CONSISTENT_REFERENCE)
    controller = load_controller(BASELINE, model)
    loop = ClosedLoop(model, mode="held")
    run = loop.run(
        reference_state(model, reference),
        4 * reference.period,
        controller.vector(),
        reference,
        model.default_parameters,
    )
    assert run["fall_time"] is None
    for k in range(0, len(run["t"]), 97):
        np.testing.assert_allclose(
            run["phase"][:, k], np.array(phase_weights(model, run["f"][:, k])).ravel(), atol=1e-12
        )
    for cycle in (1, 2, 3):
        inside = (run["t"] >= cycle * reference.period) & (
            run["t"] < (cycle + 1) * reference.period
        )
        swing = np.r_[False, run["phase"][S, inside] > 0.5, False]
        edges = np.flatnonzero(np.diff(swing.astype(int)))
        lengths = sorted((edges[1::2] - edges[::2]) * CONTROL_PERIOD)  # s, each lift
        assert 0.25 < lengths[-1] / reference.period < 0.40, (cycle, lengths)
        assert all(length < MIN_SWING for length in lengths[:-1]), (cycle, lengths)
