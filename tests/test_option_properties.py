"""Property-based: random values, NaN, inf, huge, negative and empty among them, for every
numeric option of every command. Each case exits 0, or 2 with one line on stderr; never a
traceback, and never a write outside the named output."""

import json
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from biogait.cli import build_parser, main

# every numeric option of every command, with what else the command needs
NUMERIC_OPTIONS = {
    "simulate": ["--cycles", "--push", "--push-start", "--push-duration", "--speed", "--sinkage"],
    "fit-reference": ["--sinkage", "--clearance", "--tilt", "--samples"],
    "optimize": [
        "--mesh",
        "--check-mesh",
        "--guess-cycle",
        "--max-iter",
        "--print-every",
        "--evaluations",
        "--seed",
        "--workers",
    ],
    "animate": ["--fps", "--playback"],
    "stability": ["--push-start"],
    "robustness": ["--push", "--push-start", "--cycles", "--workers"],
    "steps": ["--cycles", "--workers"],
    "demo": ["--mesh", "--evaluations"],
    "bench": ["--repeats", "--max-iter"],
    "example": ["--state"],
}
NASTY = [
    "nan",
    "-nan",
    "inf",
    "-inf",
    "1e999",
    "-1e999",
    "1e308",
    "-1e308",
    "0",
    "-0",
    "-1",
    "1e-300",
    "",
    " ",
    "abc",
    "1,2",
    "nan,1",
    "0x10",
    "1_000",
    "3.5",
    "2",
    "7",
]
VALUES = st.one_of(
    st.sampled_from(NASTY),
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
    st.integers(min_value=-(10**12), max_value=10**12).map(str),
    st.lists(st.floats(-1e4, 1e4), min_size=0, max_size=3).map(
        lambda xs: ",".join(f"{x:g}" for x in xs)
    ),
)


def test_every_numeric_option_is_covered():
    """The table above lists every option whose value is a number."""
    parser = build_parser()
    commands = parser._subparsers._group_actions[0].choices
    numeric = {}
    for name, sub in commands.items():
        for action in sub._actions:
            kind = getattr(action.type, "__name__", "")
            if kind in ("number", "integer", "list of numbers"):
                numeric.setdefault(name, []).extend(action.option_strings)
    assert {k: sorted(v) for k, v in numeric.items()} == {
        k: sorted(v) for k, v in NUMERIC_OPTIONS.items()
    }


@pytest.fixture(scope="module")
def workspace(tmp_path_factory):
    """A folder with a simulation run (for animate) whose contents must not change."""
    root = tmp_path_factory.mktemp("props")
    assert main(["simulate", "--cycles", "0.2", "--out", str(root / "run")]) == 0
    return root


def _snapshot(root: Path) -> dict:
    return {str(p.relative_to(root)): p.stat().st_mtime_ns for p in root.rglob("*")}


CASES = st.sampled_from(
    [(command, option) for command, options in NUMERIC_OPTIONS.items() for option in options]
)


@settings(
    max_examples=300, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(case=CASES, value=VALUES)
def test_any_value_of_any_numeric_option_exits_0_or_2_in_one_line(workspace, capsys, case, value):
    command, option = case
    argv = [command, f"{option}={value}", "--dry-run"]
    if command == "animate":
        argv.insert(1, str(workspace / "run"))
    elif command not in ("stability", "example"):
        argv += ["--out", str(workspace / "out" / command)]
    if command == "bench":
        argv += ["--only", "model"]
    before = _snapshot(workspace)
    code = main(argv)
    err = capsys.readouterr().err
    assert code in (0, 2), (argv, err)
    if code == 2:
        assert err.count("\n") == 1 and "Traceback" not in err, (argv, err)
    assert _snapshot(workspace) == before, argv  # a dry run writes nothing, anywhere


@settings(
    max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(
    cycles=st.one_of(st.sampled_from(["nan", "0", "1e9", "0.15"]), st.floats(0.05, 0.4).map(repr)),
    push=st.one_of(st.sampled_from(["nan", "inf", "0", "-80"]), st.floats(-200, 200).map(repr)),
    start=st.one_of(st.sampled_from(["nan", "-5", "100"]), st.floats(0, 0.3).map(repr)),
    duration=st.one_of(st.sampled_from(["nan", "0"]), st.floats(0.01, 0.2).map(repr)),
)
def test_simulate_runs_to_strict_json_or_refuses_in_one_line(
    tmp_path_factory, capsys, cycles, push, start, duration
):
    root = tmp_path_factory.mktemp("sim")
    out = root / "out"
    code = main(
        [
            "simulate",
            f"--cycles={cycles}",
            f"--push={push}",
            f"--push-start={start}",
            f"--push-duration={duration}",
            "--out",
            str(out),
        ]
    )
    err = capsys.readouterr().err
    assert code in (0, 2), err
    if code == 0:

        def no_constants(name):
            raise AssertionError(f"{name} in metrics.json")

        json.loads((out / "metrics.json").read_text(), parse_constant=no_constants)
        assert sorted(p.name for p in root.iterdir()) == ["out"]
    else:
        assert err.count("\n") == 1 and "Traceback" not in err, err
        assert list(root.iterdir()) == []
