"""The legs as the model file's ``[roles]`` name them (codegen/model_file.py), one home for
them: the sides, each leg's joints by kind (hip, knee, ankle), a side's foot (the body its
ankle moves) with its contact spheres, the heel and toe among them, and the names the human
data give each coordinate. Everything downstream asks here, never a part's name.
"""

from __future__ import annotations

from .codegen.model_file import LEG_JOINTS, SIDES

JOINT_KINDS = LEG_JOINTS  # hip, knee, ankle

# The human data's (and the shipped reference files') names of each role, OpenSim's
# gait2392 coordinate names: a joint's is its kind's name and side, the base's its own.
DATA_JOINT_NAMES = {"hip": "hip_flexion", "knee": "knee_angle", "ankle": "ankle_angle"}
DATA_BASE_NAMES = {"rotation": "pelvis_tilt", "x": "pelvis_tx", "y": "pelvis_ty"}


def _legs(model) -> dict[str, dict[str, str]]:
    roles = model.manifest.get("roles")
    if not roles:
        raise ValueError(f"model {model.name}: its model file gives no [roles] (no legs)")
    return roles["legs"]


def leg_joint(model, side: str, kind: str) -> str:
    """The joint coordinate of ``kind`` (hip, knee, ankle) on the leg of ``side``."""
    return _legs(model)[side][kind]


def _joint_role(model, joint: str) -> tuple[str, str]:
    for side, leg in _legs(model).items():
        for kind in JOINT_KINDS:
            if leg[kind] == joint:
                return side, kind
    raise ValueError(f"model {model.name}: joint {joint!r} has no role in its legs")


def joint_kind(model, joint: str) -> str:
    """A joint's kind (hip, knee, ankle)."""
    return _joint_role(model, joint)[1]


def joint_side(model, joint: str) -> str:
    """The side ('r' or 'l') of the leg a joint is on."""
    return _joint_role(model, joint)[0]


def leg_body(model, side: str, kind: str) -> str:
    """The body the joint of ``kind`` on the leg of ``side`` moves: the thigh (hip), the
    shank (knee) or the foot (ankle)."""
    joint = leg_joint(model, side, kind)
    return next(b["name"] for b in model.manifest["bodies"] if b["joint"] == joint)


def foot_body(model, side: str) -> str:
    """The body of a side's foot: the one its ankle joint moves."""
    return leg_body(model, side, "ankle")


def foot_spheres(model, side: str) -> tuple[int, list[int]]:
    """Indices (into the model's points) of the heel sphere and of all contact spheres of
    a foot (those on :func:`foot_body`)."""
    foot = foot_body(model, side)
    spheres = [i for i in model.sphere_indices if model.manifest["points"][i]["body"] == foot]
    return heel_sphere(model, side), spheres


def heel_sphere(model, side: str) -> int:
    """Index of a foot's heel sphere."""
    return model.point_names.index(_legs(model)[side]["heel"])


def toe_sphere(model, side: str) -> int:
    """Index of a foot's toe sphere."""
    return model.point_names.index(_legs(model)[side]["toe"])


def foot_of(model, sphere: int) -> str:
    """The side ('r' or 'l') of the foot the contact sphere (a model point index) is on."""
    return next(side for side in SIDES if sphere in foot_spheres(model, side)[1])


def data_names(model) -> dict[str, str]:
    """Each coordinate of ``model`` by the human data's name for its role (those with a
    role: the legs' joints and the base)."""
    names = {
        f"{DATA_JOINT_NAMES[kind]}_{side}": leg_joint(model, side, kind)
        for side in SIDES
        for kind in JOINT_KINDS
    }
    base = model.manifest["base"]
    names.update({DATA_BASE_NAMES[key]: base[key] for key in DATA_BASE_NAMES})
    return names
