"""The stick figure's forward kinematics agree with the generated model; `biogait animate`
writes a GIF of a run and refuses a folder without a trajectory."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import random_states

from biogait.cli import main
from biogait.controller.animation import body_frames, ffmpeg_executable


def test_stick_figure_kinematics_match_the_model(model):
    p = dict(zip(model.parameter_names, model.default_parameters))
    for q, qd in random_states(model.n_coordinates, 10, seed=5):
        frames = body_frames(model, q)
        positions = np.array(model["points"](q, qd, model.default_parameters)[0])
        for j, pt in enumerate(model.manifest["points"]):
            origin, angle = frames[pt["body"]]
            c, s = np.cos(angle), np.sin(angle)
            local = np.array([p[f"{pt['name']}.x"], p[f"{pt['name']}.y"]])
            np.testing.assert_allclose(
                origin + np.array([[c, -s], [s, c]]) @ local, positions[:, j], atol=1e-12
            )


@pytest.fixture(scope="module")
def animated_run(tmp_path_factory):
    """A short simulate run, animated at 10 frames per second."""
    run = tmp_path_factory.mktemp("animated") / "run"
    assert main(["simulate", "--cycles", "0.3", "--out", str(run)]) == 0
    assert main(["animate", str(run), "--fps", "10"]) == 0
    return run


def test_animate_writes_a_gif(animated_run, tmp_path, capsys):
    gif = animated_run / "animation.gif"
    assert gif.read_bytes()[:6] in (b"GIF89a", b"GIF87a") and gif.stat().st_size > 5000
    assert main(["animate", str(tmp_path), "--fps", "10"]) == 2
    assert "no trajectory.npz" in capsys.readouterr().err


def test_animate_writes_an_mp4_beside_the_gif(animated_run):
    """With ffmpeg (the video extra; CI installs it, and fails this test's skip)."""
    if not ffmpeg_executable():
        pytest.skip("no ffmpeg: pip install 'biogait[video]'")
    mp4 = animated_run / "animation.mp4"
    assert mp4.read_bytes()[4:8] == b"ftyp" and mp4.stat().st_size > 5000


def test_animate_draws_the_runs_subject_and_ground(tmp_path):
    from biogait.cli.simulate import _run_model
    from biogait.controller.ground import Slope

    run = tmp_path / "run"
    assert (
        main(
            [
                "simulate",
                "--cycles",
                "0.2",
                "--ground",
                "slope:5",
                "--subject",
                "height=1.9,mass=95",
                "--out",
                str(run),
            ]
        )
        == 0
    )
    model, ground = _run_model(run, None)
    assert ground == Slope(5.0)
    assert model.default_parameters[model.parameter_names.index("thigh_r.mass")] == np.float64(
        0.1416 * 95
    )
    assert main(["animate", str(run), "--fps", "10"]) == 0
    assert (run / "animation.gif").stat().st_size > 5000
