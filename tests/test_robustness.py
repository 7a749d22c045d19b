"""Push sweeps: identical results twice and on any executor, and bad input fails with one
line and no results."""

from __future__ import annotations

from concurrent.futures import ProcessPoolExecutor, ThreadPoolExecutor

import pytest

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
        assert (
            main(
                [
                    "robustness",
                    "--push",
                    "0,150",
                    "--push-start",
                    "1.5",
                    "--push-directions",
                    "backward",
                    "--cycles",
                    "2.5",
                    "--workers",
                    "2",
                    "--no-stability",
                    "--out",
                    str(out),
                ]
            )
            == 0
        )
    for name in ("runs.csv", "survivable.csv"):
        assert (outs[0] / name).read_text() == (outs[1] / name).read_text()
    for figure in ("push_amplitude.png", "push_histories.png", "survivable_push.png"):
        assert (outs[0] / figure).stat().st_size > 10_000
    from biogait.controller.robustness import read_sweep_metrics

    summaries = [read_sweep_metrics(out) for out in outs]  # a "robustness" result file each
    assert summaries[0]["kind"] == "robustness"
    assert summaries[0]["survivable"] == summaries[1]["survivable"]


def test_bad_sweep_input_is_one_line(tmp_path, capsys):
    out = tmp_path / "r"
    for bad in (["--push", ""], ["--push", "30,-5"], ["--push-directions", "up"]):
        assert main(["robustness", *bad, "--out", str(out)]) == 2
        assert len(capsys.readouterr().err.strip().splitlines()) == 1
    assert not out.exists()


def test_dask_cluster_gives_the_same_results(tmp_path):
    """The same sweep on a Dask LocalCluster as on a local process pool."""
    distributed = pytest.importorskip("distributed")  # the `cluster` extra; CI installs it
    arguments = (SETUP, [0.0, 300.0], [1.5], [1.0])
    with ProcessPoolExecutor(max_workers=2) as pool:
        local = sweep(*arguments, executor=pool, resolution=100.0)
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
    ) as cluster:
        with distributed.Client(cluster) as client:
            remote = sweep(*arguments, executor=client.get_executor(), resolution=100.0)
    assert remote == local


@pytest.mark.slow  # waits out the scheduler timeout
def test_a_scheduler_that_does_not_answer_is_one_line(tmp_path, capsys):
    out = tmp_path / "r"
    assert (
        main(
            [
                "robustness",
                "--push",
                "0",
                "--push-start",
                "1.5",
                "--scheduler",
                "tcp://127.0.0.1:9",
                "--out",
                str(out),
            ]
        )
        == 2
    )
    err = capsys.readouterr().err.strip()
    assert "tcp://127.0.0.1:9" in err and len(err.splitlines()) == 1 and not out.exists()


def test_spearman_ranks_with_ties_and_constant_inputs():
    from biogait.controller.robustness import spearman

    assert spearman([1, 2, 3, 4], [10, 20, 30, 40]) == pytest.approx(1.0)
    assert spearman([1, 2, 3, 4], [4, 3, 2, 1]) == pytest.approx(-1.0)
    assert spearman([1, 1, 2, 3], [5, 5, 6, 7]) == pytest.approx(1.0)  # shared mean ranks
    assert spearman([1, 2, 3], [7, 7, 7]) is None


def test_floquet_cannot_rank_onsets_and_the_gait_sensitivity_norm_can():
    from biogait.controller.robustness import which_tracks_survivable

    measures = {
        "largest_floquet_multiplier": 0.46,
        "gait_sensitivity_norm": [
            {"onset": o, "norm_per_newton": g} for o, g in ((1.0, 0.03), (1.2, 0.01), (1.4, 0.02))
        ],
    }
    survivable = [
        {"onset": o, "direction": "forward", "largest_survivable_push": f}
        for o, f in ((1.0, 50.0), (1.2, 150.0), (1.4, 100.0))
    ]
    rho = which_tracks_survivable(measures, survivable)["forward"]
    assert rho["spearman_gait_sensitivity_norm"] == pytest.approx(1.0)
    assert rho["spearman_floquet"] is None


def test_each_sweep_figure_is_drawn_on_its_own_canvas(tmp_path):
    """write_sweep's figures, with and without the time histories: each PNG has its own
    figure's size (110 dpi), so none is drawn over another."""
    import numpy as np
    from PIL import Image

    from biogait.controller.robustness import write_sweep

    runs = [
        {
            "force": f,
            "onset": 1.5,
            "fell": False,
            "rmse_deg": 1 + f / 100,
            "mean_tilt_deg": -6.0,
            "mean_speed": 1.0,
        }
        for f in (0.0, 50.0, -50.0, 100.0)
    ]
    survivable = [
        {"onset": 1.5, "direction": d, "largest_survivable_push": 120.0}
        for d in ("forward", "backward")
    ]
    summary = {"controller_file": "baseline.toml", "mode": "held"}
    history = {
        "force": 50.0,
        "fall_time": None,
        "t": np.linspace(0, 3, 4),
        "tilt": np.zeros(4),
        "speed": np.ones(4),
        "error": np.zeros(4),
    }
    sizes = {"push_amplitude.png": (1540, 440), "survivable_push.png": (770, 440)}
    for folder, histories in ((tmp_path / "without", ()), (tmp_path / "with", [history])):
        folder.mkdir()
        write_sweep(folder, runs, survivable, summary, histories)
        expected = dict(sizes, **({"push_histories.png": (990, 880)} if histories else {}))
        drawn = {p.name: Image.open(p).size for p in folder.glob("*.png")}
        assert drawn == expected


def test_both_modes_sweep_into_a_folder_each(tmp_path, capsys):
    """--mode both: each mode's sweep in its own result folder inside --out, its metrics
    naming its mode; the held and the continuous runs differ."""
    from biogait.controller.robustness import read_sweep_metrics

    out = tmp_path / "both"
    argv = ["robustness", "--mode", "both", "--push", "0,150", "--push-start", "1.5"]
    argv += ["--push-directions", "forward", "--cycles", "2.5", "--workers", "2"]
    assert main([*argv, "--no-stability", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    runs = {}
    for mode in ("held", "continuous"):
        metrics = read_sweep_metrics(out / mode)
        assert metrics["provenance"]["mode"] == mode and f"{mode}: " in printed
        runs[mode] = (out / mode / "runs.csv").read_text()
    assert runs["held"] != runs["continuous"]
