"""Push sweeps: identical results twice and on any executor, and bad input fails with one
line and no results."""

from __future__ import annotations

from concurrent.futures import ProcessPoolExecutor, ThreadPoolExecutor

from biogait.cli import main
from biogait.controller.parameters import BASELINE
from biogait.controller.robustness import SweepSetup, sweep

SETUP = SweepSetup(str(BASELINE), "held", 2.5)


def test_sweep_is_deterministic_and_executor_independent():
    arguments = (SETUP, [0.0, 30.0, 300.0], [1.5], [1.0])
    with ProcessPoolExecutor(max_workers=2) as pool:
        first = sweep(*arguments, executor=pool, resolution=50.0)
    with ThreadPoolExecutor(max_workers=1) as serial:
        second = sweep(*arguments, executor=serial, resolution=50.0)
    assert first == second
    runs, survivable = first
    assert [r["fell"] for r in runs] == [False, False, True]  # 300 N topples the baseline
    assert 0 < survivable[0]["largest_survivable_push"] < 300


def test_sweep_cli_twice_gives_identical_csv(tmp_path):
    outs = [tmp_path / "a", tmp_path / "b"]
    for out in outs:
        assert main(["robustness", "--amplitudes", "0,150", "--onsets", "1.5",
                     "--directions", "backward", "--cycles", "2.5", "--workers", "2",
                     "--out", str(out)]) == 0
    for name in ("runs.csv", "survivable.csv"):
        assert (outs[0] / name).read_text() == (outs[1] / name).read_text()
    assert (outs[0] / "push_amplitude.png").exists()


def test_bad_sweep_input_is_one_line(tmp_path, capsys):
    out = tmp_path / "r"
    for bad in (["--amplitudes", ""], ["--amplitudes", "30,-5"], ["--directions", "up"]):
        assert main(["robustness", *bad, "--out", str(out)]) == 2
        assert len(capsys.readouterr().err.strip().splitlines()) == 1
    assert not out.exists()
