"""Where a result came from, recorded in every ``metrics.json``: the tool's version and
commit, the command line, each input file's absolute path and SHA-256, the model and its
hash, and the integration step and controller mode where a simulation is involved.

:func:`write_json` writes strict JSON: a non-finite number becomes ``null`` (Python's
``NaN`` and ``Infinity`` are not JSON)."""

from __future__ import annotations

import hashlib
import json
import math
import subprocess
import sys
from pathlib import Path

PACKAGE_ROOT = Path(__file__).resolve().parent.parent


def sha256(path: Path) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as handle:
        for block in iter(lambda: handle.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def source_commit() -> str | None:
    """The git commit of the source tree biogait runs from (with ``+dirty`` for uncommitted
    changes), or None outside a checkout."""
    try:
        commit = subprocess.run(
            ["git", "-C", str(PACKAGE_ROOT), "rev-parse", "HEAD"],
            capture_output=True,
            text=True,
            timeout=10,
        )
        if commit.returncode != 0:
            return None
        dirty = subprocess.run(
            ["git", "-C", str(PACKAGE_ROOT), "status", "--porcelain", "--untracked-files=no"],
            capture_output=True,
            text=True,
            timeout=10,
        )
    except (OSError, subprocess.SubprocessError):
        return None
    return commit.stdout.strip() + ("+dirty" if dirty.stdout.strip() else "")


def provenance(
    inputs: dict[str, Path | str | None],
    model=None,
    *,
    step: float | None = None,
    mode: str | None = None,
    argv: list[str] | None = None,
) -> dict:
    """The provenance block of a metrics.json. ``inputs`` maps a role (e.g. "controller")
    to a file; ``step`` is the integration step in s, ``mode`` the controller mode."""
    from . import __version__

    block = {
        "biogait_version": __version__,
        "commit": source_commit(),
        "command_line": ["biogait", *(sys.argv[1:] if argv is None else argv)],
        "inputs": {
            role: {"path": str(Path(path).resolve()), "sha256": sha256(Path(path))}
            for role, path in inputs.items()
            if path is not None
        },
    }
    if model is not None:
        block["model"] = model.name
        block["model_file_sha256"] = model.manifest["model_file_sha256"]
        block["generator_sha256"] = model.manifest["generator_sha256"]
    if step is not None:
        block["integration_step"] = step
    if mode is not None:
        block["mode"] = mode
    return block


def strict(value):
    """``value`` with every non-finite float replaced by None (for strict JSON)."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {key: strict(item) for key, item in value.items()}
    if isinstance(value, (list, tuple)):
        return [strict(item) for item in value]
    if hasattr(value, "tolist"):  # numpy scalars and arrays
        return strict(value.tolist())
    return value


def write_json(path: Path, value) -> None:
    """``value`` as indented strict JSON (non-finite numbers as null)."""
    Path(path).write_text(json.dumps(strict(value), indent=2, allow_nan=False) + "\n")
