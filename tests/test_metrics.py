"""The gait metrics of a run against values worked out by hand on a made-up run: work, cost
of transport, speed, tilt range, peak ground reaction forces and the RMSE."""

from __future__ import annotations

import numpy as np
import pytest

from biogait.controller.body import body_weight
from biogait.controller.reference import load_fourier_csv
from biogait.controller.results import metrics
from biogait.legs import foot_spheres


def made_up_run(model, data, seconds=2.0, dt=1e-3):
    """The pelvis moving forward at 1.25 m/s with its tilt going from -5 to +3 deg, every
    joint 2 deg off the data, each joint turning at 0.5 rad/s under 10 N m (so each
    delivers 5 W), and one sphere per foot loaded: the right with a vertical force peaking at
    900 N, the left a constant 300 N down and ±40 N across."""
    n = model.n_coordinates
    t = np.arange(0, seconds, dt)
    x = np.zeros((2 * n, len(t)))
    x[model.forward_index] = 1.25 * t
    x[model.tilt_index] = np.deg2rad(np.linspace(-5, 3, len(t)))
    x[model.actuated_index] = data.select(model.actuated).sample(t) + np.deg2rad(2.0)
    x[n + model.actuated_index] = 0.5
    tau = np.full((len(model.actuated), len(t)), 10.0)
    f = np.zeros((3 * len(model.point_names), len(t)))
    right, left = foot_spheres(model, "r")[1][0], foot_spheres(model, "l")[1][0]
    f[3 * right + 1] = 900.0 * np.sin(np.pi * t / seconds) ** 2
    f[3 * left + 1], f[3 * left] = 300.0, 40.0 * np.cos(2 * np.pi * t)
    return {"t": t, "x": x, "tau": tau, "f": f, "fall_time": None}


def test_metrics_of_a_made_up_run(model):
    data = load_fourier_csv()
    run = made_up_run(model, data)
    summary = metrics(model, run, data, data, 2.0)
    joints = len(model.actuated)
    elapsed = run["t"][-1] - run["t"][0]
    assert summary["status"] == "walked" and summary["simulated_time"] == pytest.approx(2.0)
    assert summary["mean_speed"] == pytest.approx(1.25)
    assert summary["pelvis_tilt_deg"] == pytest.approx({"mean": -1.0, "min": -5.0, "max": 3.0})
    assert summary["mechanical_work"] == pytest.approx(joints * 5.0 * 2.0)  # J over the run
    distance = 1.25 * elapsed
    assert summary["cost_of_transport"] == pytest.approx(
        joints * 5.0 * 2.0 / (body_weight(model) * distance)
    )
    assert summary["peak_grf"]["r"] == pytest.approx(
        {"vertical": 900.0, "horizontal": 0.0}, abs=1e-3
    )
    assert summary["peak_grf"]["l"] == pytest.approx({"vertical": 300.0, "horizontal": 40.0})
    assert all(value == pytest.approx(2.0, abs=1e-4) for value in summary["rmse_deg"].values())
    assert summary["recovery_time"] is None  # no push


def test_no_distance_no_cost_of_transport(model):
    data = load_fourier_csv()
    run = made_up_run(model, data)
    run["x"][model.forward_index] = 0.0
    summary = metrics(model, run, data, data, 2.0)
    assert summary["mean_speed"] == 0.0 and summary["cost_of_transport"] is None
    assert summary["mechanical_work"] > 0
