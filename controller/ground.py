"""The ground the feet meet: level, a constant slope, or a step.

A ground model gives, for a horizontal position x (m, ground frame, + forward), the height
of its surface below x (m, + up) and the surface's upward unit normal there; the contact
law (:mod:`biogait.contact`) measures a sphere's indentation from the tangent plane below its
centre. Every method works on numbers, SX and MX alike.

* :class:`LevelGround`: height 0 (the data's and every shipped controller's ground).
* :class:`Slope`: a plane through the origin rising at ``angle`` (+ uphill when walking
  forward). Exact: the indentation is the sphere's distance to the plane.
* :class:`Step`: level until ``at``, then ``rise`` higher (+ a step up, − a step down). The
  edge is smoothed over :data:`STEP_EDGE` by a tanh, and the normal is taken straight up:
  a sphere meets the height below its centre, and the riser is not a wall.

On the command line a ground is written ``level``, ``slope:DEG`` or ``step:RISE@X``
(:func:`parse_ground`), e.g. ``slope:5`` or ``step:-0.02@3.0``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca

from .limits import MAX_POSITION

MAX_SLOPE = 30.0  # deg, the steepest slope accepted: well beyond walkable ramps (ADA: 4.8°)
MAX_RISE = 0.2  # m, the highest step accepted, up or down
STEP_EDGE = 0.002  # m, the half-width of a step's smoothed edge
MAX_WALKING_SPEED = 3.0  # m/s, faster than any walk: a run of T s reaches at most 3 T m


def reach_problem(ground: GroundModel, duration: float) -> str | None:
    """Why a run of ``duration`` s cannot meet ``ground``'s step (None if it can, or the
    ground has none): the step lies beyond what the walker reaches, MAX_WALKING_SPEED ×
    ``duration`` forward."""
    at = getattr(ground, "at", None)
    reach = MAX_WALKING_SPEED * duration
    if at is None or at <= reach:
        return None
    return (
        f"the step at {at:g} m lies beyond the run's reach ({reach:g} m in "
        f"{duration:g} s at {MAX_WALKING_SPEED:g} m/s); move it nearer or simulate more "
        "--cycles"
    )


class GroundError(ValueError):
    """A ground specification that is not one (the message names it and says why)."""


class GroundModel:
    """What every ground gives: ``surface(x)``, (height m, upward unit normal) of the
    surface below horizontal position x; ``spec``, its command-line specification (it
    parses back to the same ground); ``periodic``, whether a gait on it can repeat (the
    same surface a step length on, raised by ``grade`` × that length: level ground and
    slopes, which give ``grade(x)``, dh/dx)."""

    periodic = True

    def height_at(self, x):
        """The surface's height below x (m)."""
        return self.surface(x)[0]


@dataclass(frozen=True)
class LevelGround(GroundModel):
    """Ground at height 0."""

    def surface(self, x):
        return 0.0, (0.0, 1.0)

    def grade(self, x):
        return 0.0

    @property
    def spec(self) -> str:
        return "level"


@dataclass(frozen=True)
class Slope(GroundModel):
    """A plane through the origin at ``angle`` (deg, + rising forward)."""

    angle: float

    def surface(self, x):
        a = math.radians(self.angle)
        return math.tan(a) * x, (-math.sin(a), math.cos(a))

    def grade(self, x):
        return math.tan(math.radians(self.angle))

    @property
    def spec(self) -> str:
        return f"slope:{_text(self.angle)}"


@dataclass(frozen=True)
class Step(GroundModel):
    """Level ground that is ``rise`` m higher (+ up, − down) from ``at`` m forward on."""

    periodic = False

    rise: float
    at: float

    def surface(self, x):
        return self.rise * (0.5 + 0.5 * ca.tanh((x - self.at) / STEP_EDGE)), (0.0, 1.0)

    @property
    def spec(self) -> str:
        return f"step:{_text(self.rise)}@{_text(self.at)}"


LEVEL = LevelGround()


def _text(value: float) -> str:
    """A number as short as prints back exactly."""
    short = f"{value:g}"
    return short if float(short) == value else repr(float(value))


def _finite(text: str, what: str, spec: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise GroundError(f"ground {spec!r}: {what} {text!r} is not a number") from None
    if not math.isfinite(value):
        raise GroundError(f"ground {spec!r}: {what} {text!r} is not finite")
    return value


def parse_ground(spec: str) -> GroundModel:
    """The ground of a specification ``level``, ``slope:DEG`` (|DEG| ≤ MAX_SLOPE) or
    ``step:RISE@X`` (RISE m, |RISE| ≤ MAX_RISE; X m forward, |X| ≤ MAX_POSITION);
    GroundError otherwise."""
    kind, _, value = spec.strip().partition(":")
    if kind == "level" and not value:
        return LEVEL
    if kind == "slope" and value:
        angle = _finite(value, "the angle", spec)
        if abs(angle) > MAX_SLOPE:
            raise GroundError(
                f"ground {spec!r}: the angle {angle:g} deg is outside "
                f"[-{MAX_SLOPE:g}, {MAX_SLOPE:g}]"
            )
        return Slope(angle)
    if kind == "step" and "@" in value:
        rise_text, _, at_text = value.partition("@")
        rise, at = _finite(rise_text, "the rise", spec), _finite(at_text, "the position", spec)
        if abs(rise) > MAX_RISE:
            raise GroundError(
                f"ground {spec!r}: the rise {rise:g} m is outside [-{MAX_RISE:g}, {MAX_RISE:g}]"
            )
        if abs(at) > MAX_POSITION:
            raise GroundError(
                f"ground {spec!r}: the position {at:g} m is outside "
                f"[-{MAX_POSITION:g}, {MAX_POSITION:g}]"
            )
        return Step(rise, at)
    raise GroundError(
        f"ground {spec!r}: expected 'level', 'slope:DEG' or 'step:RISE@X' "
        "(e.g. slope:5, step:-0.02@3.0)"
    )
