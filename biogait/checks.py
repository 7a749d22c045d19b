"""One validation layer for the numbers a user gives: every command's numeric options are
parsed by these converters (argparse ``type=``) and checked for consistency by the helpers
below, before anything is loaded or computed.

Each number must be finite and inside its stated range; NaN fails every comparison and is
refused by name, never let through by a ``x <= 0`` test. A refusal is one line naming the
option, the value and the reason (the CLI exits 2).
"""

from __future__ import annotations

import argparse
import math
from dataclasses import dataclass

MAX_CYCLES = 1000  # gait cycles in one simulation: 0.46 MB of trajectory per cycle in
# memory (51 numbers per 1 ms sample), twice that with a push (the unpushed run too)
MAX_FORCE = 5000.0  # N: a push of more than 7 body weights is no push


@dataclass(frozen=True)
class Range:
    """Closed or open interval [low, high] of a number; None is unbounded."""

    low: float | None = None
    high: float | None = None
    open_low: bool = False

    def contains(self, value: float) -> bool:
        if self.low is not None and (value <= self.low if self.open_low else value < self.low):
            return False
        return self.high is None or value <= self.high

    def __str__(self) -> str:
        low = "-inf" if self.low is None else f"{self.low:g}"
        high = "inf" if self.high is None else f"{self.high:g}"
        return f"{'(' if self.open_low else '['}{low}, {high}]"


def parse_number(text: str, allowed: Range, integer: bool = False) -> float | int:
    """``text`` as a finite number (a whole one if ``integer``) inside ``allowed``; raises
    ValueError with the reason otherwise."""
    text = text.strip()
    try:
        value = int(text) if integer else float(text)
    except ValueError:
        raise ValueError(f"{text!r} is not {'a whole number' if integer else 'a number'}") from None
    if not math.isfinite(value):
        raise ValueError(f"{text!r} is not a finite number")
    if not allowed.contains(value):
        raise ValueError(f"{value:g} is outside {allowed}")
    return value


def number(low=None, high=None, *, integer=False, open_low=False):
    """An argparse ``type=``: one finite number in [low, high] (or (low, high])."""
    allowed = Range(low, high, open_low)

    def convert(text: str):
        try:
            return parse_number(text, allowed, integer)
        except ValueError as err:
            raise argparse.ArgumentTypeError(str(err)) from None

    convert.__name__ = "integer" if integer else "number"
    return convert


def number_list(low=None, high=None, *, open_low=False, empty=False):
    """An argparse ``type=``: comma-separated finite numbers, each in [low, high]; an empty
    list only if ``empty``."""
    allowed = Range(low, high, open_low)

    def convert(text: str) -> tuple[float, ...]:
        parts = text.split(",") if text.strip() else []
        if not parts and not empty:
            raise argparse.ArgumentTypeError(f"{text!r}: an empty list")
        if any(not part.strip() for part in parts):
            raise argparse.ArgumentTypeError(
                f"{text!r}: an empty item; separate numbers by single commas"
            )
        try:
            return tuple(parse_number(part, allowed) for part in parts)
        except ValueError as err:
            raise argparse.ArgumentTypeError(f"{text!r}: {err}") from None

    convert.__name__ = "list of numbers"
    return convert


class Inconsistent(ValueError):
    """Options that are each valid but do not fit together."""


def push_inside_run(start: float, duration: float, run: float, start_option: str) -> None:
    """A push from ``start`` for ``duration`` (s) must end inside a run of ``run`` seconds."""
    if start + duration > run:
        raise Inconsistent(
            f"{start_option} = {start:g}: a push of {duration:g} s from there "
            f"ends after the run ({run:g} s); push at most at "
            f"{max(run - duration, 0):g} s or simulate more --cycles"
        )
