"""A custom objective term: the gait problem with one more term of one's own, here the
pelvis's angular speed squared (a calmer trunk), solved on a small mesh beside the default
problem.

    python -m biogait.examples.custom_term [--weight 0.05] [--mesh 20]

A :class:`~biogait.optimize.gait.terms.Term` is an integrand of one collocation point's
quantities (``PointQuantities``: the state, the torques, the forces, ...) with the key of
its weight; the problem's ``terms`` and ``weights`` take it, and every report lists it.
Prints the pelvis's RMS angular speed with and without the term.
"""

from __future__ import annotations

import argparse
import dataclasses

import numpy as np

from biogait.examples.small_mesh_gait import SmallGait, default_problem, solve_on_mesh
from biogait.optimize.gait.terms import TERMS, Term


def tilt_rate_term(tilt_index: int) -> Term:
    """(dθ/dt)², deg²/s², of the pelvis tilt θ (the model coordinate ``tilt_index``)."""
    return Term(
        "tilt_rate",
        "tilt_rate",
        "(deg/s)²",
        "the pelvis's angular speed squared",
        lambda p: (p.qd[tilt_index] * 180 / np.pi) ** 2,
    )


def tilt_rate_rms(gait: SmallGait) -> float:
    """The pelvis's RMS angular speed over the collocated cycle, deg/s."""
    model = gait.collocation.problem.model
    rate = gait.solution.states[model.n_coordinates + model.tilt_index]
    return float(np.degrees(np.sqrt(np.mean(rate[1:] ** 2))))


def with_and_without(weight: float = 0.05, mesh: int = 20) -> dict[str, SmallGait]:
    problem = default_problem()
    calmer = dataclasses.replace(
        problem,
        terms=(*TERMS, tilt_rate_term(problem.model.tilt_index)),
        weights={**problem.weights, "tilt_rate": weight},
    )
    return {"default": solve_on_mesh(problem, mesh), "tilt_rate": solve_on_mesh(calmer, mesh)}


def main(argv=None) -> dict[str, SmallGait]:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--weight", type=float, default=0.05, help="the term's (default 0.05)")
    parser.add_argument("--mesh", type=int, default=20, help="intervals (default 20)")
    args = parser.parse_args(argv)
    gaits = with_and_without(args.weight, args.mesh)
    for name, gait in gaits.items():
        print(
            f"{name:10s} {gait.solution.status}: pelvis {tilt_rate_rms(gait):.2f} deg/s RMS, "
            f"tracking {gait.figures['terms']['tracking']:.2f} deg²"
        )
    return gaits


if __name__ == "__main__":
    main()
