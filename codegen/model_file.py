"""Model files: a TOML description of a planar tree, loaded into validated, typed objects.

A model is one floating planar base body and any number of bodies, each joined to a parent
by a revolute joint, plus named points on bodies (contact spheres, push points). Frames
and signs: x forward, y up, angles counter-clockwise about z; a body's frame has its
origin at its joint with the parent and its absolute angle is the parent's plus its joint
coordinate. Units are SI (kg, m, kg m^2, rad).

Every problem with a file raises :class:`ModelFileError`, whose message is one line that
names the file, the field and the offending value.
"""

from __future__ import annotations

import keyword
import math
import re
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..contact import CONTACT_LAWS, DEFAULT_LAW
from ..input_files import InputFileError, read_text

_IDENTIFIER = re.compile(r"[A-Za-z_][A-Za-z0-9_]{0,63}\Z")

# C keywords (and CasADi's reserved prefix) cannot be names: names end up in generated C.
_RESERVED = frozenset(
    "auto break case char const continue default do double else enum extern float for "
    "goto if inline int long register restrict return short signed sizeof static struct "
    "switch typedef union unsigned void volatile while".split()
)


# A model's name names its C symbols, CasADi functions and generated folder: CasADi's rule
# for function names (a letter, then letters, digits and single underscores; not null, jac
# or hess), and no C or Python keyword.
_MODEL_NAME = re.compile(r"[A-Za-z](?:_?[A-Za-z0-9])*\Z")
_RESERVED_MODEL_NAMES = frozenset({"null", "jac", "hess"} | set(keyword.kwlist))
# The largest model the generator takes: SymPy's derivation grows with the tree's depth
# (`biogait bench --only scaling` derives chains of up to 40 links).
MAX_BODIES = 100
MAX_POINTS = 200


class ModelFileError(ValueError):
    """A model file that cannot be used; ``str()`` is one line naming file, field and value."""

    def __init__(self, path: Path | str, field: str, value: Any, problem: str):
        self.path, self.field, self.value, self.problem = str(path), field, value, problem
        shown = "" if value is None else f" = {value!r}"
        super().__init__(f"{path}: {field}{shown}: {problem}")


@dataclass(frozen=True)
class Body:
    """A rigid body. ``com`` is in the body frame (m), ``inertia`` is about the centre of
    mass (kg m^2). For the base, ``parent``, ``joint`` and ``joint_in_parent`` are None;
    otherwise ``joint_in_parent`` is the joint centre in the parent's frame (m) and
    ``joint`` the name of the joint's coordinate (rad, child angle = parent angle + q)."""

    name: str
    mass: float
    com: tuple[float, float]
    inertia: float
    parent: str | None = None
    joint: str | None = None
    joint_in_parent: tuple[float, float] | None = None
    length: float | None = None  # for drawing only


@dataclass(frozen=True)
class Point:
    """A named point fixed on a body, ``position`` in the body frame (m). A point with a
    ``radius`` (m) is the centre of a contact sphere."""

    name: str
    body: str
    position: tuple[float, float]
    radius: float | None = None


@dataclass(frozen=True)
class Base:
    """The floating planar base: its body and the names of its three coordinates
    (rotation in rad, x and y translation of the body-frame origin in the ground frame, m)."""

    body: str
    rotation: str
    x: str
    y: str

    @property
    def coordinates(self) -> tuple[str, str, str]:
        return (self.rotation, self.x, self.y)


@dataclass(frozen=True)
class ContactParameters:
    """The contact law every contact sphere meets the ground by (a module of
    biogait/contact/, by name) and its constants, by the law's names."""

    law: str
    constants: dict[str, float]


# The roles a model may give its parts ([roles]), for the controller, the gait phases, the
# human data and the subject scaling; the generator only checks that they name real parts.
SIDES = ("r", "l")  # the legs, right and left: the side names of every output
LEG_JOINTS = ("hip", "knee", "ankle")  # a leg's joints by kind, from the trunk down
FOOT_SPHERES = ("heel", "toe")  # the contact spheres of a foot that the gait phases read


@dataclass(frozen=True)
class Roles:
    """Which part of a model is what. ``legs[side]`` maps each of LEG_JOINTS to its joint
    coordinate and each of FOOT_SPHERES to a contact sphere on the foot (the body the
    ankle moves); ``push`` names the point that pushes are applied at (None: no pushes)."""

    legs: dict[str, dict[str, str]]
    push: str | None = None


@dataclass(frozen=True)
class Model:
    """A validated planar tree model. ``bodies`` are ordered parents before children."""

    name: str
    gravity: float
    coordinates: tuple[str, ...]
    base: Base
    bodies: tuple[Body, ...]
    points: tuple[Point, ...]
    contact: ContactParameters | None
    source: str
    forward_dynamics: str = "auto"  # one of FORWARD_DYNAMICS_METHODS
    roles: Roles | None = None  # None: a model without legs (the generator needs none)

    @property
    def actuated(self) -> tuple[str, ...]:
        """The joint coordinates, in coordinate order (the base is unactuated)."""
        return tuple(c for c in self.coordinates if c not in self.base.coordinates)

    @property
    def unactuated(self) -> tuple[str, ...]:
        return tuple(c for c in self.coordinates if c in self.base.coordinates)

    @property
    def forward_dynamics_method(self) -> str:
        """The method ``forward_dynamics`` resolves to ("auto" decided by size)."""
        if self.forward_dynamics != "auto":
            return self.forward_dynamics
        if len(self.coordinates) > ARTICULATED_BODY_ABOVE:
            return "articulated-body"
        return "mass-matrix-ldl"

    def body(self, name: str) -> Body:
        return next(b for b in self.bodies if b.name == name)

    def body_of_coordinate(self, coordinate: str) -> Body:
        return next(b for b in self.bodies if b.joint == coordinate)


# How the generator computes forward_dynamics: Featherstone's O(n) articulated-body
# recursion (codegen/articulated.py), or a sparse symbolic LDLᵀ of the derived M, O(n³),
# or "auto": the LDLᵀ up to ARTICULATED_BODY_ABOVE coordinates, the recursion above.
# The threshold is the crossover of `biogait bench --only scaling` (C loop, this machine,
# benchmarks/bench.json): the LDLᵀ is faster at 7 coordinates (140 vs 178 ns) and on the
# 9-DOF human model (147 vs 168 ns); the recursion at 12 coordinates of a serial chain
# (377 vs 498 ns) and 13× at 42; the two are even on the 16-coordinate humanoid tree
# (372 vs 374 ns).
FORWARD_DYNAMICS_METHODS = ("auto", "articulated-body", "mass-matrix-ldl")
ARTICULATED_BODY_ABOVE = 10

_BODY_KEYS = {"name", "mass", "com", "inertia", "parent", "joint", "joint_in_parent", "length"}
_POINT_KEYS = {"name", "body", "position", "radius"}


class _Reader:
    """Checks of single fields, each raising a ModelFileError that names the field."""

    def __init__(self, path: Path):
        self.path = path

    def fail(self, field: str, value: Any, problem: str):
        raise ModelFileError(self.path, field, value, problem)

    def table(self, data: Any, field: str) -> dict:
        if not isinstance(data, dict):
            self.fail(field, data, "must be a table")
        return data

    def keys(self, data: dict, field: str, allowed: set[str], required: set[str]):
        for key in sorted(data):
            if key not in allowed:
                self.fail(f"{field}.{key}", data[key], "unknown field")
        for key in sorted(required):
            if key not in data:
                self.fail(f"{field}.{key}", None, "missing")

    def name(self, value: Any, field: str) -> str:
        if not isinstance(value, str) or not _IDENTIFIER.match(value) or value in _RESERVED:
            self.fail(
                field,
                value,
                "must be a plain identifier (letters, digits, _; at most "
                "64 characters; not starting with a digit; not a C keyword)",
            )
        return value

    def number(
        self, value: Any, field: str, *, positive: bool = False, nonnegative: bool = False
    ) -> float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            self.fail(field, value, "must be a number")
        if not math.isfinite(value):
            self.fail(field, value, "must be finite")
        if positive and value <= 0:
            self.fail(field, value, "must be positive")
        if nonnegative and value < 0:
            self.fail(field, value, "must not be negative")
        return float(value)

    def vector2(self, value: Any, field: str) -> tuple[float, float]:
        if not isinstance(value, list) or len(value) != 2:
            self.fail(field, value, "must be a list of 2 numbers [x, y]")
        return (self.number(value[0], f"{field}[0]"), self.number(value[1], f"{field}[1]"))


def load_model(path: str | Path) -> Model:
    """Read and validate a model file. Raises ModelFileError (one line) on any problem."""
    path = Path(path)
    try:
        text = read_text(path)
    except InputFileError as err:
        raise ModelFileError(err.path, "file", None, err.problem) from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise ModelFileError(path, "toml", str(err).split("\n")[0], "TOML syntax error") from None
    return _parse(data, path)


def _parse(data: dict, path: Path) -> Model:
    r = _Reader(path)
    r.keys(
        data,
        "<top>",
        {"model", "base", "bodies", "points", "contact", "roles"},
        {"model", "base", "bodies"},
    )
    header = r.table(data["model"], "model")
    r.keys(
        header,
        "model",
        {"name", "gravity", "coordinates", "forward_dynamics"},
        {"name", "gravity", "coordinates"},
    )
    method = header.get("forward_dynamics", FORWARD_DYNAMICS_METHODS[0])
    if method not in FORWARD_DYNAMICS_METHODS:
        r.fail(
            "model.forward_dynamics",
            method,
            "must be one of " + ", ".join(f'"{m}"' for m in FORWARD_DYNAMICS_METHODS),
        )
    name = r.name(header["name"], "model.name")
    if not _MODEL_NAME.match(name) or name in _RESERVED_MODEL_NAMES:
        r.fail(
            "model.name",
            name,
            "must start with a letter and have no double or leading "
            "underscore, and not be null, jac, hess or a Python keyword (it names the C "
            "symbols, CasADi functions and the generated folder)",
        )
    gravity = r.number(header["gravity"], "model.gravity", nonnegative=True)
    coordinates = header["coordinates"]
    if not isinstance(coordinates, list) or not coordinates:
        r.fail("model.coordinates", coordinates, "must be a non-empty list of names")
    coordinates = [r.name(c, f"model.coordinates[{i}]") for i, c in enumerate(coordinates)]
    _no_duplicates(r, coordinates, "model.coordinates")

    base_table = r.table(data["base"], "base")
    r.keys(base_table, "base", {"body", "rotation", "x", "y"}, {"body", "rotation", "x", "y"})
    base = Base(**{k: r.name(base_table[k], f"base.{k}") for k in ("body", "rotation", "x", "y")})

    if isinstance(data["bodies"], list) and len(data["bodies"]) > MAX_BODIES:
        r.fail(
            "bodies",
            f"{len(data['bodies'])} bodies",
            f"at most {MAX_BODIES} (the generator's stated limit)",
        )
    if isinstance(data.get("points"), list) and len(data["points"]) > MAX_POINTS:
        r.fail("points", f"{len(data['points'])} points", f"at most {MAX_POINTS}")
    bodies = _parse_bodies(r, data["bodies"], base)
    body_names = [b.name for b in bodies]
    if base.body not in body_names:
        r.fail("base.body", base.body, "no body of that name")

    points = _parse_points(r, data.get("points", []), set(body_names))
    _no_duplicates(r, body_names + [p.name for p in points], "bodies/points name")

    joints = [b.joint for b in bodies if b.joint is not None]
    _no_duplicates(r, joints + list(base.coordinates), "joint/base coordinate")
    declared = set(coordinates)
    for i, b in enumerate(bodies):
        if b.joint is not None and b.joint not in declared:
            r.fail(f"bodies[{i}].joint", b.joint, "not listed in model.coordinates")
    for key, coordinate in zip(("rotation", "x", "y"), base.coordinates):
        if coordinate not in declared:
            r.fail(f"base.{key}", coordinate, "not listed in model.coordinates")
    for i, c in enumerate(coordinates):
        if c not in set(joints) | set(base.coordinates):
            r.fail(f"model.coordinates[{i}]", c, "is neither a joint nor a base coordinate")

    contact = None
    if "contact" in data:
        table = r.table(data["contact"], "contact")
        law_name = table.get("law", DEFAULT_LAW)
        if not isinstance(law_name, str) or law_name not in CONTACT_LAWS:
            r.fail("contact.law", law_name, f"is not a contact law ({', '.join(CONTACT_LAWS)})")
        law = CONTACT_LAWS[law_name]
        r.keys(table, "contact", set(law.constants) | {"law"}, set(law.constants))
        constants = {k: r.number(table[k], f"contact.{k}", nonnegative=True) for k in law.constants}
        for k in sorted(law.positive):
            if constants[k] <= 0:
                r.fail(f"contact.{k}", constants[k], "must be positive")
        contact = ContactParameters(law_name, constants)

    roles = _parse_roles(r, data["roles"], bodies, points) if "roles" in data else None
    return Model(
        name=name,
        gravity=gravity,
        coordinates=tuple(coordinates),
        base=base,
        bodies=_topological(r, bodies, base),
        points=tuple(points),
        contact=contact,
        source=str(path),
        forward_dynamics=method,
        roles=roles,
    )


def _parse_roles(r: _Reader, raw: Any, bodies: list[Body], points: list[Point]) -> Roles:
    table = r.table(raw, "roles")
    r.keys(table, "roles", {"legs", "push"}, {"legs"})
    legs_table = r.table(table["legs"], "roles.legs")
    r.keys(legs_table, "roles.legs", set(SIDES), set(SIDES))
    joint_body = {b.joint: b.name for b in bodies if b.joint is not None}
    spheres = {p.name: p.body for p in points if p.radius is not None}
    legs, used = {}, set()
    for side in SIDES:
        field = f"roles.legs.{side}"
        leg = r.table(legs_table[side], field)
        r.keys(leg, field, set(LEG_JOINTS + FOOT_SPHERES), set(LEG_JOINTS + FOOT_SPHERES))
        leg = {kind: r.name(leg[kind], f"{field}.{kind}") for kind in LEG_JOINTS + FOOT_SPHERES}
        for kind in LEG_JOINTS:
            joint = leg[kind]
            if joint not in joint_body:
                r.fail(f"{field}.{kind}", joint, "no body's joint of that name")
            if joint in used:
                r.fail(f"{field}.{kind}", joint, "already has a role")
            used.add(joint)
        foot = joint_body[leg["ankle"]]
        for kind in FOOT_SPHERES:
            sphere = leg[kind]
            if spheres.get(sphere) != foot:
                r.fail(f"{field}.{kind}", sphere, f"no contact sphere of that name on {foot}")
        legs[side] = leg
    push = table.get("push")
    if push is not None and r.name(push, "roles.push") not in {p.name for p in points}:
        r.fail("roles.push", push, "no point of that name")
    return Roles(legs, push)


def _no_duplicates(r: _Reader, names: list[str], field: str):
    seen = set()
    for n in names:
        if n in seen:
            r.fail(field, n, "duplicate name")
        seen.add(n)


def _parse_bodies(r: _Reader, raw: Any, base: Base) -> list[Body]:
    if not isinstance(raw, list) or not raw:
        r.fail("bodies", raw, "must be a non-empty array of tables [[bodies]]")
    bodies = []
    for i, entry in enumerate(raw):
        f = f"bodies[{i}]"
        entry = r.table(entry, f)
        name = r.name(entry.get("name"), f"{f}.name")
        is_base = name == base.body
        required = {"name", "mass", "com", "inertia"}
        if not is_base:
            required |= {"parent", "joint", "joint_in_parent"}
        r.keys(entry, f, _BODY_KEYS, required)
        if is_base:
            for key in ("parent", "joint", "joint_in_parent"):
                if key in entry:
                    r.fail(f"{f}.{key}", entry[key], "the base body has no parent joint")
        length = entry.get("length")
        bodies.append(
            Body(
                name=name,
                mass=r.number(entry["mass"], f"{f}.mass", positive=True),
                com=r.vector2(entry["com"], f"{f}.com"),
                inertia=r.number(entry["inertia"], f"{f}.inertia", positive=True),
                parent=None if is_base else r.name(entry["parent"], f"{f}.parent"),
                joint=None if is_base else r.name(entry["joint"], f"{f}.joint"),
                joint_in_parent=None
                if is_base
                else r.vector2(entry["joint_in_parent"], f"{f}.joint_in_parent"),
                length=None if length is None else r.number(length, f"{f}.length", positive=True),
            )
        )
    return bodies


def _parse_points(r: _Reader, raw: Any, body_names: set[str]) -> list[Point]:
    if not isinstance(raw, list):
        r.fail("points", raw, "must be an array of tables [[points]]")
    points = []
    for i, entry in enumerate(raw):
        f = f"points[{i}]"
        entry = r.table(entry, f)
        r.keys(entry, f, _POINT_KEYS, {"name", "body", "position"})
        body = r.name(entry["body"], f"{f}.body")
        if body not in body_names:
            r.fail(f"{f}.body", body, "no body of that name")
        radius = entry.get("radius")
        points.append(
            Point(
                name=r.name(entry["name"], f"{f}.name"),
                body=body,
                position=r.vector2(entry["position"], f"{f}.position"),
                radius=None if radius is None else r.number(radius, f"{f}.radius", positive=True),
            )
        )
    return points


def _topological(r: _Reader, bodies: list[Body], base: Base) -> tuple[Body, ...]:
    """Order bodies parents-first; fail on an unknown parent or a cycle."""
    by_name = {b.name: b for b in bodies}
    index = {b.name: i for i, b in enumerate(bodies)}
    for b in bodies:
        if b.parent is not None and b.parent not in by_name:
            r.fail(f"bodies[{index[b.name]}].parent", b.parent, "no body of that name")
    ordered: list[Body] = []
    placed: set[str] = set()
    for b in bodies:
        chain, node = [], b
        while node.name not in placed:
            if node in chain:
                r.fail(
                    f"bodies[{index[b.name]}].parent",
                    b.parent,
                    "the parent chain forms a cycle: " + " -> ".join(c.name for c in chain),
                )
            chain.append(node)
            if node.parent is None:
                break
            node = by_name[node.parent]
        for node in reversed(chain):
            if node.name not in placed:
                ordered.append(node)
                placed.add(node.name)
    roots = [b.name for b in bodies if b.parent is None]
    if roots != [base.body]:
        r.fail("bodies", roots, f"exactly one body, the base {base.body!r}, may lack a parent")
    return tuple(ordered)
