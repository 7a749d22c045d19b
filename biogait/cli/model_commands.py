"""The commands on a model file and its generated code: regenerate, build, example,
export-osim, export-fmu and import-osim; and subject, a subject's segments."""

from __future__ import annotations

import math
import subprocess
import sys
import time
from pathlib import Path

from ..atomic import ResultFile
from ..checks import number
from ..model import GENERATED_ROOT
from .common import (
    UsageError,
    add_dry_run_option,
    add_model_option,
    add_subject_option,
    checked_output,
    load_model,
    model_path,
    require_extra,
)

EXAMPLE_SOURCE = Path(__file__).resolve().parents[1] / "examples" / "model_example.c"


def cmd_regenerate(args) -> int:
    from ..codegen.emit import differences, regenerate

    root = Path(args.out) if args.out else GENERATED_ROOT
    path = model_path(args)
    if args.check:
        start = time.perf_counter()
        stale = differences(path, root)
        if stale:
            print(
                f"generated/ is stale ({len(stale)} file(s) differ from the generator's "
                "output; run `biogait regenerate`):",
                file=sys.stderr,
            )
            for name in stale:
                print(f"  {name}", file=sys.stderr)
            return 1
        print(f"{root}: up to date with {path} ({time.perf_counter() - start:.1f} s)")
        return 0
    if args.dry_run:
        from ..codegen.emit import GeneratedFolder, check_package_init
        from ..codegen.model_file import load_model

        check_package_init(root)
        GeneratedFolder(root / load_model(path).name, "--out", [path]).check()
        print(f"dry run: {path} is a valid model file; {root} may be written")
        return 0
    start = time.perf_counter()
    report = regenerate(path, root, progress=lambda text: print(f"  {text} ...", file=sys.stderr))
    total = time.perf_counter() - start
    state = "written" if report.changed else "unchanged (already up to date)"
    print(f"{report.model}: {report.target} {state}")
    print(
        f"  derivation {report.derive_seconds:.2f} s, emission {report.emit_seconds:.2f} s, "
        f"total {total:.2f} s"
    )
    for name, count in report.instructions.items():
        print(f"  {name:<20} {count:6d} instructions")
    return 0


def cmd_build(args) -> int:
    from ..clib import shared_library
    from ..install import check_install, library_files, run_install

    model = load_model(args)
    if args.out is None:
        if args.dry_run:
            print(f"dry run: {model.name} would be compiled")
            return 0
        print(shared_library(model))
        return 0
    if not args.out:
        raise UsageError("--out = '': names no folder")
    prefix = Path(args.out)
    plan = check_install(library_files(model, prefix, compiled=False))  # before compiling
    if args.dry_run:
        print(f"dry run: the options and inputs are valid; {plan}")
        return 0
    for path in run_install(library_files(model, prefix, native=args.native)):
        print(path)
    print(
        f"link with: pkg-config --cflags --libs {model.name} (PKG_CONFIG_PATH="
        f"{prefix}/lib/pkgconfig), or CMake's find_package({model.name}) "
        f"(CMAKE_PREFIX_PATH={prefix}) and {model.name}::{model.name}"
    )
    return 0


def cmd_example(args) -> int:
    """Compile the example C program against the generated model and run it at a state."""
    import numpy as np

    from ..clib import compile_cached

    model = load_model(args)
    executable = compile_cached(
        [EXAMPLE_SOURCE, model.c_source],
        f"{model.name}_example",
        (
            "-O2",
            f'-DMODEL_HEADER="{model.name}.h"',
            f"-DMODEL={model.name}",
            f"-DMODEL_UPPER={model.name.upper()}",
        ),
        include_dirs=(model.folder,),
        libraries=("-lm",),
    )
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


def cmd_export_osim(args) -> int:
    """Write the model as an OpenSim model, in a worker process (OpenSim and CasADi cannot
    share one), to a temporary name renamed into place."""
    from ..atomic import SIGNATURE
    from ..codegen.model_file import load_model
    from ..contact import CONTACT_LAWS
    from ..interop.opensim_worker import run_task

    path = model_path(args)
    description = load_model(path)  # bad model files fail here, with one line
    law = description.contact and CONTACT_LAWS[description.contact.law]
    if law and law.opensim_force is None:
        raise UsageError(
            f"--model {path}: OpenSim has no counterpart of the {law.name} contact law"
        )
    require_extra("opensim", "export-osim")
    output = checked_output(args, ResultFile, path)
    if output is None:
        return 0
    with output:
        answer = run_task("export_osim", {"model_file": str(path), "out": str(output.path)})
        declaration, rest = output.path.read_text().split("\n", 1)
        output.path.write_text(f"{declaration}\n<!-- {SIGNATURE} from {path.name} -->\n{rest}")
    warnings = [line for line in answer["log"] if "[warning]" in line or "[error]" in line]
    for line in warnings:
        print(line, file=sys.stderr)
    print(
        f"{output.target}: OpenSim {answer['opensim_version']} model of {path.name}"
        f"{' (with warnings)' if warnings else ', loads without warnings'}"
    )
    return 0


def cmd_export_fmu(args) -> int:
    """Write an FMI 2.0 model-exchange FMU of the passive model with contact."""
    from ..fmu import export_fmu

    model = load_model(args)
    if Path(args.out).suffix != ".fmu":
        raise UsageError(f"--out = {args.out!r}: name a .fmu file")
    output = checked_output(args, ResultFile, model.c_source)
    if output is None:
        return 0
    with output:
        export_fmu(model, output.path)
    print(
        f"{output.target}: FMI 2.0 model exchange and co-simulation, {model.name}: states "
        "q and qd, inputs the joint torques and the push, outputs the ground reaction "
        "forces, the pelvis pose and the joints' angles and speeds, the model's parameters "
        "fixed after initialization"
    )
    return 0


def cmd_import_osim(args) -> int:
    """Turn a planar OpenSim model into a model file (checked by loading it back)."""
    from ..codegen.model_file import load_model
    from ..interop.osim_import import import_osim

    text = import_osim(args.osim)
    output = checked_output(args, ResultFile, Path(args.osim))
    if output is None:
        return 0
    with output:
        output.path.write_text(text)
        description = load_model(output.path)  # the generator must accept it
    print(
        f"{output.target}: {description.name}, {len(description.bodies)} bodies, "
        f"{len(description.coordinates)} coordinates, {len(description.points)} points "
        f"(next: biogait regenerate --model {output.target})"
    )
    return 0


def cmd_subject(args) -> int:
    """A subject's segments from de Leva's table beside the shipped model's."""
    from ..anthropometry import PAPER_SUBJECT, segment_table, subject_model
    from ..model_spec import load_from

    model = load_from(args.model)
    subject = args.subject or PAPER_SUBJECT
    table, shipped = segment_table(subject_model(model, subject)), segment_table(model)
    print(
        f"subject {subject.spec} (m, kg) by de Leva (1996), beside the shipped model "
        f"({PAPER_SUBJECT.spec}); each leg's segments, the right side's:"
    )
    print(f"{'segment':<8}{'quantity':<16}{'subject':>12}{'shipped':>12}{'ratio':>8}")
    units = {"mass": "kg", "length": "m", "centre_of_mass": "m", "inertia": "kg m^2"}
    for segment, row in table.items():
        for quantity, value in row.items():
            if not math.isnan(value):  # the HAT has no length
                print(
                    f"{segment:<8}{quantity + ' ' + units[quantity]:<16}{value:>12.4f}"
                    f"{shipped[segment][quantity]:>12.4f}"
                    f"{value / shipped[segment][quantity]:>8.3f}"
                )
    return 0


def add_parsers(sub) -> None:
    """Add this module's commands to the subparsers ``sub``."""
    p = sub.add_parser(
        "subject",
        help="a subject's segments from de Leva's table",
        description="Mass, length, centre of mass (from the proximal joint; "
        "the HAT's from the hip) and inertia of each segment for a subject "
        "from de Leva's table (biogait/anthropometry.py), beside the shipped "
        "model's; with the default subject, how close the table reproduces the "
        "shipped one.",
    )
    add_model_option(p)
    add_subject_option(p)
    p.set_defaults(run=cmd_subject)

    p = sub.add_parser(
        "regenerate",
        help="derive a model's equations and write generated/",
        description="Derive the equations of motion of a model file with SymPy "
        "and write its CasADi functions, C code and manifest to "
        "generated/<model>/ (atomically; unchanged models are left alone).",
    )
    add_model_option(p)
    p.add_argument("--out", metavar="DIR", help=f"generated root (default: {GENERATED_ROOT})")
    p.add_argument(
        "--check",
        action="store_true",
        help="write nothing; exit 1 if generated/ differs from what the generator produces now",
    )
    add_dry_run_option(p)
    p.set_defaults(run=cmd_regenerate)

    p = sub.add_parser(
        "build",
        help="compile a generated model to a shared library",
        description="Compile generated/<model>/<model>.c with the system C "
        "compiler into the cache (~/.cache/biogait or $BIOGAIT_CACHE) and print "
        "the library's path; with --out, install it into that prefix for other "
        "projects, beside other packages: lib/lib<model>.so.<version> (and "
        "its links), include/<model>.h, a pkg-config file and a CMake package "
        "(target <model>::<model>), replacing only an earlier install's own, "
        "unchanged files.",
    )
    add_model_option(p)
    p.add_argument(
        "--out",
        metavar="PREFIX",
        help="the install prefix (default: none, the cached library's path is printed)",
    )
    p.add_argument(
        "--native",
        action="store_true",
        help="compile the installed library "
        "for this machine's CPU (-march=native; default: portable flags)",
    )
    add_dry_run_option(p)
    p.set_defaults(run=cmd_build)

    p = sub.add_parser(
        "example",
        help="build and run the example C program that links a model",
        description="Compile biogait/examples/model_example.c against the "
        "generated C model and run it: prints M(q) and the forward-dynamics "
        "accelerations at a state (default: all zeros).",
    )
    add_model_option(p)
    p.add_argument(
        "--state", nargs="+", type=number(), metavar="X", help="q then qd (2n numbers, SI units)"
    )
    add_dry_run_option(p)
    p.set_defaults(run=cmd_example)

    p = sub.add_parser(
        "export-osim",
        help="write the model as an OpenSim model (.osim)",
        description="Bodies with mass, centre of mass and inertia, a planar "
        "joint for the base, pin joints, the contact spheres as "
        "SmoothSphereHalfSpaceForce against a ground half-space and coordinate "
        "actuators on the joints; coordinate names and signs as biogait's. "
        "Runs OpenSim in a worker process.",
    )
    add_model_option(p)
    p.add_argument(
        "--out", metavar="MODEL.osim", required=True, help="the OpenSim model file to write"
    )
    add_dry_run_option(p)
    p.set_defaults(run=cmd_export_osim)

    p = sub.add_parser(
        "export-fmu",
        help="write an FMI 2.0 FMU of the model (model exchange and co-simulation)",
        description="The passive planar model with its smooth foot contact as "
        "an FMU (biogait/fmu), for model exchange and co-simulation (an "
        "embedded RK4 of 0.1 ms): states q and qd; inputs the joint torques "
        "(N m) and a horizontal push on the push point (N); outputs each foot's "
        "ground reaction force (N), the pelvis pose and the joints' angles and "
        "speeds; the model file's parameters, fixed after initialization. "
        "Compiled for linux64 with the system C compiler; the sources ship in "
        "the FMU. biogait/examples/fmu_walk.py drives it with a controller.",
    )
    add_model_option(p)
    p.add_argument("--out", metavar="MODEL.fmu", required=True, help="the FMU file to write")
    add_dry_run_option(p)
    p.set_defaults(run=cmd_export_fmu)

    p = sub.add_parser(
        "import-osim",
        help="turn a planar OpenSim model into a model file",
        description="Reads the .osim XML: a planar base joint, pin joints, "
        "contact spheres and markers as points; locked coordinates and welded "
        "bodies are merged into their parents (parallel-axis theorem). A model "
        "that cannot be represented fails with one line naming the joint.",
    )
    p.add_argument("osim", metavar="MODEL.osim", help="the OpenSim model file to read")
    p.add_argument(
        "--out", metavar="MODEL.toml", required=True, help="the biogait model file to write"
    )
    add_dry_run_option(p)
    p.set_defaults(run=cmd_import_osim)
