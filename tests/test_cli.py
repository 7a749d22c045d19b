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

    assert choices("simulate", "--mode") == MODES
    assert choices("simulate", "--plant") == (OWN_PLANT, OpenSimPlant.name)
    assert choices("robustness", "--mode") == MODES
    assert choices("stability", "--mode") == ("both", *MODES)
