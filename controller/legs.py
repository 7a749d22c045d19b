"""The legs as the model's names give them, one home for those conventions: the sides
(``_r``, ``_l`` at the end of a joint's or point's name), a joint's kind (its name's first
word: ankle, knee, hip), a side's foot (the body its ``ankle_angle_<side>`` joint moves)
with its contact spheres, the heel (``heel_<side>``) and toe (``toe_<side>``) among them.
Everything downstream asks here, so that a model file that named these roles itself would
change this module only.
"""

from __future__ import annotations

SIDES = ("r", "l")
JOINT_KINDS = ("ankle", "knee", "hip")


def joint_kind(joint: str) -> str:
    """A joint's kind (ankle, knee, hip), the start of its name."""
    return joint.split("_")[0].replace("flexion", "")


def side_of(name: str) -> str:
    """The side ('r' or 'l') a joint's or point's name ends with."""
    return name.rsplit("_", 1)[1]


def foot_body(model, side: str) -> str:
    """The body of a side's foot: the one its ``ankle_angle_<side>`` joint moves."""
    return next(b["name"] for b in model.manifest["bodies"] if b["joint"] == f"ankle_angle_{side}")


def foot_spheres(model, side: str) -> tuple[int, list[int]]:
    """Indices (into the model's points) of the heel sphere and all spheres of a foot: the
    contact spheres on :func:`foot_body`; the heel is the one named ``heel_<side>``."""
    foot = foot_body(model, side)
    spheres = [i for i in model.sphere_indices if model.manifest["points"][i]["body"] == foot]
    return model.point_names.index(f"heel_{side}"), spheres


def toe_sphere(model, side: str) -> int:
    """Index of a foot's toe sphere, the one named ``toe_<side>``."""
    return model.point_names.index(f"toe_{side}")


def foot_of(model, sphere: int) -> str:
    """The side ('r' or 'l') of the foot the contact sphere (a model point index) is on."""
    return next(side for side in SIDES if sphere in foot_spheres(model, side)[1])
