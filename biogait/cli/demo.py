"""The demo command: optimize, tune for pushes, refit, and compare the controllers."""

from __future__ import annotations

import math
import sys

from ..atomic import ResultFolder
from ..checks import number
from ..optimize import defaults
from .common import (EVALUATIONS, MESH, UsageError, add_dry_run_option, add_out_option,
                     checked_output)



def cmd_demo(args) -> int:
    """The demo workflow (optimize/demo.py) into one result folder; the comparison printed."""
    from ..optimize.demo import DemoFailed, DemoSettings, check_refit_gains, run_demo

    try:
        settings = DemoSettings(
            guesses=tuple(guess.strip() for guess in args.guesses.split(",")), mesh=args.mesh,
            robust=args.robust,
            refit_gains=None if args.refit_gains == "optimum" else args.refit_gains,
            rounds=args.rounds, evaluations=args.evaluations, refit_mesh=args.refit_mesh,
            refit_radius=args.refit_radius)
    except ValueError:
        raise UsageError(f"--guesses = {args.guesses!r}: a comma-separated list of "
                         f"{', '.join(defaults.GUESSES)}") from None
    refit_gains = check_refit_gains(settings)  # a bad file is refused now, not after solves
    output = checked_output(args, ResultFolder, refit_gains)
    if output is None:
        return 0
    with output:
        try:
            result = run_demo(settings, output.path, args.command_line)
        except DemoFailed as failure:
            output.discard()
            print(f"biogait: demo: {failure}; {args.out} left untouched", file=sys.stderr)
            return 1
    _print_demo(result, settings)
    print(f"all figures and metrics in {args.out}/")
    return 0


def _print_demo(result, settings) -> None:
    """The demo's summary: each solve and refit in a line, then the comparison table."""
    print("\noptimization, per guess: " + "; ".join(
        f"{guess} {solve['status']}, {solve['total_iterations']} iterations, "
        f"{solve['total_ipopt_time']:.0f} s, J = {solve['objective']:.4g} "
        f"({solve['mesh_check']['objective']:.4g} on mesh {solve['mesh_check']['mesh']}), "
        f"largest Floquet multiplier {_largest_multiplier(solve)}"
        for guess, solve in result.solves.items()) + f"; kept: {result.best}")
    first = 0 if settings.refit_gains is not None else 1
    for k, (tuning, fit) in enumerate(result.rounds, start=first):
        tuning_text = (f"the gains of {settings.refit_gains}" if tuning is None else
                       f"robust tuning, {tuning['search']['evaluations']} gain sets in "
                       f"{tuning['search']['wall_time']:.0f} s")
        print(f"round {k}: {tuning_text}; the gait refit to those gains, {fit['status']}, "
              f"{fit['total_iterations']} iterations, J = {fit['objective']:.4g} "
              f"({fit['mesh_check']['objective_change']:+.1%} on mesh "
              f"{fit['mesh_check']['mesh']}), {_orbit_agreement(fit)}, largest Floquet "
              f"multiplier {_largest_multiplier(fit)}")
    _print_comparison(result.runs, result.controllers)


def _print_comparison(summary: dict[str, dict], controllers: tuple[str, ...]) -> None:
    """The comparison's table: each controller's outcome, RMSE, speed, cost of transport
    and recovery, held (continuous in brackets)."""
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


def add_parsers(sub) -> None:
    """Add this module's commands to the subparsers ``sub``."""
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
    add_out_option(p, "results/demo")
    p.add_argument("--mesh", type=MESH, default=50, help="collocation intervals of the "
                   "optimization and of the first refit (default 50)")
    p.add_argument("--refit-mesh", type=MESH, default=defaults.REFIT_MESH,
                   help="collocation intervals of the refits to the tuned gains, the results "
                   f"(default {defaults.REFIT_MESH}: on 50 a tuned gain set's refit was a cycle "
                   "of the mesh alone, docs/collocation.md)")
    p.add_argument("--refit-radius", type=number(0, 1000), default=defaults.REFIT_RADIUS,
                   metavar="R", help="trust radius of those refits around the tuned controller "
                   f"(`optimize --trust-radius`; default {defaults.REFIT_RADIUS:g}; 0: none, the "
                   "refit moved the gait off the one the gains were tuned on)")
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
    p.add_argument("--rounds", type=number(0, 100, integer=True), default=defaults.DEMO_ROUNDS,
                   help="robust tuning + refit rounds after the optimization (default "
                   f"{defaults.DEMO_ROUNDS}; 0: none)")
    p.add_argument("--robust", action="store_true", help="optimize with the push scenarios "
                   "(multi-scenario collocation)")
    add_dry_run_option(p)
    p.set_defaults(run=cmd_demo)
