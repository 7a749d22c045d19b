"""The README: its quick start and its Python example run as written, in a fresh folder, and
print what the README says they print; it stays a short guide."""

import re
import subprocess
import sys
from pathlib import Path

import pytest

README = Path(__file__).resolve().parents[1] / "README.md"


def quick_start() -> list[str]:
    text = README.read_text()
    block = text.split("<!-- quick-start:begin -->")[1].split("<!-- quick-start:end -->")[0]
    return [line.strip() for line in block.splitlines() if line.strip()]


@pytest.mark.slow  # four commands, each compiling on an empty cache
def test_the_quick_start_runs_as_written(tmp_path):
    commands = quick_start()
    assert len(commands) >= 3 and all(c.startswith("biogait ") for c in commands)
    printed = []
    for command in commands:
        result = subprocess.run(
            [sys.executable, "-m", "biogait.cli", *command.split()[1:]],
            cwd=tmp_path,
            capture_output=True,
            text=True,
            timeout=600,
        )
        assert result.returncode == 0, (command, result.stderr)
        printed.append(result.stdout)
    baseline, push, robust = printed[:3]
    # what the README says each prints: the first's line as quoted, its time left out
    said = re.search(
        r"prints `(walked; simulated 6\.72 s in) … ms; (mean\s+speed [^`]+)`", README.read_text()
    )
    assert said, "the README quotes the first command's line"
    assert baseline.startswith(said[1])
    assert " ".join(said[2].split()) in baseline
    assert "push 150 N: fell" in push
    assert "push 150 N: tilt and speed back" in robust
    results = tmp_path / "results"
    for name in ("metrics.json", "trajectory.npz", "motion.mot", "gait_cycle.png"):
        assert (results / "baseline" / name).is_file()
    assert (results / "push150" / "push_response.png").is_file()
    assert (results / "robust-push150" / "animation.gif").is_file()


def test_the_python_example_runs_as_written(tmp_path):
    text = README.read_text()
    block = text.split("<!-- python:begin -->")[1].split("<!-- python:end -->")[0]
    code = "\n".join(line[4:] for line in block.splitlines())
    result = subprocess.run(
        [sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, timeout=600
    )
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == "fell at None"
    assert list(tmp_path.iterdir()) == []  # the library call writes nothing


def test_the_readme_is_a_short_guide_that_stays_in_the_repository():
    """At most 200 lines; every document it names (a link, or a ``.md`` file in backticks)
    is a file of the repository, and none lies above it."""
    text = README.read_text()
    assert len(text.splitlines()) <= 200
    named = re.findall(r"\]\(([^)#]+)\)", text) + re.findall(r"`([\w./-]+\.md)`", text)
    assert len(named) >= 10
    for name in named:
        if "://" in name:
            continue
        assert not name.startswith(".."), name
        assert (README.parent / name).exists(), name
