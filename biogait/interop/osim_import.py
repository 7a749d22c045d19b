"""A planar OpenSim model (.osim) as a biogait model file, read from its XML (no OpenSim
needed, so it runs in any process).

Representable: a PlanarJoint from ground for the base; PinJoints (rotation about z, no
frame rotation, the child frame at the child body's origin); WeldJoints and PinJoints
whose coordinate is locked, whose child body is merged into its parent (parallel-axis
theorem); ContactSpheres and Markers as points; the first SmoothSphereHalfSpaceForce's
constants as the contact law. Anything else (another joint type, a rotated or out-of-plane
frame, a kinematic constraint) fails with :class:`OsimImportError`, one line naming it.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

from ..atomic import signature_line
from ..input_files import InputFileError, read_text

CONTACT_FIELDS = (
    "stiffness",
    "dissipation",
    "static_friction",
    "dynamic_friction",
    "viscous_friction",
    "transition_velocity",
    "constant_contact_force",
    "hertz_smoothing",
    "hunt_crossley_smoothing",
)
SUFFIX = "_sphere"  # export-osim names a point's contact sphere <point>_sphere


class OsimImportError(ValueError):
    def __init__(self, path, what: str, problem: str):
        super().__init__(f"{path}: {what}: {problem}")


@dataclass
class _Body:
    name: str
    mass: float
    com: tuple[float, float]
    inertia: float  # about the centre of mass, z
    parent: str | None = None
    joint: str | None = None
    joint_in_parent: tuple[float, float] | None = None
    points: list = field(default_factory=list)  # (name, (x, y), radius or None)


def _vector(text: str | None, n: int = 3) -> list[float]:
    values = [float(v) for v in (text or "").split()]
    return values if len(values) == n else [0.0] * n


def import_osim(path: Path | str) -> str:
    """The model file (TOML text) of the planar OpenSim model at ``path``."""
    path = Path(path)
    try:
        root = ET.fromstring(read_text(path))
    except InputFileError as err:
        raise OsimImportError(path, "file", err.problem) from None
    except ET.ParseError as err:
        raise OsimImportError(path, "file", f"cannot be read as XML ({err})") from None
    model = root.find("Model")
    if model is None:
        raise OsimImportError(path, "Model", "no <Model> element")

    def fail(what, problem):
        raise OsimImportError(path, what, problem)

    gx, gy, gz = _vector(model.findtext("gravity"))
    if gx or gz or gy >= 0:
        fail("gravity", f"{gx} {gy} {gz} is not along -y")
    constraints = model.find("ConstraintSet/objects")
    if constraints is not None and len(constraints):
        fail(
            f"constraint {constraints[0].get('name')}",
            f"a {constraints[0].tag} cannot be "
            "represented (kinematic constraints are not supported)",
        )

    bodies = {}
    for element in model.findall("BodySet/objects/Body"):
        inertia = _vector(element.findtext("inertia"), 6)
        cx, cy, cz = _vector(element.findtext("mass_center"))
        bodies[element.get("name")] = _Body(
            element.get("name"), float(element.findtext("mass")), (cx, cy), inertia[2]
        )

    def frame(joint, socket: str):
        """(body name or 'ground', translation (x, y)) of a joint's parent/child frame."""
        reference = joint.findtext(socket) or ""
        offsets = {f.get("name"): f for f in joint.findall("frames/PhysicalOffsetFrame")}
        if reference in offsets:
            offset = offsets[reference]
            rotation = _vector(offset.findtext("orientation"))
            x, y, z = _vector(offset.findtext("translation"))
            if any(abs(v) > 1e-12 for v in rotation) or abs(z) > 1e-12:
                fail(
                    f"joint {joint.get('name')}",
                    f"frame {reference} is rotated or out of the x-y plane",
                )
            reference, translation = offset.findtext("socket_parent"), (x, y)
        else:
            translation = (0.0, 0.0)
        return reference.rsplit("/", 1)[-1], translation

    base, pins, welds = None, [], []
    for joint in model.find("JointSet/objects") or []:
        name = joint.get("name")
        coordinates = joint.findall("coordinates/Coordinate")
        parent, parent_offset = frame(joint, "socket_parent_frame")
        child, child_offset = frame(joint, "socket_child_frame")
        if child_offset != (0.0, 0.0):
            fail(f"joint {name}", "the child frame is offset from the child body's origin")
        if joint.tag == "PlanarJoint":
            if parent != "ground" or parent_offset != (0.0, 0.0):
                fail(
                    f"joint {name}",
                    "a planar joint must connect ground (at its origin) to the base",
                )
            base = (child, [c.get("name") for c in coordinates])
        elif joint.tag == "PinJoint":
            locked = (coordinates[0].findtext("locked") or "false").strip() == "true"
            if locked and abs(float(coordinates[0].findtext("default_value") or 0)) > 1e-12:
                fail(f"joint {name}", "locked at a nonzero angle")
            (welds if locked else pins).append(
                (child, parent, parent_offset, coordinates[0].get("name"))
            )
        elif joint.tag == "WeldJoint":
            welds.append((child, parent, parent_offset, None))
        else:
            free = [
                c.get("name")
                for c in coordinates
                if (c.findtext("locked") or "false").strip() != "true"
            ]
            fail(
                f"joint {name}",
                f"a {joint.tag} with free coordinates "
                f"{', '.join(free) or '(none)'} cannot be represented in the plane",
            )
    if base is None:
        fail("JointSet", "no PlanarJoint for the base")
    for child, parent, offset, coordinate in pins:
        body = bodies[child]
        body.parent, body.joint, body.joint_in_parent = parent, coordinate, offset

    for element in model.findall("ContactGeometrySet/objects/ContactSphere"):
        name = element.get("name")
        owner = (element.findtext("socket_frame") or "").rsplit("/", 1)[-1]
        x, y, _ = _vector(element.findtext("location"))
        point = name[: -len(SUFFIX)] if name.endswith(SUFFIX) else name
        bodies[owner].points.append((point, (x, y), float(element.findtext("radius"))))
    for element in model.findall("MarkerSet/objects/Marker"):
        owner = (element.findtext("socket_parent_frame") or "").rsplit("/", 1)[-1]
        x, y, _ = _vector(element.findtext("location"))
        bodies[owner].points.append((element.get("name"), (x, y), None))

    for child, parent, offset, _ in welds:  # merge each welded body into its parent
        _merge(bodies, child, parent, offset)

    forces = model.findall("ForceSet/objects/SmoothSphereHalfSpaceForce")
    contact = {k: float(forces[0].findtext(k)) for k in CONTACT_FIELDS} if forces else None
    return _toml(model.get("name"), -gy, base, bodies, contact, path)


def _merge(bodies: dict, child: str, parent: str, offset: tuple[float, float]):
    c, p = bodies.pop(child), bodies[parent]
    ox, oy = offset
    mass = p.mass + c.mass
    cx = (p.mass * p.com[0] + c.mass * (ox + c.com[0])) / mass
    cy = (p.mass * p.com[1] + c.mass * (oy + c.com[1])) / mass
    inertia = (
        p.inertia
        + p.mass * ((p.com[0] - cx) ** 2 + (p.com[1] - cy) ** 2)
        + c.inertia
        + c.mass * ((ox + c.com[0] - cx) ** 2 + (oy + c.com[1] - cy) ** 2)
    )
    p.mass, p.com, p.inertia = mass, (cx, cy), inertia
    p.points += [(n, (ox + x, oy + y), r) for n, (x, y), r in c.points]
    for body in bodies.values():
        if body.parent == child:
            jx, jy = body.joint_in_parent
            body.parent, body.joint_in_parent = parent, (ox + jx, oy + jy)


def _toml(name, gravity, base, bodies, contact, path) -> str:
    base_body, (rotation, x, y) = base
    order, queue = [], [base_body]
    while queue:  # the tree from the base, parents before children
        current = queue.pop(0)
        order.append(bodies[current])
        queue += [b.name for b in bodies.values() if b.parent == current]
    joints = [b.joint for b in order if b.parent is not None]
    lines = [
        signature_line(),
        f"# Imported from {Path(path).name} by `biogait import-osim`.",
        "",
        "[model]",
        f'name = "{name}"',
        f"gravity = {gravity!r}",
        "coordinates = [" + ", ".join(f'"{c}"' for c in joints + [rotation, x, y]) + "]",
        "",
        "[base]",
        f'body = "{base_body}"',
        f'rotation = "{rotation}"',
        f'x = "{x}"',
        f'y = "{y}"',
    ]
    for b in order:
        lines += ["", "[[bodies]]", f'name = "{b.name}"']
        if b.parent is not None:
            lines += [
                f'parent = "{b.parent}"',
                f'joint = "{b.joint}"',
                f"joint_in_parent = [{b.joint_in_parent[0]!r}, {b.joint_in_parent[1]!r}]",
            ]
        lines += [
            f"mass = {b.mass!r}",
            f"com = [{b.com[0]!r}, {b.com[1]!r}]",
            f"inertia = {b.inertia!r}",
        ]
    for b in order:
        for point, (px, py), radius in b.points:
            lines += [
                "",
                "[[points]]",
                f'name = "{point}"',
                f'body = "{b.name}"',
                f"position = [{px!r}, {py!r}]",
            ]
            if radius is not None:
                lines.append(f"radius = {radius!r}")
    if contact:
        lines += ["", "[contact]"] + [f"{k} = {v!r}" for k, v in contact.items()]
    return "\n".join(lines) + "\n"
