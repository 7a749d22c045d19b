"""`biogait simulate`: result files, fall reporting, and bad input."""

from __future__ import annotations

import csv
import json
import subprocess
import sys

import numpy as np
import pytest

from biogait.cli import main
from biogait.controller.parameters import BASELINE
from biogait.controller.results import read_trajectory


def test_simulate_writes_metrics_and_trajectory(tmp_path, capsys):
    out = tmp_path / "run"
    assert (
        main(
            [
                "simulate",
                "--cycles",
                "2",
                "--reference",
                "raw",
                "--csv",
                "--figures",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    summary = json.loads((out / "metrics.json").read_text())
    assert summary["status"] == "fell" and 0.8 < summary["fall_time"] < 1.2
    assert set(summary["rmse_deg"]) == {
        "ankle_angle_r",
        "knee_angle_r",
        "hip_flexion_r",
        "ankle_angle_l",
        "knee_angle_l",
        "hip_flexion_l",
    }
    assert max(summary["rmse_deg"].values()) < 2.5  # the joints track; the base falls
    with open(out / "trajectory.csv") as handle:
        rows = list(csv.reader(handle))
    assert rows[0][:2] == ["time [s]", "ankle_angle_r [rad]"]
    assert "pelvis_tx_speed [m/s]" in rows[0] and "tau_knee_angle_r [N m]" in rows[0]
    table = np.array(rows[1:], dtype=float)
    assert np.isfinite(table).all() and table[-1, 0] < summary["fall_time"]
    # the binary trajectory holds the same table, to the CSV's 10 significant digits
    with np.load(out / "trajectory.npz") as stored:
        assert stored["columns"].tolist() == rows[0]
        np.testing.assert_allclose(stored["data"], table, rtol=1e-9, atol=1e-12)
    columns = read_trajectory(out / "trajectory.npz")
    assert list(columns)[:2] == ["time", "ankle_angle_r"]
    np.testing.assert_allclose(columns["time"], table[:, 0], rtol=1e-9)
    assert [p.name for p in tmp_path.iterdir()] == ["run"]
    motion = (out / "motion.mot").read_text().splitlines()
    assert motion[1:6] == [
        "version=1",
        f"nRows={len(table)}",
        "nColumns=10",
        "inDegrees=yes",
        "endheader",
    ]
    assert motion[6].split("\t")[:2] == ["time", "ankle_angle_r"]
    first = np.array(motion[7].split("\t"), dtype=float)
    np.testing.assert_allclose(first[1], np.rad2deg(table[0, 1]), rtol=1e-6)
    assert (out / "gait_cycle.png").stat().st_size > 10_000
    assert not (out / "push_response.png").exists()


def test_simulate_writes_text_and_figures_only_on_request(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["simulate", "--cycles", "0.5", "--out", str(out)]) == 0
    assert sorted(p.name for p in out.iterdir()) == [
        ".biogait-result",
        "metrics.json",
        "motion.mot",
        "trajectory.npz",
    ]
    assert "(metrics.json, trajectory.npz, motion.mot)" in capsys.readouterr().out


def test_default_reference_walks_and_a_push_reports_recovery(tmp_path, capsys):
    out = tmp_path / "push"
    assert main(["simulate", "--cycles", "4", "--push", "30", "--figures", "--out", str(out)]) == 0
    summary = json.loads((out / "metrics.json").read_text())
    assert summary["status"] == "walked" and summary["reference"] == "consistent"
    assert 0 <= summary["recovery_time"] < 2.5
    # the push acted: the run equals the unpushed one up to 1.5 s and leaves it after
    assert main(["simulate", "--cycles", "4", "--out", str(tmp_path / "none")]) == 0
    pushed, unpushed = (
        np.load(folder / "trajectory.npz")["data"] for folder in (out, tmp_path / "none")
    )
    before = pushed[:, 0] < 1.5
    np.testing.assert_array_equal(pushed[before], unpushed[before])
    assert np.abs(pushed[~before, 1:] - unpushed[~before, 1:]).max() > 1e-3
    assert (out / "push_response.png").stat().st_size > 10_000


def test_bad_input_leaves_no_results(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text(BASELINE.read_text().replace("kd_tilt = 1137.33093212631", "kd_tilt = -5"))
    out = tmp_path / "run"
    assert main(["simulate", "--params", str(bad), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert "gains.kd_tilt" in err and str(bad) in err and len(err.splitlines()) == 1
    assert main(["simulate", "--push-duration", "-0.1", "--out", str(out)]) == 2
    assert main(["simulate", "--reference", str(tmp_path / "none.csv"), "--out", str(out)]) == 2
    assert "none.csv" in capsys.readouterr().err
    assert not out.exists()


def test_recovery_time_is_when_the_signals_stay_back_in_band():
    from biogait.controller.results import recovery_time

    t = np.arange(0, 5, 0.01)
    tilt = np.where((t > 1.7) & (t < 2.5), 5.0, 0.0)
    speed = np.where((t > 1.7) & (t < 3.0), 2.0, 1.0)
    bands = [(-1.0, 1.0), (0.9, 1.1)]
    assert recovery_time(t, [tilt, speed], bands, 1.7) == pytest.approx(1.3, abs=0.011)
    assert recovery_time(t, [tilt, speed + (t > 4.9)], bands, 1.7) is None


def test_the_library_run_is_the_commands(model):
    """`simulate_controller` is what `biogait simulate` runs: a push changes the run only
    after its start, the contact pattern is the unpushed run's, and OpenSim's plant refuses
    a push."""
    from biogait.controller.evaluation import simulate_controller
    from biogait.controller.parameters import load_controller
    from biogait.controller.reference import CONSISTENT_REFERENCE, load_fourier_csv
    from biogait.controller.simulation import Push, reference_state
    from biogait.interop.opensim_plant import OpenSimPlant

    controller = load_controller(BASELINE, model)
    reference, data = load_fourier_csv(CONSISTENT_REFERENCE), load_fourier_csv()
    x0 = reference_state(model, reference)
    plain = simulate_controller(model, controller, reference, x0, 3, data)
    pushed = simulate_controller(
        model, controller, reference, x0, 3, data, push=Push(30.0, 1.5, 0.2)
    )
    assert plain.summary["status"] == pushed.summary["status"] == "walked"
    assert pushed.summary["recovery_time"] is not None and plain.summary["recovery_time"] is None
    before = plain.run["t"] < 1.5
    np.testing.assert_array_equal(pushed.run["x"][:, before], plain.run["x"][:, before])
    assert np.abs(pushed.run["x"][:, ~before] - plain.run["x"][:, ~before]).max() > 1e-3
    assert pushed.summary["contact_pattern"] == plain.summary["contact_pattern"]
    with pytest.raises(ValueError, match="opensim plant: held torques only"):
        simulate_controller(
            model, controller, reference, x0, 1, data, push=Push(30.0), plant=OpenSimPlant()
        )


def test_a_reader_that_closes_the_pipe_silences_the_output_not_the_command(tmp_path):
    """`biogait simulate --out DIR | head -0`: the reader is gone before the first line;
    the command still finishes, writes its results and exits 0, with no traceback."""
    out = tmp_path / "run"
    child = subprocess.Popen(
        [sys.executable, "-m", "biogait.cli", "simulate", "--cycles", "0.3", "--out", str(out)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
    )
    child.stdout.close()  # the reader leaves
    stderr = child.stderr.read().decode()
    assert child.wait(timeout=600) == 0, stderr
    assert "Traceback" not in stderr and "BrokenPipe" not in stderr, stderr
    assert json.loads((out / "metrics.json").read_text())["status"] == "walked"


def test_both_modes_write_a_result_folder_each(tmp_path, capsys):
    """--mode both: the held and the continuous run, each in its own result folder inside
    --out; animate adds to one of them, a re-run replaces both, and a user's file inside
    one stops the re-run."""
    from biogait.controller.results import read_simulation_metrics

    out = tmp_path / "both"
    argv = ["simulate", "--mode", "both", "--cycles", "1", "--out", str(out)]
    assert main(argv) == 0
    printed = capsys.readouterr().out
    for mode in ("held", "continuous"):
        assert read_simulation_metrics(out / mode)["mode"] == mode
        assert f"{mode}: walked" in printed and f"results in {out / mode}/" in printed
    held = read_simulation_metrics(out / "held")["simulated_time"]
    assert main(["animate", str(out / "held"), "--fps", "5"]) == 0
    assert main(argv) == 0  # the animation was biogait's, part of the held run's result
    assert read_simulation_metrics(out / "held")["simulated_time"] == held
    (out / "continuous" / "notes.txt").write_text("mine")
    assert main(argv) == 2
    assert (out / "continuous" / "notes.txt").read_text() == "mine"
