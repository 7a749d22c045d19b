"""`biogait simulate`: result files, fall reporting, and bad input."""

from __future__ import annotations

import csv
import json

import numpy as np

from biogait.cli import main
from biogait.controller.parameters import BASELINE


def test_simulate_writes_metrics_and_trajectory(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["simulate", "--cycles", "2", "--reference", "raw", "--out", str(out)]) == 0
    summary = json.loads((out / "metrics.json").read_text())
    assert summary["status"] == "fell" and 0.8 < summary["fall_time"] < 1.2
    assert set(summary["rmse_deg"]) == {"ankle_angle_r", "knee_angle_r", "hip_flexion_r",
                                        "ankle_angle_l", "knee_angle_l", "hip_flexion_l"}
    assert max(summary["rmse_deg"].values()) < 2.0  # the joints track; the base falls
    with open(out / "trajectory.csv") as handle:
        rows = list(csv.reader(handle))
    assert rows[0][:2] == ["time", "ankle_angle_r"]
    table = np.array(rows[1:], dtype=float)
    assert np.isfinite(table).all() and table[-1, 0] < summary["fall_time"]
    assert [p.name for p in tmp_path.iterdir()] == ["run"]


def test_bad_input_leaves_no_results(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text(BASELINE.read_text().replace("kd_tilt = 1137.33093212631", "kd_tilt = -5"))
    out = tmp_path / "run"
    assert main(["simulate", "--params", str(bad), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert "gains.kd_tilt" in err and str(bad) in err and len(err.splitlines()) == 1
    assert main(["simulate", "--push-duration", "-0.1", "--out", str(out)]) == 2
    assert not out.exists()
