"""The FMU as another tool uses it: its co-simulation stepped through FMPy, its joint torques
set by biogait's controller at the paper's 1 kHz (held for each 1 ms step), so that the
model walks instead of collapsing as it does with no torques.

    biogait export-fmu --out amini2025.fmu
    python -m biogait.examples.fmu_walk amini2025.fmu [--controller robust] [--cycles 2]

At every 1 ms the controller reads the FMU's states, computes the torques as
``biogait simulate --mode held`` does (the control law of ``controller/control_law.py``
at the update's time, the reference sampled there), and sets them as the FMU's inputs
for the next ``fmi2DoStep``. :func:`walk_fmu` returns the run; the command prints how far
it walked. (tests/test_fmu.py: the baseline's 2 s stay within 1e-3 rad of ``biogait
simulate``'s.)
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass

import numpy as np

from biogait.controller.limits import MIN_PELVIS_HEIGHT, TILT_LIMITS
from biogait.controller.parameters import controller_path, load_controller
from biogait.controller.reference import RAW_PERIOD
from biogait.controller.simulation import (
    CONTROL_PERIOD,
    closed_loop_functions,
    tracked_reference_and_start,
)
from biogait.model import load


@dataclass
class FmuWalk:
    """A run of the FMU under the controller: ``times`` (s, each update's), ``states``
    (2n × updates, the FMU's q and q̇ at each update, the model's coordinate order),
    ``fall_time`` (s; None if it walked) and the controller's name."""

    times: np.ndarray
    states: np.ndarray
    fall_time: float | None
    controller: str


def walk_fmu(fmu: str, controller: str = "robust", duration: float = 2 * RAW_PERIOD) -> FmuWalk:
    """Step the co-simulation FMU ``fmu`` for ``duration`` s under the shipped (or file)
    ``controller``, from the controller's start state (module docstring)."""
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    model = load()
    parameters = load_controller(controller_path(controller), model)
    reference, x0, _ = tracked_reference_and_start(model, parameters)
    rows = reference.controller_rows(model.actuated)
    update = closed_loop_functions(model)["update_sampled"]
    c, p = parameters.vector(), model.default_parameters

    description = read_model_description(fmu)
    reference_of = {v.name: v.valueReference for v in description.modelVariables}
    n = model.n_coordinates
    state_refs = [reference_of[name] for name in model.coordinates] + [
        reference_of[f"{name}_speed"] for name in model.coordinates
    ]
    torque_refs = [reference_of[f"tau_{joint}"] for joint in model.actuated]
    parameter_refs = [reference_of[name] for name in model.parameter_names]
    slave = FMU2Slave(
        guid=description.guid,
        unzipDirectory=extract(fmu),
        modelIdentifier=description.coSimulation.modelIdentifier,
        instanceName="walk",
    )
    slave.instantiate()
    try:
        slave.setupExperiment(startTime=0.0)
        slave.enterInitializationMode()
        slave.setReal(state_refs, list(x0))
        slave.setReal(parameter_refs, list(p))
        slave.exitInitializationMode()
        times, states, fall_time = [], [], None
        tilt_low, tilt_high = TILT_LIMITS
        for k in range(round(duration / CONTROL_PERIOD)):
            t = k * CONTROL_PERIOD
            x = np.array(slave.getReal(state_refs))
            if not (
                tilt_low <= x[model.tilt_index] <= tilt_high
                and x[model.height_index] >= MIN_PELVIS_HEIGHT
            ):
                fall_time = t
                break
            times.append(t)
            states.append(x)
            tau = np.array(update(x, t, c, rows.samples([t])[:, 0], p, np.zeros(3))[1]).ravel()
            slave.setReal(torque_refs, list(tau))
            slave.doStep(currentCommunicationPoint=t, communicationStepSize=CONTROL_PERIOD)
        slave.terminate()
    finally:
        slave.freeInstance()
    return FmuWalk(np.array(times), np.array(states).T.reshape(2 * n, -1), fall_time, controller)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("fmu", help="the FMU biogait export-fmu wrote")
    parser.add_argument(
        "--controller",
        default="robust",
        help="a shipped controller's name or a controller file (default robust)",
    )
    parser.add_argument(
        "--cycles",
        type=float,
        default=2.0,
        help=f"gait cycles of {RAW_PERIOD:g} s to walk (default 2)",
    )
    args = parser.parse_args(argv)
    run = walk_fmu(args.fmu, args.controller, args.cycles * RAW_PERIOD)
    model = load()
    walked = run.states[model.forward_index, -1] - run.states[model.forward_index, 0]
    outcome = "walked" if run.fall_time is None else f"fell at {run.fall_time:.3f} s"
    print(
        f"the FMU under the {run.controller} controller: {outcome}, {walked:.2f} m in "
        f"{run.times[-1] + CONTROL_PERIOD:.2f} s"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
