"""Result files of an optimization, written into a folder atomically: ``controller.toml``
(loadable by ``biogait simulate --params``), ``solution.csv`` (the collocated cycle),
``metrics.json`` and ``bdc_phases.png`` (the paper's Fig. 3)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.figure import Figure  # no pyplot: no backend to choose, no global state

from ..controller.parameters import PHASES, write_controller
from ..controller.results import write_trajectory_csv
from ..provenance import write_json
from .problem import GaitProblem
from .solve import Solution, collocated_outputs


def bdc_figure(path: Path, problem: GaitProblem, solution: Solution, P_u, phase):
    joints = problem.model.actuated
    fig = Figure(figsize=(12, 4.5))
    bars, pu = fig.subplots(1, 2)
    width = 0.8 / len(joints)
    for i, joint in enumerate(joints):
        bars.bar(np.arange(len(PHASES)) + (i - len(joints) / 2 + 0.5) * width,
                 solution.controller.bdc[i], width, label=joint)
    bars.set_xticks(range(len(PHASES)), [p.replace("_", " ") for p in PHASES])
    bars.set_xlabel("gait phase of the right leg")
    bars.set_ylabel("balance distribution coefficient")
    bars.set_ylim(0, 1)
    bars.legend(fontsize=7)
    bars.set_title("optimal BDCs by gait phase of the right leg")
    percent = 100 * solution.times / problem.period
    pu.plot(percent, np.rad2deg(P_u.ravel()), "k", lw=1.0, label="P_u")
    dominant = np.argmax(phase, axis=0)
    for j, name in enumerate(PHASES):
        pu.fill_between(percent, 0, 1, where=dominant == j, alpha=0.15, step="mid",
                        transform=pu.get_xaxis_transform(), label=name.replace("_", " "))
    pu.set_xlabel("gait cycle (%)")
    pu.set_ylabel("P_u (deg/s²)")
    pu.set_title("P_u over the collocated cycle, phases shaded")
    pu.legend(fontsize=7)
    fig.suptitle(f"controller optimized by collocation (continuous torques), J = "
                 f"{solution.objective:.4g}")
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def write_optimization(out: Path, problem: GaitProblem, solution: Solution, metrics: dict,
                       comments: list[str]):
    """Write the four result files into the existing folder ``out`` (a
    :class:`~biogait.atomic.ResultFolder`'s scratch)."""
    model, out = problem.model, Path(out)
    write_controller(out / "controller.toml", solution.controller, comments)
    tau, f, P_u, phase = collocated_outputs(problem, solution)
    write_trajectory_csv(out / "solution.csv", model, solution.times, solution.states,
                         tau, f, P_u, phase)
    write_json(out / "metrics.json", metrics)
    bdc_figure(out / "bdc_phases.png", problem, solution, P_u, phase)


def write_optimize_result(out: Path, result, settings, inputs, argv: list[str]):
    """Write :func:`~.pipeline.co_optimize`'s ``result`` into the existing folder ``out``
    with its provenance (the start controller, gains and weights files of ``settings``,
    ``argv`` the command line that asked for it)."""
    from ..controller.parameters import controller_path
    from ..provenance import provenance

    gains = controller_path(settings.gains) if settings.gains else None
    result.metrics["provenance"] = provenance(
        {"controller": controller_path(settings.params), "gains": gains,
         "weights": settings.weights}, inputs.model, step=inputs.data.period / settings.mesh,
        mode="continuous (Radau collocation)", argv=argv)
    write_optimization(out, result.problem, result.solution, result.metrics, result.comments)
