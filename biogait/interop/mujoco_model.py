"""MuJoCo, built from a model file: the peer the simulation benchmark times.

The planar model becomes an MJCF in MuJoCo's x-z plane (our y is MuJoCo's z; our
counter-clockwise rotations are about MuJoCo's −y axis): slide x, slide z and a hinge for
the base, one hinge per body at its offset in the parent, each contact point with a radius
a sphere geom against a ground plane (spheres do not collide with one another), and a
position servo on each actuated joint. Contact is MuJoCo's own (soft constraints, default
solver settings), not the Hunt–Crossley law: this is MuJoCo doing what MuJoCo does.
"""

from __future__ import annotations

from xml.sax.saxutils import quoteattr

from ..codegen.model_file import Model

SERVO_KP = 300.0  # N m/rad, position servos holding the joints
SERVO_KV = 10.0  # N m s/rad


def mjcf(model: Model, timestep: float = 0.002) -> str:
    """The MJCF text of ``model``: MuJoCo's default 2 ms step, and its ``implicitfast``
    integrator (stable with the servos' damping on the light feet, where Euler is not)."""
    children: dict[str | None, list] = {}
    for body in model.bodies:
        children.setdefault(body.parent, []).append(body)
    spheres: dict[str, list] = {}
    for pt in model.points:
        if pt.radius is not None:
            spheres.setdefault(pt.body, []).append(pt)

    def body_xml(body, indent: str) -> list[str]:
        if body.parent is None:
            lines = [
                f"{indent}<body name={quoteattr(body.name)} pos='0 0 0'>",
                f"{indent}  <joint name={quoteattr(model.base.x)} type='slide' axis='1 0 0'/>",
                f"{indent}  <joint name={quoteattr(model.base.y)} type='slide' axis='0 0 1'/>",
                f"{indent}  <joint name={quoteattr(model.base.rotation)} type='hinge' "
                "axis='0 -1 0'/>",
            ]
        else:
            x, y = body.joint_in_parent
            lines = [
                f"{indent}<body name={quoteattr(body.name)} pos='{x!r} 0 {y!r}'>",
                f"{indent}  <joint name={quoteattr(body.joint)} type='hinge' axis='0 -1 0'/>",
            ]
        lines.append(
            f"{indent}  <inertial pos='{body.com[0]!r} 0 {body.com[1]!r}' "
            f"mass='{body.mass!r}' diaginertia='{body.inertia!r} {body.inertia!r} "
            f"{body.inertia!r}'/>"
        )
        for pt in spheres.get(body.name, []):
            lines.append(
                f"{indent}  <geom name={quoteattr(pt.name)} type='sphere' "
                f"size='{pt.radius!r}' pos='{pt.position[0]!r} 0 {pt.position[1]!r}' "
                "contype='1' conaffinity='0'/>"
            )
        for child in children.get(body.name, []):
            lines += body_xml(child, indent + "  ")
        lines.append(f"{indent}</body>")
        return lines

    actuated = [b.joint for b in model.bodies if b.parent is not None]
    root = children[None][0]
    return "\n".join(
        [
            f"<mujoco model={quoteattr(model.name)}>",
            f"  <option timestep='{timestep!r}' gravity='0 0 {-model.gravity!r}' "
            "integrator='implicitfast'/>",
            "  <worldbody>",
            "    <geom name='ground' type='plane' size='100 1 0.1' contype='0' conaffinity='1'/>",
            *body_xml(root, "    "),
            "  </worldbody>",
            "  <actuator>",
            *[
                f"    <position joint={quoteattr(j)} kp='{SERVO_KP!r}' kv='{SERVO_KV!r}'/>"
                for j in actuated
            ],
            "  </actuator>",
            "</mujoco>",
        ]
    )
