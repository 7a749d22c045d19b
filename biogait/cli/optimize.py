"""The optimize command: the co-optimization of gains, BDCs and reference by collocation."""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

from ..atomic import ResultFolder
from ..checks import number
from ..optimize import defaults
from .common import (MESH, PUSH_FORCES, SHIPPED_CONTROLLERS, UsageError, add_dry_run_option,
                     add_out_option, add_subject_option, checked_output, ground)

# the optimizer's defaults (optimize/defaults.py) as the command line spells them
STABLE_MODES = ",".join(defaults.STABLE_MODES)
PUSH_DIRECTIONS = {"both": (1.0, -1.0), "forward": (1.0,), "backward": (-1.0,)}
ROBUST_RAMP = ",".join(f"{force:g}" for force in defaults.ROBUST_RAMP)


def cmd_optimize(args) -> int:
    """Co-optimize gains, BDCs and the reference by collocation (optimize/pipeline.py)."""
    from ..controller.parameters import controller_path
    from ..optimize.output import write_optimize_result
    from ..optimize.pipeline import SettingsError, co_optimize, load_inputs

    settings = _optimize_settings(args)
    try:
        inputs = load_inputs(settings)
    except SettingsError as err:
        raise UsageError(f"--hold-gains: {err}") from None
    params_path = controller_path(args.params)
    gains_path = controller_path(args.gains) if args.gains else None
    output = checked_output(args, ResultFolder, params_path, gains_path, settings.weights,
                            settings.reference)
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
        write_optimize_result(output.path, result, settings, inputs, args.command_line)
        metrics = result.metrics
    print(f"{solution.status}: J = {solution.objective:.5g} (J_TE {solution.tracking:.4g} "
          f"deg^2, J_ME {solution.energy:.4g} W, J_GRF {solution.contact:.3g} BW^2) in "
          f"{metrics['total_iterations']} Ipopt "
          f"iterations, {metrics['total_ipopt_time']:.1f} s; mean speed "
          f"{metrics['mean_speed']:.3f} m/s")
    print(f"results in {args.out}/ (controller.toml, solution.csv, metrics.json, bdc_phases.png)")
    return 0


def _optimize_settings(args):
    """The command's options as the library's OptimizeSettings, checked."""
    from ..controller.simulation import MODES
    from ..optimize.pipeline import OptimizeSettings
    from ..optimize.solve import check_options

    modes = tuple(mode.strip() for mode in args.stable_modes.split(","))
    if not modes or any(mode not in MODES for mode in modes):
        raise UsageError(f"--stable-modes = {args.stable_modes!r}: a comma-separated list of "
                         "continuous, held")
    if not args.ground.periodic:
        raise UsageError(f"--ground = {args.ground.spec!r}: a periodic gait needs level "
                         "ground or a slope")
    options = ipopt_options(args.ipopt)
    complaint = check_options(options)
    if complaint:
        raise UsageError(f"--ipopt {' '.join(args.ipopt)}: {complaint}")
    return OptimizeSettings(
        params=args.params, gains=args.gains, subject=args.subject, ground=args.ground,
        reference=Path(args.reference) if args.reference else None,
        weights=Path(args.weights) if args.weights else OptimizeSettings.weights,
        mesh=args.mesh, guess=args.guess, guess_cycle=args.guess_cycle,
        trust_radius=args.trust_radius, hessian=args.hessian, robust=args.robust,
        push_forces=args.push_amplitudes, push_directions=PUSH_DIRECTIONS[args.push_directions],
        balance_gains=parse_balance_gains(args.balance_gains), hold_gains=args.hold_gains,
        tilt_band=parse_tilt_band(args.tilt_band), stabilize=args.stabilize,
        stable_target=args.stable_target, stable_modes=modes, max_iter=args.max_iter,
        print_every=args.print_every, ipopt=options)


def parse_balance_gains(text: str | None) -> tuple[float, float] | None:
    """--balance-gains KP,KD: two gains in the paper's bounds, Λd_u within the held-torque
    bound."""
    from ..controller.parameters import GAIN_BOUNDS
    from ..controller.simulation import CONTROL_PERIOD
    from ..optimize.held_bound import HELD_DAMPING_LIMIT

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

    from ..controller.simulation import TILT_LIMITS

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


def add_parsers(sub) -> None:
    """Add this module's commands to the subparsers ``sub``."""
    p = sub.add_parser("optimize", help="co-optimize gains, BDCs and reference (Ipopt)",
                       description="One periodic gait cycle of the closed loop by Radau "
                       "collocation; decision variables: states, the controller's gains, "
                       "balance coefficients and reference; objective: tracking of the human "
                       "data plus mechanical energy (optimize/problem.py). Ipopt's progress is "
                       "printed; a failed solve exits 1 and leaves --out untouched.")
    problem = p.add_argument_group("the problem and its guess")
    pushes = p.add_argument_group("push scenarios")
    stages = p.add_argument_group(
        "refits and later stages", "for gains tuned elsewhere (the demo's refits), and the "
        "stages after the nominal solve")
    solver = p.add_argument_group("the solver")
    problem.add_argument("--mesh", type=MESH, default=50, help="collocation intervals over the "
                   "1.12 s cycle, 4 to 1000 (default 50, Radau degree 3: 22 ms intervals)")
    problem.add_argument("--weights", metavar="FILE", help="objective weights (default: "
                   "optimize/data/weights.toml)")
    problem.add_argument("--params", metavar="FILE|NAME", help="controller to start from, a file or "
                   f"{SHIPPED_CONTROLLERS} (default: baseline; its [reference], if any, is the "
                   "starting reference)")
    problem.add_argument("--reference", metavar="FILE", help="a reference file (`biogait "
                   "fit-reference --out FILE`) the start controller tracks instead of its own, "
                   "its start state the reference's (default: the --params file's [reference], "
                   "else the shipped consistent reference)")
    add_subject_option(problem)
    problem.add_argument("--ground", type=ground, default="level", metavar="SPEC",
                   help="the ground the cycle walks on: 'level' (default) or 'slope:DEG' (+ "
                   "uphill, |DEG| <= 30); the cycle repeats raised by the grade times its "
                   "advance")
    stages.add_argument("--gains", metavar="FILE|NAME", help="the guess's 12 joint gains and 2 "
                   "tilt gains from this controller file instead (e.g. --hold-gains --gains "
                   "robust: the --params gait refit to the shipped push-tuned gains)")
    problem.add_argument("--guess", choices=defaults.GUESSES, default="default", help="initial guess of the "
                   "controller: as given (default), gains halved, or BDCs uniform")
    problem.add_argument("--guess-cycle", type=number(0, 100, integer=True), metavar="K", help="the guess's states: cycle K "
                   "of a continuous-mode walk of the --params controller from its "
                   "[initial_state] (default 0), or from the consistent reference's state if "
                   f"it has none (default {defaults.GUESS_CYCLE}). A later cycle for a controller "
                   "whose gains changed since its start state was set (`biogait robustify` "
                   "keeps it)")
    solver.add_argument("--hessian", choices=defaults.HESSIANS, default="limited-memory",
                   help="Ipopt's Hessian: L-BFGS (default, faster here) or exact (assembled "
                   "from compiled point Hessians)")
    pushes.add_argument("--robust", action="store_true", help="after the nominal cycle, add push "
                   "scenarios of +-F N at 1.5 s for 0.2 s, back near the cycle 2 cycles later, "
                   "sharing its controller and reference; F grows over --push-amplitudes, "
                   "each stage warm-started from the last (optimize/push_continuation.py)")
    pushes.add_argument("--push-amplitudes", type=PUSH_FORCES, default=ROBUST_RAMP, metavar="F,F,..",
                   help=f"the stages of --robust, N (default {ROBUST_RAMP})")
    pushes.add_argument("--push-directions", choices=tuple(PUSH_DIRECTIONS), default="both",
                   help="the push scenarios of --robust: forward (+F, the paper's push), "
                   "backward (-F) or both (default)")
    stages.add_argument("--balance-gains", metavar="KP,KD", help="after the nominal cycle, hold "
                   "the tilt gains at these (1/s^2, 1/s) and free the tilt reference's "
                   "oscillation, which keeps the cycle's balance term: gains for pushes "
                   "without moving the gait (optimize/balance.py; default: the tilt gains "
                   "optimized with a constant set point, as in the paper)")
    stages.add_argument("--hold-gains", action="store_true", help="hold the 12 joint gains and the "
                   "2 tilt gains at the guess's (--params, e.g. from `biogait robustify`) and "
                   "optimize the BDCs, tilt set point and reference for them")
    stages.add_argument("--trust-radius", type=number(0, 1000, open_low=True), metavar="R", help="keep the controller and "
                   "reference of the nominal solve and of --robust's push stages within R "
                   "times the box of GaitProblem.confine around the guess's (default: no "
                   "box). With --hold-gains, a refit that stays near the gait the gains were "
                   "tuned on (docs/collocation.md, Held gains)")
    stages.add_argument("--tilt-band", metavar="LO,HI", help="keep the cycle's pelvis tilt in "
                   "[LO, HI] deg, a margin from the fall limits for pushes, e.g. "
                   "--tilt-band=-8,2 (with '=': the value starts with '-'; default: the "
                   "fall limits, -12,10)")
    stages.add_argument("--stabilize", action=argparse.BooleanOptionalAction,
                   default=defaults.STABILIZE,
                   help="then cut the simulation's largest Floquet multiplier (in each of "
                   "--stable-modes) down to --stable-target by linear constraints on the "
                   "controller and reference, one re-solve per step (optimize/stabilize.py; "
                   f"default {'on' if defaults.STABILIZE else 'off'})")
    stages.add_argument("--stable-target", type=number(0, 10, open_low=True),
                   default=defaults.STABLE_TARGET, metavar="LAMBDA",
                   help="largest |multiplier| --stabilize asks for (default "
                   f"{defaults.STABLE_TARGET}; below 1 is stable)")
    stages.add_argument("--stable-modes", default=STABLE_MODES, metavar="MODES",
                   help="the controller modes whose orbits --stabilize cuts, comma-separated: "
                   "continuous (the NLP's dynamics) and/or held (1 kHz held torques; its "
                   f"sensitivities cost about 5x); default {STABLE_MODES}")
    solver.add_argument("--max-iter", type=number(1, 1_000_000, integer=True),
                   default=defaults.MAX_ITER,
                   help=f"Ipopt's iteration limit (default {defaults.MAX_ITER})")
    solver.add_argument("--ipopt", action="append", default=[], metavar="NAME=VALUE",
                   help="an Ipopt option, e.g. --ipopt mu_strategy=monotone (repeatable; "
                   "over the defaults of optimize/solve.py)")
    solver.add_argument("--print-every", type=number(1, 1_000_000, integer=True),
                   default=defaults.PRINT_EVERY, metavar="N",
                   help=f"print every Nth Ipopt iteration (default {defaults.PRINT_EVERY})")
    add_out_option(p, "results/optimize")
    add_dry_run_option(p)
    p.set_defaults(run=cmd_optimize)
