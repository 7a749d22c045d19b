"""The controller modes are a seam (controller/modes/): each module of the package is one
mode, found by file, the paper's held mode first."""

from __future__ import annotations

from pathlib import Path

import numpy as np

import biogait.controller.modes as modes
from biogait.controller.simulation import DEFAULT_STEPS, INTEGRATORS, MODES


def test_every_module_of_the_package_is_a_mode_and_the_papers_comes_first():
    files = sorted(p.stem for p in Path(modes.__file__).parent.glob("*.py") if p.stem != "__init__")
    assert sorted(modes.CONTROLLER_MODES) == files == ["continuous", "held"]
    assert MODES == ("held", "continuous") and MODES[0] == modes.PAPER_MODE
    assert INTEGRATORS == {"held": "Rodas3", "continuous": "RK4"}
    assert DEFAULT_STEPS == {"held": 1e-3, "continuous": 1e-3}


def test_each_mode_reads_the_reference_where_its_integrator_evaluates_the_law():
    """Held: once, at the update; continuous: at every RK4 stage of every substep."""
    held, continuous = (modes.CONTROLLER_MODES[name] for name in MODES)
    np.testing.assert_array_equal(held.offsets(1e-3, 2), [0.0])
    np.testing.assert_allclose(continuous.offsets(1e-3, 2), [0, 5e-4, 1e-3, 1.5e-3, 2e-3])
