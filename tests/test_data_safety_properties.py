"""A property test over random folder trees (hypothesis): user files and folders, biogait
results, results nested in user folders, user files inside results, symbolic links (to
files, folders and nothing) and names like biogait's scratch, retired copies and locks.
Running a command with --out at any node, or at a new name under one, never removes or
changes a byte of a file biogait did not write, whatever it answers."""

from __future__ import annotations

import contextlib
import io
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from biogait.atomic import MARKER, SCRATCH_MARKER, SIGNATURE, read_manifest, written_by_biogait
from biogait.cli import main

NAMES = [
    "a",
    "b",
    "out",
    "rr",
    "x.gif",
    ".out.biogait-lock",
    ".rr.biogait-tmp-mine",
    ".a.biogait-tmp-{dead}-0123abcd",
    ".out.biogait-old-{dead}-89abcdef",
    MARKER,
    "metrics.json",
    "animation.gif",
]
KINDS = [
    "file",
    "empty file",
    "folder",
    "folder",
    "result",
    "result",
    "user file in result",
    "user file in result",
    "link to file",
    "link to folder",
    "dangling link",
    "marked scratch",
]  # (folders and results twice: more trees with depth)
NODES = st.lists(
    st.tuples(st.integers(0, 40), st.sampled_from(KINDS), st.sampled_from(NAMES)),
    min_size=1,
    max_size=14,
)
COMMANDS = ["simulate", "animate", "animate into"]


def _dead_pid() -> int:
    return int(
        subprocess.run(
            [sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True
        ).stdout
    )


DEAD = _dead_pid()


def _quiet(argv) -> int:
    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
        return main(argv)


def _build(root: Path, nodes, source: Path) -> list[Path]:
    """The tree: each node goes under an earlier folder-like node (index modulo their
    count); returns every node's path, the root first."""
    paths, folders = [root], [root]
    for parent_index, kind, name in nodes:
        parent = folders[parent_index % len(folders)]
        path = parent / name.format(dead=DEAD)
        if os.path.lexists(path):
            continue
        try:
            if kind == "file":
                path.write_text(f"user data in {name}\n")
            elif kind == "empty file":
                path.write_bytes(b"")
            elif kind == "folder":
                path.mkdir()
                folders.append(path)
            elif kind == "result":
                _quiet(["simulate", "--cycles", "0.1", "--out", str(path)])
                if path.is_dir():
                    folders.append(path)
            elif kind == "user file in result":
                _quiet(["simulate", "--cycles", "0.1", "--out", str(path)])
                if path.is_dir():
                    (path / "notes.txt").write_text("mine\n")
            elif kind == "link to file":
                path.symlink_to(source / "trajectory.npz")
            elif kind == "link to folder":
                path.symlink_to(source)
            elif kind == "dangling link":
                path.symlink_to(root / "nowhere")
            elif kind == "marked scratch":
                path.mkdir()
                (path / SCRATCH_MARKER).write_text(f"{SIGNATURE}: pid {DEAD}\n")
                (path / "half.txt").write_text("a killed run's\n")
        except OSError:
            continue
        paths.append(path)
    return paths


def _users_bytes(root: Path) -> dict[str, bytes]:
    """Every regular file under ``root`` (links not followed) that biogait did not write."""
    own = set()
    for folder, _dirs, files in os.walk(root):
        if MARKER in files:
            listed = read_manifest(Path(folder)) or []
            own |= {os.path.join(folder, f) for f in listed + [MARKER]}
    found = {}
    for folder, _dirs, files in os.walk(root):
        for name in files:
            path = os.path.join(folder, name)
            if os.path.islink(path) or path in own or written_by_biogait(Path(path)):
                continue
            if SCRATCH_MARKER in os.listdir(folder) and name != SCRATCH_MARKER:
                continue  # a killed run's half-written scratch: biogait's to clean
            found[path] = Path(path).read_bytes()
    return found


RUNS = st.lists(
    st.tuples(st.integers(0, 60), st.booleans(), st.sampled_from(COMMANDS)), min_size=1, max_size=5
)


@pytest.mark.slow  # every command, many times
@settings(
    max_examples=80,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)
@given(nodes=NODES, runs=RUNS)
# the audit's four cases of data loss, always tried: a user's file in a result; a result
# nested in a result; writes into a folder another run writes are the next test's; a user's
# folder named like scratch
@example(nodes=[(0, "user file in result", "rr")], runs=[(1, False, "simulate")])
@example(nodes=[(0, "result", "rr")], runs=[(1, True, "simulate"), (1, False, "simulate")])
@example(nodes=[(0, "result", "rr"), (1, "file", "a")], runs=[(1, False, "animate into")])
@example(
    nodes=[(0, "folder", ".rr.biogait-tmp-mine"), (1, "file", "a"), (0, "result", "rr")],
    runs=[(3, False, "simulate")],
)
def test_no_command_removes_a_byte_biogait_did_not_write(nodes, runs):
    with tempfile.TemporaryDirectory() as scratch:
        base = Path(scratch)
        source = base / "source"  # a run outside the tree, for animate and the links
        assert _quiet(["simulate", "--cycles", "0.1", "--out", str(source)]) == 0
        root = base / "tree"
        root.mkdir()
        paths = _build(root, nodes, source)
        before = _users_bytes(root)
        source_before = _users_bytes(source)
        here = os.getcwd()
        os.chdir(root)
        try:
            for target, child, command in runs:
                out = paths[target % len(paths)] / ("new" if child else "")
                if command == "simulate":
                    code = _quiet(["simulate", "--cycles", "0.1", "--out", str(out)])
                elif command == "animate":
                    code = _quiet(
                        [
                            "animate",
                            str(source),
                            "--fps",
                            "1",
                            "--out",
                            str(out.with_suffix(".gif")),
                        ]
                    )
                else:
                    code = _quiet(["animate", str(out), "--fps", "1"])
                assert code in (0, 1, 2)
        finally:
            os.chdir(here)
        after = _users_bytes(root)
        assert {p: after.get(p) for p in before} == before
        assert _users_bytes(source) == source_before
