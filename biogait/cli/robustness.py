"""The commands on pushes and stability: stability (Floquet multipliers), steps (steps in
the ground) and robustness (push sweeps)."""

from __future__ import annotations

import sys
from pathlib import Path

from ..atomic import ResultFile, ResultFolder
from ..checks import MAX_CYCLES, MAX_FORCE, Inconsistent, number_list, push_inside_run
from ..controller.robustness import SWEEP_AMPLITUDES, SWEEP_ONSETS
from .common import (
    CYCLES,
    SHIPPED_CONTROLLERS,
    WORKERS,
    UsageError,
    add_dry_run_option,
    add_mode_option,
    add_model_option,
    add_out_option,
    add_subject_option,
    checked_output,
    load_model,
    mode_folders,
    require_extra,
)


def cmd_stability(args) -> int:
    """Floquet multipliers of the periodic gait found by Newton's method from the
    controller file's initial state (or the consistent reference's state)."""

    from ..controller.parameters import controller_path, load_controller
    from ..controller.reference import RAW_PERIOD
    from ..controller.simulation import MODES
    from ..controller.stability_analysis import analyse_stability
    from ..controller.stability_file import write_stability
    from ..provenance import provenance

    model = load_model(args)
    controller = load_controller(controller_path(args.params), model)
    reference = controller.reference
    period = reference.period if reference is not None else RAW_PERIOD
    for phase in args.push_start:
        if not phase < period:
            raise UsageError(f"--push-start: {phase:g} is outside one cycle [0, {period:g}) s")
    output = None
    if args.out is not None:
        output = checked_output(args, ResultFile, controller_path(args.params))
        if output is None:
            return 0
    elif args.dry_run:
        print(
            "dry run: the options and inputs are valid (without --out, stability writes no files)"
        )
        return 0
    analysis = analyse_stability(
        model,
        controller,
        MODES if args.mode == "both" else (args.mode,),
        tuple(args.push_start),
        args.subject,
        on_orbit=lambda mode, orbit: _print_orbit(orbit, controller.source, mode),
    )
    if analysis.failed_mode:
        print(
            f"biogait: stability: no periodic orbit found in {analysis.failed_mode} mode (the "
            "gait falls or diverges from this start)"
            + (f"; {args.out} left as it was" if output else ""),
            file=sys.stderr,
        )
        return 1
    if analysis.norms:  # the norm is the continuous mode's
        print(
            "gait sensitivity norm (Hobbelen & Wisse 2007) of a 0.2 s horizontal push, "
            "indicators pelvis tilt (deg) and forward speed (dm/s) per cycle, per newton:"
        )
        for phase, norm in analysis.norms.items():
            print(f"  push at {phase:.2f} s into the cycle: {norm:.4f} per N")
    if output is not None:
        with output:
            figures = {
                **analysis.figures(),
                "subject": args.subject.spec if args.subject else None,
            }
            write_stability(
                output.path,
                figures,
                provenance(
                    {"controller": controller_path(args.params)}, model, argv=args.command_line
                ),
            )
        print(f"results in {args.out}")
    return 0


def _print_orbit(orbit, source: str, mode: str) -> None:
    """How Newton found the orbit, its Floquet multipliers and what the largest means."""
    import numpy as np

    print(
        f"{mode} mode: periodic orbit of period {orbit.cycles} cycle(s): Newton on the "
        f"{orbit.cycles}-cycle map, {orbit.iterations} iterations (settling cycles "
        f"included), max |P(x) - x| = {orbit.residual:.2g}"
    )
    moduli = np.abs(orbit.multipliers)
    print(f"Floquet multipliers of the {orbit.cycles}-cycle map ({source}), pelvis tx removed:")
    print(
        "  "
        + "  ".join(f"{m:.4g}" for m in orbit.multipliers[:8])
        + (" ..." if len(moduli) > 8 else "")
    )
    per_cycle = orbit.largest_per_cycle
    print(
        f"largest |lambda| = {moduli[0]:.4g}: "
        + (
            f"locally stable, a perturbation shrinks to {per_cycle:.3g} of itself per cycle"
            if orbit.stable
            else f"unstable, a perturbation grows {per_cycle:.3g}x per cycle"
        )
    )


def cmd_robustness(args) -> int:
    from ..controller.defaults import PUSH_DURATION
    from ..controller.parameters import controller_path, load_controller
    from ..controller.reference import RAW_PERIOD
    from ..controller.robustness import PAPER_ONSET, SweepSetup, write_sweep
    from ..controller.simulation import DEFAULT_STEPS, MODES, file_start_state
    from ..provenance import provenance

    amplitudes, onsets = list(args.push), list(args.push_start)
    directions = {"forward": 1.0, "backward": -1.0}
    chosen = (
        ["forward", "backward"]
        if args.push_directions.strip() == "both"
        else [d.strip() for d in args.push_directions.split(",")]
    )
    if not chosen or any(d not in directions for d in chosen) or len(set(chosen)) < len(chosen):
        raise UsageError(
            f"--push-directions = {args.push_directions!r}: forward, backward, "
            "forward,backward or both"
        )
    params = controller_path(args.params)
    model = load_model(args)
    controller = load_controller(params, model)  # bad files fail here
    file_start_state(model, controller)
    run = args.cycles * (controller.reference.period if controller.reference else RAW_PERIOD)
    for onset, option in ((max(onsets), "--push-start"), (PAPER_ONSET, "--cycles")):
        try:  # the sweep's pushes, and the paper's Fig. 5 pushes at 1.5 s
            push_inside_run(onset, PUSH_DURATION, run, option)
        except Inconsistent as err:
            raise UsageError(str(err)) from None
    if args.scheduler:
        require_extra("distributed", "--scheduler")
    output = checked_output(args, ResultFolder, params)
    if output is None:
        return 0
    signs = {name: directions[name] for name in chosen}
    modes = MODES if args.mode == "both" else (args.mode,)
    results = {}
    with output, mode_folders(args, output, modes) as folders:
        for mode, folder in folders.items():  # with both, each mode's sweep in its subfolder
            setup = SweepSetup(
                str(params), mode, args.cycles, subject=args.subject, model=args.model
            )
            result = _sweep(args, setup, amplitudes, onsets, signs)
            result.summary["provenance"] = provenance(
                {"controller": params},
                model,
                step=DEFAULT_STEPS[mode],
                mode=mode,
                argv=args.command_line,
            )
            write_sweep(folder, result.runs, result.survivable, result.summary, result.histories)
            results[mode] = result
    for mode, result in results.items():
        where = Path(args.out) / mode if len(results) > 1 else Path(args.out)
        _print_sweep(args, result, where, mode if len(results) > 1 else None)
    return 0


def _sweep(args, setup, amplitudes, onsets, signs):
    """The sweep on --scheduler's Dask cluster, else on a process pool of --workers."""
    from ..controller.robustness import push_sweep
    from ..workers import process_pool

    if args.scheduler:
        from ..controller.robustness import SchedulerError, dask_executor

        try:
            with dask_executor(args.scheduler) as executor:
                return push_sweep(setup, amplitudes, onsets, signs, executor, args.stability)
        except SchedulerError as err:
            raise UsageError(str(err)) from None
    with process_pool(args.workers) as executor:
        return push_sweep(setup, amplitudes, onsets, signs, executor, args.stability)


def _print_sweep(args, result, folder: Path, mode: str | None) -> None:
    """A sweep's summary lines (headed by its ``mode`` when the command ran both), ending
    with the ``folder`` its results are in."""
    from ..controller.robustness import PAPER_ONSET

    runs, survivable, summary = result.runs, result.survivable, result.summary
    wall = summary["wall_time"]
    print(
        (f"{mode}: " if mode else "")
        + f"{len(runs)} runs + bisections in {wall:.1f} s ({args.workers or 'all'} workers); "
        f"{summary['fell']} of {len(runs)} fell"
    )
    norms = {
        g["onset"]: g["norm_per_newton"]
        for g in summary.get("stability", {}).get("gait_sensitivity_norm", [])
    }
    for row in survivable:
        gsn = f"  (gait sensitivity norm {norms[row['onset']]:.3f} /N)" if norms else ""
        print(
            f"  onset {row['onset']:.2f} s, {row['direction']:<8}: survives up to "
            f"{row['largest_survivable_push']:.0f} N{gsn}"
        )
    if "which_tracks_survivable_push" in summary:
        print(
            f"largest Floquet multiplier {summary['stability']['largest_floquet_multiplier']:.3f}"
            " (one for every onset); Spearman rho of the survivable push across onsets:"
        )
        for direction, rho in summary["which_tracks_survivable_push"].items():
            shown = {
                k: "undefined (constant)" if v is None else f"{v:+.2f}" for k, v in rho.items()
            }
            print(
                f"  {direction:<8}: with -GSN {shown['spearman_gait_sensitivity_norm']}, "
                f"with -max|lambda| {shown['spearman_floquet']}"
            )
    print(
        f"footfalls from the paper's pushes at {PAPER_ONSET:g} s on (step m / extrapolated COM "
        "ahead of the new heel m):"
    )
    for row in summary["footfalls"]["runs"]:
        steps = ", ".join(f"{f['step']:.2f} / {f['xcom_ahead']:+.2f}" for f in row["footfalls"])
        fall = f"; falls at {row['fall_time']:.2f} s" if row["fall_time"] is not None else ""
        label = f"{row['force']:+.0f} N" if row["force"] else "unpushed"
        print(f"  {label:>8}: {steps}{fall}")
    print(
        f"results in {folder}/ (runs.csv, survivable.csv, metrics.json, "
        "push_histories.png (Fig. 5), push_amplitude.png (Fig. 6), survivable_push.png)"
    )


def cmd_steps(args) -> int:
    """The steps up and down a controller walks over, met in mid-stance
    (controller/step_survival.py)."""
    import time

    from ..controller.parameters import controller_path, load_controller
    from ..controller.robustness import SweepSetup
    from ..controller.simulation import MODES
    from ..controller.step_survival import (
        MIN_CYCLES,
        STEP_CYCLE,
        StepSurvivalError,
        step_survival,
        write_steps,
    )
    from ..provenance import provenance
    from ..workers import process_pool

    model = load_model(args)
    params_path = controller_path(args.params)
    load_controller(params_path, model)  # bad files fail here
    if args.cycles < MIN_CYCLES:
        raise UsageError(
            f"--cycles = {args.cycles:g}: the step lies in cycle {STEP_CYCLE + 1}; "
            f"a run of at least {MIN_CYCLES} cycles meets it and walks past it"
        )
    output = checked_output(args, ResultFolder, params_path)
    if output is None:
        return 0
    results = {}
    with output, process_pool(args.workers) as executor:
        for mode in MODES if args.mode == "both" else (args.mode,):
            start = time.perf_counter()
            try:
                survival = step_survival(
                    SweepSetup(
                        str(params_path), mode, args.cycles, subject=args.subject, model=args.model
                    ),
                    executor,
                )
            except StepSurvivalError as err:
                output.discard()
                print(f"biogait: steps: {err}; {args.out} left as it was", file=sys.stderr)
                return 1
            results[mode] = {**survival.as_dict(), "wall_time": time.perf_counter() - start}
            print(survival.describe() + f" ({results[mode]['wall_time']:.0f} s)")
        write_steps(
            output.path,
            params_path,
            args.cycles,
            results,
            provenance({"controller": params_path}, model, argv=args.command_line),
        )
    print(f"results in {args.out}/ (steps.json)")
    return 0


def _listed(values) -> str:
    """1.12,1.26,..: a default list as its option is written."""
    return ",".join(f"{value:g}" for value in values)


def add_parsers(sub) -> None:
    """Add this module's commands to the subparsers ``sub``."""
    p = sub.add_parser(
        "stability",
        help="Floquet multipliers and gait sensitivity norms of a periodic gait",
        description="Eigenvalues of the monodromy matrix of the one-cycle map "
        "(CasADi forward sensitivities of the simulation's own steps in each "
        "--mode), pelvis tx removed, at the periodic orbit that Newton's method "
        "finds from the controller file's [initial_state] (an optimized cycle) "
        "or the consistent reference's state.",
    )
    p.add_argument(
        "--params",
        metavar="NAME|FILE",
        help=f"controller file, or a shipped one: {SHIPPED_CONTROLLERS} (default: baseline)",
    )
    add_mode_option(
        p,
        "continuous",
        "each mode's orbit (the held mode's one-cycle derivatives take about 2 minutes "
        "to compile, once)",
    )
    p.add_argument(
        "--push-start",
        type=number_list(0, empty=True),
        default="0,0.14,0.28,0.42,0.56,0.7,0.84,0.98",
        metavar="S,S,..",
        help="also the gait sensitivity norm of a 0.2 s push "
        "starting this many seconds into the cycle, with --mode continuous or "
        "both ('' for none; default 0,0.14,...,0.98, eighths of the cycle)",
    )
    add_model_option(p)
    add_subject_option(p)
    p.add_argument(
        "--out",
        metavar="FILE.json",
        help="also write the figures there, a "
        "typed result file (default: none, printed only); replaced only if "
        "biogait wrote it",
    )
    add_dry_run_option(p)
    p.set_defaults(run=cmd_stability)

    p = sub.add_parser(
        "steps",
        help="the steps up and down in the ground the controller walks over",
        description="Puts an unexpected step's edge under the "
        "right foot in mid-stance of cycle 2 and simulates the controller over "
        "it, unchanged: whether it walks over a 2 cm step down and a 1 cm step "
        "up, and the largest step up and down it survives with every lower "
        "probe (the step doubles from 0.5 cm to its first fall, up to 0.2 m, "
        "then a bisection to 2.5 mm). Each probe compiles the loop for its ground "
        "(about 15 s held, 4 s continuous).",
    )
    p.add_argument(
        "--params",
        metavar="NAME|FILE",
        help=f"controller file, or a shipped one: {SHIPPED_CONTROLLERS} (default: baseline)",
    )
    add_mode_option(p, "both", "each mode's largest steps")
    p.add_argument(
        "--cycles",
        type=CYCLES,
        default=20,
        help=f"gait cycles per run, 4 to "
        f"{MAX_CYCLES} (default 20); a run that walks them survives its step",
    )
    p.add_argument(
        "--workers",
        type=WORKERS,
        help="processes for the bisections up and down (default: all cores; 2 are used)",
    )
    add_model_option(p)
    add_subject_option(p)
    add_out_option(p, "results/steps")
    add_dry_run_option(p)
    p.set_defaults(run=cmd_steps)

    p = sub.add_parser(
        "robustness",
        help="push sweeps: what the controller survives",
        description="Simulates one push per run over amplitudes, onsets and "
        "directions (0.2 s each), and finds for each onset and direction the "
        "largest survivable push by bisection to 5 N, in a process pool.",
    )
    p.add_argument(
        "--params",
        metavar="NAME|FILE",
        help=f"controller file, or a shipped one: {SHIPPED_CONTROLLERS} (default: baseline)",
    )
    p.add_argument(
        "--push",
        type=number_list(0, MAX_FORCE),
        default=_listed(SWEEP_AMPLITUDES),
        metavar="N,N,..",
        help=f"push forces, N, each 0 to {MAX_FORCE:g} (the direction is --push-directions; "
        f"default {_listed(SWEEP_AMPLITUDES)})",
    )
    p.add_argument(
        "--push-start",
        type=number_list(0),
        default=_listed(SWEEP_ONSETS),
        metavar="S,S,..",
        help="push starts, s; each push must end inside the run (default "
        f"{_listed(SWEEP_ONSETS)}: the second cycle in steps of 1/8)",
    )
    p.add_argument(
        "--push-directions",
        default="forward,backward",
        help="forward, backward, forward,backward or both (default forward,backward)",
    )
    add_mode_option(p, "held", "both writes each mode's sweep into DIR/held and DIR/continuous")
    p.add_argument(
        "--cycles",
        type=CYCLES,
        default=6,
        help=f"gait cycles per run, 0.1 to "
        f"{MAX_CYCLES} (default 6); the pushes must end inside the run",
    )
    p.add_argument(
        "--no-stability",
        dest="stability",
        action="store_false",
        help="skip the Floquet multiplier and the gait sensitivity norm per onset "
        "(continuous-mode linearisation on the periodic orbit, about 2 s per "
        "onset) and their rank correlation with the survivable push",
    )
    p.add_argument("--workers", type=WORKERS, help="processes (default: all cores)")
    p.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="run on a Dask distributed cluster (e.g. tcp://host:8786) instead of local processes",
    )
    add_model_option(p)
    add_subject_option(p)
    add_out_option(p, "results/robustness")
    add_dry_run_option(p)
    p.set_defaults(run=cmd_robustness)
