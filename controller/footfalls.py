"""Where a walk puts its feet, and where its body is headed when it does: the footfalls of
a run, to read what a push does to foot placement.

At each heel strike (the end of a foot's swing, :func:`.contact_pattern.swings`):

- ``step`` (m): the new heel sphere's forward position less the other foot's heel sphere's
  at that foot's last strike (the step length; two steps make a stride);
- ``speed`` (m/s): the forward speed of the centre of mass;
- ``xcom_ahead`` (m): the extrapolated centre of mass ξ = x_com + v_com / ω0 less the new
  heel's position, with ω0 = √(g / l), l the unpushed run's mean COM height above the ground
  (Hof, Gazendam & Sinke 2005, J Biomech 38:1–8). ξ is the point over which the body, as an
  inverted pendulum of that length, would come to rest: a foot put down at ξ stops the body
  in one step, and the farther ξ lies ahead of the new heel, the more the body must be
  slowed over the steps that follow. On level walking ξ lies some 0.1 m ahead of the heel
  at every strike.

Positions are along the ground frame's x (forward positive).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from ..legs import SIDES, foot_spheres
from ..model import GeneratedModel
from .body import foot_forces, gravity
from .contact_pattern import STANCE_LOAD, swings


@dataclass(frozen=True)
class Footfall:
    """One heel strike (module docstring): time (s), side ("r" or "l"), step (m), COM
    speed (m/s), ξ ahead of the new heel (m)."""

    time: float
    side: str
    step: float
    speed: float
    xcom_ahead: float

    def as_dict(self) -> dict:
        return asdict(self)


def _at_columns(model: GeneratedModel, function: str, run: dict, columns) -> list[np.ndarray]:
    """The generated ``function``'s outputs at the states of ``columns`` of ``run`` (default
    parameters), each sample's output side by side."""
    n, x = model.n_coordinates, run["x"][:, columns]
    parameters = np.tile(np.reshape(model.default_parameters, (-1, 1)), (1, len(columns)))
    return [np.array(out) for out in model[function].map(len(columns))(x[:n], x[n:], parameters)]


def pendulum_frequency(model: GeneratedModel, nominal: dict, period: float) -> float:
    """ω0 (1/s) of an unpushed run: √(g / its mean COM height (m) after the first
    ``period`` s, or over all of it if it is no longer)."""
    keep = nominal["t"] >= period
    keep = keep if keep.any() else np.ones_like(keep)
    height = _at_columns(model, "com", nominal, np.flatnonzero(keep))[0][1].mean()
    return float(np.sqrt(gravity(model) / height))


def footfalls(model: GeneratedModel, run: dict, omega0: float, after: float = 0.0):
    """The heel strikes of ``run`` (ClosedLoop.run's arrays) at or after ``after`` s that
    follow a strike of the other foot, in time order (:class:`Footfall`), ξ with ``omega0``
    (1/s)."""
    t = run["t"]
    strikes = sorted(
        (end, side)
        for side in SIDES
        for _, end in swings(foot_forces(model, run, side)[1] > STANCE_LOAD, t)
    )
    if not strikes:
        return []
    columns = [k for k, _ in strikes]
    position, velocity = _at_columns(model, "com", run, columns)
    points = _at_columns(model, "points", run, columns)[0]  # 2 × (strikes · points)
    forward = points[0].reshape(len(columns), -1)
    heel_x = {side: forward[:, foot_spheres(model, side)[0]] for side in SIDES}
    result, last_heel = [], {}
    for i, (k, side) in enumerate(strikes):
        other = SIDES[1 - SIDES.index(side)]
        if other in last_heel and t[k] >= after:
            xi = position[0, i] + velocity[0, i] / omega0
            result.append(
                Footfall(
                    float(t[k]),
                    side,
                    float(heel_x[side][i] - last_heel[other]),
                    float(velocity[0, i]),
                    float(xi - heel_x[side][i]),
                )
            )
        last_heel[side] = heel_x[side][i]
    return result
