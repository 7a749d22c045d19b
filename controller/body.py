"""A model's body mass and weight, and the forces its feet take along a run: the units of
every per-kilogram and body-weight figure."""

from __future__ import annotations

from ..legs import foot_spheres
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
    gravity = model.default_parameters[model.parameter_names.index("gravity")]
    return body_mass(model) * float(gravity)


def foot_forces(model: GeneratedModel, run: dict, side: str):
    """(fx, fy) of one foot's contact spheres summed along a run, N, ground frame."""
    _, rows = foot_spheres(model, side)
    return (
        run["f"][[3 * i for i in rows]].sum(axis=0),
        run["f"][[3 * i + 1 for i in rows]].sum(axis=0),
    )
