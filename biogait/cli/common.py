"""What every command shares: the usage error, the parser class, the checked output,
the progress line and the option types."""

from __future__ import annotations

import argparse
import contextlib
import sys
from pathlib import Path

from ..atomic import ResultFolder
from ..checks import MAX_CYCLES, MAX_FORCE, number, number_list
from ..controller.parameters import SHIPPED
from ..model import DEFAULT_MODEL, model_file

CYCLES = number(0.1, MAX_CYCLES)  # gait cycles of a simulation
WORKERS = number(1, 256, integer=True)
EVALUATIONS = number(1, 1_000_000, integer=True)
MESH = number(4, 1000, integer=True)
PUSH_FORCES = number_list(0, MAX_FORCE, open_low=True)  # N, the stages of optimize --robust


def ground(text: str):
    """An argparse ``type=``: a ground specification (:func:`~..controller.ground.parse_ground`)."""
    from ..controller.ground import GroundError, parse_ground

    try:
        return parse_ground(text)
    except GroundError as err:
        raise argparse.ArgumentTypeError(str(err)) from None


def model_spec(text: str) -> str:
    """An argparse ``type=``: a model (:func:`~..model_spec.load_from`): a generated model's
    name, or a model file ending in .toml that exists."""
    from ..model_spec import is_model_file, name_problem

    problem = (
        (None if Path(text).is_file() else f"{text}: no such file")
        if is_model_file(text)
        else name_problem(text)
    )
    if problem:
        raise argparse.ArgumentTypeError(problem)
    return text


# The controller modes (controller.simulation.MODES, spelled out so that --help loads no
# CasADi; tests/test_cli.py checks they agree), or both, one after the other.
MODE_CHOICES = ("both", "held", "continuous")


def add_mode_option(p, default: str, what: str) -> None:
    """``--mode held|continuous|both``; ``what`` says what a mode's run gives."""
    p.add_argument(
        "--mode",
        choices=MODE_CHOICES,
        default=default,
        help="the controller updated at 1 kHz with torques held, or evaluated at every "
        f"integration stage (continuous), or both: {what} (default {default})",
    )


def add_model_option(p, default: str = DEFAULT_MODEL) -> None:
    """``--model NAME|FILE``: the model a command works on (``default`` in words)."""
    p.add_argument(
        "--model",
        type=model_spec,
        metavar="NAME|FILE",
        help="a generated model's name, or a model file (.toml), generated on first use "
        f"into the cache (default: {default})",
    )


def subject(text: str):
    """An argparse ``type=``: a subject ``height=M,mass=KG``
    (:func:`~..anthropometry.parse_subject`)."""
    from ..anthropometry import SubjectError, parse_subject

    try:
        return parse_subject(text)
    except SubjectError as err:
        raise argparse.ArgumentTypeError(str(err)) from None


def add_subject_option(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--subject",
        type=subject,
        metavar="height=M,mass=KG",
        help="a subject of that height (1.2 to 2.2 m) and mass (30 to 200 kg), "
        "its segments from de Leva's table (biogait/anthropometry.py); default: "
        "the shipped model's own subject (1.66 m, 66.5 kg)",
    )


def load_model(args):
    """The model of ``args.model`` (default: the default model), with ``args.subject``'s
    parameters if the command takes a subject and one is given."""
    from ..anthropometry import subject_model
    from ..model_spec import load_from

    return subject_model(load_from(args.model), getattr(args, "subject", None))


class UsageError(Exception):
    """Bad input from the user: printed as one line, exit code 2."""


def require_extra(module: str, option: str) -> None:
    """Refuse ``option`` (UsageError) where the optional package ``module`` is not
    installed, naming the extra of pyproject.toml that installs it."""
    import importlib.util

    extra = OPTIONAL_PACKAGES[module]
    try:
        found = importlib.util.find_spec(module) is not None
    except (ImportError, ValueError):  # ValueError: a module set to None in sys.modules
        found = False
    if not found:
        raise UsageError(
            f"{option} needs the optional package {module}: pip install 'biogait[{extra}]'"
        )


# The optional packages some options need, with the extra of pyproject.toml that has each.
OPTIONAL_PACKAGES = {"opensim": "opensim", "distributed": "cluster"}


class Parser(argparse.ArgumentParser):
    """argparse with a one-line error (the usage is in --help), exit code 2."""

    def error(self, message):
        self.exit(2, f"{self.prog}: error: {message}\n")


def checked_output(args, kind=ResultFolder, *inputs, option="--out", target=None, **options):
    """The command's output, checked now, before any computation (atomic.py); None on
    --dry-run, which then says what the run would write and writes nothing. ``options`` go
    to the output's class (``joins_result`` for a file)."""
    output = kind(args.out if target is None else target, option, inputs, **options)
    if kind is ResultFolder:
        output.command = " ".join(["biogait", *args.command_line])
    plan = output.check()
    if args.dry_run:
        print(f"dry run: the options and inputs are valid; {plan}")
        return None
    return output


@contextlib.contextmanager
def mode_folders(args, output, modes):
    """For each of ``modes``, the folder its result goes in: ``output``'s own for one mode;
    for both, ``output``'s subfolder of each mode's name, each a result folder of its own
    (so that `animate` may add to it, as to any run's)."""
    if len(modes) == 1:
        yield {modes[0]: output.path}
        return
    command = " ".join(["biogait", *args.command_line])
    with contextlib.ExitStack() as stack:
        yield {
            mode: stack.enter_context(
                ResultFolder(output.path / mode, "--out", (), command=command)
            ).path
            for mode in modes
        }


def model_path(args) -> Path:
    """The model file of ``args.model``: the file given, or a shipped model's own."""
    from ..model_spec import is_model_file

    if args.model and is_model_file(args.model):
        return Path(args.model)
    return model_file(args.model or DEFAULT_MODEL)


def progress_line(label: str):
    """A progress callback that redraws one line on a terminal (nothing otherwise)."""
    if not sys.stderr.isatty():
        return None

    def show(done: float, total: float):
        end = "\n" if done >= total else ""
        print(f"\r{label} {done:6.2f} / {total:.2f} s", end=end, file=sys.stderr, flush=True)

    return show


def add_dry_run_option(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--dry-run",
        action="store_true",
        help="check the options, the input "
        "files and the output, then stop: nothing is computed or written",
    )


def add_out_option(p: argparse.ArgumentParser, default: str, metavar: str = "DIR") -> None:
    """``--out``: the command's result folder (or file), written as atomic.py says."""
    what = "folder" if metavar == "DIR" else "file"
    p.add_argument(
        "--out",
        metavar=metavar,
        default=default,
        help=f"the result {what} (default {default}); replaced only if biogait wrote it",
    )


SHIPPED_CONTROLLERS = ", ".join(SHIPPED)
