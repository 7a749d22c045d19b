"""The eighteen cases a hostile audit found (data loss, tracebacks, nonsense accepted, a
leak), each as the audit ran it: every test here failed before its fix."""

from __future__ import annotations

import errno
import os
import signal
import subprocess
import sys
import textwrap
import time
import warnings
from pathlib import Path

import numpy as np
import pytest

from biogait.atomic import SCRATCH_MARKER, read_manifest
from biogait.cli import main
from biogait.controller.parameters import BASELINE
from biogait.controller.reference import RAW_REFERENCE

CYCLES = ["--cycles", "0.2"]  # the shortest run that writes every file


def _tree(folder: Path) -> dict[str, bytes]:
    return {
        str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()
    }


def _one_line_refusal(capsys, argv, code=2) -> str:
    assert main(argv) == code, argv
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err, err
    return err


def _simulated(folder: Path, capsys) -> None:
    assert main(["simulate", *CYCLES, "--out", str(folder)]) == 0
    capsys.readouterr()


# 1-4: data loss ---------------------------------------------------------------------------
def test_1_a_users_files_in_a_result_are_kept_and_the_rerun_refused(tmp_path, capsys):
    rr = tmp_path / "rr"
    _simulated(rr, capsys)
    assert set(read_manifest(rr)) == {"metrics.json", "trajectory.npz", "motion.mot"}
    (rr / "analysis.txt").write_text("x")
    (rr / "sub").mkdir()
    (rr / "sub" / "y.txt").write_text("y")
    before = _tree(rr)
    for extra in (["--dry-run"], []):
        err = _one_line_refusal(capsys, ["simulate", *CYCLES, "--out", str(rr), *extra])
        assert "'analysis.txt'" in err and "biogait did not write" in err
    assert _tree(rr) == before


def test_1_the_dry_run_says_what_a_rerun_replaces(tmp_path, capsys):
    rr = tmp_path / "rr"
    _simulated(rr, capsys)
    assert main(["simulate", "--out", str(rr), "--dry-run"]) == 0
    assert (
        "would be replaced: it holds only what biogait wrote (3 files)" in capsys.readouterr().out
    )


def test_2_an_output_inside_a_result_is_refused(tmp_path, capsys):
    rr2 = tmp_path / "rr2"
    _simulated(rr2, capsys)
    before = _tree(rr2)
    for extra in (["--dry-run"], []):
        err = _one_line_refusal(capsys, ["simulate", *CYCLES, "--out", str(rr2 / "inner"), *extra])
        assert "inside the biogait result folder" in err
    assert _tree(rr2) == before


HOLDER = textwrap.dedent("""
    import sys, time
    from biogait.atomic import ResultFolder
    with ResultFolder(sys.argv[1]) as output:
        (output.path / "result.txt").write_text("first run")
        print("holding", flush=True)
        sys.stdin.readline()
""")


@pytest.fixture
def held_folder(tmp_path):
    """A folder another process is writing (it holds the lock until told to finish)."""
    target = tmp_path / "lx"
    holder = subprocess.Popen(
        [sys.executable, "-c", HOLDER, str(target)],
        text=True,
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
    )
    assert holder.stdout.readline().strip() == "holding"
    yield target
    holder.communicate("done\n", timeout=60)
    assert holder.returncode == 0


def test_3_writes_into_a_locked_folder_are_refused(held_folder, tmp_path, capsys):
    for extra in (["--dry-run"], []):
        err = _one_line_refusal(
            capsys, ["simulate", *CYCLES, "--out", str(held_folder / "inner"), *extra]
        )
        assert "another biogait run is writing" in err
    assert not held_folder.exists()


def test_3_animate_takes_the_runs_lock_and_joins_its_manifest(tmp_path, capsys):
    run = tmp_path / "run"
    _simulated(run, capsys)
    holder = subprocess.Popen(
        [sys.executable, "-c", HOLDER, str(run)],
        text=True,
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
    )
    try:
        assert holder.stdout.readline().strip() == "holding"
        for extra in (["--dry-run"], []):
            err = _one_line_refusal(capsys, ["animate", str(run), "--fps", "2", *extra])
            assert "another biogait run is writing" in err
    finally:
        holder.communicate("done\n", timeout=60)
    assert not (run / "animation.gif").exists()  # the holder's result replaced the run
    _simulated(run, capsys)
    assert main(["animate", str(run), "--fps", "2"]) == 0
    assert "animation.gif" in read_manifest(run)
    _simulated(run, capsys)  # the animation is part of the run: the rerun replaces it
    assert not (run / "animation.gif").exists()


def test_4_a_users_folder_named_like_scratch_is_kept(tmp_path, capsys):
    mine = tmp_path / ".zz.biogait-tmp-mine"
    mine.mkdir()
    (mine / "notes.txt").write_text("mine")
    fake = tmp_path / ".zz.biogait-tmp-1-0123abcd"  # scratch-like, no marker
    fake.mkdir()
    (fake / "data.csv").write_text("mine too")
    _simulated(tmp_path / "zz", capsys)
    assert (mine / "notes.txt").read_text() == "mine"
    assert (fake / "data.csv").read_text() == "mine too"


def test_4_only_marked_scratch_of_a_dead_process_is_cleaned(tmp_path, capsys):
    dead = subprocess.run(
        [sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True
    ).stdout.strip()
    stale = tmp_path / f".zz.biogait-tmp-{dead}-0123abcd"
    stale.mkdir()
    (stale / SCRATCH_MARKER).write_text("written by biogait: pid\n")
    (stale / "metrics.json").write_text("half")
    alive = tmp_path / f".zz.biogait-tmp-{os.getpid()}-89abcdef"  # a live run's
    alive.mkdir()
    (alive / SCRATCH_MARKER).write_text("written by biogait: pid\n")
    _simulated(tmp_path / "zz", capsys)
    assert not stale.exists() and alive.exists()


# 5-12: tracebacks ---------------------------------------------------------------------------
def test_5_the_working_folder_and_its_ancestors_are_refused(tmp_path, capsys, monkeypatch):
    here = tmp_path / "work"
    here.mkdir()
    monkeypatch.chdir(here)
    for out in (".", "..", str(tmp_path)):
        err = _one_line_refusal(capsys, ["simulate", *CYCLES, "--out", out])
        assert "working folder" in err
    assert Path.cwd() == here and list(here.iterdir()) == []


@pytest.mark.parametrize("out", ["n" * 256, "/".join(["deep"] * 1000)])
def test_6_a_name_or_path_too_long_is_one_line(tmp_path, capsys, out):
    err = _one_line_refusal(capsys, ["simulate", *CYCLES, "--out", str(tmp_path / out)])
    assert "bytes" in err
    assert list(tmp_path.iterdir()) == []


def test_7_the_longest_name_biogait_makes_is_checked_up_front(tmp_path, capsys):
    out = str(tmp_path / ("n" * 230))
    for extra in (["--dry-run"], []):
        err = _one_line_refusal(capsys, ["simulate", *CYCLES, "--out", out, *extra])
        assert "at most 225" in err
    assert list(tmp_path.iterdir()) == []  # no stale lock
    assert main(["simulate", *CYCLES, "--out", str(tmp_path / ("n" * 225))]) == 0


def _reference_with(tmp_path, value: str) -> Path:
    lines = RAW_REFERENCE.read_text().splitlines()
    row = next(i for i, line in enumerate(lines) if line.startswith("knee_angle_r"))
    cells = lines[row].split(",")
    cells[3] = value
    lines[row] = ",".join(cells)
    path = tmp_path / f"ref{value}.csv"
    path.write_text("\n".join(lines) + "\n")
    return path


@pytest.mark.parametrize(
    "value, reason", [("1e308", "magnitude"), ("1e6", "magnitude"), ("5", "reaches")]
)
def test_8_reference_coefficients_have_a_plausible_range(tmp_path, capsys, value, reason):
    path = _reference_with(tmp_path, value)
    err = _one_line_refusal(
        capsys, ["simulate", "--reference", str(path), "--out", str(tmp_path / "o")]
    )
    assert reason in err and "knee_angle_r" in err


@pytest.mark.parametrize("damage", ["nan", "no time"])
def test_9_animate_refuses_a_trajectory_it_cannot_draw(tmp_path, capsys, damage):
    run = tmp_path / "run"
    _simulated(run, capsys)
    with np.load(run / "trajectory.npz") as stored:
        data, columns = stored["data"].copy(), stored["columns"].copy()
    if damage == "nan":
        data[:] = np.nan
    else:
        data, columns = data[:, 1:], columns[1:]
    np.savez(run / "trajectory.npz", data=data, columns=columns)
    err = _one_line_refusal(capsys, ["animate", str(run)])
    assert ("finite" if damage == "nan" else "'time'") in err
    assert not (run / "animation.gif").exists()


def test_10_steps_refuses_too_few_cycles_at_the_dry_run(tmp_path, capsys):
    for extra in (["--dry-run"], []):
        err = _one_line_refusal(
            capsys, ["steps", "--cycles", "1", "--out", str(tmp_path / "s"), *extra]
        )
        assert "at least 4 cycles" in err


def test_11_a_full_disk_is_one_line_exit_1_and_the_old_result_stays(tmp_path, capsys, monkeypatch):
    from biogait.controller import evaluation

    run = tmp_path / "run"
    _simulated(run, capsys)
    before = _tree(run)

    def full(*args, **kwargs):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(run / "trajectory.npz"))

    monkeypatch.setattr(evaluation, "write_simulation", full)
    err = _one_line_refusal(capsys, ["simulate", *CYCLES, "--out", str(run)], code=1)
    assert "No space left on device" in err
    assert _tree(run) == before and sorted(p.name for p in tmp_path.iterdir()) == ["run"]


@pytest.mark.parametrize(
    "argv, module, extra",
    [
        (["simulate", "--plant", "opensim"], "opensim", "opensim"),
        (["export-osim", "--out", "{tmp}/m.osim"], "opensim", "opensim"),
        (["robustness", "--scheduler", "tcp://127.0.0.1:1"], "distributed", "cluster"),
    ],
)
def test_12_a_missing_optional_package_is_named_at_the_dry_run(
    tmp_path, capsys, monkeypatch, argv, module, extra
):
    monkeypatch.setitem(sys.modules, module, None)  # as if it were not installed
    argv = [a.format(tmp=tmp_path) for a in argv]
    if "--out" not in argv:
        argv += ["--out", str(tmp_path / "o")]
    for more in (["--dry-run"], []):
        err = _one_line_refusal(capsys, argv + more)
        assert f"pip install 'biogait[{extra}]'" in err
    assert list(tmp_path.iterdir()) == []


# 13-17: nonsense accepted ---------------------------------------------------------------
def _controller_with(tmp_path, old: str, new: str) -> Path:
    text = BASELINE.read_text()
    assert old in text
    path = tmp_path / "controller.toml"
    path.write_text(text.replace(old, new))
    return path


@pytest.mark.parametrize("value", ["-6", "3.0", "0.2"])
def test_13_the_tilt_set_point_lies_inside_the_fall_limits(tmp_path, capsys, value):
    path = _controller_with(
        tmp_path, "tilt_target = -0.10471975511965977", f"tilt_target = {value}"
    )
    err = _one_line_refusal(
        capsys, ["simulate", "--params", str(path), "--out", str(tmp_path / "o")]
    )
    assert "gains.tilt_target" in err and "fall limits" in err


@pytest.mark.parametrize(
    "section, field, reason",
    [
        (
            "[reference]\nperiod = 1000.0\n"
            + "\n".join(
                f"{j} = [0.0, 0.1, 0.0]"
                for j in (
                    "ankle_angle_r",
                    "knee_angle_r",
                    "hip_flexion_r",
                    "ankle_angle_l",
                    "knee_angle_l",
                    "hip_flexion_l",
                )
            ),
            "reference.period",
            "gait cycle",
        ),
        (
            "[reference]\nperiod = 1.12\n"
            + "\n".join(
                f"{j} = [0.0, {9.0 if j == 'knee_angle_l' else 0.1}, 0.0]"
                for j in (
                    "ankle_angle_r",
                    "knee_angle_r",
                    "hip_flexion_r",
                    "ankle_angle_l",
                    "knee_angle_l",
                    "hip_flexion_l",
                )
            ),
            "reference.knee_angle_l",
            "reaches",
        ),
    ],
)
def test_13_a_controllers_reference_has_physical_ranges(tmp_path, capsys, section, field, reason):
    path = tmp_path / "controller.toml"
    path.write_text(BASELINE.read_text() + "\n" + section + "\n")
    err = _one_line_refusal(
        capsys, ["simulate", "--params", str(path), "--out", str(tmp_path / "o")]
    )
    assert field in err and reason in err


def test_13_a_start_state_has_physical_ranges(tmp_path, capsys):
    import re

    from biogait.controller.parameters import SHIPPED

    text = SHIPPED["optimized"].read_text()
    start = text.index("[initial_state")
    path = tmp_path / "controller.toml"
    path.write_text(
        text[:start] + re.sub(r"pelvis_ty = [-0-9.e]+", "pelvis_ty = 30.0", text[start:], count=1)
    )
    err = _one_line_refusal(
        capsys, ["simulate", "--params", str(path), "--out", str(tmp_path / "o")]
    )
    assert "initial_state.q.pelvis_ty = 30.0" in err


def test_15_empty_list_items_are_refused(tmp_path, capsys):
    for argv in (
        ["robustness", "--push", "150,,300"],
        ["robustness", "--push-start", "1.5,"],
        ["robustness", "--push-directions", "forward,,backward"],
        ["stability", "--push-start", ",0.2"],
    ):
        argv = argv + (["--out", str(tmp_path / "o")] if argv[0] != "stability" else [])
        err = _one_line_refusal(capsys, argv)
        assert "empty item" in err or "forward, backward" in err


def test_16_a_step_beyond_reach_is_refused_without_warnings(tmp_path, capsys):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for spec, reason in (("step:0.01@1e308", "outside"), ("step:0.01@100", "reach")):
            err = _one_line_refusal(
                capsys, ["simulate", "--ground", spec, "--out", str(tmp_path / "o")]
            )
            assert reason in err


def test_17_the_dry_run_refuses_a_dangling_link_as_parent(tmp_path, capsys):
    (tmp_path / "gone").symlink_to(tmp_path / "nowhere")
    for extra in (["--dry-run"], []):
        err = _one_line_refusal(
            capsys, ["simulate", *CYCLES, "--out", str(tmp_path / "gone" / "run"), *extra]
        )
        assert "symbolic link to nothing" in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["gone"]


# 18: a leak -------------------------------------------------------------------------------
def _children(pid: int) -> list[int]:
    found = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(fields[1]) == pid:
                found.append(int(entry.name))
    return found


def _alive(pid: int) -> bool:
    try:
        state = (Path("/proc") / str(pid) / "stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


def test_18_pool_workers_die_with_their_parent(tmp_path):
    parent = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "biogait.cli",
            "robustness",
            "--workers",
            "2",
            "--cycles",
            "3",
            "--push-start",
            "1.5",
            "--push",
            "30,60",
            "--out",
            str(tmp_path / "r"),
        ],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        preexec_fn=lambda: signal.signal(signal.SIGTERM, signal.SIG_DFL),
    )
    deadline, workers = time.time() + 120, []
    while time.time() < deadline and len(workers) < 2 and parent.poll() is None:
        workers = [pid for pid in _children(parent.pid) if _alive(pid)]
        time.sleep(0.1)
    assert len(workers) >= 2, "the pool never started"
    parent.send_signal(signal.SIGTERM)
    parent.wait(timeout=60)
    deadline = time.time() + 20
    while time.time() < deadline and any(_alive(pid) for pid in workers):
        time.sleep(0.1)
    assert not any(_alive(pid) for pid in workers)
    assert sorted(p.name for p in tmp_path.iterdir()) == []  # no lock, no scratch left
