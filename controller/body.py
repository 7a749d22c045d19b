"""A model's body mass and weight, and the forces its feet take along a run: the units of
every per-kilogram and body-weight figure."""

from __future__ import annotations

import numpy as np

from ..legs import SIDES, foot_spheres
from ..model import GeneratedModel


def body_mass(model: GeneratedModel) -> float:
    """kg: the sum of the model's segment masses (default parameters)."""
    return float(
        sum(
            value
            for name, value in zip(model.parameter_names, model.default_parameters)
            if name.endswith(".mass")
        )
    )


def body_weight(model: GeneratedModel) -> float:
    """N: the body mass times the model file's gravity (default parameters), the unit of
    body weights (BW) and of the cost of transport's denominator."""
    return body_mass(model) * gravity(model)


def gravity(model: GeneratedModel) -> float:
    """m/s²: the model file's gravity (default parameters)."""
    return float(model.default_parameters[model.parameter_names.index("gravity")])


def foot_forces(model: GeneratedModel, run: dict, side: str):
    """(fx, fy) of one foot's contact spheres summed along a run, N, ground frame."""
    _, rows = foot_spheres(model, side)
    return (
        run["f"][[3 * i for i in rows]].sum(axis=0),
        run["f"][[3 * i + 1 for i in rows]].sum(axis=0),
    )


def peak_loads(model: GeneratedModel, run: dict) -> tuple[float, float]:
    """The largest vertical force on either foot (BW) and the largest |joint moment| (N m
    per kg of body mass) along a run (ClosedLoop.run's arrays; 0 for an empty run)."""
    if not run["t"].size:
        return 0.0, 0.0
    vertical = max(float(foot_forces(model, run, side)[1].max()) for side in SIDES)
    moment = float(np.abs(run["tau"]).max())
    return vertical / body_weight(model), moment / body_mass(model)
