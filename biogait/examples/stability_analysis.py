"""A stability analysis: the periodic gait of a controller found by Newton's method on the
one-cycle map, and its Floquet multipliers, in both controller modes.

    python -m biogait.examples.stability_analysis [--controller robust]

A multiplier's modulus is how much a perturbation along its direction grows per gait cycle:
all below 1, the gait is stable; the largest is how fast it recovers. ``biogait stability``
prints the same, with the gait sensitivity norm of pushes.
"""

from __future__ import annotations

import argparse

import numpy as np

from biogait.controller.parameters import controller_path, load_controller
from biogait.controller.simulation import MODES
from biogait.controller.stability import PeriodicOrbit
from biogait.controller.stability_analysis import analyse_stability
from biogait.model import load


def orbits(controller: str = "robust") -> dict[str, PeriodicOrbit | None]:
    """{mode: the periodic orbit (None if Newton found none)} of the shipped ``controller``."""
    model = load()
    return analyse_stability(
        model, load_controller(controller_path(controller), model), MODES
    ).orbits


def main(argv=None) -> dict[str, PeriodicOrbit | None]:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--controller", default="robust", help="default robust")
    args = parser.parse_args(argv)
    found = orbits(args.controller)
    for mode, orbit in found.items():
        if orbit is None:
            print(f"{mode}: no periodic orbit")
            continue
        moduli = ", ".join(f"{m:.3f}" for m in np.abs(orbit.multipliers[:3]))
        print(
            f"{mode}: period-{orbit.cycles} orbit in {orbit.iterations} Newton steps; "
            f"largest multipliers |λ| {moduli} ({'stable' if orbit.stable else 'unstable'})"
        )
    return found


if __name__ == "__main__":
    main()
