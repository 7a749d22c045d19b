"""The gait collocation on a small mesh: the problem (model, human data, weights) apart
from its transcription (Radau collocation on ``mesh`` intervals), solved by Ipopt from the
baseline controller's walk, in a few seconds.

    python -m biogait.examples.small_mesh_gait [--mesh 20]

Prints the objective's terms and the right and left stance fractions. ``biogait optimize``
runs the same problem on 50 intervals, then derives the controller's reference from it.
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass

from biogait.optimize.gait.problem import GaitProblem
from biogait.optimize.gait.report import gait_figures
from biogait.optimize.gait.solve import GaitSolution, quiet_solve
from biogait.optimize.gait.transcription import GaitCollocation
from biogait.optimize.pipeline import OptimizeSettings, gait_guess, load_inputs


@dataclass
class SmallGait:
    collocation: GaitCollocation
    solution: GaitSolution
    figures: dict  # what metrics.json's "gait" holds: terms, contact pattern, ...


def solve_on_mesh(problem: GaitProblem, mesh: int = 20) -> SmallGait:
    """``problem`` collocated on ``mesh`` intervals and solved from the baseline's walk."""
    settings = OptimizeSettings(mesh=mesh)
    inputs = load_inputs(settings)
    collocation = GaitCollocation(problem, mesh)
    guess, _ = gait_guess(collocation, inputs, settings)
    solution, _ = quiet_solve(collocation, guess, settings.ipopt_options())
    return SmallGait(
        collocation, solution, gait_figures(collocation, solution.scaled, solution.smoothing)
    )


def default_problem() -> GaitProblem:
    """``biogait optimize``'s problem: the shipped model, the human data and weights."""
    inputs = load_inputs(OptimizeSettings())
    return GaitProblem(inputs.model, inputs.data, weights=inputs.weights)


def main(argv=None) -> SmallGait:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--mesh", type=int, default=20, help="intervals (default 20)")
    args = parser.parse_args(argv)
    gait = solve_on_mesh(default_problem(), args.mesh)
    print(f"Ipopt: {gait.solution.status} in {gait.solution.iterations} iterations")
    for name, value in gait.figures["terms"].items():
        print(f"  {name:10s} {value:10.4g}")
    stance = gait.figures["contact_pattern"]["stance"]
    print(f"stance: right {100 * stance['r']:.0f} %, left {100 * stance['l']:.0f} %")
    return gait


if __name__ == "__main__":
    main()
