"""The command line as a whole: its version."""

from __future__ import annotations

from biogait import __version__
from biogait.cli import main


def test_version_prints_the_package_version(capsys):
    assert main(["--version"]) == 0
    assert capsys.readouterr().out == f"biogait {__version__}\n"
