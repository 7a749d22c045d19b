"""The ``biogait`` command. Each subcommand is a thin layer over the library.

Exit codes: 0 success, 1 a check failed (e.g. ``regenerate --check`` found stale files),
2 bad input (one line on stderr naming the file, field and value).
"""

from __future__ import annotations

import argparse
import math
import subprocess
import sys
import time
from pathlib import Path

from .atomic import SIGNATURE, OutputError, ResultFile, ResultFolder
from .checks import MAX_CYCLES, MAX_FORCE, Inconsistent, number, number_list, push_inside_run
from .controller.parameters import SHIPPED
from .model import DEFAULT_MODEL, GENERATED_ROOT, model_file
from .optimize import defaults

EXAMPLE_SOURCE = Path(__file__).resolve().parent / "examples" / "model_example.c"
CYCLES = number(0.1, MAX_CYCLES)  # gait cycles of a simulation
WORKERS = number(1, 256, integer=True)
EVALUATIONS = number(1, 1_000_000, integer=True)
MESH = number(4, 1000, integer=True)
PUSH_FORCES = number_list(0, MAX_FORCE, open_low=True)  # N, the stages of optimize --robust


class UsageError(Exception):
    """Bad input from the user: printed as one line, exit code 2."""


class Parser(argparse.ArgumentParser):
    """argparse with a one-line error (the usage is in --help), exit code 2."""

    def error(self, message):
        self.exit(2, f"{self.prog}: error: {message}\n")


def _output(args, kind=ResultFolder, *inputs, option="--out", target=None):
    """The command's output, checked now, before any computation (atomic.py); None on
    --dry-run, which then says so and writes nothing."""
    output = kind(args.out if target is None else target, option, inputs)
    if kind is ResultFolder:
        output.command = " ".join(["biogait", *args.command_line])
    output.check()
    if args.dry_run:
        print(f"dry run: the options and inputs are valid; {output.target} may be written")
        return None
    return output


def _model_path(args) -> Path:
    return Path(args.model) if args.model else model_file(DEFAULT_MODEL)


def cmd_regenerate(args) -> int:
    from .codegen.emit import differences, regenerate

    root = Path(args.out) if args.out else GENERATED_ROOT
    path = _model_path(args)
    if args.check:
        start = time.perf_counter()
        stale = differences(path, root)
        if stale:
            print(f"generated/ is stale ({len(stale)} file(s) differ from the generator's "
                  "output; run `biogait regenerate`):", file=sys.stderr)
            for name in stale:
                print(f"  {name}", file=sys.stderr)
            return 1
        print(f"{root}: up to date with {path} ({time.perf_counter() - start:.1f} s)")
        return 0
    if args.dry_run:
        from .codegen.emit import GeneratedFolder, check_package_init
        from .codegen.model_file import load_model

        check_package_init(root)
        GeneratedFolder(root / load_model(path).name, "--out", [path]).check()
        print(f"dry run: {path} is a valid model file; {root} may be written")
        return 0
    start = time.perf_counter()
    report = regenerate(path, root, progress=lambda text: print(f"  {text} ...",
                                                                file=sys.stderr))
    total = time.perf_counter() - start
    state = "written" if report.changed else "unchanged (already up to date)"
    print(f"{report.model}: {report.target} {state}")
    print(f"  derivation {report.derive_seconds:.2f} s, emission {report.emit_seconds:.2f} s, "
          f"total {total:.2f} s")
    for name, count in report.instructions.items():
        print(f"  {name:<20} {count:6d} instructions")
    return 0


def _generated(name: str):
    """The generated model of that name, or a one-line refusal."""
    from .model import load

    if not (name.isidentifier() and (GENERATED_ROOT / name / "manifest.json").is_file()):
        raise UsageError(f"MODEL = {name!r}: no generated model of that name in "
                         f"{GENERATED_ROOT} (run `biogait regenerate --model FILE`)")
    return load(name)


def cmd_build(args) -> int:
    from .clib import install_library, shared_library

    model = _generated(args.model_name)
    if args.out is None:
        if args.dry_run:
            print(f"dry run: {model.name} would be compiled")
            return 0
        print(shared_library(model))
        return 0
    output = _output(args, ResultFolder, model.c_source)
    if output is None:
        return 0
    with output:
        files = install_library(model, output.path)
    for path in files:
        print(output.target / path.relative_to(output.path))
    print(f"link with: pkg-config --cflags --libs {model.name} (PKG_CONFIG_PATH="
          f"{output.target}/lib/pkgconfig), or CMake's find_package({model.name}) "
          f"(CMAKE_PREFIX_PATH={output.target}) and {model.name}::{model.name}")
    return 0


def cmd_example(args) -> int:
    """Compile the example C program against the generated model and run it at a state."""
    import numpy as np

    from .clib import compile_cached

    model = _generated(args.model_name)
    executable = compile_cached(
        [EXAMPLE_SOURCE, model.c_source], f"{model.name}_example",
        ("-O2", f'-DMODEL_HEADER="{model.name}.h"', f"-DMODEL={model.name}",
         f"-DMODEL_UPPER={model.name.upper()}"), include_dirs=(model.folder,),
        libraries=("-lm",))
    n = model.n_coordinates
    state = np.zeros(2 * n) if args.state is None else np.array(args.state, dtype=float)
    if state.size != 2 * n:
        raise UsageError(f"--state: {state.size} numbers given, {2 * n} needed (q then qd)")
    if args.dry_run:
        print("dry run: the options are valid")
        return 0
    print(f"$ {executable} {' '.join(repr(float(v)) for v in state)}")
    result = subprocess.run([str(executable), *[repr(float(v)) for v in state]])
    return result.returncode


def _progress(label: str):
    """A progress callback that redraws one line on a terminal (nothing otherwise)."""
    if not sys.stderr.isatty():
        return None

    def show(done: float, total: float):
        end = "\n" if done >= total else ""
        print(f"\r{label} {done:6.2f} / {total:.2f} s", end=end, file=sys.stderr, flush=True)
    return show


def cmd_fit_reference(args) -> int:
    import numpy as np

    from .controller.reference import RAW_REFERENCE, load_fourier_csv, write_fourier_csv
    from .controller.reference_fit import FitSettings, fit_reference, provenance
    from .model import load

    output = _output(args, ResultFile, RAW_REFERENCE)
    if output is None:
        return 0
    model = load()
    settings = FitSettings(sinkage=args.sinkage, clearance=args.clearance,
                           tilt=np.deg2rad(args.tilt), samples=args.samples)
    with output:
        print(f"fitting a consistent reference on {model.name} (Ipopt, every 10th iteration):")
        start = time.perf_counter()
        result = fit_reference(model, load_fourier_csv(), settings, print_level=5,
                               ipopt_options={"ipopt.print_frequency_iter": 10})
        wall = time.perf_counter() - start
        if result.status != "Solve_Succeeded":
            output.discard()
            print(f"biogait: fit-reference failed: Ipopt {result.status} after "
                  f"{result.iterations} iterations; {args.out} left untouched", file=sys.stderr)
            return 1
        write_fourier_csv(output.path, result.reference,
                          provenance(result, model, RAW_REFERENCE))
    print(f"{result.status} in {result.iterations} iterations, {wall:.1f} s; "
          f"mean speed {result.speed:.3f} m/s")
    print("distance from the data (deg):  " + "  ".join(
        f"{j} {result.rmse_deg[j]:.2f} (max {result.max_deg[j]:.2f})" for j in model.actuated))
    print(f"written {out}")
    return 0


def _reference(choice: str, model):
    """The reference the controller tracks: 'consistent' (shipped, fitted), 'raw' (the data)
    or a reference file, checked against the model: its rows are model coordinates (or the
    tilt oscillation), every actuated joint among them."""
    from .controller.reference import (CONSISTENT_REFERENCE, RAW_REFERENCE, TILT_OSCILLATION,
                                       load_fourier_csv)
    from .input_files import InputFileError

    path = {"consistent": CONSISTENT_REFERENCE, "raw": RAW_REFERENCE}.get(choice, Path(choice))
    try:
        reference = load_fourier_csv(path)
    except InputFileError as err:
        raise UsageError(f"--reference = {choice!r}: {err}") from None
    for name in reference.coordinates:
        if name not in model.coordinates and name != TILT_OSCILLATION:
            raise UsageError(f"--reference = {choice!r}: row {name!r} is not a coordinate of "
                             f"{model.name}")
    missing = [j for j in model.actuated if j not in reference.coordinates]
    if missing:
        raise UsageError(f"--reference = {choice!r}: no row for {missing[0]}")
    return path, reference


def _start_state(model, controller, reference, speed: float, sinkage: float):
    """The run's initial state and where it came from: the controller file's
    [initial_state], else the reference's own (when it has a row for every coordinate),
    else one built from the geometry at ``speed`` (m/s) and ``sinkage`` (m)."""
    from .controller.simulation import initial_state, reference_state

    x0 = controller.start_state(model.coordinates)
    if x0 is not None:
        return x0, "the controller file's [initial_state]"
    if reference.has(model.coordinates):
        return reference_state(model, reference), "the reference's state at t = 0"
    missing = [c for c in model.coordinates if c not in reference.coordinates]
    return (initial_state(model, reference, controller.tilt_target, speed, sinkage),
            f"built from the geometry at --speed {speed:g} m/s and --sinkage {sinkage:g} m "
            f"(the reference has no row for {', '.join(missing)})")


def cmd_simulate(args) -> int:
    import numpy as np

    from .controller.parameters import controller_path, load_controller
    from .controller.reference import RAW_REFERENCE, load_fourier_csv
    from .controller.contact_pattern import contact_pattern, describe, human_pattern, peak_moments
    from .controller.results import metrics, write_results
    from .controller.simulation import ClosedLoop, Push
    from .model import load
    from .provenance import provenance

    if args.plant == "opensim" and (args.push or args.mode != "held"):
        raise UsageError("--plant opensim: held torques only, and no push yet")
    model = load()
    params_path = controller_path(args.params)
    controller = load_controller(params_path, tuple(model.actuated))
    data = load_fourier_csv()
    if args.reference is None and controller.reference is not None:
        reference_path, reference = params_path, controller.reference
        reference_name = f"{args.params or 'baseline'} [reference]"
    else:
        reference_name = args.reference or "consistent"
        reference_path, reference = _reference(reference_name, model)
    x0, start_from = _start_state(model, controller, reference, args.speed, args.sinkage)
    if not np.all(np.isfinite(x0)):
        raise UsageError(f"--speed = {args.speed:g}, --sinkage = {args.sinkage:g}: no finite "
                         "initial state")
    duration = args.cycles * reference.period
    push = Push(args.push, args.push_start, args.push_duration)
    if push.force:
        try:
            push_inside_run(push.start, push.duration, duration, "--push-start")
        except Inconsistent as err:
            raise UsageError(str(err)) from None
    output = _output(args, ResultFolder, params_path, reference_path)
    if output is None:
        return 0
    with output:
        start = time.perf_counter()
        loop = ClosedLoop(model, reference.harmonics, reference.period, mode=args.mode)
        built = time.perf_counter()
        if args.plant == "opensim":
            from .controller.opensim_plant import run_opensim_plant

            print(f"OpenSim plant: {duration:.2f} s at 1 kHz in a worker process ...")
            run = run_opensim_plant(model, x0, duration, controller.vector(), reference)
        else:
            run = loop.run(x0, duration, controller.vector(), reference,
                           model.default_parameters, push, progress=_progress("simulating"))
        wall = time.perf_counter() - built
        nominal = None
        if push.force:  # the unpushed run, whose tilt and speed bands define recovery
            nominal = loop.run(x0, duration, controller.vector(), reference,
                               model.default_parameters)
        summary = metrics(model, run, data, reference, duration, push, nominal)
        pattern, human = contact_pattern(model, nominal or run), human_pattern(model, data)
        summary.update({
            "contact_pattern": pattern.as_dict() if pattern else None,
            "human_contact_pattern": human.as_dict(),
            "peak_moment_nm_per_kg": peak_moments(model, run),
            "wall_time": wall, "build_time": built - start, "mode": args.mode,
            "plant": args.plant, "cycles": args.cycles,
            "reference": reference_name, "push": vars(push),
            "controller_file": str(params_path), "controller": controller.named(),
            "model": model.name, "model_file_sha256": model.manifest["model_file_sha256"],
            "initial_state": np.asarray(x0).tolist(), "initial_state_from": start_from,
            "provenance": provenance({"controller": params_path, "reference": reference_path,
                                      "data": RAW_REFERENCE}, model,
                                     step=loop.step, mode=args.mode, argv=args.command_line),
        })
        label = f"{args.params or 'baseline'} controller, {args.mode} torques"
        figures = None
        if args.figures:
            from .controller.figures import draw_run_figures  # matplotlib: about a second

            def figures(folder):
                draw_run_figures(folder, model, run, data, reference, label, push,
                                 summary["recovery_time"])
        write_results(output.path, summary, model, run, figures, csv=args.csv)
    fell = f"fell at {summary['fall_time']:.3f} s" if summary["fall_time"] is not None \
        else "walked"
    print(f"{fell}; simulated {summary['simulated_time']:.2f} s in {wall * 1e3:.1f} ms "
          f"(+{(built - start):.1f} s build); mean speed {summary['mean_speed']:.3f} m/s; "
          f"tilt {summary['pelvis_tilt_deg']['min']:.1f}..{summary['pelvis_tilt_deg']['max']:.1f} deg")
    print(f"initial state: {start_from}")
    print(("unpushed " if push.force else "") + describe(pattern, human))
    if push.force:
        recovery = summary["recovery_time"]
        print(f"push {push.force:g} N: " + ("fell" if summary["fall_time"] is not None else
              "tilt and speed back in the unpushed run's bands %.2f s after it" % recovery
              if recovery is not None else "not back in the unpushed run's bands by the end"))
    written = ["metrics.json", "trajectory.npz"] + (["trajectory.csv"] if args.csv else []) \
        + ["motion.mot"] + (["PNG figures"] if args.figures else [])
    print(f"results in {args.out}/ ({', '.join(written)})")
    return 0


def cmd_export_osim(args) -> int:
    """Write the model as an OpenSim model, in a worker process (OpenSim and CasADi cannot
    share one), to a temporary name renamed into place."""
    from .atomic import SIGNATURE
    from .codegen.model_file import load_model
    from .opensim_worker import run_task

    path = _model_path(args)
    load_model(path)  # bad model files fail here, with one line
    output = _output(args, ResultFile, path)
    if output is None:
        return 0
    with output:
        answer = run_task("export_osim", {"model_file": str(path), "out": str(output.path)})
        declaration, rest = output.path.read_text().split("\n", 1)
        output.path.write_text(f"{declaration}\n<!-- {SIGNATURE} from {path.name} -->\n{rest}")
    warnings = [line for line in answer["log"] if "[warning]" in line or "[error]" in line]
    for line in warnings:
        print(line, file=sys.stderr)
    print(f"{output.target}: OpenSim {answer['opensim_version']} model of {path.name}"
          f"{' (with warnings)' if warnings else ', loads without warnings'}")
    return 0


def cmd_export_fmu(args) -> int:
    """Write an FMI 2.0 model-exchange FMU of the passive model with contact."""
    from .fmu import export_fmu

    model = _generated(args.model_name)
    if Path(args.out).suffix != ".fmu":
        raise UsageError(f"--out = {args.out!r}: name a .fmu file")
    output = _output(args, ResultFile, model.c_source)
    if output is None:
        return 0
    with output:
        export_fmu(model, output.path)
    print(f"{output.target}: FMI 2.0 model exchange, {model.name}: states q and qd, inputs "
          "the joint torques and the push, outputs the ground reaction forces and the pelvis "
          "pose, the model's parameters settable")
    return 0


def cmd_import_osim(args) -> int:
    """Turn a planar OpenSim model into a model file (checked by loading it back)."""
    from .codegen.model_file import load_model
    from .osim_import import import_osim

    text = import_osim(args.osim)
    output = _output(args, ResultFile, Path(args.osim))
    if output is None:
        return 0
    with output:
        output.path.write_text(text)
        description = load_model(output.path)  # the generator must accept it
    print(f"{output.target}: {description.name}, {len(description.bodies)} bodies, "
          f"{len(description.coordinates)} coordinates, {len(description.points)} points "
          f"(next: biogait regenerate --model {output.target})")
    return 0


def cmd_animate(args) -> int:
    import zipfile

    from .controller.animation import animate, ffmpeg_executable
    from .controller.results import TRAJECTORY, read_trajectory
    from .model import load

    run = Path(args.run_dir)
    trajectory = run / TRAJECTORY
    try:
        read_trajectory(trajectory)
    except (OSError, ValueError, KeyError, zipfile.BadZipFile) as err:
        problem = err.strerror if isinstance(err, OSError) and err.strerror else str(err)
        raise UsageError(f"RUN_DIR = {str(run)!r}: no {TRAJECTORY} to read ({problem}); "
                         "name a `biogait simulate --out` folder") from None
    gif = Path(args.out) if args.out else run / "animation.gif"
    if gif.suffix.lower() != ".gif":
        raise UsageError(f"--out = {str(gif)!r}: name a .gif file (an .mp4 goes beside it)")
    gif_output = _output(args, ResultFile, trajectory, target=gif)
    if gif_output is None:
        return 0
    video = ResultFile(gif.with_suffix(".mp4"), "--out (its .mp4)", [trajectory]) \
        if ffmpeg_executable() else None
    if video is not None:
        video.check()
    with gif_output:
        if video is None:
            animate(load(), run, gif_output.path, args.fps, args.speed)
        else:
            with video:
                animate(load(), run, gif_output.path, args.fps, args.speed, video.path)
    print("written " + ", ".join(str(output.target) for output in (gif_output, video)
                                 if output is not None))
    return 0


def cmd_stability(args) -> int:
    """Floquet multipliers of the periodic gait found by Newton's method from the
    controller file's initial state (or the consistent reference's state)."""
    import numpy as np

    from .controller.parameters import controller_path, load_controller
    from .controller.robustness import PUSH_DURATION
    from .controller.simulation import tracked_reference_and_start
    from .controller.stability import PushSensitivity, gait_sensitivity_norm, periodic_orbit
    from .model import load

    model = load()
    controller = load_controller(controller_path(args.params), tuple(model.actuated))
    reference, x0, _ = tracked_reference_and_start(model, controller)
    for phase in args.push_phases:
        if not phase < reference.period:
            raise UsageError(f"--push-phases: {phase:g} is outside one cycle "
                             f"[0, {reference.period:g}) s")
    if args.dry_run:
        print("dry run: the options and inputs are valid (stability writes no files)")
        return 0
    orbit = periodic_orbit(model, x0, controller.vector(), reference)
    if orbit is None:
        print("biogait: stability: no periodic orbit found (the gait falls or diverges "
              "from this start)", file=sys.stderr)
        return 1
    print(f"periodic orbit of period {orbit.cycles} cycle(s): Newton on the "
          f"{orbit.cycles}-cycle map, {orbit.iterations} iterations (settling cycles "
          f"included), max |P(x) - x| = {orbit.residual:.2g}")
    moduli = np.abs(orbit.multipliers)
    print(f"Floquet multipliers of the {orbit.cycles}-cycle map ({controller.source}), "
          "pelvis tx removed:")
    print("  " + "  ".join(f"{m:.4g}" for m in orbit.multipliers[:8]) +
          (" ..." if len(moduli) > 8 else ""))
    per_cycle = orbit.largest_per_cycle
    print(f"largest |lambda| = {moduli[0]:.4g}: " + (
        f"locally stable, a perturbation shrinks to {per_cycle:.3g} of itself per cycle"
        if orbit.stable else f"unstable, a perturbation grows {per_cycle:.3g}x per cycle"))
    phases = args.push_phases
    sensitivity = PushSensitivity(model, reference)
    if phases:
        print("gait sensitivity norm (Hobbelen & Wisse 2007) of a 0.2 s horizontal push, "
              "indicators pelvis tilt (deg) and forward speed (dm/s) per cycle, per newton:")
    for phase in phases:
        norm = gait_sensitivity_norm(sensitivity, orbit, controller.vector(), phase,
                                     PUSH_DURATION).norm
        print(f"  push at {phase:.2f} s into the cycle: {norm:.4f} per N")
    return 0


def cmd_robustness(args) -> int:
    from concurrent.futures import ProcessPoolExecutor

    from .controller.parameters import controller_path, load_controller
    from .controller.reference import RAW_PERIOD
    from .controller.simulation import DEFAULT_STEPS
    from .controller.robustness import (PAPER_ONSET, PAPER_PUSHES, PUSH_DURATION, SweepSetup,
                                        stability_measures, sweep, time_histories,
                                        which_tracks_survivable, write_sweep)
    from .model import load
    from .provenance import provenance

    amplitudes, onsets = list(args.amplitudes), list(args.onsets)
    directions = {"forward": 1.0, "backward": -1.0}
    chosen = ["forward", "backward"] if args.directions.strip() == "both" else \
        [d.strip() for d in args.directions.split(",") if d.strip()]
    if not chosen or any(d not in directions for d in chosen) or len(set(chosen)) < len(chosen):
        raise UsageError(f"--directions = {args.directions!r}: forward, backward, "
                         "forward,backward or both")
    params = controller_path(args.params)
    model = load()
    controller = load_controller(params, tuple(model.actuated))  # bad files fail here
    controller.start_state(model.coordinates)
    run = args.cycles * (controller.reference.period if controller.reference else RAW_PERIOD)
    for onset, option in ((max(onsets), "--onsets"), (PAPER_ONSET, "--cycles")):
        try:  # the sweep's pushes, and the paper's Fig. 5 pushes at 1.5 s
            push_inside_run(onset, PUSH_DURATION, run, option)
        except Inconsistent as err:
            raise UsageError(str(err)) from None
    output = _output(args, ResultFolder, params)
    if output is None:
        return 0
    setup = SweepSetup(str(params), args.mode, args.cycles)
    with output:
        start = time.perf_counter()
        if args.scheduler:
            from .controller.robustness import SchedulerError, dask_executor

            try:
                with dask_executor(args.scheduler) as executor:
                    runs, survivable = sweep(setup, amplitudes, onsets,
                                             [directions[d] for d in chosen], executor)
            except SchedulerError as err:
                raise UsageError(str(err)) from None
        else:
            with ProcessPoolExecutor(max_workers=args.workers) as executor:
                runs, survivable = sweep(setup, amplitudes, onsets,
                                         [directions[d] for d in chosen], executor)
        wall = time.perf_counter() - start
        summary = {"controller_file": str(params), "mode": args.mode, "cycles": args.cycles,
                   "amplitudes": amplitudes, "onsets": onsets, "directions": chosen,
                   "runs": len(runs), "fell": sum(r["fell"] for r in runs),
                   "survivable": survivable, "wall_time": wall,
                   "provenance": provenance({"controller": params}, model,
                                            step=DEFAULT_STEPS[args.mode], mode=args.mode,
                                            argv=args.command_line)}
        if args.stability:
            measures = stability_measures(setup, onsets)
            summary["stability"] = measures
            if measures["largest_floquet_multiplier"] is None:
                print(f"no periodic orbit found (residual {measures['orbit_residual']:.2g}): "
                      "no Floquet multipliers or gait sensitivity norms")
            else:
                summary["which_tracks_survivable_push"] = which_tracks_survivable(measures,
                                                                                  survivable)
        histories = time_histories(setup, PAPER_PUSHES, PAPER_ONSET)
        write_sweep(output.path, runs, survivable, summary, histories)
    print(f"{len(runs)} runs + bisections in {wall:.1f} s ({args.workers or 'all'} workers); "
          f"{summary['fell']} of {len(runs)} fell")
    norms = {g["onset"]: g["norm_per_newton"]
             for g in summary.get("stability", {}).get("gait_sensitivity_norm", [])}
    for row in survivable:
        gsn = f"  (gait sensitivity norm {norms[row['onset']]:.3f} /N)" if norms else ""
        print(f"  onset {row['onset']:.2f} s, {row['direction']:<8}: survives up to "
              f"{row['largest_survivable_push']:.0f} N{gsn}")
    if "which_tracks_survivable_push" in summary:
        print(f"largest Floquet multiplier {summary['stability']['largest_floquet_multiplier']:.3f}"
              " (one for every onset); Spearman rho of the survivable push across onsets:")
        for direction, rho in summary["which_tracks_survivable_push"].items():
            shown = {k: "undefined (constant)" if v is None else f"{v:+.2f}"
                     for k, v in rho.items()}
            print(f"  {direction:<8}: with -GSN {shown['spearman_gait_sensitivity_norm']}, "
                  f"with -max|lambda| {shown['spearman_floquet']}")
    print(f"results in {args.out}/ (runs.csv, survivable.csv, metrics.json, "
          "push_histories.png (Fig. 5), push_amplitude.png (Fig. 6), survivable_push.png)")
    return 0


def cmd_robustify(args) -> int:
    """Tune the gains of a controller file for push survival by CMA-ES over simulations;
    see optimize/robust_tuning.py."""
    import dataclasses

    import numpy as np

    from .controller.parameters import ParameterLayout, controller_path, load_controller
    from .model import load
    from .optimize.robust_tuning import ROBUST_PUSHES, TuningSetup, tune
    from .optimize.tuning_output import write_tuning
    from .optimize.weights import DEFAULT_WEIGHTS, load_weights

    from .controller.reference import RAW_PERIOD
    from .controller.robustness import PUSH_DURATION
    from .controller.simulation import DEFAULT_STEPS, MODES
    from .provenance import provenance

    model = load()
    params_path = controller_path(args.params)
    params = str(params_path)
    controller = load_controller(params, tuple(model.actuated))  # bad files fail here
    controller.start_state(model.coordinates)
    weights = str(args.weights or DEFAULT_WEIGHTS)
    load_weights(weights)
    pushes = ROBUST_PUSHES if args.pushes is None else args.pushes
    run = args.cycles * (controller.reference.period if controller.reference else RAW_PERIOD)
    try:
        push_inside_run(args.onset, PUSH_DURATION, run, "--onset")
    except Inconsistent as err:
        raise UsageError(str(err)) from None
    modes = MODES if args.mode == "both" else (args.mode,)
    output = _output(args, ResultFolder, params_path, Path(weights))
    if output is None:
        return 0
    with output:
        setup = TuningSetup(params, pushes, args.onset, modes, args.cycles, weights)
        layout = ParameterLayout(len(model.actuated))
        print(f"robust tuning of {params}: {len(pushes)} pushes of 0.2 s at {args.onset:g} s "
              f"({', '.join(f'{f:+g} N' for f in pushes)}), {' and '.join(modes)} torques, "
              f"{args.cycles:g} cycles, CMA-ES over {layout.n_gains} log gains, "
              f"{args.evaluations} gain sets")
        result = tune(setup, args.evaluations, args.workers, args.seed)
        g = np.array(result["best"]["gains"])
        tuned = dataclasses.replace(controller, kp=g[layout.kp], kd=g[layout.kd],
                                    kp_tilt=float(g[layout.kp_tilt]),
                                    kd_tilt=float(g[layout.kd_tilt]))
        metrics = {"controller_file": params, "pushes": list(pushes), "onset": args.onset,
                   "modes": list(modes), "cycles": args.cycles, "weights_file": weights,
                   "start": result["start"], "tuned": result["best"],
                   "objective_scale": result["objective_scale"],
                   "search": {"method": "CMA-ES (cma), log gains", "seed": args.seed,
                              "evaluations": result["history"][-1]["evaluations"],
                              "wall_time": result["wall_time"], "history": result["history"]}}
        comments = [f"Gains tuned for push survival by `biogait robustify` from "
                    f"{args.params or 'baseline'}:",
                    f"CMA-ES over simulated pushes {', '.join(f'{f:+g} N' for f in pushes)} at "
                    f"{args.onset:g} s ({' and '.join(modes)} torques, {args.cycles:g} cycles, "
                    f"seed {args.seed}). BDCs, tilt set point, reference and start state are the "
                    "input file's."]
        metrics["provenance"] = provenance({"controller": params_path, "weights": weights}, model,
                                           step=DEFAULT_STEPS[modes[0]], mode=",".join(modes),
                                           argv=args.command_line)
        write_tuning(output.path, tuned, metrics, comments)
    print(f"{'mode':<12}{'push':>8}{'start':>24}{'tuned':>24}")
    for mode in modes:
        before, after = result["start"]["modes"][mode], result["best"]["modes"][mode]
        print(f"{mode:<12}{'none':>8}{_objective(before):>24}{_objective(after):>24}")
        for index, force in enumerate(pushes):
            cells = [_outcome(e["pushes"][index]) if e["pushes"] else "-"
                     for e in (before, after)]
            print(f"{'':<12}{force:>+7g}N{cells[0]:>24}{cells[1]:>24}")
    print(f"(J of the unpushed run on the 'none' rows); results in {args.out}/ "
          "(controller.toml, metrics.json, tuning.png)")
    return 0


def _objective(mode_evaluation: dict) -> str:
    if mode_evaluation["objective"] is None:
        return f"fell at {mode_evaluation['nominal_fall_time']:.2f} s"
    return f"walked, J = {mode_evaluation['objective']:.4g}"


def _outcome(push: dict) -> str:
    if push["fall_time"] is not None:
        return f"fell at {push['fall_time']:.2f} s"
    if push["recovery_time"] is None:
        return "walked, not recovered"
    return f"recovered in {push['recovery_time']:.2f} s"


REFIT_MESH = 100  # demo: the refits to tuned gains (docs/collocation.md, Held gains)
REFIT_RADIUS = 1.0  # demo: their trust radius around the tuned controller (docs/collocation.md, Held gains)
DEMO_ROUNDS = 1  # robustify + refit rounds after the refit to the shipped robust gains
STABLE_MODES = ",".join(defaults.STABLE_MODES)
PUSH_DIRECTIONS = {"both": (1.0, -1.0), "forward": (1.0,), "backward": (-1.0,)}
ROBUST_RAMP = ",".join(f"{force:g}" for force in defaults.ROBUST_RAMP)
SHIPPED_CONTROLLERS = ", ".join(SHIPPED)


def parse_balance_gains(text: str | None) -> tuple[float, float] | None:
    """--balance-gains KP,KD: two gains in the paper's bounds, Λd_u within the held-torque
    bound."""
    from .controller.parameters import GAIN_BOUNDS
    from .controller.simulation import CONTROL_PERIOD
    from .optimize.problem import HELD_DAMPING_LIMIT

    if text is None:
        return None
    try:
        kp, kd = (float(v) for v in text.split(","))
    except ValueError:
        raise UsageError(f"--balance-gains = {text!r}: two numbers KP,KD (1/s^2, 1/s)") from None
    top = HELD_DAMPING_LIMIT / CONTROL_PERIOD
    if not (GAIN_BOUNDS[0] < kp <= GAIN_BOUNDS[1] and GAIN_BOUNDS[0] < kd <= top):
        raise UsageError(f"--balance-gains = {text!r}: KP in (0, {GAIN_BOUNDS[1]:g}], "
                         f"KD in (0, {top:g}] (the paper's bounds; the held-torque bound)")
    return kp, kd


def parse_tilt_band(text: str | None) -> tuple[float, float]:
    """--tilt-band LO,HI in degrees, inside the fall limits; as radians (default: the fall
    limits)."""
    import numpy as np

    from .controller.simulation import TILT_LIMITS

    if text is None:
        return TILT_LIMITS
    low, high = np.rad2deg(TILT_LIMITS)
    try:
        lo, hi = (float(v) for v in text.split(","))
    except ValueError:
        raise UsageError(f"--tilt-band = {text!r}: two numbers LO,HI (deg)") from None
    if not low <= lo < hi <= high:
        raise UsageError(f"--tilt-band = {text!r}: need {low:g} <= LO < HI <= {high:g} deg "
                         "(the fall limits)")
    return float(np.deg2rad(lo)), float(np.deg2rad(hi))


def ipopt_options(settings: list[str]) -> dict:
    """{"ipopt.NAME": value} from NAME=VALUE strings, numbers as numbers."""
    options = {}
    for setting in settings:
        name, sep, value = setting.partition("=")
        if not sep or not name or not value:
            raise UsageError(f"--ipopt {setting!r}: expected NAME=VALUE")
        for kind in (int, float, str):
            try:
                options[f"ipopt.{name}"] = kind(value)
                break
            except ValueError:
                continue
        if isinstance(options[f"ipopt.{name}"], float) and \
                not math.isfinite(options[f"ipopt.{name}"]):
            raise UsageError(f"--ipopt {setting!r}: {value} is not a finite number")
    return options


def cmd_optimize(args) -> int:
    """Co-optimize gains, BDCs and the reference by collocation (optimize/pipeline.py)."""
    from .controller.parameters import controller_path
    from .controller.simulation import MODES
    from .optimize.output import write_optimization
    from .optimize.pipeline import OptimizeSettings, SettingsError, co_optimize, load_inputs
    from .optimize.solve import check_options
    from .provenance import provenance

    modes = tuple(mode.strip() for mode in args.stable_modes.split(","))
    if not modes or any(mode not in MODES for mode in modes):
        raise UsageError(f"--stable-modes = {args.stable_modes!r}: a comma-separated list of "
                         "continuous, held")
    options = ipopt_options(args.ipopt)
    complaint = check_options(options)
    if complaint:
        raise UsageError(f"--ipopt {' '.join(args.ipopt)}: {complaint}")
    settings = OptimizeSettings(
        params=args.params, gains=args.gains,
        weights=Path(args.weights) if args.weights else OptimizeSettings.weights,
        mesh=args.mesh, guess=args.guess, guess_cycle=args.guess_cycle,
        trust_radius=args.trust_radius, hessian=args.hessian, robust=args.robust,
        push_forces=args.push_forces, push_directions=PUSH_DIRECTIONS[args.push_directions],
        balance_gains=parse_balance_gains(args.balance_gains), hold_gains=args.hold_gains,
        tilt_band=parse_tilt_band(args.tilt_band), stabilize=args.stabilize,
        stable_target=args.stable_target, stable_modes=modes, max_iter=args.max_iter,
        print_every=args.print_every, ipopt=options)
    try:
        inputs = load_inputs(settings)
    except SettingsError as err:
        raise UsageError(f"--hold-gains: {err}") from None
    params_path = controller_path(args.params)
    gains_path = controller_path(args.gains) if args.gains else None
    output = _output(args, ResultFolder, params_path, gains_path, settings.weights)
    if output is None:
        return 0
    with output:
        try:
            result = co_optimize(settings, inputs)
        except SettingsError as err:
            raise UsageError(f"--params {args.params or 'baseline'}: {err}") from None
        solution = result.solution
        if not solution.success:
            output.discard()
            print(f"biogait: optimize failed: Ipopt {solution.status} after "
                  f"{solution.iterations} iterations; {args.out} left untouched", file=sys.stderr)
            return 1
        metrics = result.metrics
        metrics["provenance"] = provenance(
            {"controller": params_path, "gains": gains_path, "weights": settings.weights},
            inputs.model, step=inputs.data.period / args.mesh,
            mode="continuous (Radau collocation)", argv=args.command_line)
        write_optimization(output.path, result.problem, solution, metrics, result.comments)
    print(f"{solution.status}: J = {solution.objective:.5g} (J_TE {solution.tracking:.4g} "
          f"deg^2, J_ME {solution.energy:.4g} W) in {metrics['total_iterations']} Ipopt "
          f"iterations, {metrics['total_ipopt_time']:.1f} s; mean speed "
          f"{metrics['mean_speed']:.3f} m/s")
    print(f"results in {args.out}/ (controller.toml, solution.csv, metrics.json, bdc_phases.png)")
    return 0


def cmd_demo(args) -> int:
    """Optimize with the defaults from each of --guesses and keep the lowest J (the NLP has
    nearby local optima). Then the push branch: refit the optimum's gait to the
    --refit-gains (DIR/refit-0, `optimize --hold-gains --gains`), and --rounds times tune
    the gains for pushes (DIR/robustify-K) and refit the BDCs, tilt set point and
    reference to them within --refit-radius of the tuned controller (DIR/refit-K).
    Simulate the baseline, the optimum, the last tuning and the last refit for 6 cycles
    with the paper's 150 N push; print the comparison."""
    from .controller.parameters import controller_path, load_controller
    from .model import load

    guesses = [guess.strip() for guess in args.guesses.split(",")]
    if not guesses or any(guess not in defaults.GUESSES for guess in guesses):
        raise UsageError(f"--guesses = {args.guesses!r}: a comma-separated list of "
                         f"{', '.join(defaults.GUESSES)}")
    seeded = args.refit_gains != "optimum"  # the push branch starts from other gains
    if seeded:  # a bad file is refused now, not after the solves
        load_controller(controller_path(args.refit_gains), tuple(load().actuated))
    output = _output(args, ResultFolder, controller_path(args.refit_gains) if seeded else None)
    if output is None:
        return 0
    with output:
        status = _demo(args, output.path, guesses, seeded)
        if status != 0:
            output.discard()
            print(f"biogait: demo: a step failed; {args.out} left untouched", file=sys.stderr)
    if status == 0:
        print(f"all figures and metrics in {args.out}/")
    return status


def _demo(args, out: Path, guesses: list[str], seeded: bool) -> int:
    """The demo's steps, each a `biogait` command writing into ``out``; 0 if all
    succeeded."""
    import json

    from .controller.simulation import MODES

    solves = {}
    for guess in guesses:
        folder = out / f"optimize-{guess}"
        status = main(["optimize", "--guess", guess, "--out", str(folder), "--mesh",
                       str(args.mesh)] + (["--robust"] if args.robust else []))
        if status == 0:
            solves[guess] = json.loads((folder / "metrics.json").read_text())
    if not solves:
        print("biogait: demo: no guess converged", file=sys.stderr)
        return 1
    best = min(solves, key=lambda guess: solves[guess]["objective"])
    optimum = out / f"optimize-{best}" / "controller.toml"

    def refit(params: Path, folder: Path, mesh: int, gains: list[str]) -> int:
        return main(["optimize", "--hold-gains", "--params", str(params), *gains,
                     "--ipopt", f"mumps_pivtol={defaults.HELD_PIVTOL}", "--mesh", str(mesh),
                     "--out", str(folder)])

    params, rounds, tuned = optimum, [], None
    if seeded:
        status = refit(optimum, out / "refit-0", args.mesh, ["--gains", args.refit_gains])
        if status != 0:
            return status
        params = out / "refit-0" / "controller.toml"
        rounds.append((None, json.loads((out / "refit-0" / "metrics.json").read_text())))
    for k in range(1, args.rounds + 1):  # gains for pushes, then the gait refit to them
        tuned = out / f"robustify-{k}"
        status = main(["robustify", "--params", str(params), "--evaluations",
                       str(args.evaluations), "--out", str(tuned)])
        if status == 0:
            # from the tuned gains' settled gait: robustify keeps its input's start state
            status = refit(tuned / "controller.toml", out / f"refit-{k}", args.refit_mesh,
                           ["--guess-cycle", str(defaults.GUESS_CYCLE)]
                           + (["--trust-radius", str(args.refit_radius)] if args.refit_radius
                              else []))
        if status != 0:
            return status
        rounds.append((json.loads((tuned / "metrics.json").read_text()),
                       json.loads((out / f"refit-{k}" / "metrics.json").read_text())))
        params = out / f"refit-{k}" / "controller.toml"
    controllers = {"baseline": [], "optimized": ["--params", str(optimum)]}
    if tuned is not None:
        controllers["robust"] = ["--params", str(tuned / "controller.toml")]
    if rounds:
        controllers["refit"] = ["--params", str(params)]
    for name, arguments in controllers.items():
        for mode in MODES:
            folder = out / (name + ("" if mode == "held" else "-continuous"))
            status = main(["simulate", "--cycles", "6", "--push", "150", "--mode", mode,
                           "--figures"] + arguments + ["--out", str(folder)])
            if status != 0:
                return status
    summary = {folder.name: json.loads((folder / "metrics.json").read_text())
               for name in controllers for folder in (out / name, out / f"{name}-continuous")}
    print("\noptimization, per guess: " + "; ".join(
        f"{guess} {solve['status']}, {solve['total_iterations']} iterations, "
        f"{solve['total_ipopt_time']:.0f} s, J = {solve['objective']:.4g} "
        f"({solve['mesh_check']['objective']:.4g} on mesh {solve['mesh_check']['mesh']}), "
        f"largest Floquet multiplier {_largest_multiplier(solve)}"
        for guess, solve in solves.items()) + f"; kept: {best}")
    for k, (tuning, fit) in enumerate(rounds, start=0 if seeded else 1):
        tuning_text = (f"the gains of {args.refit_gains}" if tuning is None else
                       f"robust tuning, {tuning['search']['evaluations']} gain sets in "
                       f"{tuning['search']['wall_time']:.0f} s")
        print(f"round {k}: {tuning_text}; the gait refit to those gains, {fit['status']}, "
              f"{fit['total_iterations']} iterations, J = {fit['objective']:.4g} "
              f"({fit['mesh_check']['objective_change']:+.1%} on mesh "
              f"{fit['mesh_check']['mesh']}), {_orbit_agreement(fit)}, largest Floquet "
              f"multiplier {_largest_multiplier(fit)}")
    print("6 cycles with the paper's 150 N push (1.5-1.7 s), controller held at 1 kHz "
          "(continuous in brackets):")
    joints = list(summary["baseline"]["rmse_deg"])
    header = f"{'':<22}" + "".join(f"{name:>24}" for name in controllers)
    print(header)
    print("-" * len(header))

    def cell(name, value):
        return f"{value(summary[name])} ({value(summary[f'{name}-continuous'])})"

    def outcome(m):
        return "walked" if m["status"] == "walked" else f"fell {m['fall_time']:.2f}s"

    rows = [("outcome", outcome)]
    rows += [(f"RMSE {j} deg", lambda m, j=j: f"{m['rmse_deg'][j]:.2f}") for j in joints]
    rows += [("mean speed m/s", lambda m: f"{m['mean_speed']:.3f}"),
             ("cost of transport", lambda m: f"{m['cost_of_transport']:.2f}"
              if m["cost_of_transport"] else "-"),
             ("recovery time s", lambda m: f"{m['recovery_time']:.2f}"
              if m["recovery_time"] is not None else "-")]
    for label, value in rows:
        print(f"{label:<22}" + "".join(f"{cell(name, value):>24}" for name in controllers))
    return 0


def _orbit_agreement(metrics: dict) -> str:
    """How far the simulation's periodic orbit lies from the collocated cycle, from
    optimize's metrics."""
    difference = metrics.get("simulation_vs_collocation_deg")
    if difference is None:
        return "no periodic orbit of the simulation found"
    if "fell_at" in difference:
        return f"the simulation from its orbit falls at {difference['fell_at']:.2f} s"
    return f"simulated cycle within {max(difference.values()):.2f} deg of the collocated one"


def _largest_multiplier(metrics: dict) -> str:
    """The simulation's orbits' largest |Floquet multiplier| from optimize's metrics: per
    controller mode after the stabilization, else the continuous orbit's."""
    stabilized = metrics.get("stabilized_multipliers")
    if stabilized:
        return ", ".join(f"{mode} {value:.3g}" if math.isfinite(value) else f"{mode} (no orbit)"
                         for mode, value in stabilized.items())
    orbit = metrics.get("simulated_orbit")
    return f"{orbit['largest_floquet_multiplier']:.3g}" if orbit else "(no orbit)"


def _update_readme(readme: Path, report: dict) -> None:
    from .bench_markdown import ReportError, render, update_readme

    try:
        update_readme(readme, render(report))
    except (ReportError, OSError) as err:
        raise UsageError(str(err)) from None
    print(f"{readme}: performance section regenerated from the report")


def cmd_bench(args) -> int:
    import json

    from .bench import run_model_benchmark
    from .bench_optimize import run_optimize_benchmark
    from .bench_report import BENCHMARKS, write_report
    from .bench_scaling import run_scaling_benchmark
    from .bench_simulation import run_simulation_benchmark
    from .bench_sweep import run_sweep_benchmark

    names = [args.only] if args.only else list(BENCHMARKS)
    if args.from_report:
        if not args.readme:
            raise UsageError("--from-report needs --readme FILE (the README to update)")
        try:
            report = json.loads(Path(args.from_report).read_text())
        except (OSError, ValueError) as err:
            raise UsageError(f"--from-report = {args.from_report!r}: cannot be read "
                             f"({type(err).__name__})") from None
        _update_readme(Path(args.readme), report)
        return 0
    if args.readme and not args.out:
        raise UsageError("--readme needs --out DIR (the report it is generated from) or "
                         "--from-report FILE")
    if args.out:
        extra = ["--repeats", str(args.repeats), "--max-iter", str(args.max_iter),
                 "--evaluations", str(args.evaluations)]
        output = _output(args, ResultFolder)
        if output is None:
            return 0
        with output:
            report = write_report(output.path, names, extra,
                                  previous=Path(args.out) if args.only else None)
        print(f"report in {args.out}/ (bench.md, bench.json)")
        if args.readme:
            _update_readme(Path(args.readme), report)
        return 0
    runs = {"model": lambda: run_model_benchmark(repeats=args.repeats),
            "simulation": lambda: run_simulation_benchmark(repeats=args.repeats),
            "scaling": lambda: run_scaling_benchmark(repeats=args.repeats),
            "optimize": lambda: run_optimize_benchmark(max_iter=args.max_iter,
                                                       evaluations=args.evaluations),
            "sweep": lambda: run_sweep_benchmark(repeats=max(3, args.repeats // 2))}
    output = _output(args, ResultFile, target=args.json, option="--json") if args.json \
        else None
    if args.json and output is None:
        return 0
    if args.dry_run:
        print("dry run: the options are valid")
        return 0
    figures = {}
    for name in names:
        figures[name] = runs[name]()
        print()
    if output is not None:
        from . import __version__
        from .provenance import strict

        with output:  # the signature, so that a later run may replace the file
            result = {"written_by": f"{SIGNATURE} {__version__}",
                      **(figures[names[0]] if len(names) == 1 else figures)}
            output.path.write_text(json.dumps(strict(result), indent=2) + "\n")
    return 0


def _dry_run_option(p: argparse.ArgumentParser) -> None:
    p.add_argument("--dry-run", action="store_true", help="check the options, the input "
                   "files and the output, then stop: nothing is computed or written")


def build_parser() -> argparse.ArgumentParser:
    from . import __version__

    parser = Parser(
        prog="biogait", description="Model-based simulation and optimization of human walking.")
    parser.add_argument("--version", action="version", version=f"biogait {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    p = sub.add_parser("regenerate", help="derive a model's equations and write generated/",
                       description="Derive the equations of motion of a model file with SymPy "
                       "and write its CasADi functions, C code and manifest to "
                       "generated/<model>/ (atomically; unchanged models are left alone).")
    p.add_argument("--model", metavar="FILE", help="model file (default: the shipped "
                   f"{DEFAULT_MODEL}.toml)")
    p.add_argument("--out", metavar="DIR", help=f"generated root (default: {GENERATED_ROOT})")
    p.add_argument("--check", action="store_true", help="write nothing; exit 1 if generated/ "
                   "differs from what the generator produces now")
    _dry_run_option(p)
    p.set_defaults(run=cmd_regenerate)

    p = sub.add_parser("build", help="compile a generated model to a shared library",
                       description="Compile generated/<model>/<model>.c with the system C "
                       "compiler into the cache (~/.cache/biogait or $BIOGAIT_CACHE) and print "
                       "the library's path; with --out, install it there for other "
                       "projects: lib/lib<model>.so, include/<model>.h, a pkg-config file "
                       "and a CMake package (target <model>::<model>).")
    p.add_argument("model_name", nargs="?", default=DEFAULT_MODEL, metavar="MODEL",
                   help=f"a generated model's name (default {DEFAULT_MODEL})")
    p.add_argument("--out", metavar="DIR", help="the install prefix to write (default: "
                   "none, the cached library's path is printed)")
    _dry_run_option(p)
    p.set_defaults(run=cmd_build)

    p = sub.add_parser("example", help="build and run the example C program that links a model",
                       description="Compile biogait/examples/model_example.c against the "
                       "generated C model and run it: prints M(q) and the forward-dynamics "
                       "accelerations at a state (default: all zeros).")
    p.add_argument("model_name", nargs="?", default=DEFAULT_MODEL, metavar="MODEL",
                   help=f"a generated model's name (default {DEFAULT_MODEL})")
    p.add_argument("--state", nargs="+", type=number(), metavar="X",
                   help="q then qd (2n numbers, SI units)")
    _dry_run_option(p)
    p.set_defaults(run=cmd_example)

    p = sub.add_parser("simulate", help="simulate the gait controller in closed loop",
                       description="Closed-loop forward simulation of the bio-inspired gait "
                       "controller on the generated model with smooth foot contact, from a "
                       "state derived from the geometry; stops on a fall (pelvis tilt outside "
                       "[-12, +10] deg, pelvis below 0.5 m, or a non-finite state).")
    p.add_argument("--cycles", type=CYCLES, default=6, help="gait cycles of 1.12 s, 0.1 to "
                   f"{MAX_CYCLES} (default 6)")
    p.add_argument("--params", metavar="FILE|NAME", help="controller file, or a shipped one: "
                   f"{SHIPPED_CONTROLLERS} (default: baseline, the reference "
                   "implementation's numbers)")
    p.add_argument("--reference", metavar="NAME|FILE",
                   help="reference gait the controller tracks: 'consistent' (the shipped fit "
                   "of `biogait fit-reference`, which also gives the initial state; the "
                   "default unless the --params file has a [reference]), 'raw' (the human "
                   "data as given) or a reference file")
    p.add_argument("--mode", choices=["held", "continuous"], default="held",
                   help="controller updated at 1 kHz with torques held (default), or "
                   "evaluated at every integration stage")
    p.add_argument("--plant", choices=["biogait", "opensim"], default="biogait",
                   help="forward dynamics: our compiled model (default) or OpenSim's, the "
                   "controller compiled and called from an OpenSim worker (held torques)")
    p.add_argument("--push", type=number(-MAX_FORCE, MAX_FORCE), default=0.0, metavar="N",
                   help=f"horizontal push on the trunk point, N (+ forward; |N| <= "
                   f"{MAX_FORCE:g}; default 0, none)")
    p.add_argument("--push-start", type=number(0), default=1.5, metavar="S",
                   help="push start, s; the push must end inside the run (default 1.5)")
    p.add_argument("--push-duration", type=number(0, 10, open_low=True), default=0.2,
                   metavar="S", help="push duration, s (default 0.2)")
    p.add_argument("--speed", type=number(0, 5), default=1.44877063, metavar="M/S",
                   help="initial forward speed for a joints-only reference such as 'raw' "
                   "(default: the reference implementation's)")
    p.add_argument("--sinkage", type=number(0, 0.05), default=0.015, metavar="M",
                   help="initial depth of the lowest contact sphere in the ground, for a "
                   "joints-only reference (default 0.015 m)")
    p.add_argument("--out", metavar="DIR", default="results/simulate",
                   help="the result folder (default results/simulate); replaced only if biogait wrote it")
    p.add_argument("--figures", action="store_true",
                   help="also draw gait_cycle.png (the paper's Fig. 4) and, with a push, "
                   "push_response.png (Fig. 5); matplotlib adds about 3 s")
    p.add_argument("--csv", action="store_true",
                   help="also write the trajectory as text, trajectory.csv (the columns of "
                   "trajectory.npz)")
    _dry_run_option(p)
    p.set_defaults(run=cmd_simulate)

    p = sub.add_parser("fit-reference", help="fit a reference gait consistent with the model",
                       description="Refit the data's Fourier reference (CasADi, Ipopt) as "
                       "close to the data as possible such that the feet meet level ground at "
                       "the contact law's sinkage where the data's gait events say, the swing "
                       "foot clears the ground and the pelvis tilt is at the set point. The "
                       "shipped controller/data/reference_gait_consistent.csv is this "
                       "command's output with the defaults.")
    p.add_argument("--sinkage", type=number(0, 0.05, open_low=True), default=0.015, metavar="M",
                   help="depth of the loaded spheres in the ground (default 0.015 m, what the "
                   "contact law sinks a stance foot)")
    p.add_argument("--clearance", type=number(0, 0.2, open_low=True), default=0.01, metavar="M",
                   help="least swing-foot clearance (default 0.01 m)")
    p.add_argument("--tilt", type=number(-30, 30), default=-6.0, metavar="DEG",
                   help="pelvis tilt, the controller's set point (default -6 deg, the baseline)")
    p.add_argument("--samples", type=number(16, 10000, integer=True), default=224,
                   help="samples over the cycle, 16 to 10000 (default "
                   "224, every 5 ms)")
    p.add_argument("--out", metavar="FILE", default="results/reference_gait_consistent.csv",
                   help="the result file (default results/reference_gait_consistent.csv); replaced only if biogait wrote it")
    _dry_run_option(p)
    p.set_defaults(run=cmd_fit_reference)

    p = sub.add_parser("robustify", help="tune the gains for push survival (CMA-ES over "
                       "simulations)",
                       description="Second stage after `biogait optimize`: search the 14 "
                       "gains (log space, 1..10000) of a controller file by CMA-ES so that "
                       "the simulated gait survives a set of pushes and recovers within 2 s, "
                       "then walks with the least J; the gains are kept inside the held-torque "
                       "bound. BDCs, tilt set point, reference and start state stay the file's.")
    p.add_argument("--params", metavar="FILE|NAME", help="controller file, or a shipped one: "
                   f"{SHIPPED_CONTROLLERS} (default: baseline)")
    p.add_argument("--pushes", type=number_list(-MAX_FORCE, MAX_FORCE), metavar="N,N,..",
                   help="push forces, + forward (default: 30, 50 and 100 to 300 N in 50 N "
                   "steps forward, 30, 50, 100 and 150 N backward)")
    p.add_argument("--onset", type=number(0), default=1.5, help="push start, s (default 1.5, "
                   "the paper's); the pushes must end inside the run")
    p.add_argument("--mode", choices=["both", "held", "continuous"], default="both",
                   help="controller modes every gain set is simulated in (default both; "
                   "their costs add)")
    p.add_argument("--cycles", type=CYCLES, default=6, help=f"gait cycles per simulation, "
                   f"0.1 to {MAX_CYCLES} (default 6)")
    p.add_argument("--weights", metavar="FILE", help="objective weights (default: shipped)")
    p.add_argument("--evaluations", type=EVALUATIONS, default=600, help="gain sets to "
                   "simulate (default 600)")
    p.add_argument("--workers", type=WORKERS, help="processes (default: all cores)")
    p.add_argument("--seed", type=number(0, 2 ** 32 - 1, integer=True), default=1,
                   help="CMA-ES's random seed (default 1)")
    p.add_argument("--out", metavar="DIR", default="results/robustify",
                   help="the result folder (default results/robustify); replaced only if biogait wrote it")
    _dry_run_option(p)
    p.set_defaults(run=cmd_robustify)

    p = sub.add_parser("optimize", help="co-optimize gains, BDCs and reference (Ipopt)",
                       description="One periodic gait cycle of the closed loop by Radau "
                       "collocation; decision variables: states, the controller's gains, "
                       "balance coefficients and reference; objective: tracking of the human "
                       "data plus mechanical energy (optimize/problem.py). Ipopt's progress is "
                       "printed; a failed solve exits 1 and leaves --out untouched.")
    p.add_argument("--mesh", type=MESH, default=50, help="collocation intervals over the "
                   "1.12 s cycle, 4 to 1000 (default 50, Radau degree 3: 22 ms intervals)")
    p.add_argument("--weights", metavar="FILE", help="objective weights (default: "
                   "optimize/data/weights.toml)")
    p.add_argument("--params", metavar="FILE|NAME", help="controller to start from, a file or "
                   f"{SHIPPED_CONTROLLERS} (default: baseline; its [reference], if any, is the "
                   "starting reference)")
    p.add_argument("--gains", metavar="FILE|NAME", help="the guess's 12 joint gains and 2 "
                   "tilt gains from this controller file instead (e.g. --hold-gains --gains "
                   "robust: the --params gait refit to the shipped push-tuned gains)")
    p.add_argument("--guess", choices=defaults.GUESSES, default="default", help="initial guess of the "
                   "controller: as given (default), gains halved, or BDCs uniform")
    p.add_argument("--guess-cycle", type=number(0, 100, integer=True), metavar="K", help="the guess's states: cycle K "
                   "of a continuous-mode walk of the --params controller from its "
                   "[initial_state] (default 0), or from the consistent reference's state if "
                   f"it has none (default {defaults.GUESS_CYCLE}). A later cycle for a controller "
                   "whose gains changed since its start state was set (`biogait robustify` "
                   "keeps it)")
    p.add_argument("--hessian", choices=defaults.HESSIANS, default="limited-memory",
                   help="Ipopt's Hessian: L-BFGS (default, faster here) or exact (assembled "
                   "from compiled point Hessians)")
    p.add_argument("--robust", action="store_true", help="after the nominal cycle, add push "
                   "scenarios of +-F N at 1.5 s for 0.2 s, back near the cycle 2 cycles later, "
                   "sharing its controller and reference; F grows over --push-forces, "
                   "each stage warm-started from the last (optimize/push_continuation.py)")
    p.add_argument("--push-forces", type=PUSH_FORCES, default=ROBUST_RAMP, metavar="F,F,..",
                   help=f"the stages of --robust, N (default {ROBUST_RAMP})")
    p.add_argument("--push-directions", choices=tuple(PUSH_DIRECTIONS), default="both",
                   help="the push scenarios of --robust: forward (+F, the paper's push), "
                   "backward (-F) or both (default)")
    p.add_argument("--balance-gains", metavar="KP,KD", help="after the nominal cycle, hold "
                   "the tilt gains at these (1/s^2, 1/s) and free the tilt reference's "
                   "oscillation, which keeps the cycle's balance term: gains for pushes "
                   "without moving the gait (optimize/balance.py; default: the tilt gains "
                   "optimized with a constant set point, as in the paper)")
    p.add_argument("--hold-gains", action="store_true", help="hold the 12 joint gains and the "
                   "2 tilt gains at the guess's (--params, e.g. from `biogait robustify`) and "
                   "optimize the BDCs, tilt set point and reference for them")
    p.add_argument("--trust-radius", type=number(0, 1000, open_low=True), metavar="R", help="keep the controller and "
                   "reference of the nominal solve and of --robust's push stages within R "
                   "times the box of GaitProblem.confine around the guess's (default: no "
                   "box). With --hold-gains, a refit that stays near the gait the gains were "
                   "tuned on (docs/collocation.md, Held gains)")
    p.add_argument("--tilt-band", metavar="LO,HI", help="keep the cycle's pelvis tilt in "
                   "[LO, HI] deg, a margin from the fall limits for pushes (default: the "
                   "fall limits, -12,10)")
    p.add_argument("--stabilize", action=argparse.BooleanOptionalAction,
                   default=defaults.STABILIZE,
                   help="then cut the simulation's largest Floquet multiplier (in each of "
                   "--stable-modes) down to --stable-target by linear constraints on the "
                   "controller and reference, one re-solve per step (optimize/stabilize.py; "
                   f"default {'on' if defaults.STABILIZE else 'off'})")
    p.add_argument("--stable-target", type=number(0, 10, open_low=True),
                   default=defaults.STABLE_TARGET, metavar="LAMBDA",
                   help="largest |multiplier| --stabilize asks for (default "
                   f"{defaults.STABLE_TARGET}; below 1 is stable)")
    p.add_argument("--stable-modes", default=STABLE_MODES, metavar="MODES",
                   help="the controller modes whose orbits --stabilize cuts, comma-separated: "
                   "continuous (the NLP's dynamics) and/or held (1 kHz held torques; its "
                   f"sensitivities cost about 5x); default {STABLE_MODES}")
    p.add_argument("--max-iter", type=number(1, 1_000_000, integer=True),
                   default=defaults.MAX_ITER,
                   help=f"Ipopt's iteration limit (default {defaults.MAX_ITER})")
    p.add_argument("--ipopt", action="append", default=[], metavar="NAME=VALUE",
                   help="an Ipopt option, e.g. --ipopt mu_strategy=monotone (repeatable; "
                   "over the defaults of optimize/solve.py)")
    p.add_argument("--print-every", type=number(1, 1_000_000, integer=True),
                   default=defaults.PRINT_EVERY, metavar="N",
                   help=f"print every Nth Ipopt iteration (default {defaults.PRINT_EVERY})")
    p.add_argument("--out", metavar="DIR", default="results/optimize",
                   help="the result folder (default results/optimize); replaced only if biogait wrote it")
    _dry_run_option(p)
    p.set_defaults(run=cmd_optimize)

    p = sub.add_parser("export-osim", help="write the model as an OpenSim model (.osim)",
                       description="Bodies with mass, centre of mass and inertia, a planar "
                       "joint for the base, pin joints, the contact spheres as "
                       "SmoothSphereHalfSpaceForce against a ground half-space and coordinate "
                       "actuators on the joints; coordinate names and signs as biogait's. "
                       "Runs OpenSim in a worker process.")
    p.add_argument("--model", metavar="FILE", help="model file (default: the shipped one)")
    p.add_argument("--out", metavar="MODEL.osim", required=True,
                   help="the OpenSim model file to write")
    _dry_run_option(p)
    p.set_defaults(run=cmd_export_osim)

    p = sub.add_parser("export-fmu", help="write an FMI 2.0 model-exchange FMU of the model",
                       description="The passive planar model with its smooth foot contact as "
                       "an FMU (biogait/fmu): states q and qd; inputs the joint torques (N m) "
                       "and a horizontal push on the push point (N); outputs each foot's "
                       "ground reaction force (N) and the pelvis pose; the model file's "
                       "parameters settable. Compiled for linux64 with the system C compiler.")
    p.add_argument("model_name", nargs="?", default=DEFAULT_MODEL, metavar="MODEL",
                   help=f"a generated model's name (default {DEFAULT_MODEL})")
    p.add_argument("--out", metavar="MODEL.fmu", required=True, help="the FMU file to write")
    _dry_run_option(p)
    p.set_defaults(run=cmd_export_fmu)

    p = sub.add_parser("import-osim", help="turn a planar OpenSim model into a model file",
                       description="Reads the .osim XML: a planar base joint, pin joints, "
                       "contact spheres and markers as points; locked coordinates and welded "
                       "bodies are merged into their parents (parallel-axis theorem). A model "
                       "that cannot be represented fails with one line naming the joint.")
    p.add_argument("osim", metavar="MODEL.osim", help="the OpenSim model file to read")
    p.add_argument("--out", metavar="MODEL.toml", required=True,
                   help="the biogait model file to write")
    _dry_run_option(p)
    p.set_defaults(run=cmd_import_osim)

    p = sub.add_parser("animate", help="stick-figure animation of a simulation run (GIF)",
                       description="Draws the run in RUN_DIR/trajectory.csv as a stick figure "
                       "with the ground reaction forces and the push as arrows; GIF, and MP4 "
                       "too where ffmpeg is installed.")
    p.add_argument("run_dir", metavar="RUN_DIR", help="a result folder of biogait simulate")
    p.add_argument("--out", metavar="FILE.gif", help="default: RUN_DIR/animation.gif")
    p.add_argument("--fps", type=number(1, 120, integer=True), default=25,
                   help="frames per second, 1 to 120 (default 25)")
    p.add_argument("--speed", type=number(0.01, 100), default=1.0,
                   help="simulated seconds per second, 0.01 to 100 (default 1)")
    _dry_run_option(p)
    p.set_defaults(run=cmd_animate)

    p = sub.add_parser("stability", help="Floquet multipliers and gait sensitivity norms of "
                       "a periodic gait",
                       description="Eigenvalues of the monodromy matrix of the one-cycle map "
                       "(continuous mode, CasADi forward sensitivities of the simulation's "
                       "RK4), pelvis tx removed, at the periodic orbit that Newton's method "
                       "finds from the controller file's [initial_state] (an optimized cycle) "
                       "or the consistent reference's state.")
    p.add_argument("--params", metavar="FILE|NAME", help="controller file, or a shipped one: "
                   f"{SHIPPED_CONTROLLERS} (default: baseline)")
    p.add_argument("--push-phases", type=number_list(0, empty=True),
                   default="0,0.14,0.28,0.42,0.56,0.7,0.84,0.98",
                   metavar="S,S,..", help="also the gait sensitivity norm of a 0.2 s push "
                   "starting this many seconds into the cycle ('' for none; default "
                   "0,0.14,...,0.98, eighths of the cycle)")
    _dry_run_option(p)
    p.set_defaults(run=cmd_stability)

    p = sub.add_parser("robustness", help="push sweeps: what the controller survives",
                       description="Simulates one push per run over amplitudes, onsets and "
                       "directions (0.2 s each), and finds for each onset and direction the "
                       "largest survivable push by bisection to 5 N, in a process pool.")
    p.add_argument("--params", metavar="FILE|NAME", help="controller file, or a shipped one: "
                   f"{SHIPPED_CONTROLLERS} (default: baseline)")
    p.add_argument("--amplitudes", type=number_list(0, MAX_FORCE),
                   default="0,30,60,90,120,150,200,250,300", metavar="N,N,..",
                   help="push forces, N, each 0 to %g (the direction is --directions; "
                   "default 0,30,60,90,120,150,200,250,300)" % MAX_FORCE)
    p.add_argument("--onsets", type=number_list(0),
                   default="1.12,1.26,1.4,1.5,1.68,1.82,1.96,2.1", metavar="S,S,..",
                   help="push starts, s; each push must end inside the run (default "
                   "1.12,1.26,1.4,1.5,1.68,1.82,1.96,2.1: the second cycle in steps of 1/8)")
    p.add_argument("--directions", default="forward,backward", help="forward, backward, "
                   "forward,backward or both (default forward,backward)")
    p.add_argument("--mode", choices=["held", "continuous"], default="held",
                   help="controller updated at 1 kHz with torques held (default), or "
                   "evaluated at every integration stage")
    p.add_argument("--cycles", type=CYCLES, default=6, help=f"gait cycles per run, 0.1 to "
                   f"{MAX_CYCLES} (default 6); the pushes must end inside the run")
    p.add_argument("--no-stability", dest="stability", action="store_false",
                   help="skip the Floquet multiplier and the gait sensitivity norm per onset "
                   "(continuous-mode linearisation on the periodic orbit, about 2 s per "
                   "onset) and their rank correlation with the survivable push")
    p.add_argument("--workers", type=WORKERS, help="processes (default: all cores)")
    p.add_argument("--scheduler", metavar="ADDRESS", help="run on a Dask distributed cluster "
                   "(e.g. tcp://host:8786) instead of local processes")
    p.add_argument("--out", metavar="DIR", default="results/robustness",
                   help="the result folder (default results/robustness); replaced only if biogait wrote it")
    _dry_run_option(p)
    p.set_defaults(run=cmd_robustness)

    p = sub.add_parser("demo", help="optimize, tune for pushes and refit, then compare "
                       "under the paper's 150 N push",
                       description="Runs `biogait optimize` with the defaults from each "
                       "of --guesses (DIR/optimize-GUESS) and keeps the lowest J. Then refits "
                       "its gait to --refit-gains (`biogait optimize --hold-gains --gains`, "
                       "DIR/refit-0), and --rounds times, `biogait robustify` "
                       "(DIR/robustify-K: gains for pushes) and `biogait optimize "
                       "--hold-gains --trust-radius` (DIR/refit-K: BDCs, tilt set point and "
                       "reference refit to those gains, near the tuned gait). Simulates "
                       "the baseline, the optimum, the last tuning and the last refit for 6 "
                       "cycles with the paper's 150 N push (held torques and continuous), "
                       "writes every result into DIR and prints a summary table.")
    p.add_argument("--out", metavar="DIR", default="results/demo",
                   help="the result folder (default results/demo); replaced only if biogait wrote it")
    p.add_argument("--mesh", type=MESH, default=50, help="collocation intervals of the "
                   "optimization and of the first refit (default 50)")
    p.add_argument("--refit-mesh", type=MESH, default=REFIT_MESH, help="collocation intervals "
                   "of the refits to the tuned gains, the results (default "
                   f"{REFIT_MESH}: on 50 a tuned gain set's refit was a cycle of the mesh "
                   "alone, docs/collocation.md)")
    p.add_argument("--refit-radius", type=number(0, 1000), default=REFIT_RADIUS, metavar="R",
                   help="trust radius of those refits around the tuned controller (`optimize "
                   f"--trust-radius`; default {REFIT_RADIUS:g}; 0: none, the refit moved the "
                   "gait off the one the gains were tuned on)")
    p.add_argument("--evaluations", type=EVALUATIONS, default=600, help="gain sets the robust tuning "
                   "simulates (default 600)")
    p.add_argument("--guesses", default="default", metavar="G,G,..", help="the guesses "
                   f"optimized, the lowest J kept: any of {', '.join(defaults.GUESSES)} (default: "
                   "default; the NLP has nearby local optima)")
    p.add_argument("--refit-gains", default="robust", metavar="FILE|NAME",
                   help="gains the optimum's gait is first refit to (DIR/refit-0), where the "
                   "robust tuning starts: a controller file or a shipped one (default robust, "
                   "the shipped push-tuned gains; 'optimum': none, the tuning starts from the "
                   "optimum's own gains)")
    p.add_argument("--rounds", type=number(0, 100, integer=True), default=DEMO_ROUNDS, help="robust tuning + refit "
                   f"rounds after the optimization (default {DEMO_ROUNDS}; 0: none)")
    p.add_argument("--robust", action="store_true", help="optimize with the push scenarios "
                   "(multi-scenario collocation)")
    _dry_run_option(p)
    p.set_defaults(run=cmd_demo)

    p = sub.add_parser("bench", help="benchmark the model against Pinocchio and the "
                       "simulation against MuJoCo",
                       description="Per-call times of the generated functions (C loop and "
                       "CasADi from Python) beside Pinocchio's crba, nonLinearEffects and aba "
                       "on the same model; then wall time per simulated gait cycle of the "
                       "closed loop beside MuJoCo on the same model, all in the same run.")
    p.add_argument("--repeats", type=number(1, 1000, integer=True), default=7,
                   help="timing repeats, the median reported (default 7)")
    p.add_argument("--only", choices=["model", "simulation", "scaling", "optimize", "sweep"],
                   help="run one benchmark: the model functions vs Pinocchio, the "
                   "closed-loop simulation vs MuJoCo, the generator on chains of 5-40 links "
                   "vs Pinocchio, the collocation solve vs CMA-ES over simulations, or the "
                   "push-sweep throughput on 1 and 2 workers (default: all)")
    p.add_argument("--max-iter", type=number(1, 1_000_000, integer=True),
                   default=defaults.MAX_ITER, help="Ipopt's iteration limit in the collocation "
                   f"benchmark (default {defaults.MAX_ITER}, the default solve's)")
    p.add_argument("--out", metavar="DIR", help="run each benchmark in a process of its own "
                   "and write one report, DIR/bench.md and DIR/bench.json, with the peak "
                   "memory of each (with --only, the other benchmarks of an existing report "
                   "are kept)")
    p.add_argument("--json", metavar="FILE", help="also write the figures as JSON")
    p.add_argument("--readme", metavar="FILE", help="with --out or --from-report: rewrite "
                   "FILE's performance section (between its bench-report markers) from the "
                   "report")
    p.add_argument("--from-report", metavar="FILE", help="write no benchmark: render "
                   "FILE (a bench.json) into --readme")
    p.add_argument("--evaluations", type=EVALUATIONS, default=600, help="simulations of the CMA-ES "
                   "benchmark (default 600)")
    _dry_run_option(p)
    p.set_defaults(run=cmd_bench)
    return parser


def main(argv: list[str] | None = None) -> int:
    from .codegen.model_file import ModelFileError
    from .controller.parameters import ControllerFileError
    from .osim_import import OsimImportError

    from .input_files import InputFileError

    try:
        args = build_parser().parse_args(argv)
    except SystemExit as stop:  # --help (0), or a refused option (2; one line printed)
        return stop.code
    args.command_line = list(sys.argv[1:] if argv is None else argv)
    try:
        return args.run(args)
    except (ModelFileError, ControllerFileError, OsimImportError, InputFileError, UsageError,
            OutputError, Inconsistent) as err:
        print(f"biogait: error: {err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("biogait: interrupted; the output was left as it was", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
