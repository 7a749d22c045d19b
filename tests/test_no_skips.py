"""CI fails on a skipped test: with BIOGAIT_NO_SKIPS set, the no_skips plugin turns a skip
into a failure; without it a skip stays a skip."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

TESTS = Path(__file__).resolve().parent


def _run(tmp_path, no_skips: bool):
    (tmp_path / "test_skipping.py").write_text(
        "import pytest\n\n\ndef test_needs_an_oracle():\n    pytest.skip('no oracle')\n"
    )
    env = {k: v for k, v in os.environ.items() if k != "BIOGAIT_NO_SKIPS"}
    env["PYTHONPATH"] = str(TESTS)
    if no_skips:
        env["BIOGAIT_NO_SKIPS"] = "1"
    return subprocess.run(
        [
            sys.executable,
            "-m",
            "pytest",
            "-p",
            "no_skips",
            "-n",
            "0",
            "-p",
            "no:cacheprovider",
            "-o",
            "addopts=",
            "-q",
            str(tmp_path / "test_skipping.py"),
        ],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
    )


def test_a_skip_fails_when_skips_are_refused(tmp_path):
    refused = _run(tmp_path, no_skips=True)
    assert refused.returncode == 1 and "1 failed" in refused.stdout
    assert "skipped while BIOGAIT_NO_SKIPS is set" in refused.stdout
    allowed = _run(tmp_path, no_skips=False)
    assert allowed.returncode == 0 and "1 skipped" in allowed.stdout
