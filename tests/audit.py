"""The data-safety audit: commands run as a careless or hostile user would, each in a folder
prepared for it, with what must happen and what did.

Every case runs the real command in this process (:func:`biogait.cli.main`) from a fresh
folder D, the working folder D/work. It passes if the exit code is the expected one, a
refusal or failure is one line on stderr without a traceback, the case's own check holds,
and no file biogait did not write (every file under D that is neither listed in a result
folder's manifest nor signed by biogait) lost a byte.

``python tests/audit.py`` runs them all and writes the table into docs/testing.md
(between its audit markers); tests/test_audit.py checks that every case passes and that
the table is what the cases give.
"""

from __future__ import annotations

import contextlib
import io
import os
import re
import subprocess
import sys
import tempfile
import textwrap
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from biogait.atomic import MARKER, SCRATCH_MARKER, SIGNATURE, read_manifest, written_by_biogait
from biogait.cli import main
from biogait.controller.parameters import BASELINE, SHIPPED
from biogait.controller.reference import RAW_REFERENCE

DOCS = Path(__file__).resolve().parents[1] / "docs" / "testing.md"
BEGIN, END = "<!-- audit:begin -->", "<!-- audit:end -->"
RUN = ["simulate", "--cycles", "0.1"]  # the shortest run; writes every file of a result
JOINTS = (
    "ankle_angle_r",
    "knee_angle_r",
    "hip_flexion_r",
    "ankle_angle_l",
    "knee_angle_l",
    "hip_flexion_l",
)


@dataclass
class Case:
    """One command in a prepared folder D: ``argv`` with ``{d}`` for D; ``expect`` the exit
    code; ``says`` a text its stderr (refusals) or stdout (successes) must hold; ``check``
    a condition on D afterwards; ``missing`` optional packages hidden for the run."""

    what: str  # the setup, in words
    argv: list[str]
    expect: int
    says: str = ""
    setup: Callable[[Path], None] = lambda d: None
    check: Callable[[Path], bool] | None = None
    missing: tuple[str, ...] = ()
    held: str | None = None  # a path (with {d}) another process writes while the case runs
    expectation: str = field(default="")

    def __post_init__(self):
        if not self.expectation:
            self.expectation = {
                0: "runs",
                1: "fails: one line, exit 1",
                2: "refused: one line, exit 2",
            }[self.expect] + (f" ({self.says})" if self.says else "")


# setups -------------------------------------------------------------------------------------
def _quiet(argv: list[str]) -> None:
    with contextlib.redirect_stdout(io.StringIO()):
        assert main(argv) == 0


def _run(path: Path) -> None:
    """A real result folder of `biogait simulate` at ``path``."""
    _quiet([*RUN, "--out", str(path)])


def _write(path: Path, text: str | bytes = "a user's data\n") -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(text if isinstance(text, bytes) else text.encode())


def _dead_pid() -> int:
    return int(
        subprocess.run(
            [sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True
        ).stdout
    )


def _scratch(
    d: Path,
    name: str,
    pid: int | None,
    marked: bool,
    user_file: bool = False,
    tag: str = "biogait-tmp",
) -> Path:
    folder = d / "work" / f".{name}.{tag}-{pid if pid is not None else 'mine'}-0123abcd"
    folder.mkdir(parents=True)
    if marked:
        (folder / SCRATCH_MARKER).write_text(f"{SIGNATURE}: pid {pid}\n")
    if user_file:
        _write(folder / "notes.txt")
    return folder


def _controller(d: Path, old: str, new: str, base: Path = BASELINE) -> None:
    text = base.read_text()
    assert old in text, old
    _write(d / "c.toml", text.replace(old, new))


def _controller_plus(d: Path, section: str) -> None:
    _write(d / "c.toml", BASELINE.read_text() + "\n" + section + "\n")


def _reference(d: Path, value: str, row: str = "knee_angle_r", column: int = 3) -> None:
    lines = RAW_REFERENCE.read_text().splitlines()
    index = next(i for i, line in enumerate(lines) if line.startswith(row + ","))
    cells = lines[index].split(",")
    cells[column] = value
    lines[index] = ",".join(cells)
    _write(d / "ref.csv", "\n".join(lines) + "\n")


def _damaged_run(d: Path, damage: str) -> None:
    _run(d / "run")
    trajectory = d / "run" / "trajectory.npz"
    if damage == "bytes":
        trajectory.write_bytes(b"not a zip file")
        return
    with np.load(trajectory) as stored:
        data, columns = stored["data"].copy(), stored["columns"].copy()
    if damage == "nan":
        data[:] = np.nan
    elif damage == "no time":
        data, columns = data[:, 1:], columns[1:]
    np.savez(trajectory, data=data, columns=columns)


def _bad_subject_run(d: Path) -> None:
    _run(d / "run")
    metrics = d / "run" / "metrics.json"
    metrics.write_text(metrics.read_text().replace('"subject": null', '"subject": {"height": -3}'))


def _all(*steps):
    def setup(d: Path):
        for step in steps:
            step(d)

    return setup


def _mkdir(*parts):
    return lambda d: (d / Path(*parts)).mkdir(parents=True, exist_ok=True)


def _link(link: str, to: str):
    return lambda d: (d / link).symlink_to(d / to)


def _exists(*parts):
    return lambda d: (d / Path(*parts)).exists()


def _gone(*parts):
    return lambda d: not os.path.lexists(d / Path(*parts))


def _manifest_has(folder: str, name: str):
    return lambda d: name in (read_manifest(d / folder) or [])


# the cases ----------------------------------------------------------------------------------
def _cases() -> list[Case]:
    dead = _dead_pid()
    out = "{d}/out"
    cases = [
        # the shape of the output folder
        Case("a new folder", [*RUN, "--out", out], 0, check=_manifest_has("out", "metrics.json")),
        Case("an empty folder", [*RUN, "--out", out], 0, setup=_mkdir("out")),
        Case("biogait's own result", [*RUN, "--out", out], 0, setup=lambda d: _run(d / "out")),
        Case(
            "its own result with a user's file in it",
            [*RUN, "--out", out],
            2,
            "'analysis.txt'",
            _all(lambda d: _run(d / "out"), lambda d: _write(d / "out" / "analysis.txt")),
        ),
        Case(
            "the same, at the dry run",
            [*RUN, "--out", out, "--dry-run"],
            2,
            "'analysis.txt'",
            _all(lambda d: _run(d / "out"), lambda d: _write(d / "out" / "analysis.txt")),
        ),
        Case(
            "its own result with a user's empty folder in it",
            [*RUN, "--out", out],
            2,
            "'sub'",
            _all(lambda d: _run(d / "out"), _mkdir("out", "sub")),
        ),
        Case(
            "its own result with a user's file two folders down",
            [*RUN, "--out", out],
            2,
            "'sub'",
            _all(lambda d: _run(d / "out"), lambda d: _write(d / "out" / "sub" / "deep" / "y.txt")),
        ),
        Case(
            "its own result with a user's symbolic link in it",
            [*RUN, "--out", out],
            2,
            "'link'",
            _all(lambda d: _run(d / "out"), _link("out/link", "out/metrics.json")),
        ),
        Case(
            "its own result, metrics.json replaced by a user's folder",
            [*RUN, "--out", out],
            2,
            "'metrics.json'",
            _all(
                lambda d: _run(d / "out"),
                lambda d: (d / "out" / "metrics.json").unlink(),
                lambda d: _write(d / "out" / "metrics.json" / "x"),
            ),
        ),
        Case(
            "its own result, metrics.json replaced by a link",
            [*RUN, "--out", out],
            2,
            "'metrics.json'",
            _all(
                lambda d: _run(d / "out"),
                lambda d: (d / "out" / "metrics.json").unlink(),
                _link("out/metrics.json", "out/motion.mot"),
            ),
        ),
        Case(
            "a marker without a file list (an earlier biogait) and a file",
            [*RUN, "--out", out],
            2,
            "biogait did not write",
            _all(
                lambda d: _write(d / "out" / MARKER, f"{SIGNATURE} 0.0.9: biogait\n"),
                lambda d: _write(d / "out" / "result.txt"),
            ),
        ),
        Case(
            "a marker that is a folder",
            [*RUN, "--out", out],
            2,
            "biogait did not write",
            _mkdir("out", MARKER),
        ),
        Case(
            "a marker that is a symbolic link to a manifest",
            [*RUN, "--out", out],
            2,
            "biogait did not write",
            _all(
                lambda d: _run(d / "real"), _mkdir("out"), _link(f"out/{MARKER}", f"real/{MARKER}")
            ),
        ),
        Case(
            "a marker that is not JSON, and a file",
            [*RUN, "--out", out],
            2,
            "biogait did not write",
            _all(
                lambda d: _write(d / "out" / MARKER, "{{{"),
                lambda d: _write(d / "out" / "data.csv"),
            ),
        ),
        Case(
            "its own result with a user's hidden file in it",
            [*RUN, "--out", out],
            2,
            "'.notes'",
            _all(lambda d: _run(d / "out"), lambda d: _write(d / "out" / ".notes")),
        ),
        Case(
            "a user's folder",
            [*RUN, "--out", out],
            2,
            "biogait did not write",
            lambda d: _write(d / "out" / "thesis.tex"),
        ),
        Case("a user's file", [*RUN, "--out", out], 2, "is a file", lambda d: _write(d / "out")),
        Case(
            "a link to a user's folder",
            [*RUN, "--out", out],
            2,
            "symbolic link",
            _all(lambda d: _write(d / "mine" / "a.txt"), _link("out", "mine")),
        ),
        Case(
            "a link to a result",
            [*RUN, "--out", out],
            2,
            "symbolic link",
            _all(lambda d: _run(d / "real"), _link("out", "real")),
        ),
        Case("a dangling link", [*RUN, "--out", out], 2, "symbolic link", _link("out", "nowhere")),
        Case(
            "inside a dangling link",
            [*RUN, "--out", "{d}/gone/out"],
            2,
            "to nothing",
            _link("gone", "nowhere"),
        ),
        Case(
            "inside a dangling link, at the dry run",
            [*RUN, "--out", "{d}/gone/out", "--dry-run"],
            2,
            "to nothing",
            _link("gone", "nowhere"),
        ),
        Case(
            "inside a user's file",
            [*RUN, "--out", "{d}/file/out"],
            2,
            "not a folder",
            lambda d: _write(d / "file"),
        ),
        Case(
            "inside a result",
            [*RUN, "--out", "{d}/rr/inner"],
            2,
            "inside the biogait result",
            lambda d: _run(d / "rr"),
        ),
        Case(
            "two folders down inside a result",
            [*RUN, "--out", "{d}/rr/a/b"],
            2,
            "inside the biogait result",
            lambda d: _run(d / "rr"),
        ),
        Case(
            "a result's file as the folder",
            [*RUN, "--out", "{d}/rr/metrics.json"],
            2,
            "inside the biogait result",
            lambda d: _run(d / "rr"),
        ),
        Case(
            "a result that holds a nested result",
            [*RUN, "--out", "{d}/rr"],
            2,
            "'inner'",
            _all(
                lambda d: _run(d / "rr"),
                lambda d: _run(d / "elsewhere"),
                lambda d: os.rename(d / "elsewhere", d / "rr" / "inner"),
            ),
        ),
        Case("the working folder, '.'", [*RUN, "--out", "."], 2, "working folder"),
        Case("its parent, '..'", [*RUN, "--out", ".."], 2, "working folder"),
        Case("the root, '/'", [*RUN, "--out", "/"], 2, "working folder"),
        Case(
            "the working folder by its absolute path",
            [*RUN, "--out", "{d}/work"],
            2,
            "working folder",
        ),
        Case("an empty name", [*RUN, "--out", ""], 2, "names no folder"),
        Case("a name of blanks", [*RUN, "--out", "   "], 2, "names no folder"),
        Case("a name of 225 bytes", [*RUN, "--out", "{d}/" + "n" * 225], 0),
        Case("a name of 226 bytes", [*RUN, "--out", "{d}/" + "n" * 226], 2, "at most 225"),
        Case("a name of 255 bytes", [*RUN, "--out", "{d}/" + "n" * 255], 2, "at most 225"),
        Case("a name of 256 bytes", [*RUN, "--out", "{d}/" + "n" * 256], 2, "at most 225"),
        Case(
            "a name of 113 two-byte letters (226 bytes)",
            [*RUN, "--out", "{d}/" + "é" * 113],
            2,
            "at most 225",
        ),
        Case(
            "a path of 5,000 bytes",
            [*RUN, "--out", "{d}/" + "/".join(["deep"] * 1000)],
            2,
            "a path of",
        ),
        Case(
            "a folder name of 300 bytes on the way",
            [*RUN, "--out", "{d}/" + "f" * 300 + "/out"],
            2,
            "a folder name of 300 bytes",
        ),
        Case("a name with spaces", [*RUN, "--out", "{d}/my results"], 0),
        Case(
            "a name with a newline",
            [*RUN, "--out", "{d}/two\nlines"],
            0,
            check=_manifest_has("two\nlines", "metrics.json"),
        ),
        Case("a name in Greek", [*RUN, "--out", "{d}/αποτελέσματα"], 0),
        Case("a name that starts with a dash", [*RUN, "--out={d}/-x"], 0),
        Case(
            "a name with glob characters, beside a scratch-like user folder",
            [*RUN, "--out", "{d}/work/a[1]"],
            0,
            check=_exists("work", ".a1.biogait-tmp-1-0123abcd"),
            setup=lambda d: _scratch(d, "a1", 1, True),
        ),
        Case(
            "a name with '*' beside another output's stale scratch",
            [*RUN, "--out", "{d}/work/a*"],
            0,
            check=_exists("work", f".ab.biogait-tmp-{dead}-0123abcd"),
            setup=lambda d: _scratch(d, "ab", dead, True),
        ),
        # what lies beside the output: scratch, retired copies, locks
        Case(
            "a user's folder named .zz.biogait-tmp-mine beside it",
            [*RUN, "--out", "{d}/work/zz"],
            0,
            check=_exists("work", ".zz.biogait-tmp-mine-0123abcd"),
            setup=lambda d: _scratch(d, "zz", None, False, True),
        ),
        Case(
            "scratch-like, a dead PID, no marker, a user's file",
            [*RUN, "--out", "{d}/work/zz"],
            0,
            check=_exists("work", f".zz.biogait-tmp-{dead}-0123abcd", "notes.txt"),
            setup=lambda d: _scratch(d, "zz", dead, False, True),
        ),
        Case(
            "a killed run's scratch (marker, dead PID)",
            [*RUN, "--out", "{d}/work/zz"],
            0,
            check=_gone("work", f".zz.biogait-tmp-{dead}-0123abcd"),
            setup=lambda d: _scratch(d, "zz", dead, True),
        ),
        Case(
            "an empty scratch of a dead PID",
            [*RUN, "--out", "{d}/work/zz"],
            0,
            check=_gone("work", f".zz.biogait-tmp-{dead}-0123abcd"),
            setup=lambda d: _scratch(d, "zz", dead, False),
        ),
        Case(
            "a live run's scratch (this PID)",
            [*RUN, "--out", "{d}/work/zz"],
            0,
            check=_exists("work", f".zz.biogait-tmp-{os.getpid()}-0123abcd"),
            setup=lambda d: _scratch(d, "zz", os.getpid(), True),
        ),
        Case(
            "scratch-like link to a user's folder",
            [*RUN, "--out", "{d}/work/zz"],
            0,
            check=_exists("mine", "a.txt"),
            setup=_all(
                lambda d: _write(d / "mine" / "a.txt"),
                _mkdir("work"),
                _link(f"work/.zz.biogait-tmp-{dead}-0123abcd", "mine"),
            ),
        ),
        Case(
            "a retired copy of a dead PID holding a whole result",
            [*RUN, "--out", "{d}/work/zz"],
            0,
            check=_gone("work", f".zz.biogait-old-{dead}-0123abcd"),
            setup=lambda d: _run(d / "work" / f".zz.biogait-old-{dead}-0123abcd"),
        ),
        Case(
            "retired-like, a dead PID, a user's file",
            [*RUN, "--out", "{d}/work/zz"],
            0,
            check=_exists("work", f".zz.biogait-old-{dead}-0123abcd", "notes.txt"),
            setup=lambda d: _scratch(d, "zz", dead, False, True, "biogait-old"),
        ),
        Case(
            "a user's file named as its lock",
            [*RUN, "--out", "{d}/work/zz"],
            2,
            "not biogait's (empty) lock",
            lambda d: _write(d / "work" / ".zz.biogait-lock"),
        ),
        Case(
            "an empty file named as its lock",
            [*RUN, "--out", "{d}/work/zz"],
            0,
            setup=lambda d: _write(d / "work" / ".zz.biogait-lock", b""),
        ),
        Case(
            "its lock is a link",
            [*RUN, "--out", "{d}/work/zz"],
            2,
            "symbolic link",
            _all(lambda d: _write(d / "target.txt"), _link("work/.zz.biogait-lock", "target.txt")),
        ),
        Case(
            "its lock is a folder",
            [*RUN, "--out", "{d}/work/zz"],
            2,
            "cannot write",
            _mkdir("work", ".zz.biogait-lock"),
        ),
        Case(
            "another run writes it", [*RUN, "--out", out], 2, "another biogait run", held="{d}/out"
        ),
        Case(
            "another run writes it, at the dry run",
            [*RUN, "--out", out, "--dry-run"],
            2,
            "another biogait run",
            held="{d}/out",
        ),
        Case(
            "another run writes the folder it lies in",
            [*RUN, "--out", "{d}/lx/inner"],
            2,
            "another biogait run",
            held="{d}/lx",
        ),
        Case(
            "another run writes the folder two levels up",
            [*RUN, "--out", "{d}/lx/a/inner"],
            2,
            "another biogait run",
            held="{d}/lx",
        ),
        # one-file outputs
        Case(
            "animate a run",
            ["animate", "{d}/run", "--fps", "2"],
            0,
            setup=lambda d: _run(d / "run"),
            check=_manifest_has("run", "animation.gif"),
        ),
        Case(
            "animate a run twice",
            ["animate", "{d}/run", "--fps", "2"],
            0,
            setup=_all(
                lambda d: _run(d / "run"),
                lambda d: _quiet(["animate", str(d / "run"), "--fps", "2"]),
            ),
        ),
        Case(
            "animate over a user's GIF",
            ["animate", "{d}/run", "--fps", "2"],
            2,
            "biogait did not write",
            _all(lambda d: _run(d / "run"), lambda d: _write(d / "run" / "animation.gif")),
        ),
        Case(
            "animate into another run",
            ["animate", "{d}/run", "--out", "{d}/other/a.gif"],
            2,
            "inside the biogait result",
            _all(lambda d: _run(d / "run"), lambda d: _run(d / "other")),
        ),
        Case(
            "animate into a subfolder of its run",
            ["animate", "{d}/run", "--out", "{d}/run/sub/a.gif"],
            2,
            "inside the biogait result",
            lambda d: _run(d / "run"),
        ),
        Case(
            "animate to a .png",
            ["animate", "{d}/run", "--out", "{d}/a.png"],
            2,
            ".gif",
            lambda d: _run(d / "run"),
        ),
        Case(
            "animate to a folder",
            ["animate", "{d}/run", "--out", "{d}/dir.gif"],
            2,
            "is a folder",
            _all(lambda d: _run(d / "run"), _mkdir("dir.gif")),
        ),
        Case(
            "animate to a link",
            ["animate", "{d}/run", "--out", "{d}/l.gif"],
            2,
            "symbolic link",
            _all(
                lambda d: _run(d / "run"),
                lambda d: _write(d / "mine.gif"),
                _link("l.gif", "mine.gif"),
            ),
        ),
        Case("animate a missing run", ["animate", "{d}/nothing"], 2, "no trajectory.npz"),
        Case(
            "animate a user's folder",
            ["animate", "{d}/mine"],
            2,
            "no trajectory.npz",
            lambda d: _write(d / "mine" / "x.txt"),
        ),
        Case(
            "animate a trajectory of NaN",
            ["animate", "{d}/run"],
            2,
            "finite",
            lambda d: _damaged_run(d, "nan"),
        ),
        Case(
            "animate a trajectory without its time column",
            ["animate", "{d}/run"],
            2,
            "'time'",
            lambda d: _damaged_run(d, "no time"),
        ),
        Case(
            "animate a trajectory that is not a zip file",
            ["animate", "{d}/run"],
            2,
            "no trajectory.npz",
            lambda d: _damaged_run(d, "bytes"),
        ),
        Case(
            "animate a run whose metrics.json names a bad subject",
            ["animate", "{d}/run"],
            2,
            "subject",
            _bad_subject_run,
        ),
        Case(
            "animate a run another process writes",
            ["animate", "{d}/run"],
            2,
            "another biogait run",
            lambda d: _run(d / "run"),
            held="{d}/run",
        ),
        Case(
            "fit-reference over a user's CSV, at the dry run",
            ["fit-reference", "--out", "{d}/mine.csv", "--dry-run"],
            2,
            "did not write",
            lambda d: _write(d / "mine.csv"),
        ),
        Case(
            "fit-reference to a folder",
            ["fit-reference", "--out", "{d}/dir", "--dry-run"],
            2,
            "is a folder",
            _mkdir("dir"),
        ),
        Case(
            "fit-reference into a result",
            ["fit-reference", "--out", "{d}/rr/ref.csv", "--dry-run"],
            2,
            "inside the biogait result",
            lambda d: _run(d / "rr"),
        ),
        Case(
            "import-osim of a file that is not XML",
            ["import-osim", "{d}/m.osim", "--out", "{d}/m.toml"],
            2,
            "m.osim",
            lambda d: _write(d / "m.osim", "not xml"),
        ),
        Case(
            "export-fmu over a user's file",
            ["export-fmu", "--out", "{d}/m.fmu", "--dry-run"],
            2,
            "did not write",
            lambda d: _write(d / "m.fmu"),
        ),
        Case(
            "bench --json over a user's file",
            ["bench", "--only", "model", "--json", "{d}/b.json", "--dry-run"],
            2,
            "did not write",
            lambda d: _write(d / "b.json"),
        ),
        Case(
            "regenerate into a user's folder",
            ["regenerate", "--out", "{d}/gen"],
            2,
            "did not write",
            lambda d: _write(d / "gen" / "amini2025" / "mine.c"),
        ),
        Case(
            "build into a prefix beside other packages' files",
            ["build", "--out", "{d}/prefix"],
            0,
            "link with",
            lambda d: _write(d / "prefix" / "lib" / "other.so"),
            check=_exists("prefix", "lib", "libamini2025.so"),
        ),
        Case("build into an empty prefix name", ["build", "--out", ""], 2, "names no folder"),
        Case(
            "build over a user's header of the model's name",
            ["build", "--out", "{d}/prefix", "--dry-run"],
            2,
            "was not written by biogait",
            lambda d: _write(d / "prefix" / "include" / "amini2025.h"),
        ),
        # numbers
        Case("--cycles nan", [*RUN[:1], "--cycles", "nan", "--out", out], 2, "finite"),
        Case("--cycles -1", [*RUN[:1], "--cycles", "-1", "--out", out], 2, "outside"),
        Case("--cycles 1e9", [*RUN[:1], "--cycles", "1e9", "--out", out], 2, "outside"),
        Case("--push inf", [*RUN, "--push", "inf", "--out", out], 2, "finite"),
        Case(
            "a push after the run",
            ["simulate", "--push", "150", "--push-start", "9", "--out", out],
            2,
            "after the run",
        ),
        Case(
            "--push-duration 0",
            ["simulate", "--push", "150", "--push-duration", "0", "--out", out],
            2,
            "outside",
        ),
        Case(
            "--speed 1e6",
            ["simulate", "--reference", "raw", "--speed", "1e6", "--out", out],
            2,
            "outside",
        ),
        Case(
            "--sinkage -1",
            ["simulate", "--reference", "raw", "--sinkage", "-1", "--out", out],
            2,
            "outside",
        ),
        Case(
            "--push 150,,300", ["robustness", "--push", "150,,300", "--out", out], 2, "empty item"
        ),
        Case(
            "--push-start ','", ["robustness", "--push-start", ",", "--out", out], 2, "empty item"
        ),
        Case(
            "--push-directions forward,",
            ["robustness", "--push-directions", "forward,", "--out", out],
            2,
            "forward, backward",
        ),
        Case("robustness --push ''", ["robustness", "--push", "", "--out", out], 2, "empty list"),
        Case(
            "stability --push-start 0.2,,", ["stability", "--push-start", "0.2,,"], 2, "empty item"
        ),
        Case(
            "--ground step:0.01@1e308",
            ["simulate", "--ground", "step:0.01@1e308", "--out", out],
            2,
            "outside",
        ),
        Case(
            "a step beyond the run's reach",
            ["simulate", "--ground", "step:0.01@100", "--out", out],
            2,
            "reach",
        ),
        Case("--ground slope:45", ["simulate", "--ground", "slope:45", "--out", out], 2, "outside"),
        Case(
            "--ground step:0.5@1",
            ["simulate", "--ground", "step:0.5@1", "--out", out],
            2,
            "outside",
        ),
        Case("--ground slope:", ["simulate", "--ground", "slope:", "--out", out], 2, "expected"),
        Case(
            "--subject height=5,mass=70",
            ["simulate", "--subject", "height=5,mass=70", "--out", out],
            2,
            "outside",
        ),
        Case(
            "--subject mass=70", ["simulate", "--subject", "mass=70", "--out", out], 2, "expected"
        ),
        Case("steps --cycles 1", ["steps", "--cycles", "1", "--out", out], 2, "at least 4 cycles"),
        Case(
            "steps --cycles 3, at the dry run",
            ["steps", "--cycles", "3", "--out", out, "--dry-run"],
            2,
            "at least 4 cycles",
        ),
        Case("optimize --mesh 3", ["optimize", "--mesh", "3", "--out", out], 2, "outside"),
        Case(
            "optimize with a missing weights file",
            ["optimize", "--weights", "{d}/w.toml", "--out", out],
            2,
            "no such file",
        ),
        Case(
            "optimize --check-mesh no finer than --mesh",
            ["optimize", "--mesh", "60", "--check-mesh", "60", "--out", out],
            2,
            "more intervals",
        ),
        # controller files
        Case(
            "tilt_target = -6 (degrees typed as rad)",
            [*RUN, "--params", "{d}/c.toml", "--out", out],
            2,
            "fall limits",
            lambda d: _controller(d, "tilt_target = -0.10471975511965977", "tilt_target = -6"),
        ),
        Case(
            "tilt_target = 3.0",
            [*RUN, "--params", "{d}/c.toml", "--out", out],
            2,
            "fall limits",
            lambda d: _controller(d, "tilt_target = -0.10471975511965977", "tilt_target = 3.0"),
        ),
        Case(
            "tilt_target = 0.175, just past +10 deg",
            [*RUN, "--params", "{d}/c.toml", "--out", out],
            2,
            "fall limits",
            lambda d: _controller(d, "tilt_target = -0.10471975511965977", "tilt_target = 0.175"),
        ),
        Case(
            "tilt_target = 0.17, inside",
            [*RUN, "--params", "{d}/c.toml", "--out", out],
            0,
            setup=lambda d: _controller(
                d, "tilt_target = -0.10471975511965977", "tilt_target = 0.17"
            ),
        ),
        Case(
            "a negative gain",
            [*RUN, "--params", "{d}/c.toml", "--out", out],
            2,
            "paper's bounds",
            lambda d: _controller(d, "ankle_angle_r = 1778.21967644131", "ankle_angle_r = -1"),
        ),
        Case(
            "a gain of 1e5",
            [*RUN, "--params", "{d}/c.toml", "--out", out],
            2,
            "paper's bounds",
            lambda d: _controller(d, "ankle_angle_r = 1778.21967644131", "ankle_angle_r = 1e5"),
        ),
        Case(
            "BDCs summing to 1.4",
            [*RUN, "--params", "{d}/c.toml", "--out", out],
            2,
            "sum to 1",
            lambda d: _controller(d, "ankle_angle_r = 0.5606", "ankle_angle_r = 0.9606"),
        ),
        Case(
            "a BDC on a knee",
            [*RUN, "--params", "{d}/c.toml", "--out", out],
            2,
            "knees",
            lambda d: _controller(
                d,
                "ankle_angle_r = 0.5606, hip_flexion_r = 0.4394",
                "ankle_angle_r = 0.5606, knee_angle_r = 0.4394",
            ),
        ),
        Case(
            "a reference period of 0",
            [*RUN, "--params", "{d}/c.toml", "--out", out],
            2,
            "gait cycle",
            lambda d: _controller_plus(d, "[reference]\nperiod = 0.0\n" + _rows(0.1)),
        ),
        Case(
            "a reference period of 1000 s",
            [*RUN, "--params", "{d}/c.toml", "--out", out],
            2,
            "gait cycle",
            lambda d: _controller_plus(d, "[reference]\nperiod = 1000.0\n" + _rows(0.1)),
        ),
        Case(
            "a reference swinging a joint by 9 rad",
            [*RUN, "--params", "{d}/c.toml", "--out", out],
            2,
            "reaches",
            lambda d: _controller_plus(d, "[reference]\nperiod = 1.12\n" + _rows(9.0)),
        ),
        Case(
            "a tilt oscillation past the fall limits",
            [*RUN, "--params", "{d}/c.toml", "--out", out],
            2,
            "fall limits",
            lambda d: _controller_plus(
                d,
                "[reference]\nperiod = 1.12\n"
                + _rows(0.1)
                + "\ntilt_oscillation = [0.0, 0.5, 0.0]",
            ),
        ),
        Case(
            "a start 30 m high",
            [*RUN, "--params", "{d}/c.toml", "--out", out],
            2,
            "initial_state.q.pelvis_ty",
            lambda d: _start(d, "q", "pelvis_ty", "30.0"),
        ),
        Case(
            "a start spinning a knee at 1e4 rad/s",
            [*RUN, "--params", "{d}/c.toml", "--out", out],
            2,
            "initial_state.qd.knee_angle_r",
            lambda d: _start(d, "qd", "knee_angle_r", "1e4"),
        ),
        Case(
            "a controller file that is a folder",
            [*RUN, "--params", "{d}/c.toml", "--out", out],
            2,
            "is a folder",
            _mkdir("c.toml"),
        ),
        Case(
            "a controller file of binary bytes",
            [*RUN, "--params", "{d}/c.toml", "--out", out],
            2,
            "not UTF-8",
            lambda d: _write(d / "c.toml", bytes(range(256))),
        ),
        Case(
            "a missing controller file",
            [*RUN, "--params", "{d}/c.toml", "--out", out],
            2,
            "no such file",
        ),
        # reference files
        Case(
            "a reference coefficient of 1e308",
            [*RUN, "--reference", "{d}/ref.csv", "--out", out],
            2,
            "magnitude",
            lambda d: _reference(d, "1e308"),
        ),
        Case(
            "a reference coefficient of 1e6",
            [*RUN, "--reference", "{d}/ref.csv", "--out", out],
            2,
            "magnitude",
            lambda d: _reference(d, "1e6"),
        ),
        Case(
            "a reference coefficient of 5 rad",
            [*RUN, "--reference", "{d}/ref.csv", "--out", out],
            2,
            "reaches",
            lambda d: _reference(d, "5"),
        ),
        Case(
            "a reference coefficient NaN",
            [*RUN, "--reference", "{d}/ref.csv", "--out", out],
            2,
            "not finite",
            lambda d: _reference(d, "nan"),
        ),
        Case(
            "a reference without a knee row",
            [*RUN, "--reference", "{d}/ref.csv", "--out", out],
            2,
            "no row for",
            lambda d: _write(
                d / "ref.csv",
                "\n".join(
                    line
                    for line in RAW_REFERENCE.read_text().splitlines()
                    if not line.startswith("knee_angle_l")
                )
                + "\n",
            ),
        ),
        Case(
            "a reference with a row twice",
            [*RUN, "--reference", "{d}/ref.csv", "--out", out],
            2,
            "named twice",
            lambda d: _write(
                d / "ref.csv",
                RAW_REFERENCE.read_text()
                + next(
                    line
                    for line in RAW_REFERENCE.read_text().splitlines()
                    if line.startswith("knee_angle_l")
                )
                + "\n",
            ),
        ),
        Case(
            "a reference with a wrong header",
            [*RUN, "--reference", "{d}/ref.csv", "--out", out],
            2,
            "header",
            lambda d: _write(d / "ref.csv", "joint,x,y\nknee_angle_r,1,2\n"),
        ),
        # optional packages
        Case(
            "--plant opensim without OpenSim",
            [*RUN, "--plant", "opensim", "--out", out],
            2,
            "biogait[opensim]",
            missing=("opensim",),
        ),
        Case(
            "export-osim without OpenSim, at the dry run",
            ["export-osim", "--out", "{d}/m.osim", "--dry-run"],
            2,
            "biogait[opensim]",
            missing=("opensim",),
        ),
        Case(
            "robustness --scheduler without Dask",
            ["robustness", "--scheduler", "tcp://127.0.0.1:1", "--out", out],
            2,
            "biogait[cluster]",
            missing=("distributed",),
        ),
    ]
    return cases


def _rows(amplitude: float) -> str:
    return "\n".join(
        f"{j} = [0.0, {amplitude if j == 'knee_angle_l' else 0.1}, 0.0]" for j in JOINTS
    )


def _start(d: Path, key: str, name: str, value: str) -> None:
    text = SHIPPED["optimized"].read_text()
    start = text.index("[initial_state")
    line = re.search(rf"^{key} = .*$", text[start:], re.M)
    edited = re.sub(rf"\b{name} = [-0-9.e]+", f"{name} = {value}", line.group(0), count=1)
    _write(d / "c.toml", text[: start + line.start()] + edited + text[start + line.end() :])


# running ------------------------------------------------------------------------------------
HOLDER = textwrap.dedent("""
    import sys
    from biogait.atomic import ResultFolder
    with ResultFolder(sys.argv[1]) as output:
        (output.path / "result.txt").write_text("first run")
        print("holding", flush=True)
        sys.stdin.readline()
""")


def _users_bytes(d: Path) -> dict[str, bytes]:
    """Every regular file under ``d`` that biogait did not write: not in a result folder's
    manifest (nor its marker), not signed."""
    own = set()
    for marker in d.rglob(MARKER):
        listed = read_manifest(marker.parent)
        if listed is not None:
            own |= {str(marker.parent / f) for f in listed} | {str(marker)}
    files = {}
    for path in d.rglob("*"):
        if (
            path.is_file()
            and not path.is_symlink()
            and str(path) not in own
            and not written_by_biogait(path)
        ):
            files[str(path)] = path.read_bytes()
    return files


@dataclass
class Observation:
    code: int
    message: str  # the line on stderr (or the last line on stdout), D for the folder
    lost: list[str]  # user files that changed or went
    check: bool

    def words(self) -> str:
        text = f"exit {self.code}" + (f": {_compact(self.message)}" if self.message else "")
        if self.lost:
            text += f"; LOST {', '.join(self.lost)}"
        return text


def run_case(case: Case, monkeypatch=None) -> Observation:
    """Run ``case`` in a fresh folder; what happened."""
    import importlib

    with tempfile.TemporaryDirectory() as scratch:
        d = Path(scratch) / "D"
        (d / "work").mkdir(parents=True)
        case.setup(d)
        before = _users_bytes(d)
        holder = None
        if case.held:
            holder = subprocess.Popen(
                [sys.executable, "-c", HOLDER, case.held.format(d=d)],
                text=True,
                stdin=subprocess.PIPE,
                stdout=subprocess.PIPE,
            )
            assert holder.stdout.readline().strip() == "holding"
        saved = {name: sys.modules.get(name) for name in case.missing}
        here = os.getcwd()
        err, outs = io.StringIO(), io.StringIO()
        try:
            for name in case.missing:
                sys.modules[name] = None
            importlib.invalidate_caches()
            os.chdir(d / "work")
            with contextlib.redirect_stderr(err), contextlib.redirect_stdout(outs):
                try:
                    code = main([a.format(d=d) for a in case.argv])
                except SystemExit as stop:  # never expected: main returns its code
                    code = f"SystemExit {stop.code}"
                except BaseException as crash:  # a traceback: the case fails
                    code, err = "crash", io.StringIO(f"Traceback: {crash!r}\n")
        finally:
            os.chdir(here)
            for name, module in saved.items():
                if module is None:
                    sys.modules.pop(name, None)
                else:
                    sys.modules[name] = module
            if holder is not None:
                holder.communicate("done\n", timeout=60)
        after = _users_bytes(d)
        lost = sorted(
            str(Path(p).relative_to(d)) for p, data in before.items() if after.get(p) != data
        )
        lines = err.getvalue().splitlines() if code else outs.getvalue().splitlines()[-1:]
        message = " / ".join(lines).replace(str(d), "D")
        return Observation(code, message, lost, case.check is None or bool(case.check(d)))


def passes(case: Case, seen: Observation) -> bool:
    """Whether ``seen`` is what ``case`` expects (module docstring)."""
    if seen.code != case.expect or seen.lost or not seen.check:
        return False
    if "Traceback" in seen.message:
        return False
    if case.expect and seen.message.count(" / ") != 0:  # one line
        return False
    return case.says in seen.message if case.expect else True


def table(cases, observations) -> str:
    """The audit as a markdown table."""
    rows = [
        "| # | case | command (D: its folder; run from D/work) | expected | observed |",
        "|---|---|---|---|---|",
    ]
    for k, (case, seen) in enumerate(zip(cases, observations), start=1):
        command = " ".join(["biogait", *(_shown(a) for a in case.argv)])
        rows.append(
            f"| {k} | {_cell(case.what)} | `{_cell(command)}` | "
            f"{_cell(case.expectation)} | {_cell(seen.words())} |"
        )
    return "\n".join(rows) + "\n"


def _compact(text: str) -> str:
    """Long runs of one letter as letter×count, and of 'deep/' likewise."""
    text = re.sub(r"(?:deep/){4,}deep", lambda m: f"deep/…×{m.group(0).count('deep')}", text)
    return re.sub(r"([nfé])\1{20,}", lambda m: f"{m.group(1)}×{len(m.group(0))}", text)


def _shown(argument: str) -> str:
    argument = _compact(argument.replace("{d}", "D").replace("\n", "\\n"))
    return argument if argument and " " not in argument else repr(argument)


def _cell(text: str) -> str:
    return text.replace("|", "\\|").replace("\n", " ")


def cases_and_observations():
    cases = _cases()
    return cases, [run_case(case) for case in cases]


def write_docs(text: str, docs: Path = DOCS) -> None:
    content = docs.read_text()
    head, rest = content.split(BEGIN, 1)
    _, tail = rest.split(END, 1)
    docs.write_text(f"{head}{BEGIN}\n{text}{END}{tail}")


def docs_table(docs: Path = DOCS) -> str:
    content = docs.read_text()
    return content.split(BEGIN, 1)[1].split(END, 1)[0].lstrip("\n")


if __name__ == "__main__":
    cases, observations = cases_and_observations()
    failed = [k for k, (c, o) in enumerate(zip(cases, observations), 1) if not passes(c, o)]
    write_docs(table(cases, observations))
    print(f"{len(cases)} cases, {len(failed)} failed" + (f": {failed}" if failed else ""))
