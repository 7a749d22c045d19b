"""Result files of ``biogait optimize``, written into a folder atomically:
``controller.toml`` (loadable by ``biogait simulate --params``), ``solution.csv`` (the
collocated cycle at its points), ``metrics.json``, ``gait.png`` (the gait beside the data
and the human force) and, with ``--robust``, ``search.png`` (the controller search)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..atomic import signature_line
from ..controller.parameters import controller_path, write_controller
from ..provenance import provenance
from ..result_files import read_typed, write_typed


def write_optimize_result(out: Path, result, settings, inputs, argv: list[str]) -> None:
    """Write :func:`~.pipeline.optimize_gait`'s ``result`` into the existing folder ``out``
    (a :class:`~biogait.atomic.ResultFolder`'s scratch) with its provenance (the controller
    and weights files of ``settings``, ``argv`` the command line)."""
    out = Path(out)
    result.metrics["provenance"] = provenance(
        {"controller": controller_path(settings.params), "weights": settings.weights},
        inputs.model,
        step=result.problem.period / settings.mesh,
        mode="the gait alone (Radau collocation)",
        argv=argv,
    )
    write_controller(out / "controller.toml", result.controller, result.comments)
    write_solution_csv(out / "solution.csv", result)
    write_typed(out / "metrics.json", "optimization", result.metrics)
    from .gait.figures import gait_figure  # matplotlib: about a second

    gait_figure(out / "gait.png", result.collocation, result.solution)
    if result.search is not None:
        from .figures import search_figure

        search_figure(out / "search.png", result.metrics["controller_search"])


def read_optimize_metrics(out: Path) -> dict:
    """The figures :func:`write_optimize_result` wrote into ``out``'s metrics.json
    (:class:`~biogait.result_files.ResultFileError` if it holds others)."""
    return read_typed(Path(out) / "metrics.json", "optimization")


def write_solution_csv(path: Path, result) -> None:
    """The collocated cycle at its points: time, the states and the accelerations (SI
    units, angles in rad), one row a point (the start has no accelerations: empty)."""
    collocation, solution = result.collocation, result.solution
    model = result.problem.model
    names = (
        ["time [s]"]
        + [f"{c} [{_unit(model, c)}]" for c in model.coordinates]
        + [f"{c}_rate [{_unit(model, c)}/s]" for c in model.coordinates]
        + [f"{c}_acceleration [{_unit(model, c)}/s^2]" for c in model.coordinates]
    )
    accelerations = np.hstack([np.full((model.n_coordinates, 1), np.nan), solution.accelerations])
    table = np.vstack([collocation.times, solution.states, accelerations]).T
    lines = [signature_line(), ",".join(names)]
    lines += [",".join("" if np.isnan(v) else f"{v:.10g}" for v in row) for row in table]
    path.write_text("\n".join(lines) + "\n")


def _unit(model, name: str) -> str:
    """A coordinate's unit: m for the base's translations, rad for every angle."""
    base = model.manifest["base"]
    return "m" if name in (base["x"], base["y"]) else "rad"
