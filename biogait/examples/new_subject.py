"""A new subject: the model's segments for a subject of given height and mass (de Leva's
table), and the baseline controller walking that subject.

    python -m biogait.examples.new_subject [--height 1.80] [--mass 80]

Every workflow takes the subject's model in place of the shipped one (``biogait simulate
--subject height=1.80,mass=80`` runs this walk; ``biogait optimize --subject ...`` its gait).
Prints the segments beside the shipped subject's and the walk's outcome.
"""

from __future__ import annotations

import argparse

from biogait.anthropometry import Subject, segment_table, subject_model
from biogait.controller.evaluation import SimulationResult, simulate_controller
from biogait.controller.parameters import BASELINE, load_controller
from biogait.controller.reference import model_gait
from biogait.controller.simulation import for_subject, tracked_reference_and_start
from biogait.model import load


def walk_subject(subject: Subject, cycles: float = 4) -> tuple[dict, SimulationResult]:
    """(the subject's segment table, the baseline controller's walk of ``cycles`` cycles)."""
    model = subject_model(load(), subject)
    controller = load_controller(BASELINE, model)
    reference, x0, start_from = tracked_reference_and_start(model, controller)
    x0 = for_subject(model, controller, start_from, x0, subject)  # settled onto the ground
    walk = simulate_controller(model, controller, reference, x0, cycles, model_gait(model))
    return segment_table(model), walk


def main(argv=None) -> tuple[dict, SimulationResult]:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--height", type=float, default=1.80, help="m (default 1.80)")
    parser.add_argument("--mass", type=float, default=80.0, help="kg (default 80)")
    args = parser.parse_args(argv)
    segments, walk = walk_subject(Subject(args.height, args.mass))
    shipped = segment_table(load())
    print("segment   mass kg (shipped)   length m (shipped)")
    for name, row in segments.items():
        print(
            f"{name:8s} {row['mass']:7.2f} ({shipped[name]['mass']:5.2f})"
            f"   {row['length']:7.3f} ({shipped[name]['length']:5.3f})"
        )
    summary = walk.summary
    print(f"baseline controller: {summary['status']}, mean speed {summary['mean_speed']:.3f} m/s")
    return segments, walk


if __name__ == "__main__":
    main()
