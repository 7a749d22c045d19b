"""The compiled C model, called from Python (ctypes), from C (the example program, two
models in one program) and from C++ through its CMake package, against the CasADi
functions; its exported symbols all carry the model's prefix."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from conftest import random_states

from biogait import __version__ as biogait_version_text
from biogait.cli import main
from biogait.clib import CLibrary

EXAMPLES = Path(__file__).resolve().parents[1] / "biogait" / "examples"
# cmake from the test extra, installed beside this Python (its bin folder may not be on PATH)
CMAKE = shutil.which(
    "cmake", path=os.pathsep.join([str(Path(sys.executable).parent), os.environ.get("PATH", "")])
)


@pytest.fixture(scope="module")
def clib(model):
    return CLibrary(model)


def inputs_for(model, name, q, qd, rng):
    n, k = model.n_coordinates, len(model.point_names)
    values = {
        "q": q,
        "qd": qd,
        "qdd": rng.normal(0, 5, n),
        "p": model.default_parameters,
        "tau": rng.normal(0, 50, len(model.actuated)),
        "f": rng.normal(0, 100, 3 * k),
    }
    return [values[io["name"]] for io in model.manifest["functions"][name]["inputs"]]


def test_a_compiled_call_is_casadis_function_and_refuses_sparse_outputs():
    """clib.CompiledCall (the simulation's chunk is called this way): matrix inputs in
    numpy's row-major order and outputs as CasADi computes them; its buffers are reused
    by the next call; a sparse output is refused."""
    import casadi as ca

    from biogait.clib import CompiledCall

    a, b = ca.SX.sym("a", 2, 3), ca.SX.sym("b", 3)
    function = ca.Function("compiled_call_test", [a, b], [ca.mtimes(a, b), ca.sin(a) * 2])
    call = CompiledCall(function, "biogait_compiled_call_test")
    rng = np.random.default_rng(23)
    for _ in range(3):
        A, B = rng.normal(size=(2, 3)), rng.normal(size=3)
        product, sines = call(A, B)
        np.testing.assert_allclose(product.ravel(), A @ B, rtol=1e-14)
        np.testing.assert_allclose(sines, 2 * np.sin(A), rtol=1e-14)
    before = product.copy()
    call(A, -B)
    np.testing.assert_allclose(product.ravel(), -before.ravel(), rtol=1e-14)
    with pytest.raises(ValueError, match="not dense"):
        CompiledCall(
            ca.Function("compiled_call_sparse", [b], [ca.diag(b)]), "biogait_compiled_call_sparse"
        )


def test_a_compiled_call_is_found_by_its_inputs_without_building(model, tmp_path, monkeypatch):
    """clib.compiled_library_by_inputs: the first call builds and compiles, the next with the
    same inputs loads the library without building, other inputs build again; the
    fingerprint changes with any source file of the folders it reads."""
    import casadi as ca

    from biogait.clib import CompiledCall, compiled_library_by_inputs, source_fingerprint

    monkeypatch.setenv("BIOGAIT_CACHE", str(tmp_path / "cache"))
    built = []

    def build(scale=2.0):
        built.append(scale)
        x = ca.SX.sym("x", 2)
        return ca.Function("by_inputs_test", [x], [scale * x, ca.sumsqr(x)])

    def call_by_inputs(build, inputs):
        return CompiledCall.from_library(
            compiled_library_by_inputs(build, "biogait_by_inputs_test", inputs), "by_inputs_test"
        )

    first = call_by_inputs(build, b"a")
    again = call_by_inputs(build, b"a")
    assert built == [2.0]
    for call in (first, again):
        doubled, squares = (out.copy() for out in call([3.0, 4.0]))
        np.testing.assert_array_equal(doubled.ravel(), [6.0, 8.0])
        assert squares.item() == 25.0
    call_by_inputs(lambda: build(3.0), b"b")
    assert built == [2.0, 3.0]
    package = tmp_path / "package"
    package.mkdir()
    (package / "module.py").write_text("X = 1\n")
    before = source_fingerprint([package], model, 8)
    assert source_fingerprint([package], model, 8) == before
    assert source_fingerprint([package], model, 9) != before
    (package / "module.py").write_text("X = 2\n")
    assert source_fingerprint([package], model, 8) != before
    # a subpackage's module too (a controller mode's, controller/modes/)
    (package / "sub").mkdir()
    (package / "sub" / "mode.py").write_text("Y = 1\n")
    with_sub = source_fingerprint([package], model, 8)
    (package / "sub" / "mode.py").write_text("Y = 2\n")
    assert source_fingerprint([package], model, 8) != with_sub


def test_ctypes_matches_casadi_for_every_function(model, clib):
    rng = np.random.default_rng(21)
    for name in model.manifest["functions"]:
        for q, qd in random_states(model.n_coordinates, 10, seed=22):
            args = inputs_for(model, name, q, qd, rng)
            expected = model[name].call(args)
            got = clib(name, *args)
            assert len(got) == len(expected)
            for g, e in zip(got, expected):
                e = np.array(e)
                assert g.shape == e.shape
                np.testing.assert_allclose(g, e, rtol=0, atol=1e-12 * max(1, np.abs(e).max()))


def check_printed_model(model, out: list[str], q, qd):
    """The example programs' output, M then qdd, against CasADi to 1e-12."""
    n = model.n_coordinates
    m_at = out.index("M")
    M = np.array([[float(v) for v in line.split()] for line in out[m_at + 1 : m_at + 1 + n]])
    qdd = np.array([float(v) for v in out[out.index("qdd") + 1].split()])
    p = model.default_parameters
    M_expected = np.array(model["mass_matrix"](q, p))
    qdd_expected = np.array(
        model["forward_dynamics"](
            q, qd, np.zeros(len(model.actuated)), np.zeros(3 * len(model.point_names)), p
        )
    ).ravel()
    np.testing.assert_allclose(M, M_expected, rtol=0, atol=1e-12 * np.abs(M_expected).max())
    np.testing.assert_allclose(qdd, qdd_expected, rtol=0, atol=1e-12 * np.abs(qdd_expected).max())


def test_c_example_prints_casadi_values(model, capfd):
    q, qd = next(random_states(model.n_coordinates, 1, seed=23))
    state = [repr(float(v)) for v in np.concatenate([q, qd])]
    assert main(["example", "--state", *state]) == 0
    check_printed_model(model, capfd.readouterr().out.splitlines(), q, qd)


@pytest.fixture(scope="module")
def installed(model, tmp_path_factory):
    """The model installed into a prefix that holds another package's files."""
    prefix = tmp_path_factory.mktemp("install") / "prefix"
    (prefix / "lib").mkdir(parents=True)
    (prefix / "lib" / "libother.so").write_text("another package's library")
    assert main(["build", "--model", model.name, "--out", str(prefix)]) == 0
    return prefix


def test_the_install_is_portable_versioned_and_beside_other_packages(model, installed):
    """Another package's file stays; the library is readable by all (0755), its SONAME
    carries the ABI version and the links lead to it; built for the baseline x86-64 (no
    FMA instructions, which -march=native gives on this machine's CPUs)."""
    import platform
    import stat

    from biogait.install import abi_version

    lib = installed / "lib"
    assert (lib / "libother.so").read_text() == "another package's library"
    real = lib / f"lib{model.name}.so.{biogait_version_text}"
    assert stat.S_IMODE(real.stat().st_mode) == 0o755
    soname = f"lib{model.name}.so.{abi_version()}"
    dynamic = subprocess.run(
        ["readelf", "-d", str(real)], check=True, capture_output=True, text=True
    ).stdout
    assert f"[{soname}]" in dynamic
    assert os.readlink(lib / soname) == real.name
    assert os.readlink(lib / f"lib{model.name}.so") == soname
    if platform.machine() == "x86_64":
        code = subprocess.run(
            ["objdump", "-d", str(real)], check=True, capture_output=True, text=True
        ).stdout
        assert "vfmadd" not in code and "ymm" not in code  # no FMA, no AVX at all


def test_three_models_install_into_one_prefix_and_link_into_one_program(model, tmp_path):
    """Two models installed into one prefix that holds another package's file, then a
    third built into it: one program links all three through pkg-config, and each gives
    its own M(q); the other package's file is untouched. A re-install replaces its own
    files; one of them that someone changed is refused (exit 2) and nothing is written."""
    from test_regenerate import SMALL_MODEL, generate_small_tree

    from biogait.install import library_files, run_install
    from biogait.model import GeneratedModel

    prefix = tmp_path / "prefix"
    (prefix / "include").mkdir(parents=True)
    (prefix / "include" / "other.h").write_text("/* another package's header */\n")
    _, small = generate_small_tree(tmp_path)
    twin_file = tmp_path / "small_twin.toml"
    twin_file.write_text(SMALL_MODEL.replace('name = "small_tree"', 'name = "small_twin"'))
    assert main(["regenerate", "--model", str(twin_file), "--out", str(tmp_path / "twin")]) == 0
    twin = GeneratedModel(tmp_path / "twin" / "small_twin")
    with pytest.raises(ValueError, match="without its compiled library"):
        run_install(library_files(model, prefix, compiled=False))  # the dry run's plan
    assert not (prefix / "lib").exists()
    for installed_model in (model, small):
        run_install(library_files(installed_model, prefix))
    run_install(library_files(twin, prefix))  # the third build into the shared prefix
    models = (model, small, twin)
    calls = "".join(
        f"  {{ double q[{m.n_coordinates}], M[{m.n_coordinates**2}];\n"
        f"    for (int i = 0; i < {m.n_coordinates}; ++i) q[i] = 0.1 * (i + 1);\n"
        f"    if ({m.name}_mass_matrix(q, {m.name}_default_parameter_values, M)) return 1;\n"
        f'    for (int i = 0; i < {m.n_coordinates**2}; ++i) printf("%.17g ", M[i]);\n'
        '    printf("\\n"); }\n'
        for m in models
    )
    source = tmp_path / "three.c"
    source.write_text(
        "#include <stdio.h>\n"
        + "".join(f'#include "{m.name}.h"\n' for m in models)
        + "int main(void) {\n"
        + calls
        + "  return 0;\n}\n"
    )
    flags = subprocess.run(
        ["pkg-config", "--cflags", "--libs", *[m.name for m in models]],
        check=True,
        capture_output=True,
        text=True,
        env={"PKG_CONFIG_PATH": str(prefix / "lib" / "pkgconfig"), "PATH": "/usr/bin:/bin"},
    ).stdout.split()
    subprocess.run(["cc", str(source), "-o", str(tmp_path / "three"), *flags], check=True)
    lines = subprocess.run(
        [str(tmp_path / "three")], check=True, capture_output=True, text=True
    ).stdout.splitlines()
    for line, m in zip(lines, models, strict=True):
        q = 0.1 * np.arange(1, m.n_coordinates + 1)
        expected = np.array(m["mass_matrix"](q, m.default_parameters)).ravel(order="F")
        np.testing.assert_allclose(
            np.array(line.split(), dtype=float),
            expected,
            rtol=0,
            atol=1e-12 * np.abs(expected).max(),
        )
    assert (prefix / "include" / "other.h").read_text() == "/* another package's header */\n"
    assert (
        main(["build", "--model", model.name, "--out", str(prefix)]) == 0
    )  # its own files: replaced
    header = prefix / "include" / f"{model.name}.h"
    header.write_text(header.read_text() + "/* a user's edit */\n")
    before = {p: p.read_bytes() for p in prefix.rglob("*") if p.is_file() and not p.is_symlink()}
    assert main(["build", "--model", model.name, "--out", str(prefix)]) == 2
    after = {p: p.read_bytes() for p in prefix.rglob("*") if p.is_file() and not p.is_symlink()}
    assert after == before


def test_the_header_has_a_guard_and_keeps_the_includers_casadi_types(model, tmp_path):
    """Included twice, in C and C++: CasADi's casadi_real and casadi_int are the header's
    own while it declares, an includer's definitions come back after it, and none leak."""
    header = f'#include "{model.name}.h"\n'
    cases = {
        "kept.c": "#define casadi_real float\n"
        + header * 2
        + '_Static_assert(sizeof(casadi_real) == sizeof(float), "restored");\n'
        "int main(void) { return 0; }\n",
        "clean.c": header * 2 + "#ifdef casadi_real\n#error leaked\n#endif\n"
        "#ifdef casadi_int\n#error leaked\n#endif\nint main(void) { return 0; }\n",
    }
    cases["clean.cpp"] = cases["clean.c"]
    for name, text in cases.items():
        (tmp_path / name).write_text(text)
        compiler = "c++" if name.endswith(".cpp") else "cc"
        result = subprocess.run(
            [compiler, "-fsyntax-only", f"-I{model.folder}", str(tmp_path / name)],
            capture_output=True,
            text=True,
        )
        assert result.returncode == 0, result.stderr


def test_find_package_takes_the_installed_version(model, installed, tmp_path):
    """find_package(<model> 0.1) finds the install; a newer minor version is refused."""
    assert CMAKE, "cmake (the test extra) is not installed"
    from biogait.install import abi_version

    outcomes = {}
    for wanted in (abi_version(), "99.0"):
        project = tmp_path / wanted
        project.mkdir()
        (project / "CMakeLists.txt").write_text(
            "cmake_minimum_required(VERSION 3.16)\nproject(probe C)\n"
            f"find_package({model.name} {wanted} REQUIRED)\n"
        )
        outcomes[wanted] = subprocess.run(
            [
                CMAKE,
                "-S",
                str(project),
                "-B",
                str(project / "build"),
                f"-DCMAKE_PREFIX_PATH={installed}",
            ],
            capture_output=True,
            text=True,
        ).returncode
    assert outcomes == {abi_version(): 0, "99.0": 1}


def test_the_library_exports_only_prefixed_symbols(model, installed):
    library = installed / "lib" / f"lib{model.name}.so"
    symbols = subprocess.run(
        ["nm", "-D", "--defined-only", str(library)], check=True, capture_output=True, text=True
    ).stdout.split("\n")
    names = [line.split()[-1] for line in symbols if line.strip()]
    assert len(names) > 100 and f"{model.name}_mass_matrix" in names
    assert [name for name in names if not name.startswith(f"{model.name}_")] == []


def test_a_cpp_program_links_the_cmake_package_and_agrees(model, installed, tmp_path):
    build = tmp_path / "build"
    assert CMAKE, "cmake (the test extra) is not installed"
    for command in (
        [CMAKE, "-S", str(EXAMPLES / "cpp"), "-B", str(build), f"-DCMAKE_PREFIX_PATH={installed}"],
        [CMAKE, "--build", str(build)],
    ):
        result = subprocess.run(command, capture_output=True, text=True)
        assert result.returncode == 0, result.stdout + result.stderr
    q, qd = next(random_states(model.n_coordinates, 1, seed=24))
    run = subprocess.run(
        [str(build / "model_example_cpp"), *[repr(float(v)) for v in np.concatenate([q, qd])]],
        capture_output=True,
        text=True,
        check=True,
    )
    check_printed_model(model, run.stdout.splitlines(), q, qd)


def test_a_c_program_links_with_one_pkg_config_line(model, installed, tmp_path):
    source = tmp_path / "one.c"
    source.write_text(
        f'#include <stdio.h>\n#include "{model.name}.h"\nint main(void) {{\n'
        f"  double p[{len(model.parameter_names)}], q[{model.n_coordinates}] = {{0}},"
        f" M[{model.n_coordinates**2}];\n"
        f"  {model.name}_default_parameters(p);\n"
        f"  if ({model.name}_mass_matrix(q, p, M)) return 1;\n"
        '  printf("%.17g\\n", M[0]);\n  return 0;\n}\n'
    )
    flags = subprocess.run(
        ["pkg-config", "--cflags", "--libs", model.name],
        check=True,
        capture_output=True,
        text=True,
        env={"PKG_CONFIG_PATH": str(installed / "lib" / "pkgconfig"), "PATH": "/usr/bin:/bin"},
    ).stdout.split()
    subprocess.run(["cc", str(source), "-o", str(tmp_path / "one"), *flags], check=True)
    printed = float(
        subprocess.run([str(tmp_path / "one")], check=True, capture_output=True, text=True).stdout
    )
    q = np.zeros(model.n_coordinates)
    assert printed == pytest.approx(
        float(model["mass_matrix"](q, model.default_parameters)[0, 0]), rel=1e-14
    )


def test_two_models_link_into_one_program(model, tmp_path):
    from test_regenerate import generate_small_tree

    _, small = generate_small_tree(tmp_path)
    calls = []
    for other in (model, small):
        n = other.n_coordinates
        calls.append(
            f"  {{ double q[{n}], M[{n * n}];\n"
            f"    for (int i = 0; i < {n}; ++i) q[i] = 0.1 * (i + 1);\n"
            f"    if ({other.name}_mass_matrix(q, {other.name}_default_parameter_values, M))"
            " return 1;\n"
            f'    for (int i = 0; i < {n * n}; ++i) printf("%.17g ", M[i]);\n'
            '    printf("\\n"); }\n'
        )
    source = tmp_path / "both.c"
    source.write_text(
        f'#include <stdio.h>\n#include "{model.name}.h"\n#include "small_tree.h"\n'
        "int main(void) {\n" + "".join(calls) + "  return 0;\n}\n"
    )
    subprocess.run(
        [
            "cc",
            "-O1",
            f"-I{model.folder}",
            f"-I{small.folder}",
            str(source),
            str(model.c_source),
            str(small.c_source),
            "-lm",
            "-o",
            str(tmp_path / "both"),
        ],
        check=True,
    )
    lines = subprocess.run(
        [str(tmp_path / "both")], check=True, capture_output=True, text=True
    ).stdout.splitlines()
    for line, other in zip(lines, (model, small)):
        n = other.n_coordinates
        q = 0.1 * np.arange(1, n + 1)
        expected = np.array(other["mass_matrix"](q, other.default_parameters)).ravel(order="F")
        np.testing.assert_allclose(
            np.array(line.split(), dtype=float),
            expected,
            rtol=0,
            atol=1e-12 * np.abs(expected).max(),
        )


def test_c_example_rejects_wrong_argument_count(model):
    from biogait.clib import cache_dir

    executables = sorted(cache_dir().glob(f"*/{model.name}_example"))
    assert executables, "the example was built by the previous test"
    result = subprocess.run([str(executables[-1]), "1", "2"], capture_output=True, text=True)
    assert result.returncode == 2 and "usage" in result.stderr


def test_parallel_builds_of_one_library_run_the_compiler_once(tmp_path):
    """Three processes ask for the same uncached library at once: one compiles it, the
    others wait for it (clib.compile_cached's lock); all three get the same file."""
    log = tmp_path / "compiler.log"
    wrapper = tmp_path / "cc"
    wrapper.write_text(
        f'#!/bin/sh\ncase "$*" in *--version*) ;; *) echo run >> {log}; '
        'sleep 1;; esac\nexec cc "$@"\n'
    )
    wrapper.chmod(0o755)
    source = tmp_path / "answer.c"
    source.write_text("int answer(void) { return 42; }\n")
    script = (
        "import sys; from pathlib import Path; from biogait.clib import compile_cached; "
        f"print(compile_cached([Path({str(source)!r})], 'libanswer.so', "
        "('-O1', '-fPIC', '-shared')))"
    )
    env = {**os.environ, "CC": str(wrapper), "BIOGAIT_CACHE": str(tmp_path / "cache")}
    children = [
        subprocess.Popen([sys.executable, "-c", script], env=env, stdout=subprocess.PIPE, text=True)
        for _ in range(3)
    ]
    paths = {child.communicate()[0].strip() for child in children}
    assert all(child.returncode == 0 for child in children)
    assert len(paths) == 1 and Path(paths.pop()).is_file()
    assert log.read_text().split() == ["run"]


def test_a_c_program_meets_each_documented_error_code(model, installed, tmp_path):
    """A C program against the installed library calls <model>_forward_dynamics_checked
    with a NULL array, a wrong length, NaN and ±Inf inputs, a negative mass, inertia and
    radius, and inputs whose outputs overflow: each returns the header's code, a good call
    returns 0 with CasADi's values, and the fast entry point checks nothing."""
    name, upper = model.name, model.name.upper()
    header = (installed / "include" / f"{name}.h").read_text()
    prefix = f"#define {upper}_ERROR_"
    codes = {
        line.split()[1][len(prefix) - len("#define ") :]: int(line.split()[2])
        for line in header.splitlines()
        if line.startswith(prefix)
    }
    assert set(codes) == {"NULL", "LENGTH", "NONFINITE_INPUT", "PARAMETERS", "NONFINITE_OUTPUT"}
    n, n_a, k = model.n_coordinates, len(model.actuated), len(model.point_names)
    n_p = len(model.parameter_names)
    index = {
        p: model.parameter_names.index(p) for p in ("hat.mass", "foot_l.inertia", "heel_r.radius")
    }
    call = (
        f"{name}_forward_dynamics_checked(Q, {n}, qd, {n}, tau, {n_a}, f, {3 * k}, p, "
        f"{n_p}, qdd, {n})"
    )
    source = f"""#include <math.h>
#include <stdio.h>
#include <string.h>
#include "{name}.h"
int main(void) {{
  double q[{n}], qd[{n}], tau[{n_a}] = {{0}}, f[{3 * k}] = {{0}}, p[{n_p}], qdd[{n}];
  const double *Q = q;
  for (int i = 0; i < {n}; ++i) {{ q[i] = 0.1 * (i + 1); qd[i] = 0.2 * (i + 1); }}
  {name}_default_parameters(p);
  printf("good %d", {call});
  for (int i = 0; i < {n}; ++i) printf(" %.17g", qdd[i]);
  printf("\\n");
  Q = NULL; printf("NULL %d\\n", {call}); Q = q;
  printf("LENGTH %d\\n", {call.replace(f"Q, {n},", f"Q, {n - 1},")});
  qd[2] = NAN; printf("NONFINITE_INPUT %d\\n", {call});
  printf("fast %d\\n", {name}_forward_dynamics(q, qd, tau, f, p, qdd));
  qd[2] = INFINITY; printf("NONFINITE_INPUT %d\\n", {call});
  qd[2] = -INFINITY; printf("NONFINITE_INPUT %d\\n", {call}); qd[2] = 0.6;
  for (int j = 0; j < 3; ++j) {{
    const int at[3] = {{{index["hat.mass"]}, {index["foot_l.inertia"]}, {index["heel_r.radius"]}}};
    double kept = p[at[j]]; p[at[j]] = -5.0;
    printf("PARAMETERS %d\\n", {call}); p[at[j]] = kept;
  }}
  for (int i = 0; i < {n}; ++i) qd[i] = 1e200;
  printf("NONFINITE_OUTPUT %d\\n", {call});
  return 0;
}}
"""
    (tmp_path / "codes.c").write_text(source)
    flags = subprocess.run(
        ["pkg-config", "--cflags", "--libs", name],
        check=True,
        capture_output=True,
        text=True,
        env={"PKG_CONFIG_PATH": str(installed / "lib" / "pkgconfig"), "PATH": "/usr/bin:/bin"},
    ).stdout.split()
    subprocess.run(
        ["cc", str(tmp_path / "codes.c"), "-o", str(tmp_path / "codes"), *flags], check=True
    )
    lines = subprocess.run(
        [str(tmp_path / "codes")], check=True, capture_output=True, text=True
    ).stdout.splitlines()
    good = lines[0].split()
    assert good[:2] == ["good", "0"]
    q, qd = 0.1 * np.arange(1, n + 1), 0.2 * np.arange(1, n + 1)
    expected = np.array(
        model["forward_dynamics"](q, qd, np.zeros(n_a), np.zeros(3 * k), model.default_parameters)
    ).ravel()
    np.testing.assert_allclose(np.array(good[2:], dtype=float), expected, rtol=1e-12)
    seen = [line.split() for line in lines[1:]]
    assert seen == [
        [what, str(0 if what == "fast" else codes[what])]
        for what in (
            "NULL",
            "LENGTH",
            "NONFINITE_INPUT",
            "fast",
            "NONFINITE_INPUT",
            "NONFINITE_INPUT",
            "PARAMETERS",
            "PARAMETERS",
            "PARAMETERS",
            "NONFINITE_OUTPUT",
        )
    ]
