"""Subjects: a body height and mass turned into the model's parameter vector by de Leva's
anthropometric table.

Source: P. de Leva, Adjustments to Zatsiorsky–Seluyanov's segment inertia parameters,
J Biomech 29(9):1223–1230, 1996, Table 4, the male values (mean stature 1.741 m, mass
73.0 kg). Per segment: its length between the landmarks named (scaled by height / 1.741 m),
its mass (a fraction of body mass), the distance of its centre of mass from the first
landmark (a fraction of its length) and its radius of gyration about the axis normal to
the sagittal plane (the table's "sagittal" column, a fraction of its length).

How the table becomes the planar model's parameters (:func:`subject_parameters`), for a
subject of height H and mass m, frames as in the model file (x forward, y up, each body's
frame at its proximal joint):

* thigh (hip to knee joint centre), shank (knee centre to lateral malleolus), foot (heel to
  toe tip): mass, length, centre of mass on the segment's axis and inertia m (r L)² from
  the table; the knee sits L_thigh below the hip, the ankle L_shank below the knee.
* The foot's contact spheres (centres and radii) are the shipped foot's scaled by the
  foot-length ratio (L_foot over the shipped heel-to-toe distance); the foot's centre of
  mass lies at the table's fraction from the heel towards the toe tip, at the shipped
  foot's height, scaled likewise (the table's landmarks give no height).
* The HAT (head, arms, trunk and pelvis; one rigid body) takes the rest of the mass. Its
  centre of mass and inertia are those of the table's head (vertex to gonion), trunk
  (suprasternale to the mid-hip joint centre) and hanging arms (upper arm, forearm, hand),
  stacked upright above the hip: the trunk from the hip centre up, the head's vertex at
  the stature above the sole, the shoulder joint at the suprasternale's height. The
  parallel-axis theorem gives the inertia about the composite centre.
* What the table does not give (the hip centre in the pelvis frame, the knee's forward
  offset) is the shipped model's scaled by H / PAPER_SUBJECT's height; the push point
  stays 0.2 m above the HAT's centre of mass (the paper's).

:data:`PAPER_SUBJECT` is the shipped model's subject (gait2392 scaled to subject01, 66.5
kg and 1.66 m, the model file's provenance); :func:`shipped_comparison` reports how close
the table comes to the shipped parameters for that subject, segment by segment.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .legs import SIDES, foot_spheres, heel_sphere, leg_body, toe_sphere
from .model import GeneratedModel

TABLE_STATURE = 1.741  # m, de Leva's male sample
# segment: (length m at TABLE_STATURE, mass fraction, centre of mass from the first
# landmark as a fraction of the length, sagittal radius of gyration as a fraction of it)
DE_LEVA_MALE = {
    "head": (0.2033, 0.0694, 0.5976, 0.362),  # vertex to mid-gonion
    "trunk": (0.5319, 0.4346, 0.4486, 0.372),  # suprasternale to mid-hip joint centre
    "upper_arm": (0.2817, 0.0271, 0.5772, 0.285),  # shoulder to elbow joint centre
    "forearm": (0.2689, 0.0162, 0.4574, 0.276),  # elbow to wrist joint centre
    "hand": (0.0862, 0.0061, 0.7900, 0.628),  # wrist joint centre to 3rd metacarpale
    "thigh": (0.4222, 0.1416, 0.4095, 0.329),  # hip to knee joint centre
    "shank": (0.4340, 0.0433, 0.4459, 0.255),  # knee joint centre to lateral malleolus
    "foot": (0.2581, 0.0137, 0.4415, 0.257),  # heel to toe tip
}
PUSH_ABOVE_HAT = 0.2  # m, the push point above the HAT's centre of mass (paper section 3)
HEIGHT_RANGE = (1.2, 2.2)  # m, the subjects accepted: adults, where the table holds
MASS_RANGE = (30.0, 200.0)  # kg


class SubjectError(ValueError):
    """A subject specification that is not one (the message names it and says why)."""


@dataclass(frozen=True)
class Subject:
    """A subject by body height (m) and mass (kg)."""

    height: float
    mass: float

    @property
    def spec(self) -> str:
        return f"height={self.height:g},mass={self.mass:g}"


PAPER_SUBJECT = Subject(1.66, 66.5)


def parse_subject(spec: str) -> Subject:
    """``height=H,mass=M`` (m, kg; in HEIGHT_RANGE and MASS_RANGE) as a Subject;
    SubjectError otherwise."""
    values = {}
    for part in spec.split(","):
        key, sep, text = part.partition("=")
        key = key.strip()
        if not sep or key not in ("height", "mass") or key in values:
            raise SubjectError(
                f"subject {spec!r}: expected 'height=M,mass=KG' (e.g. height=1.80,mass=80)"
            )
        try:
            values[key] = float(text)
        except ValueError:
            raise SubjectError(
                f"subject {spec!r}: {key} {text.strip()!r} is not a number"
            ) from None
    if len(values) != 2:
        raise SubjectError(
            f"subject {spec!r}: expected 'height=M,mass=KG' (e.g. height=1.80,mass=80)"
        )
    for key, (low, high), unit in (("height", HEIGHT_RANGE, "m"), ("mass", MASS_RANGE, "kg")):
        if not (math.isfinite(values[key]) and low <= values[key] <= high):
            raise SubjectError(
                f"subject {spec!r}: {key} {values[key]:g} {unit} is outside [{low:g}, {high:g}]"
            )
    return Subject(values["height"], values["mass"])


def _segment(name: str, subject: Subject) -> tuple[float, float, float, float]:
    """(length m, mass kg, centre of mass from the first landmark m, inertia about the
    centre of mass kg m²) of a table segment for ``subject``."""
    length, mass, com, gyration = DE_LEVA_MALE[name]
    length *= subject.height / TABLE_STATURE
    mass *= subject.mass
    return length, mass, com * length, mass * (gyration * length) ** 2


def _hat(subject: Subject, hip_height: float) -> tuple[float, float, float]:
    """(mass kg, centre of mass above the hip joint centre m, inertia about it kg m²) of
    the head, trunk and hanging arms stacked upright (module docstring); ``hip_height``
    (m) is the hip centre above the sole."""
    parts = []  # (mass, height of the centre above the hip, own inertia)
    trunk_length, mass, com, inertia = _segment("trunk", subject)
    parts.append((mass, trunk_length - com, inertia))
    head_length, mass, com, inertia = _segment("head", subject)
    parts.append((mass, subject.height - hip_height - com, inertia))
    joint = trunk_length  # the shoulder joint centre, at the suprasternale's height
    for name in ("upper_arm", "forearm", "hand"):
        length, mass, com, inertia = _segment(name, subject)
        parts += [(mass, joint - com, inertia)] * 2
        joint -= length
    masses = np.array([p[0] for p in parts])
    heights = np.array([p[1] for p in parts])
    centre = float(masses @ heights / masses.sum())
    inertia = float(sum(p[2] for p in parts) + masses @ (heights - centre) ** 2)
    return float(masses.sum()), centre, inertia


def subject_parameters(model: GeneratedModel, subject: Subject) -> np.ndarray:
    """The parameter vector of ``model`` (the amini2025 structure: a HAT, the base body, and
    per side a thigh, shank and foot with its contact spheres, as its [roles] name them)
    for ``subject`` (module docstring)."""
    shipped = dict(zip(model.parameter_names, model.default_parameters))
    scale = subject.height / PAPER_SUBJECT.height
    values = dict(shipped)
    thigh_length, thigh_mass, thigh_com, thigh_inertia = _segment("thigh", subject)
    shank_length, shank_mass, shank_com, shank_inertia = _segment("shank", subject)
    foot_length, foot_mass, foot_com, foot_inertia = _segment("foot", subject)
    heel, toe = (model.point_names[i] for i in (heel_sphere(model, "r"), toe_sphere(model, "r")))
    shipped_foot = shipped[f"{toe}.x"] - shipped[f"{heel}.x"]  # heel to toe tip, m
    foot_scale = foot_length / shipped_foot
    sole = shipped[f"{heel}.y"] - shipped[f"{heel}.radius"]  # the heel's lowest point, m
    hip_height = thigh_length + shank_length - sole * foot_scale
    for side in SIDES:
        thigh, shank, foot = (leg_body(model, side, kind) for kind in ("hip", "knee", "ankle"))
        heel = model.point_names[heel_sphere(model, side)]
        values.update(
            {
                f"{thigh}.mass": thigh_mass,
                f"{thigh}.com_x": 0.0,
                f"{thigh}.com_y": -thigh_com,
                f"{thigh}.inertia": thigh_inertia,
                f"{thigh}.joint_x": shipped[f"{thigh}.joint_x"] * scale,
                f"{thigh}.joint_y": shipped[f"{thigh}.joint_y"] * scale,
                f"{shank}.mass": shank_mass,
                f"{shank}.com_x": 0.0,
                f"{shank}.com_y": -shank_com,
                f"{shank}.inertia": shank_inertia,
                f"{shank}.joint_x": shipped[f"{shank}.joint_x"] * scale,
                f"{shank}.joint_y": -thigh_length,
                f"{foot}.mass": foot_mass,
                f"{foot}.inertia": foot_inertia,
                f"{foot}.joint_x": 0.0,
                f"{foot}.joint_y": -shank_length,
                f"{foot}.com_x": (shipped[f"{heel}.x"] * foot_scale + foot_com),
                f"{foot}.com_y": shipped[f"{foot}.com_y"] * foot_scale,
            }
        )
        for sphere in foot_spheres(model, side)[1]:
            for field in ("x", "y", "radius"):
                name = f"{model.point_names[sphere]}.{field}"
                values[name] = shipped[name] * foot_scale
    _, hat_com, hat_inertia = _hat(subject, hip_height)  # its mass: what the legs leave
    legs = 2 * (thigh_mass + shank_mass + foot_mass)
    thigh, hat = leg_body(model, "r", "hip"), model.manifest["base"]["body"]
    hip_x, hip_y = values[f"{thigh}.joint_x"], values[f"{thigh}.joint_y"]
    values.update(
        {
            f"{hat}.mass": subject.mass - legs,
            f"{hat}.com_x": hip_x,
            f"{hat}.com_y": hip_y + hat_com,
            f"{hat}.inertia": hat_inertia,
        }
    )
    if model.push_index is not None:
        push = model.point_names[model.push_index]
        values.update({f"{push}.x": hip_x, f"{push}.y": hip_y + hat_com + PUSH_ABOVE_HAT})
    return np.array([values[name] for name in model.parameter_names])


def subject_model(model: GeneratedModel, subject: Subject | None) -> GeneratedModel:
    """``model`` with the table's parameter vector for ``subject`` as its default; every
    workflow given it simulates, fits and optimizes that subject. ``model`` itself keeps
    the shipped subject's parameters, and is what None (the shipped subject) gives."""
    if subject is None:
        return model
    return model.with_parameters(subject_parameters(model, subject))


def segment_table(model: GeneratedModel) -> dict[str, dict[str, float]]:
    """Per segment of ``model``'s default parameters: mass (kg), length (m; proximal joint
    to distal joint, the foot heel to toe tip, none for the HAT), centre of mass distance
    from the proximal joint (m; the HAT's from the hip) and inertia about the centre of mass
    (kg m²)."""
    p = dict(zip(model.parameter_names, model.default_parameters))
    thigh, shank, foot = (leg_body(model, "r", kind) for kind in ("hip", "knee", "ankle"))
    heel, toe = (model.point_names[i] for i in (heel_sphere(model, "r"), toe_sphere(model, "r")))
    hip = (p[f"{thigh}.joint_x"], p[f"{thigh}.joint_y"])
    rows = {}
    for segment, body, distal in (
        ("hat", model.manifest["base"]["body"], None),
        ("thigh", thigh, shank),
        ("shank", shank, foot),
        ("foot", foot, None),
    ):
        origin = hip if segment == "hat" else (0.0, 0.0)
        rows[segment] = {
            "mass": p[f"{body}.mass"],
            "length": (
                math.hypot(p[f"{distal}.joint_x"], p[f"{distal}.joint_y"])
                if distal
                else p[f"{toe}.x"] - p[f"{heel}.x"]
                if segment == "foot"
                else math.nan
            ),
            "centre_of_mass": math.hypot(
                p[f"{body}.com_x"] - origin[0], p[f"{body}.com_y"] - origin[1]
            ),
            "inertia": p[f"{body}.inertia"],
        }
    return rows


def shipped_comparison(model: GeneratedModel) -> dict[str, dict[str, float]]:
    """Per segment and quantity of :func:`segment_table`, the table's value for
    PAPER_SUBJECT over the shipped model's (NaN where the segment has no length): how
    close the table reproduces the shipped subject."""
    table = segment_table(subject_model(model, PAPER_SUBJECT))
    shipped = segment_table(model)
    return {
        segment: {quantity: value / shipped[segment][quantity] for quantity, value in row.items()}
        for segment, row in table.items()
    }
