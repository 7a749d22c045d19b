"""OpenSim as the plant: our compiled controller against OpenSim's forward dynamics.

The model is exported to an .osim (``export_osim``), the control law (``outputs`` of
:func:`closed_loop_functions`) generated to C, and both handed to an OpenSim worker process
(OpenSim and CasADi cannot share one). The worker calls the controller through ctypes every
control period from OpenSim's state and holds the torques (actuator overrides) while
OpenSim's integrator (RungeKuttaMerson, ``accuracy``) runs to the next update, as the paper
did. The result has the shape of :meth:`ClosedLoop.run`'s; the contact wrenches, P_u and
phases are recomputed here from the states with the same functions.
"""

from __future__ import annotations

import tempfile
from dataclasses import dataclass
from pathlib import Path

import casadi as ca
import numpy as np

from ..clib import compile_casadi
from ..controller.reference import Reference
from ..controller.simulation import (
    CONTROL_PERIOD,
    MIN_PELVIS_HEIGHT,
    TILT_LIMITS,
    closed_loop_functions,
    reference_samples,
)
from ..model import GeneratedModel, model_file
from .opensim_worker import run_task

ACCURACY = 1e-5  # OpenSim integrator accuracy


@dataclass(frozen=True)
class OpenSimPlant:
    """OpenSim's forward dynamics under our controller, updated every ``control_period`` s
    with the torques held in between (a :class:`biogait.controller.evaluation.Plant`)."""

    control_period: float = CONTROL_PERIOD
    accuracy: float = ACCURACY
    name: str = "opensim"

    def run(self, model: GeneratedModel, x0, duration: float, c, reference: Reference) -> dict:
        """:func:`run_opensim_plant` with this plant's settings."""
        return run_opensim_plant(
            model, x0, duration, c, reference, self.control_period, self.accuracy
        )


def run_opensim_plant(
    model: GeneratedModel,
    x0,
    duration: float,
    c,
    reference: Reference,
    control_period: float = CONTROL_PERIOD,
    accuracy: float = ACCURACY,
) -> dict:
    """``duration`` s of OpenSim's forward dynamics from the state ``x0`` (the model's
    coordinates then their rates) under the controller vector ``c`` tracking ``reference``;
    the result has :meth:`ClosedLoop.run`'s keys."""
    update = closed_loop_functions(model)["update_sampled"]
    inputs = [ca.SX.sym(update.name_in(i), update.sparsity_in(i)) for i in range(update.n_in())]
    outputs = ca.Function("controller_outputs", inputs, update(*inputs)[1:])
    library = compile_casadi([outputs], "biogait_controller_outputs")
    steps = int(round(duration / control_period))
    t = control_period * np.arange(steps)
    samples = reference_samples(reference.controller_rows(model.actuated), t)
    with tempfile.TemporaryDirectory() as scratch:
        osim_file = Path(scratch) / f"{model.name}.osim"
        run_task("export_osim", {"model_file": str(model_file(model.name)), "out": str(osim_file)})
        answer = run_task(
            "opensim_plant",
            {
                "osim": str(osim_file),
                "actuated": model.actuated,
                "coordinates": model.coordinates,
                "x0": np.asarray(x0, dtype=float).tolist(),
                "library": str(library),
                "function": outputs.name(),
                "input_sizes": [outputs.numel_in(i) for i in range(outputs.n_in())],
                "output_sizes": [outputs.numel_out(i) for i in range(outputs.n_out())],
                "c": np.asarray(c, dtype=float).tolist(),
                "samples": samples.T.tolist(),
                "p": model.default_parameters.tolist(),
                "push": [0.0, 0.0, 0.0],
                "control_period": control_period,
                "steps": steps,
                "accuracy": accuracy,
                "tilt_index": model.tilt_index,
                "height_index": model.height_index,
                "tilt_limits": list(TILT_LIMITS),
                "min_height": MIN_PELVIS_HEIGHT,
            },
            timeout=max(600.0, 200 * duration),
        )
    x = np.array(answer["x"]).T
    t = t[: x.shape[1]]
    mapped = outputs.map(x.shape[1])
    tau, f, P_u, phase = (
        np.array(v)
        for v in mapped(x, t[None, :], c, samples[:, : len(t)], model.default_parameters, [0, 0, 0])
    )
    return {
        "t": t,
        "x": x,
        "tau": tau,
        "f": f,
        "P_u": P_u,
        "phase": phase,
        "fall_time": answer["fall_time"],
        "wall_time": answer["wall_time"],
    }
