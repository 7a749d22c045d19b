"""Benchmark of the closed-loop walking simulation against MuJoCo, measured in one run.

Ours: the compiled closed loop (:class:`biogait.controller.simulation.ClosedLoop`), baseline
controller on the consistent reference, 6 gait cycles, in both controller modes at their
default integrators and steps (those of the convergence check); and the same runs
:data:`~biogait.controller.batch_loop.LANES` at a time in lockstep
(:meth:`~biogait.controller.simulation.ClosedLoop.run_batch`), their time per simulated
cycle of one run, on the one core the process runs on. MuJoCo: the same model
(:mod:`biogait.interop.mujoco_model`) with its own contact and position servos, the same simulated
time from the same state, stepped in C by ``mujoco.rollout``, at MuJoCo's default 2 ms step
and at our held-mode step (its implicitfast integrator). Build and compile times are excluded
from both. The runs are timed in rounds, each simulator once per round
(:func:`interleaved_times`), so that the machine's drift reaches all of them alike; figures
are medians over ``repeats`` rounds with their spread (max − min). The paper's MATLAB +
OpenSim simulation took about 120 s per gait cycle.

Also the whole command ``biogait simulate --cycles 6 --out DIR`` as a process of its own:
the interpreter's start, imports, the build (compiled parts cached by the first run), the
simulation, the metrics, the result files and the figures; and the figures of the
criterion that sets the shipped steps (:mod:`biogait.controller.step_halving`) for the
baseline and the robust controller in each mode.
"""

from __future__ import annotations

import subprocess
import sys
import tempfile
import time
from functools import partial
from pathlib import Path

import numpy as np

from ..controller.batch_loop import LANES
from ..controller.parameters import BASELINE, SHIPPED, load_controller
from ..controller.reference import CONSISTENT_REFERENCE, RAW_PERIOD, model_gait
from ..controller.simulation import (
    DEFAULT_STEPS,
    INTEGRATORS,
    NO_PUSH,
    ClosedLoop,
    reference_state,
)
from ..controller.step_halving import step_halving
from ..interop.mujoco_model import mjcf
from ..model import load, model_file
from .markdown import PAPER_SECONDS_PER_CYCLE

CYCLES = 6
HALVING_CONTROLLERS = ("baseline", "robust")  # shipped controllers the criterion is shown for


def _median_and_spread(run, repeats: int) -> tuple[float, float]:
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        run()
        times.append(time.perf_counter() - start)
    return float(np.median(times)), float(np.max(times) - np.min(times))


def interleaved_times(runs: dict, repeats: int) -> dict:
    """Median wall time (s) and spread of each of ``runs`` (name → (callable, simulated
    s)), timed in turn, one of each per round for ``repeats`` rounds: a drift in the
    machine's speed then reaches every run alike, and the ratios between them hold."""
    times = {name: [] for name in runs}
    for _ in range(repeats):
        for name, (run, _) in runs.items():
            start = time.perf_counter()
            run()
            times[name].append(time.perf_counter() - start)
    return {
        name: (float(np.median(t)), float(np.max(t) - np.min(t)), runs[name][1])
        for name, t in times.items()
    }


def our_runs() -> tuple[dict, np.ndarray]:
    """Our closed loop in each controller mode, ready to time (name → (callable, simulated
    s)), after a first run that builds it and checks that the gait walks; and the start
    state."""
    model = load()
    reference = model_gait(model, CONSISTENT_REFERENCE)
    c = load_controller(BASELINE, model).vector()
    x0 = reference_state(model, reference)
    duration = CYCLES * reference.period
    p = model.default_parameters
    runs = {}
    for mode, step in DEFAULT_STEPS.items():
        loop = ClosedLoop(model, mode=mode)
        result = loop.run(x0, duration, c, reference, p)
        batch = loop.run_batch([x0] * LANES, duration, c, reference, p, [NO_PUSH] * LANES)
        for run in [result, *batch]:
            if run["fall_time"] is not None:
                raise RuntimeError(f"benchmark gait fell at {run['fall_time']} s ({mode})")
        name = f"biogait {mode}, {INTEGRATORS[mode]} {step * 1e3:g} ms"
        runs[name] = (partial(loop.run, x0, duration, c, reference, p), duration)
        runs[f"{name}, {LANES} runs in lockstep"] = (
            partial(loop.run_batch, [x0] * LANES, duration, c, reference, p, [NO_PUSH] * LANES),
            LANES * duration,
        )
    return runs, x0


def mujoco_runs(x0: np.ndarray) -> dict:
    """MuJoCo's rollouts of the same model from the same state (name → (callable,
    simulated s)), after a warm-up that checks they stay finite; empty without MuJoCo."""
    try:
        import mujoco
        from mujoco import rollout
    except ImportError:
        return {}
    from ..codegen.model_file import load_model

    description = load_model(model_file())
    gen = load()
    duration = CYCLES * RAW_PERIOD
    runs = {}
    for step in (0.002, DEFAULT_STEPS["held"]):
        mj = mujoco.MjModel.from_xml_string(mjcf(description, step))
        data = mujoco.MjData(mj)
        n = gen.n_coordinates
        for i, name in enumerate(gen.coordinates):
            joint = mj.joint(name)
            data.qpos[joint.qposadr[0]] = x0[i]
            data.qvel[joint.dofadr[0]] = x0[n + i]
        mujoco.mj_forward(mj, data)
        if data.ncon == 0:
            raise RuntimeError("MuJoCo model starts without ground contact")
        spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
        state = np.empty(mujoco.mj_stateSize(mj, spec))
        mujoco.mj_getState(mj, data, state, spec)
        nstep = round(duration / step)
        control = np.array([x0[gen.coordinates.index(j)] for j in gen.actuated])
        controls = np.tile(control, (1, nstep, 1))
        states, _ = rollout.rollout(mj, data, state[None, :], controls)  # warm-up
        if not np.isfinite(states).all():
            raise RuntimeError(f"MuJoCo diverged at a {step} s step")
        runs[f"MuJoCo {mujoco.__version__}, implicitfast {step * 1e3:g} ms"] = (
            partial(rollout.rollout, mj, data, state[None, :], controls),
            duration,
        )
    return runs


# the simulate command as a user runs it: by default, and drawing its figures
COMMANDS = (
    ("simulate", "--cycles", str(CYCLES)),
    ("simulate", "--cycles", str(CYCLES), "--figures"),
)


def time_command(command: tuple[str, ...], repeats: int) -> tuple[float, float]:
    """Median wall time (s) of ``biogait COMMAND --out DIR`` as a whole process, after one
    run that fills the compile cache, and the spread."""
    with tempfile.TemporaryDirectory() as scratch:
        out = Path(scratch) / "run"

        def run():
            subprocess.run(
                [sys.executable, "-m", "biogait.cli", *command, "--out", str(out)],
                check=True,
                capture_output=True,
            )

        run()
        return _median_and_spread(run, repeats)


def run_simulation_benchmark(repeats: int = 5) -> dict:
    """Time both, print the table and return its rows (ms per simulated gait cycle), and
    the whole command's times under ``"commands"``."""
    our, x0 = our_runs()
    peer = mujoco_runs(x0)
    measured = interleaved_times({**our, **peer}, repeats)
    ours = {name: measured[name] for name in our}
    peers = {name: measured[name] for name in peer}
    commands = [(command, *time_command(command, max(3, repeats // 2))) for command in COMMANDS]
    cycle = RAW_PERIOD
    table = {}
    print(
        f"closed-loop simulation, {CYCLES} gait cycles ({CYCLES * cycle:.2f} s simulated), "
        f"median of {repeats} rounds, each simulator once per round:"
    )
    header = f"{'simulator':<34}{'ms / cycle':>12}{'spread':>9}{'vs paper':>11}"
    print(header)
    print("-" * len(header))
    for name, (median, spread, duration) in {**ours, **peers}.items():
        per_cycle = median / (duration / cycle)
        table[name] = {
            "ms_per_cycle": per_cycle * 1e3,
            "spread_ms_per_cycle": spread / (duration / cycle) * 1e3,
        }
        print(
            f"{name:<34}{per_cycle * 1e3:>12.2f}{spread / (duration / cycle) * 1e3:>9.2f}"
            f"{PAPER_SECONDS_PER_CYCLE / per_cycle:>10.0f}x"
        )
    if peers:
        print("ratios, biogait / MuJoCo at the same step and at MuJoCo's default step:")
        for ours_name in ours:
            for peer_name in peers:
                ratio = table[ours_name]["ms_per_cycle"] / table[peer_name]["ms_per_cycle"]
                print(f"  {ours_name} / {peer_name}: {ratio:.2f}")
    print(
        "(MuJoCo runs its own contact and position servos on the same model; biogait runs "
        "the controller, Hunt-Crossley contact and records every 1 ms.)"
    )
    table["commands"] = []
    for command, seconds, spread in commands:
        print(
            f"biogait {' '.join(command)} --out DIR, the whole process: {seconds:.2f} s "
            f"(spread {spread:.2f} s)"
        )
        table["commands"].append(
            {
                "argv": ["biogait", *command, "--out", "DIR"],
                "seconds": seconds,
                "spread_seconds": spread,
            }
        )
    table["batch_speedup"] = {
        mode: table[name]["ms_per_cycle"]
        / table[f"{name}, {LANES} runs in lockstep"]["ms_per_cycle"]
        for mode, name in (
            (mode, f"biogait {mode}, {INTEGRATORS[mode]} {step * 1e3:g} ms")
            for mode, step in DEFAULT_STEPS.items()
        )
    }
    for mode, speedup in table["batch_speedup"].items():
        print(f"{LANES} runs in lockstep, {mode}: {speedup:.2f}x the cycles per second per core")
    table["step_halving"] = step_halving_rows()
    return table


def step_halving_rows() -> list[dict]:
    """The step criterion's figures (:mod:`~biogait.controller.step_halving`) for each of
    HALVING_CONTROLLERS in each mode at its shipped step, printed and returned as rows."""
    rows = []
    print(
        "halving the shipped step (6 cycles; unpushed, +150 N, -150 N at 1.5 s; the "
        "default push sweep):"
    )
    for name in HALVING_CONTROLLERS:
        for mode in DEFAULT_STEPS:
            result = step_halving(str(SHIPPED[name]), mode)
            falls = [
                run.fall_change
                for run in result.runs
                if run.fall_change is not None and np.isfinite(run.fall_change)
            ]
            x_changes = [
                run.pelvis_x_change for run in result.runs if run.pelvis_x_change is not None
            ]
            row = {
                "controller": name,
                "mode": mode,
                "integrator": INTEGRATORS[mode],
                "step_ms": result.step * 1e3,
                "rmse_change_deg": max(run.rmse_change for run in result.runs),
                "fall_change_ms": max(falls) * 1e3 if falls else None,
                "fell_at_one_step_only": sum(
                    run.fall_change == float("inf") for run in result.runs
                ),
                "pelvis_x_change_mm": max(x_changes) * 1e3 if x_changes else None,
                "sweep_cases": result.sweep_cases,
                "flips": len(result.flips),
                "threshold_flips": len(result.threshold_flips),
                "meets": result.meets,
            }
            rows.append(row)
            fall, x = row["fall_change_ms"], row["pelvis_x_change_mm"]
            one_step = row["fell_at_one_step_only"]
            print(
                f"  {name} {mode}: RMSE {row['rmse_change_deg']:.4f} deg, fall "
                f"{'-' if fall is None else f'{fall:.1f}'} ms"
                + (f" ({one_step} fell at one step only)" if one_step else "")
                + f", pelvis x {'-' if x is None else f'{x:.2f}'} mm, "
                f"{row['flips']} of {row['sweep_cases']} sweep cases flip "
                f"({row['threshold_flips']} at their threshold): "
                f"{'meets' if result.meets else 'misses'} the criterion"
            )
    return rows
