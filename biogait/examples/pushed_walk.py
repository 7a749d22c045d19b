"""A pushed walk: the shipped ``robust`` controller pushed forward at 1.5 s for 0.2 s, in
both controller modes, judged as ``biogait simulate`` judges a run.

    python -m biogait.examples.pushed_walk [--force 150] [--controller robust]

Prints, per mode, whether it walked and how long it took to recover (the tilt and speed
back in the unpushed run's bands).
"""

from __future__ import annotations

import argparse

from biogait.controller.evaluation import SimulationResult, simulate_controller
from biogait.controller.parameters import controller_path, load_controller
from biogait.controller.reference import model_gait
from biogait.controller.simulation import MODES, Push, tracked_reference_and_start
from biogait.model import load


def pushed_walk(force: float = 150.0, controller: str = "robust", cycles: float = 6):
    """{mode: SimulationResult} of ``cycles`` gait cycles under a ``force`` N push."""
    model = load()
    params = load_controller(controller_path(controller), model)
    reference, x0, _ = tracked_reference_and_start(model, params)
    data = model_gait(model)  # the human data the run is judged against
    return {
        mode: simulate_controller(
            model, params, reference, x0, cycles, data, mode, Push(force, 1.5, 0.2)
        )
        for mode in MODES
    }


def main(argv=None) -> dict[str, SimulationResult]:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--force", type=float, default=150.0, help="N, + forward (default 150)")
    parser.add_argument("--controller", default="robust", help="default robust")
    args = parser.parse_args(argv)
    results = pushed_walk(args.force, args.controller)
    for mode, result in results.items():
        summary = result.summary
        recovery = summary["recovery_time"]
        print(
            f"{mode}: {summary['status']}"
            + (f", recovered {recovery:.2f} s after the push" if recovery is not None else "")
        )
    return results


if __name__ == "__main__":
    main()
