"""The command line as a whole: its version, its help and its choices."""

from __future__ import annotations

from biogait import __version__
from biogait.cli import main


def test_version_prints_the_package_version(capsys):
    assert main(["--version"]) == 0
    assert capsys.readouterr().out == f"biogait {__version__}\n"


def test_every_option_has_help_that_shows_its_default():
    """Each option and argument of every command has help text, and the help of each that
    has a default value (not a switch) names it."""
    import argparse

    from biogait.cli import build_parser

    commands = [a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction)][
        0
    ].choices
    switches = (
        argparse._StoreTrueAction,
        argparse._StoreFalseAction,
        argparse.BooleanOptionalAction,
        argparse._HelpAction,
    )
    for name, command in commands.items():
        for action in command._actions:
            if isinstance(action, argparse._HelpAction):
                continue
            option = "/".join(action.option_strings) or action.dest
            assert action.help, f"{name} {option}: no help"
            if action.default not in (None, False) and not isinstance(action, switches):
                assert "default" in action.help.lower(), f"{name} {option}: default not shown"


def test_the_commands_choices_are_the_librarys():
    """The command line spells its choices out (so that `--help` loads no CasADi); they are
    the library's: the controller modes and the plants."""
    import argparse

    from biogait.cli import build_parser
    from biogait.controller.evaluation import OWN_PLANT
    from biogait.controller.simulation import MODES
    from biogait.interop.opensim_plant import OpenSimPlant

    commands = [a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction)][
        0
    ].choices

    def choices(command, option):
        return next(
            tuple(a.choices) for a in commands[command]._actions if option in a.option_strings
        )

    assert choices("simulate", "--plant") == (OWN_PLANT, OpenSimPlant.name)
    for command in ("simulate", "robustness", "stability", "steps"):
        assert choices(command, "--mode") == ("both", *MODES), command


def _commands():
    import argparse

    from biogait.cli import build_parser

    return [a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction)][
        0
    ].choices


def _options(command) -> dict:
    """A command's options by their first spelling (positionals by their dest)."""
    return {(a.option_strings or [a.dest])[0]: a for a in command._actions}


# The spellings each concept once had beside its one spelling now (--push, --push-start,
# --push-duration, --model, --params, --playback): none may come back.
RETIRED = {
    "--pushes",
    "--push-amplitudes",
    "--amplitudes",
    "--push-starts",
    "--push-phases",
    "--phases",
    "--onsets",
    "--controller",
    "--model-file",
    "model_name",
}
NO_MODEL = {"bench", "import-osim"}  # they load no model: the benchmarks' own, an .osim file
WITH_SUBJECT = {
    "simulate",
    "fit-reference",
    "optimize",
    "stability",
    "steps",
    "robustness",
    "demo",
    "subject",
}


def test_one_spelling_per_concept_across_the_commands():
    """Across every command's options: no retired spelling; every command that loads a
    model takes --model NAME|FILE, every one that simulates or optimizes a subject
    --subject, every controller --params NAME|FILE; every --mode is held, continuous or
    both; animate's playback rate is not --speed (m/s elsewhere)."""
    from biogait.controller.simulation import MODES

    commands = _commands()
    assert len(commands) >= 15
    for name, command in commands.items():
        options = _options(command)
        assert not RETIRED & set(options), (name, RETIRED & set(options))
        if name not in NO_MODEL:
            assert options["--model"].metavar == "NAME|FILE", name
        assert ("--subject" in options) == (name in WITH_SUBJECT), name
        if "--params" in options:
            assert options["--params"].metavar == "NAME|FILE", name
        if "--mode" in options:
            assert tuple(options["--mode"].choices) == ("both", *MODES), name
    assert "--speed" not in _options(commands["animate"])
    assert "--playback" in _options(commands["animate"])
    assert _options(commands["simulate"])["--speed"].metavar == "M/S"


def test_a_model_that_is_not_there_is_one_line(tmp_path, capsys):
    """--model names a generated model or an existing .toml file; anything else is refused
    before any work, exit 2, naming what was given."""
    for spec in ("nosuchmodel", str(tmp_path / "missing.toml")):
        argv = ["simulate", "--model", spec, "--out", str(tmp_path / "run"), "--dry-run"]
        assert main(argv) == 2
        err = capsys.readouterr().err
        assert spec in err and "--model" in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "run").exists()
