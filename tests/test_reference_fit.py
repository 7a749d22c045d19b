"""The consistent reference: the fit's events, its ground constraints, that the shipped file
is what `biogait fit-reference` produces, and that the baseline controller walks on it."""

from __future__ import annotations

import numpy as np
import pytest

from biogait.controller.parameters import BASELINE, load_controller
from biogait.controller.reference import CONSISTENT_REFERENCE, load_fourier_csv, write_fourier_csv
from biogait.controller.reference_fit import (
    FitSettings,
    fit_reference,
    ground_violations,
    zeni_events,
)
from biogait.controller.results import metrics
from biogait.controller.simulation import ClosedLoop, Push, reference_state

# s: the data's events as a first prototype read them by Zeni's method (docs/reference.md)
PROTOTYPE_EVENTS = {"left toe-off": 0.19, "left heel strike": 0.53, "right toe-off": 0.71}


@pytest.fixture(scope="module")
def data():
    return load_fourier_csv()


@pytest.fixture(scope="module")
def shipped():
    return load_fourier_csv(CONSISTENT_REFERENCE)


@pytest.fixture(scope="module")
def fitted(model, data):
    return fit_reference(model, data)


def test_zeni_events_match_the_prototype_reading(model, data):
    events, zeni_right = zeni_events(model, data, np.deg2rad(-6))
    found = {
        "left toe-off": events.toe_off["l"],
        "left heel strike": events.heel_strike["l"],
        "right toe-off": events.toe_off["r"],
    }
    for name, expected in PROTOTYPE_EVENTS.items():
        assert found[name] == pytest.approx(expected, abs=0.006), name
    assert events.heel_strike["r"] == 0.0
    assert abs(zeni_right - 1.12) < 0.05  # Zeni's reading of the data's t = 0 event


@pytest.mark.slow  # the reference fit
def test_fit_converges_and_is_the_shipped_file(model, data, fitted, shipped, tmp_path):
    assert fitted.status == "Solve_Succeeded"
    written = tmp_path / "fit.csv"
    write_fourier_csv(written, fitted.reference, [])
    again = load_fourier_csv(written)
    assert again.coordinates == shipped.coordinates
    np.testing.assert_allclose(again.coefficients, shipped.coefficients, atol=1e-6)
    np.testing.assert_allclose(again.rates, shipped.rates, atol=1e-6)
    # close to the data (a quick prototype's: 2.0-3.1 deg RMSE); the shipped file's pelvis
    # tilt is constant at the set point over the whole cycle
    assert all(0.5 < v < 5.0 for v in fitted.rmse_deg.values())
    tilt = shipped.select(["pelvis_tilt"]).sample(np.linspace(0, shipped.period, 57))
    np.testing.assert_allclose(tilt, np.deg2rad(-6), rtol=0, atol=1e-9)
    header = CONSISTENT_REFERENCE.read_text()
    assert "RMSE " + " ".join(f"{fitted.rmse_deg[j]:.2f}" for j in model.actuated) in header


def test_shipped_reference_meets_the_ground(model, data, shipped):
    """Between the fit's 5 ms samples too: every bound holds to 2 mm / 2 cm/s at 0.5 ms."""
    settings = FitSettings()
    events, _ = zeni_events(model, data, settings.tilt)
    worst = ground_violations(model, shipped, events, settings, 2240)
    assert worst.max() < 0.02
    at_samples = ground_violations(model, shipped, events, settings, settings.samples)
    assert at_samples.max() < 1e-6


def test_baseline_walks_six_cycles_on_the_consistent_reference(model, data, shipped):
    baseline = load_controller(BASELINE, model)
    loop = ClosedLoop(model)
    x0 = reference_state(model, shipped)
    run = loop.run(x0, 6 * 1.12, baseline.vector(), shipped, model.default_parameters)
    summary = metrics(model, run, data, shipped, 6 * 1.12)
    assert summary["status"] == "walked"
    assert 0.9 < summary["mean_speed"] < 1.3
    assert max(summary["rmse_ref_deg"].values()) < 2.0
    assert all(1.0 < v < 5.0 for v in summary["rmse_deg"].values())
    # the paper's 150 N push is too much for the baseline (a quick prototype's fell at 2.11 s)
    pushed = loop.run(
        x0, 6 * 1.12, baseline.vector(), shipped, model.default_parameters, Push(150.0)
    )
    assert pushed["fall_time"] is not None and pushed["fall_time"] > 1.5


def test_the_command_writes_a_reference_the_simulation_reads(tmp_path, capsys, model):
    from biogait.cli import main

    out = tmp_path / "fit.csv"
    assert main(["fit-reference", "--samples", "32", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert printed.splitlines()[-1] == f"written {out}" and "Solve_Succeeded" in printed
    fitted = load_fourier_csv(out)
    assert fitted.has(model.coordinates)
    assert (
        main(
            ["simulate", "--reference", str(out), "--cycles", "0.5", "--out", str(tmp_path / "run")]
        )
        == 0
    )
