"""Every example script (biogait/examples/) runs, each through its ``main`` as ``python -m``
runs it, and does what its docstring says."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import biogait.examples
from biogait.optimize.controller_problem import MULTIPLIER_LIMIT

FOLDER = Path(biogait.examples.__file__).parent
ELSEWHERE = {"fmu_walk": "tests/test_fmu.py"}  # needs an exported FMU


def test_every_example_is_run_here():
    scripts = {p.stem for p in FOLDER.glob("*.py") if p.stem != "__init__"}
    here = {name[len("test_") :] for name in globals() if name.startswith("test_")}
    assert scripts - set(ELSEWHERE) <= here, scripts - set(ELSEWHERE) - here


def test_pushed_walk(capsys):
    from biogait.examples.pushed_walk import main

    results = main([])
    for mode, result in results.items():
        assert result.summary["status"] == "walked", mode
        assert result.summary["recovery_time"] is not None, mode
        assert result.push.force == 150.0
    assert "held: walked, recovered" in capsys.readouterr().out


def test_small_mesh_gait(capsys):
    from biogait.examples.small_mesh_gait import main

    gait = main(["--mesh", "20"])
    assert gait.solution.success and gait.collocation.mesh == 20
    stance = gait.figures["contact_pattern"]["stance"]
    assert 0.55 < stance["r"] < 0.72 and 0.55 < stance["l"] < 0.72
    assert "tracking" in capsys.readouterr().out


@pytest.mark.slow
def test_custom_term():
    """The term is in the problem's report, and it halves the pelvis's angular speed."""
    from biogait.examples.custom_term import main, tilt_rate_rms

    gaits = main(["--weight", "0.05", "--mesh", "20"])
    assert all(gait.solution.success for gait in gaits.values())
    assert "tilt_rate" in gaits["tilt_rate"].figures["terms"]
    assert "tilt_rate" not in gaits["default"].figures["terms"]
    assert tilt_rate_rms(gaits["tilt_rate"]) < 0.7 * tilt_rate_rms(gaits["default"])


def test_new_subject(model):
    from biogait.anthropometry import segment_table
    from biogait.examples.new_subject import main

    segments, walk = main(["--height", "1.80", "--mass", "80"])
    shipped = segment_table(model)
    assert walk.summary["status"] == "walked"
    assert segments["thigh"]["mass"] > shipped["thigh"]["mass"]
    assert segments["shank"]["length"] > shipped["shank"]["length"]


@pytest.mark.slow
def test_stability_analysis(capsys):
    from biogait.examples.stability_analysis import main

    orbits = main(["--controller", "robust"])
    for mode, orbit in orbits.items():
        assert orbit is not None and orbit.stable, mode
        assert np.abs(orbit.multipliers[0]) <= MULTIPLIER_LIMIT, mode
    assert capsys.readouterr().out.count("(stable)") == 2
