"""Contact laws: a sphere of the model against the ground, one law per module here.

A model file's ``[contact]`` table names its law (``law = "NAME"``, by default
:data:`DEFAULT_LAW`) and gives that law's constants; the generated manifest carries both,
and every contact sphere of the model (a point with a radius) meets the ground by that law,
in the simulation, the collocation, the FMU and the reports alike.

A law is a module of this package that defines ``LAW``, a :class:`ContactLaw`: its name (the
module's), its constants (the model file's keys, each with its unit), which of them must be
positive, the OpenSim force that is the same law (its properties named as the constants;
None where OpenSim has none) and the law itself, ``sphere``. A new law is one new module:
the model file reader and the simulation find it here (:data:`CONTACT_LAWS`).

The laws import CasADi only when they are evaluated: the model file reader, which the OpenSim
worker uses, reads their constants, and that process cannot load CasADi.

Frames: the ground frame, x forward, y up; a wrench is (fx, fy, mz) about the sphere's
centre (N, N, N m), the named point of the model, so it enters the generated
``forward_dynamics`` directly through the point's Jacobian.
"""

from __future__ import annotations

import importlib
import pkgutil
from collections.abc import Callable
from dataclasses import dataclass

DEFAULT_LAW = "hunt_crossley"  # a [contact] table without a ``law`` key


@dataclass(frozen=True)
class SphereContact:
    """What a law gives for one sphere (ground frame): the wrench (fx, fy, mz) about the
    sphere centre (N, N m), the normal force F_N (N) and the slip velocity v_t of the
    contact point along the ground (vx, vy, m/s). The friction dissipates −(f · v_t) ≥ 0
    watts."""

    fx: object
    fy: object
    mz: object
    normal: object
    slip_x: object
    slip_y: object

    @property
    def wrench(self) -> tuple:
        return self.fx, self.fy, self.mz

    @property
    def friction_power(self):
        """W dissipated by friction: the tangential force against the slip velocity."""
        return -(self.fx * self.slip_x + self.fy * self.slip_y)


@dataclass(frozen=True)
class ContactPoint:
    """Where a sphere meets the ground (ground frame): the ``indentation`` δ = R − (c − g)·n
    (m; g the ground point below the centre c, n = (nx, ny) the ground's upward unit normal
    there), the lever (rx, ry) from the centre to the contact point (m), the speed
    ``v_normal`` of that point into the ground (m/s) and its velocity (vtx, vty) along the
    ground (m/s)."""

    indentation: object
    nx: object
    ny: object
    rx: object
    ry: object
    v_normal: object
    vtx: object
    vty: object

    def contact(self, normal, friction, slip) -> SphereContact:
        """The :class:`SphereContact` of a normal force (N, along n) and a friction force of
        magnitude ``friction`` (N) against the slip direction (vtx, vty) / ``slip`` (``slip``
        the slip speed, m/s, as the law regularizes it), both at the contact point."""
        fx = normal * self.nx - friction * self.vtx / slip
        fy = normal * self.ny - friction * self.vty / slip
        return SphereContact(fx, fy, self.rx * fy - self.ry * fx, normal, self.vtx, self.vty)


def contact_point(center, velocity, omega, radius, ground, lever) -> ContactPoint:
    """The :class:`ContactPoint` of a sphere of ``radius`` (m) centred at ``center`` (m)
    moving at ``velocity`` (m/s) on a body turning at ``omega`` (rad/s) against ``ground``,
    its contact point ``lever(δ)`` (m) from the centre along −n."""
    height, (nx, ny) = ground.surface(center[0])
    indentation = radius - (center[1] - height) * ny  # distance to the tangent plane
    outward = -lever(indentation)  # along n, from the centre to the contact point
    rx, ry = outward * nx, outward * ny
    vpx, vpy = velocity[0] - omega * ry, velocity[1] + omega * rx
    v_normal = -(vpx * nx + vpy * ny)
    return ContactPoint(
        indentation, nx, ny, rx, ry, v_normal, vpx + v_normal * nx, vpy + v_normal * ny
    )


@dataclass(frozen=True)
class ContactLaw:
    """One contact law. ``sphere(center, velocity, omega, radius, constants, ground)`` is
    the :class:`SphereContact` of a sphere of ``radius`` (m) whose centre is at ``center``
    (m) moving at ``velocity`` (m/s), on a body turning at ``omega`` (rad/s,
    counter-clockwise), against ``ground`` (anything with ``surface(x) → (height, (nx,
    ny))``, the ground's height below x and its upward unit normal; controller/ground.py),
    for numbers, SX and MX alike. ``constants`` maps each name of ``constants`` (here: name
    → unit) to its value."""

    name: str
    constants: dict[str, str]
    positive: frozenset[str]
    sphere: Callable[..., SphereContact]
    opensim_force: str | None = None


def _discovered() -> dict[str, ContactLaw]:
    """Every module of this package's ``LAW``, by name."""
    laws = {}
    for found in pkgutil.iter_modules(__path__):
        law = importlib.import_module(f"{__name__}.{found.name}").LAW
        assert law.name == found.name, f"{found.name}.LAW is named {law.name!r}"
        laws[law.name] = law
    return dict(sorted(laws.items()))


CONTACT_LAWS = _discovered()


def model_contact(manifest: dict) -> tuple[ContactLaw, dict[str, float]]:
    """A generated model's contact law and its constants, from its manifest."""
    contact = manifest["contact"]
    law = CONTACT_LAWS[contact["law"]]
    return law, {k: contact[k] for k in law.constants}


def sphere_wrench_function(law: ContactLaw, constants: dict, ground):
    """``law``'s wrench on one sphere as a CasADi function (center[2], velocity[2], omega,
    radius) → wrench[3] against ``ground``, built once."""
    import casadi as ca

    center, velocity = ca.SX.sym("center", 2), ca.SX.sym("velocity", 2)
    omega, radius = ca.SX.sym("omega"), ca.SX.sym("radius")
    wrench = ca.vertcat(*law.sphere(center, velocity, omega, radius, constants, ground).wrench)
    return ca.Function(
        "sphere_wrench",
        [center, velocity, omega, radius],
        [wrench],
        ["center", "velocity", "omega", "radius"],
        ["wrench"],
    )
