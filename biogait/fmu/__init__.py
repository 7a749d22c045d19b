"""An FMI 2.0 FMU of a generated model, for model exchange and co-simulation: the passive
plant with its smooth foot contact (:func:`export_fmu`).

Variables, by value reference from 0 (``modelDescription.xml`` lists each with its unit
and description):

* the states: q, then q̇ (``<coordinate>_speed``), coordinate order;
* their derivatives ``der(...)``;
* the inputs: the joint torques ``tau_<joint>`` (N m) and the horizontal ``push`` force
  on the model's push point (N, + forward);
* the outputs: each foot's ground reaction force (``grf_<side>_x``, ``grf_<side>_y``, N,
  ground frame), the pelvis pose (the base's rotation and translations), and each joint's
  angle and speed (``angle_<joint>`` rad, ``speed_<joint>`` rad/s), so that a controller
  can be wired to them;
* the parameters of the model file, settable before initialization.

The derivatives are ``forward_dynamics(q, q̇, τ, f(q, q̇, push), p)``, the contact wrenches
f from the Hunt–Crossley law that the simulation uses (``biogait/contact/``): one
CasADi function generated to C at export time and compiled with the FMI glue (``fmi2.c``)
into ``binaries/linux64/<model>.so``; the C sources ship in ``sources/`` and are listed in
``modelDescription.xml`` (FMPy's ``build_platform_binary`` rebuilds the binary from
them). Co-simulation steps the same function with an embedded RK4 of
:data:`CO_SIMULATION_STEP`. ``ModelStructure`` gives each output's and derivative's
dependencies on the states and inputs, from the sparsity of the function's Jacobian, and
the directional derivatives come from that Jacobian, generated to C beside it.
"""

from __future__ import annotations

import hashlib
import subprocess
import tempfile
import uuid
import zipfile
from pathlib import Path
from xml.sax.saxutils import quoteattr

import casadi as ca
import numpy as np

from ..atomic import SIGNATURE
from ..clib import compiler
from ..controller.results import coordinate_unit
from ..controller.simulation import point_wrenches
from ..legs import foot_spheres
from ..model import GeneratedModel

GLUE = Path(__file__).resolve().parent / "fmi2.c"
CO_SIMULATION_STEP = 1e-4  # s, the embedded RK4's longest step (the contact's stiffness)
DEFAULT_EXPERIMENT = {"startTime": 0.0, "stopTime": 1.0, "tolerance": 1e-6, "stepSize": 1e-3}
PARAMETER_UNITS = {"mass": "kg", "inertia": "kg.m2", "radius": "m", "gravity": "m/s2"}
UNITS = ("rad", "m", "rad/s", "m/s", "rad/s2", "m/s2", "N.m", "N", "kg", "kg.m2", "m/s2")
SAMPLE_INTERVAL = 1e-3  # s, between the states simulate_plant returns


def _plant_jacobian(model: GeneratedModel):
    """Symbols (x, u, p) and the Jacobian of (ẋ, y) of :func:`plant_function` with respect
    to (x, u), sparse (SX)."""
    rate = plant_function(model)
    x, u, p = (ca.SX.sym(n, rate.size_in(k)) for k, n in enumerate(("x", "u", "p")))
    return x, u, p, ca.jacobian(ca.vertcat(*rate(x, u, p)), ca.vertcat(x, u))


def jacobian_function(model: GeneratedModel) -> ca.Function:
    """``<model>_fmu_jacobian(x, u, p) → J``: that Jacobian, dense, for the FMU's
    directional derivatives."""
    x, u, p, J = _plant_jacobian(model)
    return ca.Function(
        f"{model.name}_fmu_jacobian",
        [x, u, p],
        [ca.densify(J)],
        ["x", "u", "p"],
        ["J"],
        {"cse": True},
    )


def plant_function(model: GeneratedModel) -> ca.Function:
    """``<model>_fmu_rate(x, u, p) → (ẋ, y)``: the passive plant with contact (module
    docstring), x = (q, q̇), u = (τ, push)."""
    n, n_a = model.n_coordinates, len(model.actuated)
    x, u = ca.SX.sym("x", 2 * n), ca.SX.sym("u", n_a + 1)
    p = ca.SX.sym("p", len(model.parameter_names))
    q, qd = x[:n], x[n:]
    f = point_wrenches(model, q, qd, p, u[n_a])
    qdd = model["forward_dynamics"](q, qd, u[:n_a], f, p)
    grf = []
    for side in ("r", "l"):
        _, rows = foot_spheres(model, side)
        grf += [sum(f[3 * i] for i in rows), sum(f[3 * i + 1] for i in rows)]
    pose = [q[model.tilt_index], q[model.forward_index], q[model.height_index]]
    joints = [q[i] for i in model.actuated_index] + [qd[i] for i in model.actuated_index]
    return ca.Function(
        f"{model.name}_fmu_rate",
        [x, u, p],
        [ca.vertcat(qd, qdd), ca.vertcat(*grf, *pose, *joints)],
        ["x", "u", "p"],
        ["xdot", "y"],
        {"cse": True},
    )


def variables(model: GeneratedModel) -> list[dict]:
    """Every FMU variable in value-reference order: name, causality, unit, description,
    start (or None)."""
    from ..controller.reference import CONSISTENT_REFERENCE, model_gait
    from ..controller.simulation import reference_state

    n = model.n_coordinates
    start = reference_state(model, model_gait(model, CONSISTENT_REFERENCE))
    states = []
    for i, c in enumerate(model.coordinates):
        unit = coordinate_unit(model, c)
        states.append(
            {
                "name": c,
                "kind": "state",
                "unit": unit,
                "start": float(start[i]),
                "description": f"coordinate {c}",
            }
        )
    for i, c in enumerate(model.coordinates):
        unit = coordinate_unit(model, c) + "/s"
        states.append(
            {
                "name": f"{c}_speed",
                "kind": "state",
                "unit": unit,
                "start": float(start[n + i]),
                "description": f"velocity of {c}",
            }
        )
    derivatives = [
        {
            "name": f"der({s['name']})",
            "kind": "derivative",
            "unit": s["unit"] + "/s" if not s["unit"].endswith("/s") else s["unit"] + "2",
            "start": None,
            "of": k + 1,
            "description": f"time derivative of {s['name']}",
        }
        for k, s in enumerate(states)
    ]
    inputs = [
        {
            "name": f"tau_{j}",
            "kind": "input",
            "unit": "N.m",
            "start": 0.0,
            "description": f"torque of joint {j}",
        }
        for j in model.actuated
    ]
    inputs.append(
        {
            "name": "push",
            "kind": "input",
            "unit": "N",
            "start": 0.0,
            "description": "horizontal force on the push point, + forward",
        }
    )
    base = model.manifest["base"]
    outputs = [
        {
            "name": f"grf_{side}_{axis}",
            "kind": "output",
            "unit": "N",
            "start": None,
            "description": f"{'right' if side == 'r' else 'left'} foot's ground reaction "
            f"force, {axis} (ground frame)",
        }
        for side in ("r", "l")
        for axis in ("x", "y")
    ]
    outputs += [
        {
            "name": f"pose_{base[key]}",
            "kind": "output",
            "unit": coordinate_unit(model, base[key]),
            "start": None,
            "description": f"pelvis pose: {base[key]}",
        }
        for key in ("rotation", "x", "y")
    ]
    outputs += [
        {
            "name": f"{kind}_{j}",
            "kind": "output",
            "unit": unit,
            "start": None,
            "description": f"{what} of joint {j}",
        }
        for kind, unit, what in (("angle", "rad", "angle"), ("speed", "rad/s", "speed"))
        for j in model.actuated
    ]
    parameters = [
        {
            "name": name,
            "kind": "parameter",
            "start": float(value),
            "unit": PARAMETER_UNITS.get(name.rsplit(".", 1)[-1], "m"),
            "description": f"model parameter {name} (the model file's value)",
        }
        for name, value in zip(model.parameter_names, model.default_parameters)
    ]
    return states + derivatives + inputs + outputs + parameters


def guid(model: GeneratedModel) -> str:
    from .. import __version__

    digest = hashlib.sha256(
        (
            model.manifest["model_file_sha256"] + model.manifest["generator_sha256"] + __version__
        ).encode()
    ).hexdigest()
    return "{" + str(uuid.UUID(digest[:32])) + "}"


def model_description(model: GeneratedModel, every: list[dict]) -> str:
    """``modelDescription.xml`` of the FMU with its variables ``every`` (:func:`variables`)."""
    from .. import __version__

    attributes = {
        "state": ('causality="local" variability="continuous" initial="exact"'),
        "derivative": 'causality="local" variability="continuous" initial="calculated"',
        "input": 'causality="input" variability="continuous"',
        "output": 'causality="output" variability="continuous" initial="calculated"',
        "parameter": 'causality="parameter" variability="fixed" initial="exact"',
    }
    lines = [
        '<?xml version="1.0" encoding="UTF-8"?>',
        f"<!-- {SIGNATURE} {__version__} -->",
        f'<fmiModelDescription fmiVersion="2.0" modelName="{model.name}" '
        f'guid="{guid(model)}" description="biogait model {model.name}: the passive '
        'planar plant with smooth foot contact" '
        f'generationTool="biogait {__version__}" variableNamingConvention="flat" '
        'numberOfEventIndicators="0">',
        f'  <ModelExchange modelIdentifier="{model.name}" canGetAndSetFMUstate="false" '
        'canSerializeFMUstate="false" providesDirectionalDerivative="true">',
        *_source_files(model),
        "  </ModelExchange>",
        f'  <CoSimulation modelIdentifier="{model.name}" '
        'canHandleVariableCommunicationStepSize="true" canInterpolateInputs="false" '
        'maxOutputDerivativeOrder="0" '
        'canGetAndSetFMUstate="false" canSerializeFMUstate="false" '
        'providesDirectionalDerivative="true">',
        *_source_files(model),
        "  </CoSimulation>",
        "  <UnitDefinitions>",
    ]
    lines += [f'    <Unit name="{unit}"/>' for unit in sorted(set(UNITS))] + [
        "  </UnitDefinitions>",
        "  <DefaultExperiment "
        + " ".join(f'{k}="{v!r}"' for k, v in DEFAULT_EXPERIMENT.items())
        + "/>",
        "  <ModelVariables>",
    ]
    for vr, var in enumerate(every):
        real = f'unit="{var["unit"]}"'
        if var["start"] is not None:
            real += f' start="{var["start"]!r}"'
        if var["kind"] == "derivative":
            real += f' derivative="{var["of"]}"'
        lines += [
            f'    <ScalarVariable name={quoteattr(var["name"])} valueReference="{vr}" '
            f"description={quoteattr(var['description'])} {attributes[var['kind']]}>",
            f"      <Real {real}/>",
            "    </ScalarVariable>",
        ]
    index = {
        kind: [i + 1 for i, v in enumerate(every) if v["kind"] == kind]
        for kind in ("state", "input", "derivative", "output")
    }
    depends = dependencies(model, index)
    lines += ["  </ModelVariables>", "  <ModelStructure>", "    <Outputs>"]
    lines += [f'      <Unknown index="{i}" dependencies="{depends[i]}"/>' for i in index["output"]]
    lines += ["    </Outputs>", "    <Derivatives>"]
    lines += [
        f'      <Unknown index="{i}" dependencies="{depends[i]}"/>' for i in index["derivative"]
    ]
    lines += ["    </Derivatives>", "    <InitialUnknowns>"]
    lines += [
        f'      <Unknown index="{i}"/>' for i in sorted(index["output"] + index["derivative"])
    ]
    lines += ["    </InitialUnknowns>", "  </ModelStructure>", "</fmiModelDescription>", ""]
    return "\n".join(lines)


def _source_files(model: GeneratedModel) -> list[str]:
    """``<SourceFiles>`` of the FMU's C sources (the header beside them in sources/)."""
    return (
        ["    <SourceFiles>"]
        + [f'      <File name="{name}"/>' for name in (GLUE.name, f"{model.name}_fmu_rate.c")]
        + ["    </SourceFiles>"]
    )


def dependencies(model: GeneratedModel, index: dict[str, list[int]]) -> dict[int, str]:
    """Each derivative's and output's variable index → the indices (1-based, as
    ``ModelStructure`` counts) of the states and inputs it depends on, from the sparsity of
    the plant function's Jacobian; ``index`` lists each kind's variable indices."""
    pattern = _plant_jacobian(model)[3].sparsity()
    knowns = index["state"] + index["input"]
    unknowns = index["derivative"] + index["output"]
    rows = {i: [] for i in unknowns}
    for row, column in zip(*pattern.get_triplet()):
        rows[unknowns[row]].append(knowns[column])
    return {i: " ".join(map(str, sorted(known))) for i, known in rows.items()}


def _config(model: GeneratedModel, every: list[dict]) -> str:
    def values(kind):
        return "{" + ", ".join(repr(v["start"]) for v in every if v["kind"] == kind) + "}"

    count = {
        kind: sum(v["kind"] == kind for v in every)
        for kind in ("state", "input", "output", "parameter")
    }
    return "\n".join(
        [
            f'#define FMU_GUID "{guid(model)}"',
            f"#define FMU_NX {count['state']}",
            f"#define FMU_NU {count['input']}",
            f"#define FMU_NY {count['output']}",
            f"#define FMU_NP {count['parameter']}",
            f"#define FMU_RATE {model.name}_fmu_rate",
            f"#define FMU_RATE_WORK {model.name}_fmu_rate_work",
            f"#define FMU_JACOBIAN {model.name}_fmu_jacobian",
            f"#define FMU_JACOBIAN_WORK {model.name}_fmu_jacobian_work",
            f"#define FMU_CS_SUBSTEP {CO_SIMULATION_STEP!r}",
            f"#define FMU_DEFAULT_STATES {values('state')}",
            f"#define FMU_DEFAULT_PARAMETERS {values('parameter')}",
            "",
        ]
    )


def export_fmu(model: GeneratedModel, out: Path) -> Path:
    """Write the FMU to ``out`` (a .fmu; a zip archive whose comment carries biogait's
    signature): modelDescription.xml, binaries/linux64/<model>.so, and sources/."""
    every = variables(model)
    with tempfile.TemporaryDirectory() as scratch:
        folder = Path(scratch)
        generator = ca.CodeGenerator(f"{model.name}_fmu_rate.c")
        generator.add(plant_function(model))
        generator.add(jacobian_function(model))
        generator.generate(str(folder) + "/")
        (folder / "fmu_config.h").write_text(_config(model, every))
        (folder / GLUE.name).write_bytes(GLUE.read_bytes())
        library = folder / f"{model.name}.so"
        subprocess.run(
            [
                compiler(),
                "-O2",
                "-fPIC",
                "-shared",
                f"-I{folder}",
                str(folder / GLUE.name),
                str(folder / f"{model.name}_fmu_rate.c"),
                "-lm",
                "-o",
                str(library),
            ],
            check=True,
            capture_output=True,
            text=True,
        )
        with zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as archive:
            archive.writestr("modelDescription.xml", model_description(model, every))
            archive.write(library, f"binaries/linux64/{model.name}.so")
            for name in (GLUE.name, "fmu_config.h", f"{model.name}_fmu_rate.c"):
                archive.write(folder / name, f"sources/{name}")
            from .. import __version__

            archive.comment = f"{SIGNATURE} {__version__}".encode()
    return Path(out)


def simulate_plant(
    model: GeneratedModel,
    x0: np.ndarray,
    duration: float,
    inputs: np.ndarray | None = None,
    parameters: np.ndarray | None = None,
    step: float = 2e-4,
) -> tuple[np.ndarray, np.ndarray]:
    """biogait's own integration of the FMU's plant: RK4 at ``step`` s of the same
    function, under constant ``inputs`` (τ N m, push N; default zero) and ``parameters``
    (default the model file's); (times s, states 2n × samples) every SAMPLE_INTERVAL."""
    rate = plant_function(model)
    n_a = len(model.actuated)
    u = np.zeros(n_a + 1) if inputs is None else np.asarray(inputs, dtype=float)
    p = model.default_parameters if parameters is None else np.asarray(parameters, dtype=float)

    def f(x):
        return np.array(rate(x, u, p)[0]).ravel()

    x, samples, times = np.array(x0, dtype=float), [np.array(x0, dtype=float)], [0.0]
    per_sample = round(SAMPLE_INTERVAL / step)
    for k in range(round(duration / SAMPLE_INTERVAL)):
        for _ in range(per_sample):
            k1 = f(x)
            k2 = f(x + step / 2 * k1)
            k3 = f(x + step / 2 * k2)
            k4 = f(x + step * k3)
            x = x + step / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        samples.append(x.copy())
        times.append((k + 1) * SAMPLE_INTERVAL)
    return np.array(times), np.array(samples).T
