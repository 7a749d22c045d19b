"""Objective weights from a TOML file: ``[objective]`` with one number per weight key of the
gait objective's terms (:data:`~.gait.terms.WEIGHT_KEYS`: tracking, energy, friction,
contact, effort), each non-negative. The shipped ``data/weights.toml`` is the default and the
one home of the default weights. Bad files raise one-line ControllerFileErrors."""

from __future__ import annotations

import math
import tomllib
from pathlib import Path

from ..controller.parameters import ControllerFileError
from ..input_files import InputFileError, read_text
from .gait.terms import WEIGHT_KEYS

DEFAULT_WEIGHTS = Path(__file__).resolve().parent / "data" / "weights.toml"


def load_weights(path: Path | str = DEFAULT_WEIGHTS) -> dict[str, float]:
    """The weights by key; every key must be there and no other."""
    path = Path(path)
    try:
        data = tomllib.loads(read_text(path))
    except InputFileError as err:
        raise ControllerFileError(err.path, "file", None, err.problem) from None
    except tomllib.TOMLDecodeError as err:
        raise ControllerFileError(
            path, "toml", str(err).split("\n")[0], "TOML syntax error"
        ) from None
    table = data.get("objective")
    if not isinstance(table, dict):
        raise ControllerFileError(path, "objective", table, "missing section")
    for key in sorted(table):
        if key not in WEIGHT_KEYS:
            raise ControllerFileError(
                path,
                f"objective.{key}",
                table[key],
                f"unknown weight (weights: {', '.join(WEIGHT_KEYS)})",
            )
    values = {}
    for key in WEIGHT_KEYS:
        value = table.get(key)
        if (
            isinstance(value, bool)
            or not isinstance(value, (int, float))
            or not math.isfinite(value)
            or value < 0
        ):
            raise ControllerFileError(
                path, f"objective.{key}", value, "must be a non-negative number"
            )
        values[key] = float(value)
    return values
