"""Objective weights from a TOML file (``[objective] tracking, energy``); the default is
``data/weights.toml``. Bad files raise ControllerFileError-style one-line errors."""

from __future__ import annotations

import math
import tomllib
from pathlib import Path

from ..controller.parameters import ControllerFileError
from ..input_files import InputFileError, read_text
from .terms import Weights

DEFAULT_WEIGHTS = Path(__file__).resolve().parent / "data" / "weights.toml"


def load_weights(path: Path | str = DEFAULT_WEIGHTS) -> Weights:
    path = Path(path)
    try:
        data = tomllib.loads(read_text(path))
    except InputFileError as err:
        raise ControllerFileError(err.path, "file", None, err.problem) from None
    except tomllib.TOMLDecodeError as err:
        raise ControllerFileError(path, "toml", str(err).split("\n")[0],
                                  "TOML syntax error") from None
    table = data.get("objective")
    if not isinstance(table, dict):
        raise ControllerFileError(path, "objective", table, "missing section")
    values = {}
    for key in ("tracking", "energy", "contact"):
        if key == "contact" and key not in table:  # optional: no contact term
            continue
        value = table.get(key)
        if isinstance(value, bool) or not isinstance(value, (int, float)) or \
                not math.isfinite(value) or value < 0:
            raise ControllerFileError(path, f"objective.{key}", value,
                                      "must be a non-negative number")
        values[key] = float(value)
    for key in sorted(table):
        if key not in values:
            raise ControllerFileError(path, f"objective.{key}", table[key], "unknown field")
    return Weights(**values)
