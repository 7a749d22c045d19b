"""`biogait export-fmu`: an FMI 2.0 model-exchange FMU that FMPy validates, whose
variables carry units and descriptions, and whose CVode simulation follows biogait's own
integration of the same plant under the same inputs and parameters."""

import xml.etree.ElementTree as ET
import zipfile

import numpy as np
import pytest
from fmpy import simulate_fmu
from fmpy.validation import validate_fmu

from biogait.atomic import written_by_biogait
from biogait.cli import main
from biogait.fmu import simulate_plant, variables

DURATION = 0.3  # s: the model collapses onto its feet under gravity, then rests on them


@pytest.fixture(scope="module")
def fmu(model, tmp_path_factory):
    path = tmp_path_factory.mktemp("fmu") / f"{model.name}.fmu"
    assert main(["export-fmu", "--out", str(path)]) == 0
    return path


def test_fmpy_finds_no_problem_and_every_variable_has_a_unit_and_description(model, fmu):
    assert validate_fmu(str(fmu)) == []
    with zipfile.ZipFile(fmu) as archive:
        root = ET.fromstring(archive.read("modelDescription.xml"))
        assert f"binaries/linux64/{model.name}.so" in archive.namelist()
    scalars = root.find("ModelVariables").findall("ScalarVariable")
    assert len(scalars) == len(variables(model))
    for scalar in scalars:
        assert scalar.get("description") and scalar.find("Real").get("unit"), scalar.attrib
    causality = [s.get("causality") for s in scalars]
    assert causality.count("input") == len(model.actuated) + 1
    assert causality.count("parameter") == len(model.parameter_names)
    assert written_by_biogait(fmu)


def _states(model):
    return [v["name"] for v in variables(model) if v["kind"] == "state"]


@pytest.mark.parametrize(
    "inputs, parameters",
    [
        ({}, {}),
        ({"tau_hip_flexion_r": 20.0, "tau_knee_angle_l": -10.0, "push": 80.0}, {"hat.mass": 45.0}),
    ],
)
def test_cvode_follows_our_integration_of_the_same_plant(model, fmu, inputs, parameters):
    names = _states(model)
    start = {**parameters, **inputs}
    result = simulate_fmu(
        str(fmu),
        solver="CVode",
        stop_time=DURATION,
        output_interval=1e-3,
        relative_tolerance=1e-10,
        start_values=start,
        output=names,
    )
    theirs = np.array([result[name] for name in names])
    order = [f"tau_{j}" for j in model.actuated] + ["push"]
    u = np.array([inputs.get(name, 0.0) for name in order])
    p = model.parameters(parameters)
    x0 = np.array([v["start"] for v in variables(model) if v["kind"] == "state"])
    times, ours = simulate_plant(model, x0, DURATION, u, p, step=1e-4)
    np.testing.assert_allclose(result["time"], times, atol=1e-9)
    n = model.n_coordinates
    assert np.abs(ours[:n] - x0[:n, None]).max() > 0.05  # it moved
    np.testing.assert_allclose(theirs[:n], ours[:n], rtol=0, atol=1e-5)  # rad, m
    np.testing.assert_allclose(theirs[n:], ours[n:], rtol=0, atol=1e-3)  # rad/s, m/s


def test_a_fixed_parameter_is_refused_after_initialization_and_an_infinity_is_caught(
    model, fmu, tmp_path
):
    """FMI 2.0's rules for a parameter of variability "fixed": settable until
    fmi2ExitInitializationMode, refused (fmi2Error) after it, settable again after
    fmi2Reset; a state of ±Inf makes the derivatives fmi2Discard, as NaN does."""
    from fmpy import extract, read_model_description
    from fmpy.fmi1 import FMICallException  # FMPy raises it for FMI 2.0 calls too
    from fmpy.fmi2 import FMU2Model

    description = read_model_description(str(fmu))
    references = {v.name: v.valueReference for v in description.modelVariables}
    unzipped = extract(str(fmu), unzipdir=str(tmp_path / "unzipped"))
    instance = FMU2Model(
        guid=description.guid,
        unzipDirectory=unzipped,
        modelIdentifier=description.modelExchange.modelIdentifier,
        instanceName="probe",
    )
    instance.instantiate()
    instance.setupExperiment(startTime=0.0)
    instance.enterInitializationMode()
    mass = references["hat.mass"]
    instance.setReal([mass], [45.0])
    instance.exitInitializationMode()
    assert instance.getReal([mass]) == [45.0]
    with pytest.raises(FMICallException):
        instance.setReal([mass], [-5.0])
    assert instance.getReal([mass]) == [45.0]
    import ctypes

    count = len(_states(model))
    derivatives = (ctypes.c_double * count)()
    state = references[_states(model)[-1]]
    for bad in (np.inf, -np.inf, np.nan):
        instance.setReal([state], [bad])
        with pytest.raises(FMICallException):
            instance.getDerivatives(derivatives, count)
    instance.reset()
    instance.setReal([mass], [50.0])
    assert instance.getReal([mass]) == [50.0]
    instance.terminate()
    instance.freeInstance()


def test_the_co_simulation_walks_under_biogaits_controller_as_the_held_loop_does(model, fmu):
    """biogait/examples/fmu_walk.py: FMPy steps the co-simulation FMU (embedded RK4) by
    1 ms, the baseline controller's torques held over each step, as an outside loop. It
    walks the baseline gait for 2 s, and every coordinate stays within 1e-3 (rad or m) of
    `biogait simulate`'s run (held mode, Rodas3 at 1 ms) from the same start."""
    from biogait.controller.parameters import controller_path, load_controller
    from biogait.controller.simulation import ClosedLoop, tracked_reference_and_start
    from biogait.examples.fmu_walk import walk_fmu

    run = walk_fmu(str(fmu), "baseline", duration=2.0)
    assert run.fall_time is None and run.states.shape == (2 * model.n_coordinates, 2000)
    assert run.states[model.forward_index, -1] - run.states[model.forward_index, 0] > 2.0
    controller = load_controller(controller_path("baseline"), model)
    reference, x0, _ = tracked_reference_and_start(model, controller)
    ours = ClosedLoop(model, mode="held").run(
        x0, 2.0, controller.vector(), reference, model.default_parameters
    )
    n = model.n_coordinates
    assert np.abs(run.states[:n] - ours["x"][:n]).max() < 1e-3


def test_the_description_has_sources_a_default_experiment_and_dependencies(model, fmu, tmp_path):
    """What Modelica and SSP tools read: both interfaces with their source files, from
    which FMPy's build_platform_binary rebuilds a binary that simulates the same; a
    DefaultExperiment; the joints as outputs; and dependencies: a joint's angle output on
    its own state only, a speed's derivative on the torques and the push."""
    from fmpy import read_model_description
    from fmpy.build import build_platform_binary

    description = read_model_description(str(fmu))
    assert description.modelExchange and description.coSimulation
    with zipfile.ZipFile(fmu) as archive:
        root = ET.fromstring(archive.read("modelDescription.xml"))
    for interface in ("ModelExchange", "CoSimulation"):
        files = root.find(interface).find("SourceFiles").findall("File")
        assert [f.get("name") for f in files] == ["fmi2.c", f"{model.name}_fmu_rate.c"]
    assert description.defaultExperiment.stopTime == "1.0"
    unzipped = tmp_path / "unzipped"
    with zipfile.ZipFile(fmu) as archive:
        archive.extractall(unzipped)
    binary = unzipped / "binaries" / "linux64" / f"{model.name}.so"
    binary.unlink()
    build_platform_binary(str(unzipped))
    assert binary.is_file()
    runs = [
        simulate_fmu(
            str(path),
            fmi_type="CoSimulation",
            stop_time=0.05,
            output=[f"angle_{model.actuated[0]}"],
        )
        for path in (fmu, unzipped)
    ]
    assert np.array_equal(*(run[f"angle_{model.actuated[0]}"] for run in runs))
    outputs = {o.variable.name: o for o in description.outputs}
    joint = model.actuated[1]
    assert [v.name for v in outputs[f"angle_{joint}"].dependencies] == [joint]
    speed = next(d for d in description.derivatives if d.variable.name == f"der({joint}_speed)")
    names = {v.name for v in speed.dependencies}
    assert {f"tau_{j}" for j in model.actuated} | {"push"} <= names


def test_directional_derivatives_are_the_plants_jacobian(model, fmu, tmp_path):
    """fmi2GetDirectionalDerivative of every derivative and output along a random
    direction of the states and inputs equals the plant function's Jacobian times it (the
    same CasADi Jacobian, here in Python), at a state with the feet loaded."""
    import casadi as ca
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Model

    from biogait.fmu import plant_function

    description = read_model_description(str(fmu))
    kinds = {v.valueReference: v for v in description.modelVariables}
    every = variables(model)
    knowns = [vr for vr, v in enumerate(every) if v["kind"] in ("state", "input")]
    unknowns = [vr for vr, v in enumerate(every) if v["kind"] in ("derivative", "output")]
    assert {kinds[vr].causality for vr in unknowns} == {"local", "output"}
    instance = FMU2Model(
        guid=description.guid,
        unzipDirectory=extract(str(fmu), unzipdir=str(tmp_path / "unzipped")),
        modelIdentifier=description.modelExchange.modelIdentifier,
        instanceName="jacobian",
    )
    instance.instantiate()
    instance.setupExperiment(startTime=0.0)
    instance.enterInitializationMode()
    instance.exitInitializationMode()
    rng = np.random.default_rng(41)
    x = np.array([v["start"] for v in every if v["kind"] == "state"])
    u = rng.normal(0, 20, len(model.actuated) + 1)
    instance.setReal([vr for vr in knowns if every[vr]["kind"] == "input"], list(u))
    direction = rng.normal(size=len(knowns))
    theirs = np.array(instance.getDirectionalDerivative(unknowns, knowns, list(direction)))
    rate = plant_function(model)
    xs, us = ca.SX.sym("x", x.size), ca.SX.sym("u", u.size)
    J = ca.Function(
        "J",
        [xs, us],
        [ca.jacobian(ca.vertcat(*rate(xs, us, model.default_parameters)), ca.vertcat(xs, us))],
    )
    ours = np.array(J(x, u)) @ direction
    np.testing.assert_allclose(theirs, ours, rtol=1e-12, atol=1e-12 * np.abs(ours).max())
    instance.terminate()
    instance.freeInstance()
