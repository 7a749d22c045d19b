"""The ``biogait`` command: one module per group of subcommands, each parsing its options,
calling the library and printing; :mod:`.common` holds what they share.

Exit codes: 0 success, 1 a check failed (e.g. ``regenerate --check`` found stale files)
or the run failed (a solve that did not converge, a full disk: one line on stderr), 2 bad
input (one line on stderr naming the file, field and value).

Standard output closed by its reader (``biogait optimize --out DIR | head``) silences the
rest of the command's printing, not the command: it finishes and writes its results.
"""

from __future__ import annotations

import argparse
import os
import sys

from ..atomic import OutputError
from ..checks import Inconsistent
from . import bench, demo, model_commands, optimize, robustness, simulate
from .common import Parser, UsageError

# the order of `biogait --help`: the model, one run, the optimization, pushes, the demo, bench
COMMAND_MODULES = (model_commands, simulate, optimize, robustness, demo, bench)


def build_parser() -> argparse.ArgumentParser:
    from .. import __version__

    parser = Parser(
        prog="biogait", description="Model-based simulation and optimization of human walking."
    )
    parser.add_argument("--version", action="version", version=f"biogait {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for module in COMMAND_MODULES:
        module.add_parsers(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run the command line ``argv`` (default: the process's); the exit code."""
    stdout, sys.stdout = sys.stdout, _ReaderMayClose(sys.stdout)
    try:
        return _run(argv)
    finally:
        sys.stdout = stdout


def _run(argv: list[str] | None) -> int:
    from ..codegen.model_file import ModelFileError
    from ..controller.parameters import ControllerFileError
    from ..input_files import InputFileError
    from ..interop.osim_import import OsimImportError
    from ..result_files import ResultFileError

    try:
        args = build_parser().parse_args(argv)
    except SystemExit as stop:  # --help (0), or a refused option (2; one line printed)
        return stop.code
    args.command_line = list(sys.argv[1:] if argv is None else argv)
    try:
        return args.run(args)
    except (
        ModelFileError,
        ControllerFileError,
        OsimImportError,
        InputFileError,
        UsageError,
        OutputError,
        Inconsistent,
        ResultFileError,
    ) as err:
        print(f"biogait: error: {err}", file=sys.stderr)
        return 2
    except OSError as err:  # at run time: a full disk, a folder removed under the run, ...
        where = f" ({err.filename})" if err.filename else ""
        print(
            f"biogait: error: {err.strerror or err}{where}; the output was left as it was",
            file=sys.stderr,
        )
        return 1
    except KeyboardInterrupt:
        print("biogait: interrupted; the output was left as it was", file=sys.stderr)
        return 130


class _ReaderMayClose:
    """A text stream that goes quiet, instead of raising, once its reader has closed the
    pipe: the lines after that are dropped, and the file descriptor is pointed at
    /dev/null so that no later flush of it fails either."""

    def __init__(self, stream):
        self._stream = stream

    def write(self, text: str) -> int:
        try:
            return self._stream.write(text)
        except BrokenPipeError:
            self._silence()
            return len(text)

    def flush(self) -> None:
        try:
            self._stream.flush()
        except BrokenPipeError:
            self._silence()

    def _silence(self) -> None:
        null = os.open(os.devnull, os.O_WRONLY)
        os.dup2(null, self._stream.fileno())
        os.close(null)

    def __getattr__(self, name):
        return getattr(self._stream, name)
