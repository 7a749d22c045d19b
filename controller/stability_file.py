"""``biogait stability --out FILE.json``: the periodic orbits' Floquet multipliers and the
gait sensitivity norms as a typed result file (:mod:`biogait.result_files`, kind
"stability"), its writer and reader."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..result_files import read_typed, write_typed
from .stability import PeriodicOrbit


def stability_figures(orbits: dict[str, PeriodicOrbit], norms: dict[float, float]) -> dict:
    """JSON-ready figures of each mode's orbit (its period in cycles, Newton's iterations
    and residual, the multipliers as [real, imaginary] by decreasing modulus, the largest
    modulus and its per-cycle rate) and the gait sensitivity norm (per N) of a push at each
    onset (s into the cycle; continuous mode's)."""
    return {
        "modes": {
            mode: {
                "cycles": orbit.cycles,
                "newton_iterations": orbit.iterations,
                "residual": orbit.residual,
                "multipliers": [[float(m.real), float(m.imag)] for m in orbit.multipliers],
                "largest_multiplier": float(np.abs(orbit.multipliers[0])),
                "largest_per_cycle": orbit.largest_per_cycle,
                "stable": orbit.stable,
            }
            for mode, orbit in orbits.items()
        },
        "gait_sensitivity_norm": [
            {"onset": onset, "per_newton": norm} for onset, norm in norms.items()
        ],
    }


def write_stability(path: Path, figures: dict, provenance: dict) -> None:
    """The "stability" file ``path``: :func:`stability_figures` and the provenance."""
    write_typed(path, "stability", {**figures, "provenance": provenance})


def read_stability(path: Path) -> dict:
    """The figures :func:`write_stability` wrote (:class:`~biogait.result_files.
    ResultFileError` if ``path`` holds others)."""
    return read_typed(path, "stability")
