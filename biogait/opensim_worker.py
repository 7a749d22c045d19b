"""OpenSim work in a process of its own.

OpenSim's Python wheel bundles its own CasADi build: importing both in one process fails
with undefined symbols, whichever comes second. So nothing that imports casadi may import
this module's ``opensim``; callers run it as a subprocess through :func:`run_task`, which
passes JSON on stdin and reads JSON from stdout.

Tasks:
  ``sphere_contact``  OpenSim's SmoothSphereHalfSpaceForce on a sphere at given positions
                      and velocities against level ground (y = 0, solid below): the force
                      on the sphere (fx, fy) and the moment about its centre (mz).
"""

from __future__ import annotations

import json
import math
import subprocess
import sys


def sphere_contact(request: dict) -> dict:
    import opensim as osim

    constants = request["constants"]
    model = osim.Model()
    model.setGravity(osim.Vec3(0))
    ball = osim.Body("ball", 1.0, osim.Vec3(0), osim.Inertia(1.0))
    model.addBody(ball)
    joint = osim.PlanarJoint("planar", model.getGround(), ball)
    model.addJoint(joint)
    results = []
    forces = {}
    for radius in sorted({case["radius"] for case in request["cases"]}):
        sphere = osim.ContactSphere(radius, osim.Vec3(0), ball, f"sphere_{len(forces)}")
        model.addContactGeometry(sphere)
        # the half-space's x axis, rotated by -90 deg about z, points down into the ground
        ground = osim.ContactHalfSpace(osim.Vec3(0), osim.Vec3(0, 0, -0.5 * math.pi),
                                       model.getGround(), f"floor_{len(forces)}")
        model.addContactGeometry(ground)
        force = osim.SmoothSphereHalfSpaceForce(f"contact_{len(forces)}", sphere, ground)
        for name, value in constants.items():
            getattr(force, f"set_{name}")(value)
        model.addForce(force)
        forces[radius] = force
    state = model.initSystem()
    coordinates = [joint.getCoordinate(i) for i in range(3)]  # rz, tx, ty
    for case in request["cases"]:
        x, y = case["center"]
        vx, vy = case["velocity"]
        for coordinate, value, speed in zip(coordinates, (case["angle"], x, y),
                                            (case["omega"], vx, vy)):
            coordinate.setValue(state, value, False)
            coordinate.setSpeedValue(state, speed)
        model.realizeDynamics(state)
        values = forces[case["radius"]].getRecordValues(state)
        # record: sphere force (x, y, z), sphere torque about the body origin (x, y, z), ...
        results.append([values.get(0), values.get(1), values.get(5)])
    return {"wrenches": results, "opensim_version": osim.GetVersion()}


TASKS = {"sphere_contact": sphere_contact}


def run_task(task: str, request: dict, timeout: float = 300) -> dict:
    """Run ``task`` in a fresh Python process (OpenSim imported there only)."""
    result = subprocess.run([sys.executable, "-m", "biogait.opensim_worker", task],
                            input=json.dumps(request), capture_output=True, text=True,
                            timeout=timeout)
    if result.returncode != 0:
        raise RuntimeError(f"OpenSim worker task {task!r} failed:\n{result.stderr.strip()}")
    return json.loads(result.stdout)


def main() -> int:
    task = sys.argv[1]
    print(json.dumps(TASKS[task](json.load(sys.stdin))))
    return 0


if __name__ == "__main__":
    sys.exit(main())
