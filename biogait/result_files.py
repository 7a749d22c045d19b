"""Typed result files: every JSON file a command writes names its ``kind`` and the
``schema_version`` of that kind's fields, first, with biogait's signature (so that a later
run may replace it, :mod:`.atomic`), and each kind's reader sits beside its writer
(:data:`KINDS` names both). A reader refuses a file of another kind, or of a schema
version it does not know, with one line naming the file and the field.

A kind's version changes when a field it had changes meaning or goes; added fields keep it.
"""

from __future__ import annotations

import json
from pathlib import Path

from .atomic import SIGNATURE
from .provenance import write_json

# kind → (schema version, the file, its writer and reader)
KINDS = {
    "simulation": (
        1,
        "biogait simulate's metrics.json: controller.results.write_results, "
        "read_simulation_metrics",
    ),
    "optimization": (
        1,
        "biogait optimize's metrics.json: optimize.output.write_optimize_result, "
        "read_optimize_metrics",
    ),
    "robustness": (
        1,
        "biogait robustness's metrics.json: controller.robustness.write_sweep, read_sweep_metrics",
    ),
    "steps": (1, "biogait steps's steps.json: controller.step_survival.write_steps, read_steps"),
    "stability": (
        1,
        "biogait stability --out's file: controller.stability_file.write_stability, read_stability",
    ),
    "benchmark": (
        1,
        "biogait bench --json's file (one run's figures): bench.report.write_benchmark, "
        "read_benchmark",
    ),
    "bench_report": (
        1,
        "biogait bench --out's bench.json: bench.report.write_report_files, read_report",
    ),
}


class ResultFileError(ValueError):
    """A result file that is not the kind or version asked for: one line naming it."""


def write_typed(path: Path, kind: str, figures: dict) -> None:
    """``figures`` as the JSON file ``path`` of ``kind``, its kind and version first."""
    from . import __version__

    version, _ = KINDS[kind]
    write_json(
        path,
        {
            "kind": kind,
            "schema_version": version,
            "signature": f"{SIGNATURE} {__version__}",
            **figures,
        },
    )


def read_typed(path: Path, kind: str) -> dict:
    """The figures of the JSON file ``path``, which must be a ``kind`` file of the version
    this biogait writes (:class:`ResultFileError` otherwise)."""
    version, _ = KINDS[kind]
    try:
        data = json.loads(Path(path).read_text(encoding="utf-8"))
    except (OSError, ValueError) as err:
        raise ResultFileError(f"{path}: not a readable JSON file ({err})") from None
    if not isinstance(data, dict):
        raise ResultFileError(f"{path}: not a biogait result file (not a JSON object)")
    if data.get("kind") != kind:
        raise ResultFileError(f"{path}: kind = {data.get('kind')!r}: expected {kind!r}")
    if data.get("schema_version") != version:
        raise ResultFileError(
            f"{path}: schema_version = {data.get('schema_version')!r}: this "
            f"biogait reads {kind} files of version {version}"
        )
    return data
