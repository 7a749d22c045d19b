"""Result folders and files never lose a user's data (biogait/atomic.py): what may be
replaced, the lock, the one-step swap, signals and kills, permissions; and each command's
--out on the cases that used to destroy files."""

import json
import os
import signal
import subprocess
import sys
import textwrap
import threading
import time
from pathlib import Path

import pytest

from biogait.atomic import (
    MARKER,
    OutputError,
    ResultFile,
    ResultFolder,
    read_manifest,
    signature_line,
)
from biogait.cli import main

ROOT = Path(__file__).resolve().parent.parent


def _tree(folder: Path) -> dict[str, bytes]:
    """Every file below ``folder`` (hidden ones too) with its bytes."""
    return {
        str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()
    }


def _written(folder: Path, text: str = "new") -> None:
    with ResultFolder(folder) as output:
        (output.path / "result.txt").write_text(text)


def test_a_folder_biogait_did_not_write_is_refused_and_kept(tmp_path):
    mine = tmp_path / "thesis"
    mine.mkdir()
    (mine / "thesis.tex").write_text("three years")
    with pytest.raises(OutputError, match="thesis.tex"):
        _written(mine)
    assert _tree(mine) == {"thesis.tex": b"three years"}
    assert sorted(p.name for p in tmp_path.iterdir()) == ["thesis"]  # no lock, no scratch


def test_an_empty_folder_and_biogaits_own_are_replaced(tmp_path):
    target = tmp_path / "out"
    target.mkdir()
    with ResultFolder(target) as output:
        (output.path / "result.txt").write_text("first")
        (output.path / "sub").mkdir()
        (output.path / "sub" / "stale.txt").write_text("from the first run")
    assert (target / MARKER).is_file() and (target / "result.txt").read_text() == "first"
    assert read_manifest(target) == ["result.txt", "sub/stale.txt"]
    _written(target, "second")  # what the first run wrote and the second does not goes
    assert sorted(p.name for p in target.iterdir()) == [MARKER, "result.txt"]
    assert (target / "result.txt").read_text() == "second"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]


def test_a_file_or_link_named_as_a_folder_is_refused_and_kept(tmp_path):
    plain = tmp_path / "notes.txt"
    plain.write_text("keep")
    link = tmp_path / "link"
    link.symlink_to(plain)
    for target in (plain, link):
        with pytest.raises(OutputError):
            _written(target)
    assert plain.read_text() == "keep" and link.is_symlink()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["link", "notes.txt"]


def test_a_sibling_named_like_old_scratch_is_not_biogaits_to_delete(tmp_path):
    sibling = tmp_path / ".out.old"
    sibling.write_text("someone's")
    _written(tmp_path / "out")
    assert sibling.read_text() == "someone's"


def test_an_input_inside_the_output_is_refused(tmp_path):
    target = tmp_path / "out"
    _written(target)
    (target / "controller.toml").write_text("x")
    with pytest.raises(OutputError, match="holds the input"):
        with ResultFolder(target, inputs=[target / "controller.toml"]):
            pass
    assert (target / "controller.toml").read_text() == "x"


def test_an_unwritable_parent_is_found_before_the_work(tmp_path):
    (tmp_path / "file").write_text("x")
    started = []
    with pytest.raises(OutputError, match="cannot write"):
        with ResultFolder(tmp_path / "file" / "out"):
            started.append(True)
    assert not started


def test_permissions_follow_the_umask(tmp_path):
    old = os.umask(0o027)
    try:
        _written(tmp_path / "out")
    finally:
        os.umask(old)
    assert (tmp_path / "out").stat().st_mode & 0o777 == 0o750
    assert (tmp_path / "out" / "result.txt").stat().st_mode & 0o777 == 0o640


def test_an_error_in_the_block_keeps_the_old_output(tmp_path):
    target = tmp_path / "out"
    _written(target, "old")
    with pytest.raises(RuntimeError):
        with ResultFolder(target) as output:
            (output.path / "result.txt").write_text("half")
            raise RuntimeError("the computation failed")
    assert (target / "result.txt").read_text() == "old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]


def test_a_result_file_replaces_only_its_own_kind(tmp_path):
    target = tmp_path / "reference.csv"
    target.write_text("a user's table\n")
    with pytest.raises(OutputError, match="did not write"):
        with ResultFile(target):
            pass
    assert target.read_text() == "a user's table\n"
    target.unlink()
    for text in ("one", "two"):
        with ResultFile(target) as output:
            output.path.write_text(f"{signature_line()}\n{text}\n")
    assert target.read_text().endswith("two\n")
    with pytest.raises(OutputError, match="is a folder"):
        with ResultFile(tmp_path):
            pass


CHILD = textwrap.dedent("""
    import sys, time
    from pathlib import Path
    from biogait.atomic import OutputError, ResultFolder
    target, count, pause = Path(sys.argv[1]), int(sys.argv[2]), float(sys.argv[3])
    refused = written = 0
    for k in range(count):
        try:
            with ResultFolder(target) as output:
                print("ready", flush=True)
                for name in ("a", "b", "c"):
                    (output.path / name).write_text(f"{sys.argv[4]}-{k}")
                    time.sleep(pause)
            written += 1
        except OutputError:
            refused += 1
    print(f"written {written} refused {refused}", flush=True)
""")


def _default_signals():
    """In the child: SIGTERM and SIGINT as a shell would leave them (the test process may
    have inherited them ignored, which a child would inherit in turn)."""
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _child(*args) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-c", CHILD, *map(str, args)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        preexec_fn=_default_signals,
    )


HOLDER = textwrap.dedent("""
    import sys
    from biogait.atomic import ResultFolder
    with ResultFolder(sys.argv[1]) as output:
        (output.path / "result.txt").write_text("holder")
        print("holding", flush=True)
        sys.stdin.readline()
""")


def test_a_run_that_loses_the_race_to_its_lock_leaves_no_lock_file(tmp_path, monkeypatch):
    """Another run arrives between this run's creating its lock file and locking it (the
    window is forced): this run is refused, and when the other ends no lock file is left
    (a lock file created unlocked in place was taken by the other, which left it as found)."""
    import fcntl

    import biogait.atomic as atomic

    target, holder, flock = tmp_path / "out", [], fcntl.flock

    def late_flock(fd, operation):
        if not holder:  # the first lock this run takes: let the other run in first
            holder.append(
                subprocess.Popen(
                    [sys.executable, "-c", HOLDER, str(target)],
                    text=True,
                    stdin=subprocess.PIPE,
                    stdout=subprocess.PIPE,
                )
            )
            assert holder[0].stdout.readline().strip() == "holding"
        return flock(fd, operation)

    monkeypatch.setattr(atomic.fcntl, "flock", late_flock)
    with pytest.raises(OutputError, match="another biogait run"):
        _written(target, "mine")
    holder[0].communicate("done\n", timeout=60)
    assert holder[0].returncode == 0
    assert (target / "result.txt").read_text() == "holder"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]


def test_a_lock_file_a_killed_run_was_making_is_debris(tmp_path):
    from biogait.atomic import is_debris

    dead = subprocess.run(
        [sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True
    ).stdout.strip()
    stray = tmp_path / f".out.biogait-tmp-{dead}-0123abcd"
    stray.write_bytes(b"")
    assert is_debris(stray, "out")
    stray.write_text("a user's words")  # not empty: not biogait's
    assert not is_debris(stray, "out")
    _written(tmp_path / "out")
    assert stray.read_text() == "a user's words"


def test_two_writers_of_one_output_never_leave_it_missing_or_mixed(tmp_path):
    target = tmp_path / "out"
    _written(target, "seed")
    seen, stop = [], threading.Event()

    def read():
        """Snapshots of the folder, each read through one directory handle (a reader that
        reopened the path per file would mix two folders itself)."""
        while not stop.is_set():
            try:
                handle = os.open(target, os.O_RDONLY | os.O_DIRECTORY)
            except FileNotFoundError:
                seen.append(None)  # the folder was missing: must never happen
                continue
            try:
                files = {}
                for name in os.listdir(handle):
                    fd = os.open(name, os.O_RDONLY, dir_fd=handle)
                    with os.fdopen(fd) as file:
                        files[name] = file.read()
                # still the output after the read: it was not retired (and deleted, file
                # by file) while being read, so this is what a reader of the output saw
                if os.stat(target).st_ino == os.fstat(handle).st_ino:
                    seen.append(files)
            except FileNotFoundError:
                pass  # this folder was retired and deleted while being read
            finally:
                os.close(handle)

    reader = threading.Thread(target=read)
    reader.start()
    children = [_child(target, 150, 0, tag) for tag in ("x", "y")]
    outputs = [child.communicate(timeout=300) for child in children]
    stop.set()
    reader.join()
    assert all(child.returncode == 0 for child in children), outputs
    counts = [out.strip().splitlines()[-1].split() for out, _ in outputs]
    assert sum(int(c[1]) + int(c[3]) for c in counts) == 300  # each wrote or was refused
    assert sum(int(c[1]) for c in counts) >= 2 and sum(int(c[3]) for c in counts) >= 1
    survivor = {name: (target / name).read_text() for name in ("a", "b", "c")}
    assert len(set(survivor.values())) == 1 and (target / MARKER).is_file()  # complete
    assert None not in seen and len(seen) > 10
    for files in seen:
        payload = {files.get(name) for name in ("a", "b", "c")}
        assert files.get("result.txt") == "seed" or len(payload) == 1, files  # never mixed
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]


@pytest.mark.parametrize("signum", [signal.SIGTERM, signal.SIGKILL])
@pytest.mark.parametrize("delay", [0.0, 0.05, 0.3])
def test_a_killed_writer_leaves_the_old_output_and_its_debris_goes_next_run(
    tmp_path, signum, delay
):
    target = tmp_path / "out"
    _written(target, "previous")
    child = _child(target, 1, 0.2, "killed")
    assert child.stdout.readline().strip() == "ready"
    time.sleep(delay)
    child.send_signal(signum)
    child.wait(timeout=30)
    assert child.returncode != 0
    assert (target / "result.txt").read_text() == "previous"
    debris = [p.name for p in tmp_path.iterdir() if p.name != "out"]
    if signum == signal.SIGTERM:
        assert debris == []  # the scratch was cleaned on the way out
    _written(target, "next")
    # the scratch is gone; a killed run's lock file (empty) stays, as anyone's would
    left = ["out"] if signum == signal.SIGTERM else [".out.biogait-lock", "out"]
    assert sorted(p.name for p in tmp_path.iterdir()) == left
    assert (target / "result.txt").read_text() == "next"


def test_simulate_into_a_folder_holding_a_users_file_exits_2_before_computing(
    tmp_path, capsys, monkeypatch
):
    from biogait.controller.simulation import ClosedLoop

    def never(*args, **kwargs):
        raise AssertionError("the simulation ran")

    monkeypatch.setattr(ClosedLoop, "__init__", never)
    folder = tmp_path / "thesis"
    folder.mkdir()
    (folder / "thesis.tex").write_text("chapter 1")
    assert main(["simulate", "--out", str(folder)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "thesis.tex" in err
    assert _tree(folder) == {"thesis.tex": b"chapter 1"}


def test_simulate_refuses_an_out_that_holds_its_params(tmp_path, capsys):
    from biogait.controller.parameters import BASELINE

    results = tmp_path / "results"
    assert main(["simulate", "--cycles", "0.2", "--out", str(results)]) == 0
    params = results / "mine.toml"
    params.write_bytes(BASELINE.read_bytes())
    capsys.readouterr()
    assert main(["simulate", "--params", str(params), "--out", str(results)]) == 2
    assert "holds the input" in capsys.readouterr().err
    assert params.read_bytes() == BASELINE.read_bytes()


def test_simulate_twice_to_one_out_replaces_its_own_result(tmp_path):
    out = tmp_path / "run"
    for cycles in ("0.2", "0.3"):
        assert main(["simulate", "--cycles", cycles, "--out", str(out)]) == 0
    assert json.loads((out / "metrics.json").read_text())["cycles"] == 0.3
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run"]


def test_regenerate_refuses_a_root_it_did_not_write(tmp_path, capsys):
    (tmp_path / "__init__.py").write_text("import my_package\n")
    assert main(["regenerate", "--out", str(tmp_path)]) == 2
    assert "__init__.py" in capsys.readouterr().err
    assert _tree(tmp_path) == {"__init__.py": b"import my_package\n"}
    (tmp_path / "__init__.py").unlink()
    (tmp_path / "amini2025").mkdir()
    (tmp_path / "amini2025" / "data.csv").write_text("mine")
    assert main(["regenerate", "--out", str(tmp_path)]) == 2
    assert _tree(tmp_path) == {"amini2025/data.csv": b"mine"}


def test_export_osim_and_animate_refuse_an_existing_folder_in_one_line(tmp_path, capsys):
    folder = tmp_path / "folder"
    folder.mkdir()
    assert main(["export-osim", "--out", str(folder)]) == 2
    assert capsys.readouterr().err.count("\n") == 1
    run = tmp_path / "run"
    assert main(["simulate", "--cycles", "0.2", "--out", str(run)]) == 0
    capsys.readouterr()
    assert main(["animate", str(run), "--out", str(folder)]) == 2
    assert capsys.readouterr().err.count("\n") == 1
    assert list(folder.iterdir()) == [] and not list(tmp_path.glob(".*"))


def test_fit_reference_refuses_to_overwrite_a_users_file(tmp_path, capsys):
    table = tmp_path / "mine.csv"
    table.write_text("my data\n")
    assert main(["fit-reference", "--out", str(table)]) == 2
    assert "did not write" in capsys.readouterr().err
    assert table.read_text() == "my data\n"


def test_a_sigterm_during_simulate_keeps_the_old_result_and_no_scratch(tmp_path):
    out = tmp_path / "run"
    assert main(["simulate", "--cycles", "0.2", "--out", str(out)]) == 0
    before = _tree(out)
    child = subprocess.Popen(
        [sys.executable, "-m", "biogait.cli", "simulate", "--cycles", "200", "--out", str(out)],
        cwd=tmp_path,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        preexec_fn=_default_signals,
    )
    deadline = time.time() + 120
    while not list(tmp_path.glob(".run.biogait-tmp-*")) and time.time() < deadline:
        time.sleep(0.05)  # the scratch exists: the command is past its checks
    assert list(tmp_path.glob(".run.biogait-tmp-*"))
    child.send_signal(signal.SIGTERM)
    try:
        child.communicate(timeout=60)
    except subprocess.TimeoutExpired:
        child.kill()
        pytest.fail("SIGTERM did not end simulate: " + child.communicate()[1].decode()[-2000:])
    assert child.returncode != 0
    assert _tree(out) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run"]


def test_a_parent_that_cannot_hold_the_output_is_refused_by_the_command(tmp_path, capsys):
    (tmp_path / "file").write_text("x")
    for extra in ([], ["--dry-run"]):
        assert main(["simulate", "--out", str(tmp_path / "file" / "run"), *extra]) == 2
        assert "cannot write" in capsys.readouterr().err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["file"]
