"""Store today's default gait optimum for tests/test_gait_optimum.py: Ipopt's z̃ at the end of
the default solve (``biogait optimize``'s problem, mesh and guess) with its multipliers, as
text: ``python tests/store_gait_optimum.py`` (about 20 s)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from biogait.optimize.gait.problem import GaitProblem
from biogait.optimize.gait.solve import solve_gait
from biogait.optimize.gait.transcription import GaitCollocation
from biogait.optimize.pipeline import OptimizeSettings, gait_guess, load_inputs

STORED = Path(__file__).resolve().parent / "data" / "gait_optimum.csv"


def default_collocation() -> tuple[GaitCollocation, OptimizeSettings]:
    """The default problem's collocation (the command's settings)."""
    settings = OptimizeSettings()
    inputs = load_inputs(settings)
    problem = GaitProblem(inputs.model, inputs.data, settings.ground, inputs.weights)
    return GaitCollocation(problem, settings.mesh), settings


def stored_exact_gait():
    """The exact gait (controller/exact_gait.py) of the stored optimum, as ``biogait
    optimize`` derives it: the joints' spline through the collocated joints at the derived
    reference's knots, the base's periodic response from the collocated start."""
    from biogait.controller.derived_reference import knot_count
    from biogait.controller.exact_gait import exact_gait
    from biogait.controller.parameters import controller_path, load_controller
    from biogait.controller.reference import SplineGait

    table = np.loadtxt(STORED, delimiter=",")
    collocation, _ = default_collocation()
    states, _ = collocation.unpack(table[: collocation.layout.size, 0])
    model, period = collocation.problem.model, collocation.problem.period
    knots = knot_count(period)
    collocated = collocation.interpolate(states, np.arange(knots) * period / knots)
    joints = SplineGait.through(model.actuated, collocated[model.actuated_index], period)
    baseline = load_controller(controller_path("baseline"), model)
    return exact_gait(model, joints, states[:, 0], baseline)


def main() -> None:
    collocation, settings = default_collocation()
    guess, _ = gait_guess(collocation, load_inputs(settings), settings)
    solution = solve_gait(collocation, guess, progress=print)
    assert solution.success, solution.status
    lam_g, lam_x = solution.multipliers
    width = max(len(solution.scaled), len(lam_g))
    table = np.full((width, 3), np.nan)
    table[: len(solution.scaled), 0], table[: len(lam_x), 1] = solution.scaled, lam_x
    table[: len(lam_g), 2] = lam_g
    header = (
        "written by tests/store_gait_optimum.py: the default gait optimum, "
        f"{solution.status} in {solution.iterations} iterations at smoothing "
        f"{solution.smoothing:g} W\nz_scaled,lam_x,lam_g"
    )
    np.savetxt(STORED, table, delimiter=",", header=header, fmt="%.17g")
    print(f"written {STORED}")


if __name__ == "__main__":
    main()
