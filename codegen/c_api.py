"""The generated C code of a model: CasADi's functions under collision-free names, and a
thin convenience API over them.

Every global symbol of ``<model>.c`` starts with ``<model>_``:

* ``<model>_casadi_<function>`` and its helpers (``_work``, ``_sparsity_in``, ...) are
  CasADi's calling convention: ``f(const double **arg, double **res, long long *iw,
  double *w, int mem)`` with work sizes from ``f_work``;
* ``<model>_<function>(...)`` is the convenience API: plain dense arrays in the order of
  the function's inputs, then its outputs (column-major), returning CasADi's code (0).
  It checks nothing (the fast path: a NULL input reads as zeros, NaN goes through). Work
  arrays live on the caller's stack, so calls are thread-safe. The header documents each
  argument's size and unit;
* ``<model>_<function>_checked(...)`` takes each array with its length and returns one of
  the ``<MODEL>_ERROR_*`` codes (:data:`ERROR_CODES`): a NULL array, a length that is not
  the function's, a non-finite input, non-physical parameters (a body's mass or inertia,
  or a sphere's radius, not positive), a non-finite output; 0 on success;
* ``<model>_coordinate_names``, ``<model>_actuated_names``, ``<model>_point_names``,
  ``<model>_parameter_names`` and ``<model>_default_parameter_values``, with the sizes as
  ``<MODEL>_N_*`` macros.

Output is deterministic, like the rest of ``generated/``.
"""

from __future__ import annotations

import casadi as ca

# The checked entry points' return codes, in the order they are tested.
ERROR_CODES = (
    ("NULL", "an array is NULL"),
    ("LENGTH", "an array's length is not the function's"),
    ("NONFINITE_INPUT", "an input holds NaN or an infinity"),
    (
        "PARAMETERS",
        "non-physical parameters: a body's mass or inertia, or a contact "
        "sphere's radius, is not positive",
    ),
    ("NONFINITE_OUTPUT", "an output holds NaN or an infinity (the outputs are written)"),
)
# Parameters that must be positive, by the end of their name
POSITIVE_PARAMETERS = (".mass", ".inertia", ".radius")

# What each input and output of the generated functions holds, with its unit.
ARGUMENT_DOCS = {
    "q": "generalized coordinates (rad; m for the base translations), coordinate order",
    "qd": "generalized velocities (rad/s; m/s)",
    "qdd": "generalized accelerations (rad/s^2; m/s^2)",
    "tau": "joint torques (N m), actuated order",
    "f": "wrench (fx N, fy N, mz N m) at every point, ground frame, point order",
    "p": "model parameters (SI units), parameter order; <model>_default_parameter_values",
    "M": "mass matrix (kg m^2, kg m, kg), column-major",
    "h": "bias forces: Coriolis, centrifugal and gravity (N m; N)",
    "V": "Coriolis and centrifugal forces (N m; N)",
    "G": "gravity forces (N m; N)",
    "Q": "generalized forces that produce qdd: M qdd + h - J^T f (N m; N)",
    "pos": "point positions (m), ground frame, 2 x points column-major",
    "vel": "point velocities (m/s), ground frame, 2 x points",
    "angle": "the angle of each point's body (rad)",
    "omega": "the angular velocity of each point's body (rad/s)",
    "J": "point Jacobians: rows (x, y, angle) per point, a column per coordinate",
    ("com", "pos"): "centre of mass position (m), ground frame",
    ("com", "vel"): "centre of mass velocity (m/s), ground frame",
    ("default_parameters", "p"): "the model file's parameter values (SI units)",
    "kinetic": "kinetic energy (J)",
    "potential": "potential energy (J)",
}


def raw_name(model: str, function: str) -> str:
    return f"{model}_casadi_{function}"


def prefixed(model: str, functions: dict[str, ca.Function]) -> list[ca.Function]:
    """The functions under their raw C names (the same SX graphs)."""
    renamed = []
    for name, fn in functions.items():
        inputs = fn.sx_in()
        renamed.append(
            ca.Function(
                raw_name(model, name),
                inputs,
                fn.call(inputs),
                fn.name_in(),
                fn.name_out(),
                {"cse": True},
            )
        )
    return renamed


def _doc(function: str, name: str, shape: tuple[int, int], direction: str) -> str:
    described = ARGUMENT_DOCS.get((function, name), ARGUMENT_DOCS.get(name, ""))
    return f" *   {name:<9} [{shape[0] * shape[1]}] {direction}: {described}"


def _strings(values) -> str:
    return "{" + ", ".join(f'"{v}"' for v in values) + "}"


def api_code(model, manifest: dict, functions: dict[str, ca.Function]) -> tuple[str, str]:
    """(header text, source text) of the convenience API, appended to CasADi's files."""
    name, upper = model.name, model.name.upper()
    sizes = {
        "COORDINATES": len(model.coordinates),
        "ACTUATED": len(model.actuated),
        "POINTS": len(model.points),
        "PARAMETERS": len(manifest["parameters"]),
    }
    header = [
        "",
        f"/* ---- {name}: the convenience API (biogait codegen/c_api.py) ----",
        " * Plain dense arrays, column-major. Thread-safe: the work arrays are on the",
        " * caller's stack. <model>_<function> is the fast path: it checks nothing",
        " * (a NULL input reads as zeros, NaN goes through) and returns 0.",
        " * <model>_<function>_checked takes every array with its length (in doubles)",
        " * and returns 0 on success or the first failure's code: */",
        "",
    ]
    header += _error_macros(upper)
    header += [""] + [f"#define {upper}_N_{key} {value}" for key, value in sizes.items()]
    header += [
        "",
        f"extern const char *const {name}_coordinate_names[{upper}_N_COORDINATES];",
        f"extern const char *const {name}_actuated_names[{upper}_N_ACTUATED];",
        f"extern const char *const {name}_point_names[{upper}_N_POINTS];",
        f"extern const char *const {name}_parameter_names[{upper}_N_PARAMETERS];",
        f"extern const double {name}_default_parameter_values[{upper}_N_PARAMETERS];",
        "",
    ]
    names = {
        "coordinate": model.coordinates,
        "actuated": model.actuated,
        "point": [pt.name for pt in model.points],
        "parameter": [par["name"] for par in manifest["parameters"]],
    }
    source = (
        [
            "",
            f"/* ---- {name}: the convenience API (biogait codegen/c_api.py) ---- */",
            "#include <stddef.h>",
            "",
        ]
        + _error_macros(upper)
        + [""]
    )
    source += [
        f"const char *const {name}_{kind}_names[{len(values)}] = {_strings(values)};"
        for kind, values in names.items()
    ]
    source += [
        f"const double {name}_default_parameter_values[{sizes['PARAMETERS']}] = {{"
        + ", ".join(repr(float(par["default"])) for par in manifest["parameters"])
        + "};",
        "",
    ]
    positive = [
        k
        for k, par in enumerate(manifest["parameters"])
        if par["name"].endswith(POSITIVE_PARAMETERS)
    ]
    source += _check_helpers(name, upper, positive)
    for function, fn in functions.items():
        ins = [(fn.name_in(i), fn.size_in(i)) for i in range(fn.n_in())]
        outs = [(fn.name_out(i), fn.size_out(i)) for i in range(fn.n_out())]
        for i in range(fn.n_out()):
            if fn.sparsity_out(i).nnz() != fn.numel_out(i):
                raise ValueError(f"{function}: output {fn.name_out(i)} is not dense")
        params = [f"const double {n}[{s[0] * s[1]}]" for n, s in ins] + [
            f"double {n}[{s[0] * s[1]}]" for n, s in outs
        ]
        signature = f"int {name}_{function}({', '.join(params) or 'void'})"
        header += (
            [f"/* {name}_{function}:"]
            + [_doc(function, n, s, "in") for n, s in ins]
            + [_doc(function, n, s, "out") for n, s in outs]
            + [" */", f"{signature};", ""]
        )
        raw = raw_name(name, function)
        body = [
            f"{signature} {{",
            f"  const casadi_real *arg[{max(fn.sz_arg(), 1)}];",
            f"  casadi_real *res[{max(fn.sz_res(), 1)}];",
            f"  casadi_int iw[{max(fn.sz_iw(), 1)}];",
            f"  casadi_real w[{max(fn.sz_w(), 1)}];",
        ]
        body += [f"  arg[{i}] = {n};" for i, (n, _) in enumerate(ins)]
        body += [f"  res[{i}] = {n};" for i, (n, _) in enumerate(outs)]
        body += [f"  return {raw}(arg, res, iw, w, 0);", "}", ""]
        source += body
        checked_params = [f"const double *{n}, size_t {n}_length" for n, _ in ins] + [
            f"double *{n}, size_t {n}_length" for n, _ in outs
        ]
        checked = f"int {name}_{function}_checked({', '.join(checked_params)})"
        header += [
            f"/* {name}_{function}, checked: each array with its length; "
            f"returns 0 or {upper}_ERROR_*. */",
            f"{checked};",
            "",
        ]
        arrays = [(n, s[0] * s[1]) for n, s in ins + outs]
        source += [f"{checked} {{", "  int code;"]
        source += [
            f"  if ((code = {name}_check_array({n}, {n}_length, {size}))) return code;"
            for n, size in arrays
        ]
        source += [
            f"  if ((code = {name}_check_finite({n}, {s[0] * s[1]}, "
            f"{upper}_ERROR_NONFINITE_INPUT))) return code;"
            for n, s in ins
        ]
        if "p" in [n for n, _ in ins]:
            source += [f"  if ((code = {name}_check_parameters(p))) return code;"]
        call = ", ".join([n for n, _ in ins] + [n for n, _ in outs])
        source += [f"  {name}_{function}({call});  /* CasADi's SX code cannot fail */"]
        source += [
            f"  if ((code = {name}_check_finite({n}, {s[0] * s[1]}, "
            f"{upper}_ERROR_NONFINITE_OUTPUT))) return code;"
            for n, s in outs
        ]
        source += ["  return 0;", "}", ""]
    return "\n".join(header) + "\n", "\n".join(source) + "\n"


def _check_helpers(name: str, upper: str, positive: list[int]) -> list[str]:
    """The checked entry points' static helpers (not exported)."""
    indices = ", ".join(map(str, positive)) or "0"
    return [
        f"static int {name}_check_array(const double *x, size_t length, size_t expected) {{",
        f"  if (!x) return {upper}_ERROR_NULL;",
        f"  return length == expected ? 0 : {upper}_ERROR_LENGTH;",
        "}",
        "",
        f"static int {name}_check_finite(const double *x, size_t length, int code) {{",
        "  for (size_t i = 0; i < length; ++i) if (!isfinite(x[i])) return code;",
        "  return 0;",
        "}",
        "",
        f"static const int {name}_positive_parameters[{max(len(positive), 1)}] = {{{indices}}};",
        f"static int {name}_check_parameters(const double *p) {{",
        f"  for (int i = 0; i < {len(positive)}; ++i)",
        f"    if (!(p[{name}_positive_parameters[i]] > 0)) return {upper}_ERROR_PARAMETERS;",
        "  return 0;",
        "}",
        "",
    ]


def _error_macros(upper: str) -> list[str]:
    """The ``<MODEL>_ERROR_*`` codes (:data:`ERROR_CODES`), for the header and the source."""
    return [
        f"#define {upper}_ERROR_{code} {k}  /* {text} */"
        for k, (code, text) in enumerate(ERROR_CODES, start=1)
    ]
