"""The default solve's optimum is a regression point: the decision vector and multipliers it
ended at (tests/data/default_optimum.csv, written by tests/store_default_optimum.py) are a
KKT point of today's default NLP, and J there is the stored J. A change to the objective,
the constraints, their bounds, the dynamics or the generated model moves the residuals
off zero; the last test shows that a 10 % change of one weight does."""

from __future__ import annotations

import re
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from biogait.optimize.kkt import kkt_residual
from biogait.optimize.pipeline import OptimizeSettings, load_inputs, nominal_problem
from biogait.optimize.problem import GaitProblem
from biogait.optimize.solve import DEFAULT_OPTIONS

STORED_OPTIMUM = Path(__file__).parent / "data" / "default_optimum.csv"
# The stored point: stationarity 2.8e-6 of the objective's gradient; complementarity
# 3.5e-4, at an inactive held-torque bound row 1,196 s⁻¹ from its bound with a barrier
# multiplier of 2.9e-7 (the final barrier parameter's order)
STATIONARITY = 1e-5
COMPLEMENTARITY = 1e-3


def stored_optimum():
    """(z, λ_g, λ_x, J) of the stored file."""
    lines = STORED_OPTIMUM.read_text().splitlines()
    objective = float(re.search(r"J = ([0-9.e+-]+)", lines[0]).group(1))
    variables = [line.split(",") for line in lines[2:] if line.startswith("variable,")]
    constraints = [line.split(",") for line in lines[2:] if line.startswith("constraint,")]
    z = np.array([float(row[2]) for row in variables])
    lam_x = np.array([float(row[3]) for row in variables])
    lam_g = np.array([float(row[3]) for row in constraints])
    return z, lam_g, lam_x, objective


@pytest.fixture(scope="module")
def default_problem():
    settings = OptimizeSettings()
    return nominal_problem(settings, load_inputs(settings))


def test_the_stored_default_optimum_is_a_kkt_point_of_todays_nlp(default_problem):
    z, lam_g, lam_x, objective = stored_optimum()
    residual = kkt_residual(default_problem, z, lam_g, lam_x)
    assert residual.infeasibility < DEFAULT_OPTIONS["ipopt.constr_viol_tol"]
    assert residual.stationarity < STATIONARITY
    assert residual.complementarity < COMPLEMENTARITY
    assert residual.objective == pytest.approx(objective, rel=1e-9)
    assert residual.objective <= 16.6  # the bar for the default solve


def test_the_residual_sees_a_changed_objective(default_problem):
    z, lam_g, lam_x, _ = stored_optimum()
    base = default_problem
    heavier = GaitProblem(base.model, base.data, mesh=base.mesh,
                          weights=replace(base.weights, energy=1.1 * base.weights.energy),
                          point_functions=base.point_functions, prior=base.prior)
    assert kkt_residual(heavier, z, lam_g, lam_x).stationarity > 100 * STATIONARITY


def test_a_point_of_another_size_is_refused(default_problem):
    z, lam_g, lam_x, _ = stored_optimum()
    with pytest.raises(ValueError, match="this problem has"):
        kkt_residual(default_problem, z[:-1], lam_g, lam_x[:-1])
