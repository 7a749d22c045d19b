"""The demo command: optimize, tune for pushes, refit, and compare the controllers."""

from __future__ import annotations

import math
import sys
from pathlib import Path

from ..atomic import ResultFolder
from ..checks import number
from ..optimize import defaults
from .common import EVALUATIONS, MESH, UsageError, add_dry_run_option, checked_output

# the refits to tuned gains: their mesh, and their trust radius around the tuned controller
# (docs/collocation.md, Held gains)
REFIT_MESH = 100
REFIT_RADIUS = 1.0
DEMO_ROUNDS = 1  # robustify + refit rounds after the refit to the shipped robust gains


def cmd_demo(args) -> int:
    """Optimize with the defaults from each of --guesses and keep the lowest J (the NLP has
    nearby local optima). Then the push branch: refit the optimum's gait to the
    --refit-gains (DIR/refit-0, `optimize --hold-gains --gains`), and --rounds times tune
    the gains for pushes (DIR/robustify-K) and refit the BDCs, tilt set point and
    reference to them within --refit-radius of the tuned controller (DIR/refit-K).
    Simulate the baseline, the optimum, the last tuning and the last refit for 6 cycles
    with the paper's 150 N push; print the comparison."""
    from ..controller.parameters import controller_path, load_controller
    from ..model import load

    guesses = [guess.strip() for guess in args.guesses.split(",")]
    if not guesses or any(guess not in defaults.GUESSES for guess in guesses):
        raise UsageError(f"--guesses = {args.guesses!r}: a comma-separated list of "
                         f"{', '.join(defaults.GUESSES)}")
    seeded = args.refit_gains != "optimum"  # the push branch starts from other gains
    if seeded:  # a bad file is refused now, not after the solves
        load_controller(controller_path(args.refit_gains), tuple(load().actuated))
    output = checked_output(args, ResultFolder, controller_path(args.refit_gains) if seeded else None)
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

    from ..controller.simulation import MODES
    from . import main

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
    add_dry_run_option(p)
    p.set_defaults(run=cmd_demo)
