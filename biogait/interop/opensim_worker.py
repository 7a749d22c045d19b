"""OpenSim work in a process of its own.

OpenSim's Python wheel bundles its own CasADi build: importing both in one process fails
with undefined symbols, whichever comes second. So nothing that imports casadi may import
this module's ``opensim``; callers run it as a subprocess through :func:`run_task`, which
passes JSON on stdin and reads JSON from stdout.

Tasks:
  ``sphere_contact``  OpenSim's SmoothSphereHalfSpaceForce on a sphere at given positions
                      and velocities against level ground (y = 0, solid below), or a plane
                      through the origin at ``slope`` deg (+ rising along x): the force on
                      the sphere (fx, fy) and the moment about its centre (mz).
  ``export_osim``     write a model file as an OpenSim model (.osim), see export_osim.
  ``osim_dynamics``   Simbody's M, bias, point kinematics and contact forces of an .osim
                      model at given states, in biogait's coordinate order.
  ``opensim_plant``   our compiled controller driving OpenSim's forward dynamics.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys

from ..contact import CONTACT_LAWS


def _opensim():
    """The opensim module, its log file (opensim.log in the working folder) switched off."""
    import opensim

    opensim.Logger.removeFileSink()
    return opensim


def sphere_contact(request: dict) -> dict:
    osim = _opensim()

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
        ground = _ground_half_space(
            osim, model, f"floor_{len(forces)}", math.radians(request.get("slope", 0.0))
        )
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
        for coordinate, value, speed in zip(
            coordinates, (case["angle"], x, y), (case["omega"], vx, vy)
        ):
            coordinate.setValue(state, value, False)
            coordinate.setSpeedValue(state, speed)
        model.realizeDynamics(state)
        values = forces[case["radius"]].getRecordValues(state)
        # record: sphere force (x, y, z), sphere torque about the body origin (x, y, z), ...
        results.append([values.get(0), values.get(1), values.get(5)])
    return {"wrenches": results, "opensim_version": osim.GetVersion()}


def _ground_half_space(osim, model, name: str, slope: float = 0.0):
    """Ground through the origin rising at ``slope`` rad along x, solid below: the
    half-space's x axis (its outward normal is -x) rotated by slope - 90 deg about z points
    into the ground; level ground y = 0 by default."""
    ground = osim.ContactHalfSpace(
        osim.Vec3(0), osim.Vec3(0, 0, slope - 0.5 * math.pi), model.getGround(), name
    )
    model.addContactGeometry(ground)
    return ground


def build_osim(osim, description):
    """An OpenSim model of a biogait model description (codegen.model_file.Model): bodies
    with mass, centre of mass and inertia (Izz; Ixx = Iyy = Izz, irrelevant in the plane),
    a planar joint for the base, pin joints about z at each body's joint (so angles and
    signs are biogait's), the contact spheres as their law's OpenSim force (the
    SmoothSphereHalfSpaceForce of the Hunt–Crossley law) against the ground half-space,
    every other point as a marker, and a coordinate actuator on every joint."""
    model = osim.Model()
    model.setName(description.name)
    model.setGravity(osim.Vec3(0, -description.gravity, 0))
    bodies = {}
    for b in description.bodies:
        body = osim.Body(
            b.name,
            b.mass,
            osim.Vec3(b.com[0], b.com[1], 0),
            osim.Inertia(b.inertia, b.inertia, b.inertia),
        )
        model.addBody(body)
        bodies[b.name] = body
        if b.parent is None:
            joint = osim.PlanarJoint(f"{b.name}_base", model.getGround(), body)
            names = (description.base.rotation, description.base.x, description.base.y)
            for i, name in enumerate(names):
                joint.upd_coordinates(i).setName(name)
        else:
            x, y = b.joint_in_parent
            joint = osim.PinJoint(
                f"{b.joint}_joint",
                bodies[b.parent],
                osim.Vec3(x, y, 0),
                osim.Vec3(0),
                body,
                osim.Vec3(0),
                osim.Vec3(0),
            )
            joint.upd_coordinates(0).setName(b.joint)
            joint.upd_coordinates(0).setRangeMin(-math.pi)
            joint.upd_coordinates(0).setRangeMax(math.pi)
        model.addJoint(joint)
    if any(pt.radius is not None for pt in description.points):
        law = CONTACT_LAWS[description.contact.law]
        if law.opensim_force is None:
            raise ValueError(f"the {law.name} contact law has no OpenSim counterpart")
        ground = _ground_half_space(osim, model, "ground_contact")
    for pt in description.points:
        if pt.radius is None:  # a plain point (such as the push point): a marker
            model.addMarker(
                osim.Marker(pt.name, bodies[pt.body], osim.Vec3(pt.position[0], pt.position[1], 0))
            )
            continue
        sphere = osim.ContactSphere(
            pt.radius,
            osim.Vec3(pt.position[0], pt.position[1], 0),
            bodies[pt.body],
            f"{pt.name}_sphere",
        )
        model.addContactGeometry(sphere)
        force = getattr(osim, law.opensim_force)(f"{pt.name}_contact", sphere, ground)
        for name, value in description.contact.constants.items():
            getattr(force, f"set_{name}")(value)
        model.addForce(force)
    for b in description.bodies:
        if b.parent is not None:
            actuator = osim.CoordinateActuator(b.joint)
            actuator.setName(f"{b.joint}_torque")
            actuator.setOptimalForce(1.0)
            model.addForce(actuator)
    model.finalizeConnections()
    return model


def export_osim(request: dict) -> dict:
    osim = _opensim()

    from ..codegen.model_file import load_model

    model = build_osim(osim, load_model(request["model_file"]))
    model.initSystem()
    model.printToXML(request["out"])
    osim.Model(request["out"]).initSystem()  # loads back (its log goes to the caller)
    return {"out": request["out"], "opensim_version": osim.GetVersion()}


def osim_dynamics(request: dict) -> dict:
    """At each state (q, q̇ in biogait's ``coordinates`` order): M, the bias h (Coriolis,
    centrifugal and gravity: inverse dynamics at zero acceleration with contact off), the
    position and velocity of each named point (a contact sphere's centre or a body
    station; those with a ``radius`` are the contact spheres, in the order of the model),
    and each sphere's contact wrench about its centre."""
    osim = _opensim()

    model = osim.Model(request["osim"])
    state = model.initSystem()
    coordinates = [model.getCoordinateSet().get(name) for name in request["coordinates"]]
    # the mobility (u) index of each coordinate, found by setting its speed alone
    u_index = []
    for coordinate in coordinates:
        for other in coordinates:
            other.setSpeedValue(state, 0.0)
        coordinate.setSpeedValue(state, 1.0)
        u = state.getU()
        u_index.append(max(range(u.size()), key=lambda i: abs(u.get(i))))
    contacts = [
        model.getForceSet().get(i)
        for i in range(model.getForceSet().getSize())
        if model.getForceSet().get(i).getConcreteClassName() == "SmoothSphereHalfSpaceForce"
    ]
    points = []
    for point in request["points"]:
        body = model.getBodySet().get(point["body"])
        points.append((body, osim.Vec3(point["position"][0], point["position"][1], 0)))
    matter = model.getMatterSubsystem()
    solver = osim.InverseDynamicsSolver(model)
    n = len(coordinates)
    results = []
    for q, qd in request["states"]:
        for coordinate, value, speed in zip(coordinates, q, qd):
            coordinate.setValue(state, value, False)
            coordinate.setSpeedValue(state, speed)
        model.realizeAcceleration(state)
        M = osim.Matrix()
        matter.calcM(state, M)
        mass = [[M.get(u_index[i], u_index[j]) for j in range(n)] for i in range(n)]
        positions, velocities = [], []
        for body, station in points:
            p = body.findStationLocationInGround(state, station)
            v = body.findStationVelocityInGround(state, station)
            positions.append([p.get(0), p.get(1)])
            velocities.append([v.get(0), v.get(1)])
        wrenches = []
        spheres = [i for i, point in enumerate(request["points"]) if point.get("radius")]
        for force, i in zip(contacts, spheres):
            values = force.getRecordValues(state)  # force, then torque about the body origin
            fx, fy, mz = values.get(0), values.get(1), values.get(5)
            origin = points[i][0].findStationLocationInGround(state, osim.Vec3(0))
            rx, ry = positions[i][0] - origin.get(0), positions[i][1] - origin.get(1)
            wrenches.append([fx, fy, mz - (rx * fy - ry * fx)])  # about the sphere centre
        for force in contacts:
            force.setAppliesForce(state, False)
        zero = osim.Vector(state.getNU(), 0.0)
        tau = solver.solve(state, zero)
        for force in contacts:
            force.setAppliesForce(state, True)
        results.append(
            {
                "M": mass,
                "bias": [tau.get(u_index[i]) for i in range(n)],
                "positions": positions,
                "velocities": velocities,
                "wrenches": wrenches,
            }
        )
    return {"states": results, "opensim_version": osim.GetVersion()}


class CasadiCFunction:
    """A CasADi-generated C function called through ctypes (CasADi's C API), so the
    worker runs our compiled controller without importing casadi."""

    def __init__(self, library: str, name: str, input_sizes, output_sizes):
        import ctypes

        from ..casadi_c_api import bind_casadi_symbol

        self.function, self.arg, self.res, self.iw, self.w = bind_casadi_symbol(
            ctypes.CDLL(library), name
        )
        self.inputs = [(ctypes.c_double * max(n, 1))() for n in input_sizes]
        self.outputs = [(ctypes.c_double * max(n, 1))() for n in output_sizes]
        for i, buffer in enumerate(self.inputs):
            self.arg[i] = ctypes.cast(buffer, ctypes.POINTER(ctypes.c_double))
        for i, buffer in enumerate(self.outputs):
            self.res[i] = ctypes.cast(buffer, ctypes.POINTER(ctypes.c_double))

    def __call__(self, *values):
        for buffer, value in zip(self.inputs, values):
            for i, v in enumerate(value):
                buffer[i] = v
        if self.function(self.arg, self.res, self.iw, self.w, 0):
            raise RuntimeError("the compiled controller failed")
        return [list(out) for out in self.outputs]


def opensim_plant(request: dict) -> dict:
    """Our controller (a CasADi-generated C library, ``outputs(x, t, c, r, p, push)``)
    against OpenSim's forward dynamics: the torques computed every ``control_period`` from
    OpenSim's state and held (actuator overrides) while OpenSim's integrator runs to the
    next update, as the paper did. Returns the states at every update."""
    import time

    osim = _opensim()
    osim.Logger.setLevelString("warn")  # not ten lines per control period
    model = osim.Model(request["osim"])
    actuators = [
        osim.CoordinateActuator.safeDownCast(model.getForceSet().get(f"{j}_torque"))
        for j in request["actuated"]
    ]
    state = model.initSystem()
    for actuator in actuators:
        actuator.overrideActuation(state, True)
    coordinates = [model.getCoordinateSet().get(name) for name in request["coordinates"]]
    n = len(coordinates)
    x0 = request["x0"]
    for i, coordinate in enumerate(coordinates):
        coordinate.setValue(state, x0[i], False)
        coordinate.setSpeedValue(state, x0[n + i])
    controller = CasadiCFunction(
        request["library"], request["function"], request["input_sizes"], request["output_sizes"]
    )
    c, samples, p, push = request["c"], request["samples"], request["p"], request["push"]
    dt, steps = request["control_period"], request["steps"]
    states, torques = [], []
    fall_time = None
    start = time.perf_counter()
    t = 0.0
    for k in range(steps):
        x = [co.getValue(state) for co in coordinates] + [
            co.getSpeedValue(state) for co in coordinates
        ]
        tilt = x[request["tilt_index"]]
        if (
            not (request["tilt_limits"][0] <= tilt <= request["tilt_limits"][1])
            or x[request["height_index"]] < request["min_height"]
        ):
            fall_time = t
            break
        tau = controller(x, [t], c, samples[k], p, push)[0]
        states.append(x)
        torques.append(tau)
        for actuator, value in zip(actuators, tau):
            actuator.setOverrideActuation(state, value)
        manager = osim.Manager(model)
        manager.setIntegratorAccuracy(request["accuracy"])
        state.setTime(t)
        manager.initialize(state)
        t = (k + 1) * dt
        state = osim.State(manager.integrate(t))  # a copy: the manager's dies with it
    return {
        "x": states,
        "tau": torques,
        "fall_time": fall_time,
        "wall_time": time.perf_counter() - start,
        "opensim_version": osim.GetVersion(),
    }


TASKS = {
    "sphere_contact": sphere_contact,
    "export_osim": export_osim,
    "osim_dynamics": osim_dynamics,
    "opensim_plant": opensim_plant,
}


RESULT_MARK = "biogait-result: "


def run_task(task: str, request: dict, timeout: float = 300) -> dict:
    """Run ``task`` in a fresh Python process (OpenSim imported there only). The answer's
    ``log`` holds what OpenSim printed."""
    result = subprocess.run(
        [sys.executable, "-m", "biogait.interop.opensim_worker", task],
        input=json.dumps(request),
        capture_output=True,
        text=True,
        timeout=timeout,
    )
    if result.returncode != 0:
        raise RuntimeError(f"OpenSim worker task {task!r} failed:\n{result.stderr.strip()}")
    lines = [line for line in result.stdout.splitlines() if line.startswith(RESULT_MARK)]
    if not lines:
        raise RuntimeError(f"OpenSim worker task {task!r} returned nothing:\n{result.stdout}")
    answer = json.loads(lines[-1][len(RESULT_MARK) :])
    answer["log"] = [
        line
        for line in result.stdout.splitlines() + result.stderr.splitlines()
        if line and not line.startswith(RESULT_MARK)
    ]
    return answer


def main() -> int:
    task = sys.argv[1]
    print(RESULT_MARK + json.dumps(TASKS[task](json.load(sys.stdin))))  # OpenSim logs too
    return 0


if __name__ == "__main__":
    sys.exit(main())
