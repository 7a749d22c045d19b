"""The contact pattern of a walk (stance, double support, events, peak force) beside the
human one."""

from __future__ import annotations

import numpy as np
import pytest

from biogait.controller.body import body_weight
from biogait.controller.contact_pattern import (
    contact_pattern,
    describe,
    human_pattern,
    human_vertical_grf,
    human_vertical_grf_band,
)
from biogait.controller.reference import load_fourier_csv
from biogait.legs import SIDES, foot_spheres


def test_human_pattern_is_the_datas_zeni_events(model):
    """Right heel strike at 0; stance, swing and double support follow from the events."""
    human = human_pattern(model, load_fourier_csv())
    e = human.events
    assert 0 < e["LTO"] < e["LHS"] < e["RTO"] < 1
    assert human.stance["r"] == pytest.approx(e["RTO"])
    assert human.stance["l"] == pytest.approx(1 + e["LTO"] - e["LHS"])
    assert human.double_support == pytest.approx(e["LTO"] + e["RTO"] - e["LHS"])
    # the walking pattern of the literature: stance about 60 %, double support about 20-35 %
    assert 0.55 < human.stance["r"] < 0.75 and 0.2 < human.double_support < 0.4


def _run(model, period, right_stance, left_stance, bounce, cycles=5, load=600.0):
    """A run whose feet carry ``load`` N on one sphere each during the given stance
    intervals (fractions of the cycle, the left one wrapping), with a 50 ms unloaded gap
    ``bounce`` s after each left heel strike."""
    t = np.arange(0, cycles * period, 1e-3)
    phase = np.mod(t / period, 1.0)
    f = np.zeros((3 * len(model.point_names), len(t)))
    right = (phase >= right_stance[0]) & (phase < right_stance[1])
    strike, off = left_stance
    into = np.mod(phase - strike, 1.0)
    left = (into < off - strike) & ~((into * period >= bounce) & (into * period < bounce + 0.05))
    for side, loaded in (("r", right), ("l", left)):
        sphere = foot_spheres(model, side)[1][0]
        f[3 * sphere + 1] = load * loaded
    return {"t": t, "f": f}


def test_contact_pattern_of_a_known_walk(model):
    """Shares, events and peak force of a run with known timings; a short unloaded gap is a
    bounce (counted against stance), not a swing."""
    period = 1.12
    run = _run(model, period, (0.0, 0.62), (0.48, 1.15), bounce=0.02)
    pattern = contact_pattern(model, run)
    # of five cycles: the first ends at the first right heel strike the run sees, the
    # second settles, the fifth has no right heel strike at its end in the run
    assert pattern.cycles == 2
    gap = 0.05 / period
    assert pattern.stance["r"] == pytest.approx(0.62, abs=2e-3)
    assert pattern.stance["l"] == pytest.approx(0.67 - gap, abs=2e-3)
    assert pattern.double_support == pytest.approx(0.15 + 0.62 - 0.48 - gap, abs=2e-3)
    assert pattern.events["LTO"] == pytest.approx(0.15, abs=2e-3)
    assert pattern.events["LHS"] == pytest.approx(0.48, abs=2e-3)
    assert pattern.events["RTO"] == pytest.approx(0.62, abs=2e-3)
    weight = body_weight(model)
    assert pattern.peak_vertical_bw["l"] == pytest.approx(600.0 / weight)
    assert "stance right 62.0" in describe(pattern, human_pattern(model, load_fourier_csv()))
    standing = {"t": run["t"], "f": 0 * run["f"] + 300.0}
    assert contact_pattern(model, standing) is None  # no foot ever swings


def test_the_human_vertical_force_band_has_two_humps():
    """Zero at heel strike and toe-off, peaks of 1.1-1.25 BW, a valley of 0.7-0.8 BW between,
    nothing outside the stance."""
    s = np.linspace(0, 1, 501)
    low, high = human_vertical_grf_band(s)
    assert low[0] == high[0] == 0 and low[-1] == high[-1] == 0
    assert np.all(low <= high)
    first, second = slice(0, 250), slice(250, 501)
    assert high[first].max() == pytest.approx(1.25) and high[second].max() == pytest.approx(1.25)
    assert low[200:300].min() == pytest.approx(0.7) and high[250] == pytest.approx(0.8)
    assert np.isnan(human_vertical_grf_band(np.array([-0.1, 1.1]))[0]).all()


def test_the_human_vertical_force_over_the_cycle_follows_the_datas_stances(model):
    """The contact term's target: each foot's band middle over its stance in the data's
    pattern (to 0.002 BW as a Fourier series), zero in its swing."""
    data = load_fourier_csv()
    human, target = human_pattern(model, data), human_vertical_grf(model, data)
    assert target.coordinates == SIDES
    t = np.linspace(0, data.period, 2240, endpoint=False)
    values = target.sample(t)
    for k, side in enumerate(SIDES):
        heel_strike, toe_off = human.stance_interval(side)
        fraction = ((t / data.period - heel_strike) % 1.0) / (toe_off - heel_strike)
        stance = fraction <= 1
        low, high = human_vertical_grf_band(fraction[stance])
        np.testing.assert_allclose(values[k, stance], (low + high) / 2, atol=2e-3)
        np.testing.assert_allclose(values[k, ~stance], 0.0, atol=2e-3)
        assert values[k].max() == pytest.approx(1.175, abs=2e-3)
