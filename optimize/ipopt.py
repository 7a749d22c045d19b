"""Ipopt's options checked before a solve, and its printout captured: what every solve
of the package shares."""

from __future__ import annotations

import contextlib
import io
import os
import re
import sys
import tempfile

import casadi as ca


def check_options(options: dict) -> str | None:
    """Ipopt's complaint about ``options`` in one line (an unknown name, a bad value, a
    linear solver that does not load), or None: a one-variable problem is built and solved
    with them, before the real one is. Ipopt prints why a value is bad, with the option's
    documentation, to the process's stdout; that is captured, and its first line and the
    valid settings or range make the complaint."""
    x = ca.SX.sym("x")
    with captured_stdout() as printed:  # print level 1: errors only
        try:
            check = ca.nlpsol(
                "check",
                "ipopt",
                {"x": x, "f": x**2},
                {**options, "ipopt.print_level": 1, "ipopt.sb": "yes", "print_time": False},
            )
            check(x0=1.0)  # a linear solver loads only now; an iteration limit is no error
            status = check.stats()["return_status"]
            failure = status if status == "Invalid_Option" else None
        except RuntimeError as err:
            failure = str(err).strip().splitlines()[-1].split(": ", 1)[-1]
    if failure is None:
        return None
    lines = [line.strip() for line in printed[0].splitlines() if line.strip()]
    exception = [line for line in lines if line.startswith("Exception message: ")]
    if exception:
        return exception[0].removeprefix("Exception message: ")
    if not lines or not lines[0].startswith("Setting: "):
        return failure
    name = lines[0].rsplit("Option: ", 1)[-1].removesuffix(" Check the option documentation.")
    name = name.rstrip(".")
    if "Valid Settings:" in lines:
        valid = ", ".join(
            line.split(" (")[0]
            for line in lines[lines.index("Valid Settings:") + 1 :]
            if not line.startswith("Default")
        )
    else:  # a number's range, "0 < (default) <= +inf"
        ranges = [line for line in lines if "<" in line and "(" in line]
        valid = re.sub(r"\(.*?\)", name, ranges[0]) if ranges else ""
    shown = f" (valid: {valid})" if valid else ""
    value = lines[0].split('"')[1]
    return f'"{value}" is not a valid setting of {name}{shown}'


@contextlib.contextmanager
def captured_stdout():
    """A one-element list: after the block, what was printed to stdout inside it, by C
    code (file descriptor 1) or through Python's sys.stdout (where CasADi sends its
    output when sys.stdout is not the terminal's, as under pytest)."""
    sys.stdout.flush()
    saved, printed, python = os.dup(1), [], io.StringIO()
    with tempfile.TemporaryFile(mode="w+") as scratch:
        os.dup2(scratch.fileno(), 1)
        try:
            with contextlib.redirect_stdout(python):
                yield printed
        finally:
            os.dup2(saved, 1)
            os.close(saved)
            scratch.seek(0)
            printed.append(scratch.read() + python.getvalue())
