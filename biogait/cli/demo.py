"""The demo command: the gait and its controller, compared under the paper's push."""

from __future__ import annotations

import sys
from dataclasses import replace

from ..atomic import ResultFolder
from ..optimize import defaults
from .common import (
    EVALUATIONS,
    MESH,
    add_dry_run_option,
    add_model_option,
    add_out_option,
    add_subject_option,
    checked_output,
)


def cmd_demo(args) -> int:
    """The demo workflow (optimize/demo.py) into one result folder; the comparison printed."""
    from ..optimize.demo import DemoFailed, DemoSettings, run_demo

    settings = DemoSettings(
        replace(
            DemoSettings.optimize,
            mesh=args.mesh,
            evaluations=args.evaluations,
            model=args.model,
            subject=args.subject,
        )
    )
    output = checked_output(args, ResultFolder)
    if output is None:
        return 0
    with output:
        try:
            result = run_demo(settings, output.path, args.command_line)
        except DemoFailed as failure:
            output.discard()
            print(f"biogait: demo: {failure}; {args.out} left untouched", file=sys.stderr)
            return 1
    solve = result.optimize["solve"]
    print(
        f"\nthe gait: {solve['status']} in {solve['iterations']} iterations, "
        f"{solve['wall_time']:.1f} s, J = {result.optimize['gait']['objective']:.4g}"
    )
    _print_comparison(result.runs, result.controllers)
    print(f"all figures and metrics in {args.out}/")
    return 0


def _print_comparison(summary: dict[str, dict], controllers: tuple[str, ...]) -> None:
    """The comparison's table: each controller's outcome, RMSE, speed, cost of transport
    and recovery, held (continuous in brackets)."""
    print(
        "6 cycles with the paper's 150 N push (1.5-1.7 s), controller held at 1 kHz "
        "(continuous in brackets):"
    )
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
    rows += [
        ("mean speed m/s", lambda m: f"{m['mean_speed']:.3f}"),
        (
            "cost of transport",
            lambda m: f"{m['cost_of_transport']:.2f}" if m["cost_of_transport"] else "-",
        ),
        (
            "recovery time s",
            lambda m: f"{m['recovery_time']:.2f}" if m["recovery_time"] is not None else "-",
        ),
    ]
    for label, value in rows:
        print(f"{label:<22}" + "".join(f"{cell(name, value):>24}" for name in controllers))


def add_parsers(sub) -> None:
    """Add this module's commands to the subparsers ``sub``."""
    p = sub.add_parser(
        "demo",
        help="the gait and its controller, then compared under the paper's 150 N push",
        description="Runs `biogait optimize --robust --check-mesh 0` "
        "(DIR/optimize: the gait, then the controller for it, chosen by "
        "CMA-ES over simulated pushes), then simulates the baseline and that "
        "controller for 6 cycles with the paper's 150 N push (held torques "
        "and continuous), writes every result into DIR and prints a summary "
        "table.",
    )
    add_out_option(p, "results/demo")
    p.add_argument(
        "--mesh",
        type=MESH,
        default=defaults.MESH,
        help=f"collocation intervals of the gait (default {defaults.MESH})",
    )
    p.add_argument(
        "--evaluations",
        type=EVALUATIONS,
        default=defaults.EVALUATIONS,
        metavar="N",
        help=f"controllers the search simulates (default {defaults.EVALUATIONS})",
    )
    add_model_option(p)
    add_subject_option(p)
    add_dry_run_option(p)
    p.set_defaults(run=cmd_demo)
