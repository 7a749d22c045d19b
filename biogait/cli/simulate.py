"""The commands on one closed-loop run and the reference it tracks: simulate, animate and
fit-reference."""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from ..atomic import ResultFile, ResultFolder
from ..checks import MAX_CYCLES, MAX_FORCE, Inconsistent, number, push_inside_run
from ..controller.defaults import PUSH_DURATION, PUSH_START, SINKAGE, START_SPEED
from .common import (
    CYCLES,
    SHIPPED_CONTROLLERS,
    UsageError,
    add_dry_run_option,
    add_mode_option,
    add_model_option,
    add_out_option,
    add_subject_option,
    checked_output,
    ground,
    load_model,
    mode_folders,
    progress_line,
    require_extra,
)

if TYPE_CHECKING:
    import numpy as np

    from ..controller.parameters import ControllerParameters
    from ..controller.reference import FourierGait
    from ..controller.simulation import Push
    from ..model import GeneratedModel


def _reference(choice: str, model):
    """The reference the controller tracks: 'consistent' (shipped, fitted), 'raw' (the data)
    or a reference file, checked against the model: its rows are model coordinates (or the
    tilt oscillation), every actuated joint among them."""
    from ..controller.limits import angle_rows_problem
    from ..controller.reference import (
        CONSISTENT_REFERENCE,
        RAW_REFERENCE,
        TILT_OSCILLATION,
        model_gait,
    )
    from ..input_files import InputFileError

    path = {"consistent": CONSISTENT_REFERENCE, "raw": RAW_REFERENCE}.get(choice, Path(choice))
    try:
        reference = model_gait(model, path)
    except InputFileError as err:
        raise UsageError(f"--reference = {choice!r}: {err}") from None
    for name in reference.coordinates:
        if name not in model.coordinates and name != TILT_OSCILLATION:
            raise UsageError(
                f"--reference = {choice!r}: row {name!r} is not a coordinate of {model.name}"
            )
    missing = [j for j in model.actuated if j not in reference.coordinates]
    if missing:
        raise UsageError(f"--reference = {choice!r}: no row for {missing[0]}")
    translations = {model.coordinates[model.forward_index], model.coordinates[model.height_index]}
    angles = [name for name in reference.coordinates if name not in translations]
    problem = angle_rows_problem(reference.select(angles))
    if problem:
        raise UsageError(f"--reference = {choice!r}: {problem}")
    return path, reference


def cmd_simulate(args) -> int:
    from ..controller.evaluation import OWN_PLANT, simulate_controller, write_simulation
    from ..controller.ground import reach_problem
    from ..controller.simulation import MODES, start_ground
    from ..interop.opensim_plant import OpenSimPlant

    setup = _simulation_inputs(args)
    made_for = start_ground(setup.controller, setup.start_from)
    ground = args.ground or made_for
    if args.plant == "opensim" and (args.push or args.mode != "held" or ground.spec != "level"):
        raise UsageError("--plant opensim: held torques only, no push and level ground yet")
    if args.plant == "opensim":
        require_extra("opensim", "--plant opensim")
    problem = reach_problem(ground, setup.duration)
    if problem:
        raise UsageError(f"--ground = {ground.spec!r}: {problem}")
    output = checked_output(args, ResultFolder, setup.params_path, setup.reference_path)
    if output is None:
        return 0
    modes = MODES if args.mode == "both" else (args.mode,)
    results = {}
    with output, mode_folders(args, output, modes) as folders:
        if args.plant == "opensim":
            print(f"OpenSim plant: {setup.duration:.2f} s at 1 kHz in a worker process ...")
        for mode, folder in folders.items():  # with both, each mode's run in its subfolder
            result = simulate_controller(
                setup.model,
                setup.controller,
                setup.reference,
                setup.x0,
                args.cycles,
                setup.data,
                mode,
                setup.push,
                None if args.plant == OWN_PLANT else OpenSimPlant(),
                progress=progress_line(f"simulating ({mode})"),
                ground=ground,
                made_for=made_for,
            )
            result.summary.update(
                {
                    "reference": setup.reference_name,
                    "subject": args.subject and vars(args.subject),
                    "controller_file": str(setup.params_path),
                    "initial_state_from": setup.start_from,
                }
            )
            label = f"{args.params or 'baseline'} controller, {mode} torques"
            write_simulation(
                folder,
                result,
                {"controller": setup.params_path, "reference": setup.reference_path},
                args.command_line,
                label if args.figures else None,
                args.csv,
            )
            results[mode] = result
    for mode, result in results.items():
        where = Path(args.out) / mode if len(results) > 1 else Path(args.out)
        _print_simulation(args, setup, result, where, mode if len(results) > 1 else None)
    return 0


@dataclass
class _SimulationInputs:
    """What ``biogait simulate``'s options name, loaded and checked."""

    model: GeneratedModel
    params_path: Path
    controller: ControllerParameters
    data: FourierGait  # the human data
    reference_name: str
    reference_path: Path
    reference: FourierGait  # what the controller tracks
    x0: np.ndarray
    start_from: str  # where x0 came from, in words
    push: Push
    duration: float  # s


def _simulation_inputs(args) -> _SimulationInputs:
    import numpy as np

    from ..controller.parameters import controller_path, load_controller
    from ..controller.reference import model_gait
    from ..controller.simulation import Push, for_subject, start_state

    model = load_model(args)
    params_path = controller_path(args.params)
    controller = load_controller(params_path, model)
    if args.reference is None and controller.reference is not None:
        reference_path, reference = params_path, controller.reference
        reference_name = f"{args.params or 'baseline'} [reference]"
    else:
        reference_name = args.reference or "consistent"
        reference_path, reference = _reference(reference_name, model)
    x0, start_from = start_state(model, controller, reference, args.speed, args.sinkage)
    settled = for_subject(model, controller, start_from, x0, args.subject, args.sinkage)
    if settled is not x0:
        x0 = settled
        start_from += (
            f", settled {args.sinkage:g} m deep for the subject "
            f"{args.subject.spec if args.subject else 'shipped'}"
        )
    if not np.all(np.isfinite(x0)):
        raise UsageError(
            f"--speed = {args.speed:g}, --sinkage = {args.sinkage:g}: no finite initial state"
        )
    duration = args.cycles * reference.period
    push = Push(args.push, args.push_start, args.push_duration)
    if push.force:
        try:
            push_inside_run(push.start, push.duration, duration, "--push-start")
        except Inconsistent as err:
            raise UsageError(str(err)) from None
    return _SimulationInputs(
        model,
        params_path,
        controller,
        model_gait(model),
        reference_name,
        reference_path,
        reference,
        x0,
        start_from,
        push,
        duration,
    )


def _print_simulation(
    args, setup: _SimulationInputs, result, folder: Path, mode: str | None
) -> None:
    """A run's summary lines (headed by its ``mode`` when the command ran both), ending
    with the ``folder`` its results are in."""
    from ..controller.contact_pattern import describe

    summary, push = result.summary, setup.push
    fell = f"fell at {summary['fall_time']:.3f} s" if summary["fall_time"] is not None else "walked"
    tilt = summary["pelvis_tilt_deg"]
    head = f"{mode}: " if mode else ""
    print(
        f"{head}{fell}; simulated {summary['simulated_time']:.2f} s in "
        f"{summary['wall_time'] * 1e3:.1f} ms (+{summary['build_time']:.1f} s build); mean "
        f"speed {summary['mean_speed']:.3f} m/s; tilt {tilt['min']:.1f}..{tilt['max']:.1f} deg"
    )
    print(
        f"initial state: {setup.start_from}"
        + (f"; ground {summary['ground']}" if summary["ground"] != "level" else "")
    )
    print(("unpushed " if push.force else "") + describe(result.pattern, result.human))
    if push.force:
        recovery = summary["recovery_time"]
        print(
            f"push {push.force:g} N: "
            + (
                "fell"
                if summary["fall_time"] is not None
                else f"tilt and speed back in the unpushed run's bands {recovery:.2f} s after it"
                if recovery is not None
                else "not back in the unpushed run's bands by the end"
            )
        )
    written = (
        ["metrics.json", "trajectory.npz"]
        + (["trajectory.csv"] if args.csv else [])
        + ["motion.mot"]
        + (["PNG figures"] if args.figures else [])
    )
    print(f"results in {folder}/ ({', '.join(written)})")


def cmd_animate(args) -> int:
    import zipfile

    from ..controller.animation import (
        TrajectoryError,
        animate,
        drawable_trajectory,
        ffmpeg_executable,
    )
    from ..controller.results import TRAJECTORY, read_trajectory

    run = Path(args.run_dir)
    trajectory = run / TRAJECTORY
    try:
        data = read_trajectory(trajectory)
    except (OSError, ValueError, KeyError, zipfile.BadZipFile) as err:
        problem = err.strerror if isinstance(err, OSError) and err.strerror else str(err)
        raise UsageError(
            f"RUN_DIR = {str(run)!r}: no {TRAJECTORY} to read ({problem}); "
            "name a `biogait simulate --out` folder"
        ) from None
    model, ground = _run_model(run, args.model)
    try:
        drawable_trajectory(model, data)
    except TrajectoryError as err:
        raise UsageError(f"RUN_DIR = {str(run)!r}: {TRAJECTORY}: {err}") from None
    gif = Path(args.out) if args.out else run / "animation.gif"
    if gif.suffix.lower() != ".gif":
        raise UsageError(f"--out = {str(gif)!r}: name a .gif file (an .mp4 goes beside it)")
    in_run = gif.parent.resolve() == run.resolve()  # joins the run's result, under its lock
    gif_output = checked_output(args, ResultFile, trajectory, target=gif, joins_result=in_run)
    video = (
        ResultFile(gif.with_suffix(".mp4"), "--out (its .mp4)", [trajectory], joins_result=in_run)
        if ffmpeg_executable()
        else None
    )
    if video is not None:
        video.check()
    if gif_output is None:
        return 0
    with gif_output:
        if video is None:
            animate(model, run, gif_output.path, args.fps, args.playback, ground=ground)
        else:
            with video:
                animate(model, run, gif_output.path, args.fps, args.playback, video.path, ground)
    print(
        "written "
        + ", ".join(str(output.target) for output in (gif_output, video) if output is not None)
    )
    return 0


def _run_model(run: Path, spec: str | None):
    """The model and ground a simulate folder ran: the model ``spec`` names (default: the
    one its metrics.json names), which must be the one it ran, with the subject metrics.json
    names (if any), on the ground it names (default level)."""
    from ..anthropometry import SubjectError, parse_subject, subject_model
    from ..codegen.model_file import ModelFileError
    from ..controller.ground import GroundError, parse_ground
    from ..controller.results import METRICS, read_simulation_metrics
    from ..model import DEFAULT_MODEL
    from ..model_spec import load_from
    from ..result_files import ResultFileError

    try:
        summary = read_simulation_metrics(run) if (run / METRICS).exists() else {}
    except ResultFileError as err:
        raise UsageError(f"RUN_DIR = {str(run)!r}: {err}") from None
    name = spec or str(summary.get("model", DEFAULT_MODEL))
    try:
        base = load_from(name)
    except (ValueError, ModelFileError) as err:
        raise UsageError(
            f"RUN_DIR = {str(run)!r}: its model: {err}; name it with --model"
        ) from None
    ran = summary.get("model_file_sha256")
    if ran and base.manifest["model_file_sha256"] != ran:
        raise UsageError(
            f"--model = {name!r}: not the model RUN_DIR = {str(run)!r} ran (its model file's "
            f"sha256 begins {str(ran)[:12]})"
        )
    subject = summary.get("subject")
    try:
        model = subject_model(
            base,
            parse_subject(f"height={subject['height']},mass={subject['mass']}")
            if subject
            else None,
        )
    except (TypeError, KeyError, SubjectError) as err:
        raise UsageError(
            f"RUN_DIR = {str(run)!r}: metrics.json: subject = {subject!r}: {err}"
        ) from None
    try:
        return model, parse_ground(str(summary.get("ground", "level")))
    except GroundError as err:
        raise UsageError(f"RUN_DIR = {str(run)!r}: metrics.json: {err}") from None


def cmd_fit_reference(args) -> int:
    import numpy as np

    from ..controller.reference import RAW_REFERENCE, model_gait, write_fourier_csv
    from ..controller.reference_fit import FitSettings, fit_reference, provenance

    output = checked_output(args, ResultFile, RAW_REFERENCE)
    if output is None:
        return 0
    model = load_model(args)
    settings = FitSettings(
        sinkage=args.sinkage,
        clearance=args.clearance,
        tilt=np.deg2rad(args.tilt),
        samples=args.samples,
    )
    with output:
        print(f"fitting a consistent reference on {model.name} (Ipopt, every 10th iteration):")
        start = time.perf_counter()
        result = fit_reference(
            model,
            model_gait(model),
            settings,
            print_level=5,
            ipopt_options={"ipopt.print_frequency_iter": 10},
        )
        wall = time.perf_counter() - start
        if result.status != "Solve_Succeeded":
            output.discard()
            print(
                f"biogait: fit-reference failed: Ipopt {result.status} after "
                f"{result.iterations} iterations; {args.out} left untouched",
                file=sys.stderr,
            )
            return 1
        subject = (
            []
            if args.subject is None
            else [
                f"Subject: {args.subject.spec} (m, kg), segments from de Leva's table "
                "(biogait/anthropometry.py)."
            ]
        )
        write_fourier_csv(
            output.path, result.reference, provenance(result, model, RAW_REFERENCE) + subject
        )
    print(
        f"{result.status} in {result.iterations} iterations, {wall:.1f} s; "
        f"mean speed {result.speed:.3f} m/s"
    )
    print(
        "distance from the data (deg):  "
        + "  ".join(
            f"{j} {result.rmse_deg[j]:.2f} (max {result.max_deg[j]:.2f})" for j in model.actuated
        )
    )
    print(f"written {output.target}")
    return 0


def add_parsers(sub) -> None:
    """Add this module's commands to the subparsers ``sub``."""
    p = sub.add_parser(
        "simulate",
        help="simulate the gait controller in closed loop",
        description="Closed-loop forward simulation of the bio-inspired gait "
        "controller on the generated model with smooth foot contact, from a "
        "state derived from the geometry; stops on a fall (pelvis tilt outside "
        "[-12, +10] deg, pelvis below 0.5 m, or a non-finite state).",
    )
    push = p.add_argument_group("a push")
    start = p.add_argument_group("the start state, for a reference of the joints alone")
    outputs = p.add_argument_group("more result files")
    p.add_argument(
        "--cycles",
        type=CYCLES,
        default=6,
        help=f"gait cycles of 1.12 s, 0.1 to {MAX_CYCLES} (default 6)",
    )
    p.add_argument(
        "--params",
        metavar="NAME|FILE",
        help="controller file, or a shipped one: "
        f"{SHIPPED_CONTROLLERS} (default: baseline, the reference "
        "implementation's numbers)",
    )
    p.add_argument(
        "--reference",
        metavar="NAME|FILE",
        help="reference gait the controller tracks: 'consistent' (the shipped fit "
        "of `biogait fit-reference`, which also gives the initial state; the "
        "default unless the --params file has a [reference]), 'raw' (the human "
        "data as given) or a reference file",
    )
    add_mode_option(p, "held", "both writes each mode's run into DIR/held and DIR/continuous")
    p.add_argument(
        "--ground",
        type=ground,
        metavar="SPEC",
        help="the ground the feet meet: 'level', 'slope:DEG' (+ uphill, |DEG| <= "
        "30) or 'step:RISE@X' (RISE m higher from X m forward on; + up, - down; "
        "|RISE| <= 0.2), e.g. slope:5 or step:-0.02@3.0; the start state is lifted "
        "onto it (default: the ground the start state stands on, the controller "
        "file's [initial_state] ground, else level)",
    )
    p.add_argument(
        "--plant",
        choices=["biogait", "opensim"],
        default="biogait",
        help="forward dynamics: our compiled model (default) or OpenSim's, the "
        "controller compiled and called from an OpenSim worker (held torques)",
    )
    push.add_argument(
        "--push",
        type=number(-MAX_FORCE, MAX_FORCE),
        default=0.0,
        metavar="N",
        help=f"horizontal push on the trunk point, N (+ forward; |N| <= "
        f"{MAX_FORCE:g}; default 0, none)",
    )
    push.add_argument(
        "--push-start",
        type=number(0),
        default=PUSH_START,
        metavar="S",
        help=f"push start, s; the push must end inside the run (default {PUSH_START:g})",
    )
    push.add_argument(
        "--push-duration",
        type=number(0, 10, open_low=True),
        default=PUSH_DURATION,
        metavar="S",
        help=f"push duration, s (default {PUSH_DURATION:g})",
    )
    start.add_argument(
        "--speed",
        type=number(0, 5),
        default=START_SPEED,
        metavar="M/S",
        help="initial forward speed for a joints-only reference such as 'raw' "
        f"(default {START_SPEED:g}, the reference implementation's)",
    )
    start.add_argument(
        "--sinkage",
        type=number(0, 0.05),
        default=SINKAGE,
        metavar="M",
        help="initial depth of the lowest contact sphere in the ground, for a "
        f"joints-only reference or a --subject (default {SINKAGE:g} m)",
    )
    add_model_option(start)
    add_subject_option(start)
    add_out_option(p, "results/simulate")
    outputs.add_argument(
        "--figures",
        action="store_true",
        help="also draw gait_cycle.png (the paper's Fig. 4) and, with a push, "
        "push_response.png (Fig. 5); matplotlib adds about 3 s",
    )
    outputs.add_argument(
        "--csv",
        action="store_true",
        help="also write the trajectory as text, trajectory.csv (the columns of trajectory.npz)",
    )
    add_dry_run_option(p)
    p.set_defaults(run=cmd_simulate)

    p = sub.add_parser(
        "animate",
        help="stick-figure animation of a simulation run (GIF)",
        description="Draws the run in RUN_DIR/trajectory.npz as a stick figure "
        "with the ground reaction forces and the push as arrows; GIF, and MP4 "
        "too where ffmpeg is installed.",
    )
    p.add_argument("run_dir", metavar="RUN_DIR", help="a result folder of biogait simulate")
    add_model_option(p, "the model RUN_DIR ran, as its metrics.json names it")
    p.add_argument("--out", metavar="FILE.gif", help="default: RUN_DIR/animation.gif")
    p.add_argument(
        "--fps",
        type=number(1, 120, integer=True),
        default=25,
        help="frames per second, 1 to 120 (default 25)",
    )
    p.add_argument(
        "--playback",
        type=number(0.01, 100),
        default=1.0,
        metavar="X",
        help="playback rate: simulated seconds per second of animation, 0.01 to "
        "100 (default 1; --speed is a walking speed elsewhere)",
    )
    add_dry_run_option(p)
    p.set_defaults(run=cmd_animate)

    p = sub.add_parser(
        "fit-reference",
        help="fit a reference gait consistent with the model",
        description="Refit the data's Fourier reference (CasADi, Ipopt) as "
        "close to the data as possible such that the feet meet level ground at "
        "the contact law's sinkage where the data's gait events say, the swing "
        "foot clears the ground and the pelvis tilt is at the set point. The "
        "shipped controller/data/reference_gait_consistent.csv is this "
        "command's output with the defaults.",
    )
    p.add_argument(
        "--sinkage",
        type=number(0, 0.05, open_low=True),
        default=SINKAGE,
        metavar="M",
        help=f"depth of the loaded spheres in the ground (default "
        f"{SINKAGE:g} m, what the contact law sinks a stance foot)",
    )
    p.add_argument(
        "--clearance",
        type=number(0, 0.2, open_low=True),
        default=0.01,
        metavar="M",
        help="least swing-foot clearance (default 0.01 m)",
    )
    p.add_argument(
        "--tilt",
        type=number(-30, 30),
        default=-6.0,
        metavar="DEG",
        help="pelvis tilt, the controller's set point (default -6 deg, the baseline)",
    )
    p.add_argument(
        "--samples",
        type=number(16, 10000, integer=True),
        default=224,
        help="samples over the cycle, 16 to 10000 (default 224, every 5 ms)",
    )
    add_model_option(p)
    add_subject_option(p)
    add_out_option(p, "results/reference_gait_consistent.csv", "FILE")
    add_dry_run_option(p)
    p.set_defaults(run=cmd_fit_reference)
