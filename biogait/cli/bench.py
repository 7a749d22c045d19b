"""The bench command: the benchmarks, their report and the README's performance section."""

from __future__ import annotations

from pathlib import Path

from ..atomic import ResultFile, ResultFolder
from ..checks import number
from ..optimize import defaults
from .common import UsageError, add_dry_run_option, checked_output


def cmd_bench(args) -> int:
    """The benchmarks: rendered from a report (--from-report), run each in a process of its
    own into a report folder (--out), or run in this process (and --json)."""
    from ..bench.report import BENCHMARKS

    names = [args.only] if args.only else list(BENCHMARKS)
    if args.from_report:
        return _bench_from_report(args)
    if args.readme and not args.out:
        raise UsageError(
            "--readme needs --out DIR (the report it is generated from) or --from-report FILE"
        )
    if args.out:
        return _bench_report(args, names)
    return _bench_here(args, names)


def _bench_from_report(args) -> int:
    from ..bench.report import read_report
    from ..result_files import ResultFileError

    if not args.readme:
        raise UsageError("--from-report needs --readme FILE (the README to update)")
    try:
        report = read_report(Path(args.from_report))
    except ResultFileError as err:
        raise UsageError(f"--from-report: {err}") from None
    _update_readme(Path(args.readme), report)
    return 0


def _bench_report(args, names: list[str]) -> int:
    from ..bench.report import write_report

    extra = ["--repeats", str(args.repeats), "--max-iter", str(args.max_iter)]
    output = checked_output(args, ResultFolder)
    if output is None:
        return 0
    with output:
        report = write_report(
            output.path, names, extra, previous=Path(args.out) if args.only else None
        )
    print(f"report in {args.out}/ (bench.md, bench.json)")
    if args.readme:
        _update_readme(Path(args.readme), report)
    return 0


def _bench_here(args, names: list[str]) -> int:
    from ..bench.model_calls import run_model_benchmark
    from ..bench.optimize import run_optimize_benchmark
    from ..bench.report import write_benchmark
    from ..bench.scaling import run_scaling_benchmark
    from ..bench.simulation import run_simulation_benchmark
    from ..bench.sweep import run_sweep_benchmark

    runs = {
        "model": lambda: run_model_benchmark(repeats=args.repeats),
        "simulation": lambda: run_simulation_benchmark(repeats=args.repeats),
        "scaling": lambda: run_scaling_benchmark(repeats=args.repeats),
        "optimize": lambda: run_optimize_benchmark(max_iter=args.max_iter),
        "sweep": lambda: run_sweep_benchmark(repeats=max(3, args.repeats // 2)),
    }
    output = (
        checked_output(args, ResultFile, target=args.json, option="--json") if args.json else None
    )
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
        with output:  # signed, so that a later run may replace the file
            write_benchmark(output.path, figures[names[0]] if len(names) == 1 else figures)
    return 0


def _update_readme(readme: Path, report: dict) -> None:
    from ..bench.markdown import ReportError, render, update_readme

    try:
        update_readme(readme, render(report))
    except (ReportError, OSError) as err:
        raise UsageError(str(err)) from None
    print(f"{readme}: performance section regenerated from the report")


def add_parsers(sub) -> None:
    """Add this module's commands to the subparsers ``sub``."""
    p = sub.add_parser(
        "bench",
        help="benchmark the model against Pinocchio and the simulation against MuJoCo",
        description="Per-call times of the generated functions (C loop and "
        "CasADi from Python) beside Pinocchio's crba, nonLinearEffects and aba "
        "on the same model; then wall time per simulated gait cycle of the "
        "closed loop beside MuJoCo on the same model, all in the same run.",
    )
    p.add_argument(
        "--repeats",
        type=number(1, 1000, integer=True),
        default=7,
        help="timing repeats, the median reported (default 7)",
    )
    p.add_argument(
        "--only",
        choices=["model", "simulation", "scaling", "optimize", "sweep"],
        help="run one benchmark: the model functions vs Pinocchio, the "
        "closed-loop simulation vs MuJoCo, the generator on chains of 5-40 links "
        "vs Pinocchio, `biogait optimize`'s workflow and where its iterations go, "
        "or the "
        "push-sweep throughput on 1 and 2 workers (default: all)",
    )
    p.add_argument(
        "--max-iter",
        type=number(1, 1_000_000, integer=True),
        default=defaults.MAX_ITER,
        help="Ipopt's iteration limit of each stage in "
        f"the collocation benchmark (default {defaults.MAX_ITER}, the command's)",
    )
    p.add_argument(
        "--out",
        metavar="DIR",
        help="run each benchmark in a process of its own "
        "and write one report, DIR/bench.md and DIR/bench.json, with the peak "
        "memory of each (with --only, the other benchmarks of an existing report "
        "are kept)",
    )
    p.add_argument("--json", metavar="FILE", help="also write the figures as JSON")
    p.add_argument(
        "--readme",
        metavar="FILE",
        help="with --out or --from-report: rewrite "
        "FILE's performance section (between its bench-report markers) from the "
        "report",
    )
    p.add_argument(
        "--from-report",
        metavar="FILE",
        help="write no benchmark: render FILE (a bench.json) into --readme",
    )
    add_dry_run_option(p)
    p.set_defaults(run=cmd_bench)
