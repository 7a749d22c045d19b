"""The optimize command: the gait by collocation, then the reference that walks it."""

from __future__ import annotations

import math
import sys
from pathlib import Path

from ..atomic import ResultFolder
from ..checks import number
from ..optimize import defaults
from .common import (
    EVALUATIONS,
    MESH,
    SHIPPED_CONTROLLERS,
    WORKERS,
    UsageError,
    add_dry_run_option,
    add_model_option,
    add_out_option,
    add_subject_option,
    checked_output,
    ground,
)


def cmd_optimize(args) -> int:
    """The gait first, then its reference for the --params controller
    (optimize/pipeline.py)."""
    from ..controller.parameters import controller_path
    from ..optimize.output import write_optimize_result
    from ..optimize.pipeline import load_inputs, optimize_gait

    settings = _optimize_settings(args)
    inputs = load_inputs(settings)
    output = checked_output(args, ResultFolder, controller_path(args.params), settings.weights)
    if output is None:
        return 0
    with output:
        result = optimize_gait(settings, inputs, progress=_progress)
        if result.failure:
            output.discard()
            print(
                f"biogait: optimize failed: {result.failure}; {args.out} left untouched",
                file=sys.stderr,
            )
            return 1
        write_optimize_result(output.path, result, settings, inputs, args.command_line)
    _print_result(result, args.out)
    return 0


def _progress(text: str) -> None:
    print(text, flush=True)


def _print_result(result, out: str) -> None:
    figures, solution = result.figures, result.solution
    terms = ", ".join(f"{name} {value:.4g}" for name, value in figures["terms"].items())
    print(
        f"{solution.status}: J = {figures['objective']:.5g} ({terms}) in "
        f"{solution.iterations} Ipopt iterations, {solution.wall_time:.1f} s; exact "
        f"energy {figures['exact_energy_W']:.1f} W; mean speed {figures['mean_speed']:.3f} m/s"
    )
    check = result.mesh_check
    if check:
        worst = max(check["joints_apart_deg"].values())
        worst_rms = max(check["joints_apart_rms_deg"].values())
        print(
            f"mesh check on {check['mesh']} intervals: {check['status']} in "
            f"{check['iterations']} iterations, J {100 * check['objective_change']:+.2f} %, "
            f"joints up to {worst:.2f} deg apart ({worst_rms:.2f} deg RMS)"
        )
    search = result.search
    if search is not None:
        print(
            f"the controller search: {search.evaluations} controllers simulated in "
            f"{search.wall_time:.0f} s; cost {search.start['cost']:.4g} -> "
            f"{search.best['cost']:.4g}; "
            + (
                "; ".join(f"{mode}: {_outcomes(m)}" for mode, m in search.best["modes"].items())
                or search.best.get("infeasible", "")
            )
        )
    exact = result.metrics["exact_gait"]
    print(
        f"the exact gait in {exact['newton_iterations']} Newton iterations: the base "
        f"within {exact['tilt_from_collocated_deg']:.3f} deg of tilt and "
        f"{exact['height_from_collocated_mm']:.2f} mm of height of the collocated gait, "
        f"stride {exact['stride_change_percent']:+.2f} %"
    )
    following = result.metrics["derived_reference"]["following_cycle_deg"]
    print(
        "the closed loop on the derived reference, first cycle, largest joint distance "
        "from the gait: "
        + ", ".join(f"{mode} {max(f['max']):.3f} deg" for mode, f in following.items())
    )
    print(
        f"results in {out}/ (controller.toml, solution.csv, metrics.json, gait.png"
        + (", search.png)" if search is not None else ")")
    )


def _outcomes(mode: dict) -> str:
    """A mode's evaluation in words: each push fell or recovered (s)."""
    if mode["fall_time"] is not None:
        return f"falls unpushed at {mode['fall_time']:.2f} s"
    words = [f"unpushed within {mode['following_deg']:.3f} deg of the gait"]
    for push in mode["pushes"]:
        outcome = (
            "falls"
            if push["fall_time"] is not None
            else "no recovery"
            if push["recovery_time"] is None
            else f"{push['recovery_time']:.1f} s"
        )
        words.append(f"{push['force']:+g} N at {push['onset']:g} s {outcome}")
    return ", ".join(words)


def _optimize_settings(args):
    """The command's options as the library's OptimizeSettings, checked."""
    from ..optimize.ipopt import check_options
    from ..optimize.pipeline import OptimizeSettings

    if not args.ground.periodic:
        raise UsageError(
            f"--ground = {args.ground.spec!r}: a periodic gait needs level ground or a slope"
        )
    if args.check_mesh and args.check_mesh <= args.mesh:
        raise UsageError(
            f"--check-mesh = {args.check_mesh}: more intervals than --mesh "
            f"({args.mesh}), or 0 for no check"
        )
    options = ipopt_options(args.ipopt)
    complaint = check_options(options)
    if complaint:
        raise UsageError(f"--ipopt {' '.join(args.ipopt)}: {complaint}")
    return OptimizeSettings(
        params=args.params,
        model=args.model,
        subject=args.subject,
        ground=args.ground,
        weights=Path(args.weights) if args.weights else OptimizeSettings.weights,
        mesh=args.mesh,
        check_mesh=args.check_mesh,
        guess=args.guess,
        guess_cycle=args.guess_cycle,
        max_iter=args.max_iter,
        print_every=args.print_every,
        ipopt=options,
        robust=args.robust,
        evaluations=args.evaluations,
        seed=args.seed,
        workers=args.workers,
    )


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
        if isinstance(options[f"ipopt.{name}"], float) and not math.isfinite(
            options[f"ipopt.{name}"]
        ):
            raise UsageError(f"--ipopt {setting!r}: {value} is not a finite number")
    return options


def add_parsers(sub) -> None:
    """Add this module's commands to the subparsers ``sub``."""
    p = sub.add_parser(
        "optimize",
        help="the gait by collocation (Ipopt), then its reference",
        description="One periodic walking cycle of the model with no "
        "controller in it (optimize/gait/): the states and accelerations at "
        "Radau points, the base's inverse dynamics as constraints, the human "
        "data, the joints' energy, the feet's friction, a normative vertical "
        "force and the joint moments in the objective (optimize/data/"
        "weights.toml), the swing foot clear of the ground and the moments "
        "in the human range. Then the reference under which the --params "
        "controller walks that gait (controller/derived_reference.py), the "
        "mesh check and the controller's walk in both modes. Ipopt's "
        "progress is printed; a failed solve exits 1 and leaves --out "
        "untouched.",
    )
    problem = p.add_argument_group("the problem and its guess")
    solver = p.add_argument_group("the solver")
    problem.add_argument(
        "--mesh",
        type=MESH,
        default=defaults.MESH,
        help="collocation intervals over the cycle, 4 to 1000 (default "
        f"{defaults.MESH}, Radau degree 3)",
    )
    problem.add_argument(
        "--check-mesh",
        type=number(0, 4000, integer=True),
        default=defaults.CHECK_MESH,
        metavar="N",
        help="the mesh check's intervals, more than --mesh; 0: no check "
        f"(default {defaults.CHECK_MESH})",
    )
    problem.add_argument(
        "--weights", metavar="FILE", help="objective weights (default: optimize/data/weights.toml)"
    )
    problem.add_argument(
        "--params",
        metavar="NAME|FILE",
        help="the controller whose walk "
        "is the guess and whose gains the derived reference is for, a file "
        f"or {SHIPPED_CONTROLLERS} (default: baseline)",
    )
    add_model_option(problem)
    add_subject_option(problem)
    problem.add_argument(
        "--ground",
        type=ground,
        default="level",
        metavar="SPEC",
        help="the ground the cycle walks on: 'level' (default) or "
        "'slope:DEG' (+ uphill, |DEG| <= 30); the cycle repeats raised by "
        "the grade times its advance",
    )
    problem.add_argument(
        "--guess",
        choices=defaults.GUESSES,
        default=defaults.GUESSES[0],
        help="the start: a cycle of the --params controller's walk "
        "(default), that cycle perturbed, or the human data's joint angles "
        "on the shipped consistent reference's pelvis motion",
    )
    problem.add_argument(
        "--guess-cycle",
        type=number(0, 100, integer=True),
        default=defaults.GUESS_CYCLE,
        metavar="K",
        help=f"which cycle of the walk, from 0 (default {defaults.GUESS_CYCLE})",
    )
    solver.add_argument(
        "--max-iter",
        type=number(1, 1_000_000, integer=True),
        default=defaults.MAX_ITER,
        help=f"Ipopt's iteration limit of each stage (default {defaults.MAX_ITER})",
    )
    solver.add_argument(
        "--ipopt",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="an Ipopt option, e.g. --ipopt mu_strategy=monotone "
        "(repeatable; over the defaults of optimize/gait/solve.py)",
    )
    solver.add_argument(
        "--print-every",
        type=number(0, 1_000_000, integer=True),
        default=defaults.PRINT_EVERY,
        metavar="N",
        help=f"print every Nth Ipopt iteration, 0 none (default {defaults.PRINT_EVERY})",
    )
    search = p.add_argument_group("the controller for the gait (--robust)")
    search.add_argument(
        "--robust",
        action="store_true",
        help="then choose the gains, balance coefficients and tilt set "
        "point for that gait by CMA-ES over simulations in both modes, "
        "unpushed and pushed (+-30, +-150, +-300 N at 1.5 s, 150 N at 4 "
        "onsets), from the --params controller "
        "(optimize/controller_problem.py)",
    )
    search.add_argument(
        "--evaluations",
        type=EVALUATIONS,
        default=defaults.EVALUATIONS,
        metavar="N",
        help=f"controllers the search simulates (default {defaults.EVALUATIONS})",
    )
    search.add_argument(
        "--seed",
        type=number(0, 2**31 - 1, integer=True),
        default=defaults.SEED,
        help=f"the search's seed (default {defaults.SEED})",
    )
    search.add_argument("--workers", type=WORKERS, help="processes (default: all cores)")
    add_out_option(p, "results/optimize")
    add_dry_run_option(p)
    p.set_defaults(run=cmd_optimize)
