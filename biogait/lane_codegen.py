"""C for a CasADi SX function evaluated on several inputs at once, side by side in the lanes
of GCC's vector types: one call of the emitted function ``NAME_lanes`` evaluates the
function on ``lanes`` inputs, each arithmetic instruction on all of them in one vector
operation.

The emitted code follows the function's own instruction list (``Function.instruction_id``
and its operands), one statement per instruction, in CasADi's order and with CasADi's
spelling of each operation (x² as x·x, 2x as 2·x, 1/x as 1./x, a comparison as 1 or 0,
``if_else_zero`` as c ? x : 0). Arithmetic and comparisons act on whole vectors; exp, sin
and cos are glibc's vector versions (libmvec, within 4 units in the last place of the scalar
ones), tanh and the contact law's powers biogait/fast_libm.h's formulas on whole vectors,
and the other library functions are called lane by lane (biogait/lanes.h). So lane i gives
what the function's own generated C gives for input i to round-off, and the same whatever
the other lanes hold.

Layout: every input and output is lane-interleaved, ``lanes`` doubles per nonzero (nonzero
j of lane l at ``[j * lanes + l]``, nonzeros in CasADi's column-major order).
"""

from __future__ import annotations

from pathlib import Path

import casadi as ca

# the lanes of a vector: 8 doubles fill an AVX-512 register, two AVX2 ones
DEFAULT_LANES = 8

# each operation's C on lanes_t operands {0}, {1}: CasADi's own spelling of it
_TEMPLATES = {
    ca.OP_ASSIGN: "{0}",
    ca.OP_ADD: "{0} + {1}",
    ca.OP_SUB: "{0} - {1}",
    ca.OP_MUL: "{0} * {1}",
    ca.OP_DIV: "{0} / {1}",
    ca.OP_NEG: "-{0}",
    ca.OP_SQ: "{0} * {0}",
    ca.OP_TWICE: "2. * {0}",
    ca.OP_INV: "1. / {0}",
    ca.OP_LT: "COMPARE(<, {0}, {1})",
    ca.OP_LE: "COMPARE(<=, {0}, {1})",
    ca.OP_EQ: "COMPARE(==, {0}, {1})",
    ca.OP_NE: "COMPARE(!=, {0}, {1})",
    ca.OP_IF_ELSE_ZERO: "IF_ELSE_ZERO({0}, {1})",
    ca.OP_NOT: "NOT({0})",
    ca.OP_AND: "AND({0}, {1})",
    ca.OP_OR: "OR({0}, {1})",
    ca.OP_SIGN: "SIGN({0})",
    # functions of all lanes at once (lanes.h)
    ca.OP_EXP: "LANES_EXP({0})",
    ca.OP_SIN: "LANES_SIN({0})",
    ca.OP_COS: "LANES_COS({0})",
    ca.OP_TANH: "lanes_tanh({0})",
    ca.OP_FMAX: "FMAX({0}, {1})",
    ca.OP_FMIN: "FMIN({0}, {1})",
}
# x^c for the constant exponents the contact law uses
_CONSTANT_POWERS = {0.75: "POW_3_4", -0.25: "POW_M1_4"}
# library functions called lane by lane: CasADi's op → C function of one or two doubles
_LANEWISE = {
    ca.OP_SQRT: "sqrt",
    ca.OP_TAN: "tan",
    ca.OP_LOG: "log",
    ca.OP_FABS: "fabs",
    ca.OP_ATAN: "atan",
    ca.OP_ASIN: "asin",
    ca.OP_ACOS: "acos",
    ca.OP_SINH: "sinh",
    ca.OP_COSH: "cosh",
    ca.OP_FLOOR: "floor",
    ca.OP_CEIL: "ceil",
    ca.OP_ERF: "erf",
    ca.OP_POW: "pow",
    ca.OP_CONSTPOW: "pow",
    ca.OP_ATAN2: "atan2",
    ca.OP_COPYSIGN: "copysign",
    ca.OP_FMOD: "fmod",
}


LANES_HEADER = Path(__file__).with_name("lanes.h")


def _prelude(lanes: int) -> str:
    return f"#define BIOGAIT_LANES {lanes}\n" + LANES_HEADER.read_text()


def _literal(value: float) -> str:
    text = repr(float(value))
    if text in ("inf", "-inf", "nan"):
        return {"inf": "INFINITY", "-inf": "(-INFINITY)", "nan": "NAN"}[text]
    return text


def _statement(function: ca.Function, k: int, constants: dict) -> str:
    op = function.instruction_id(k)
    operands = function.instruction_input(k)
    result = function.instruction_output(k)
    if op == ca.OP_INPUT:
        index, nonzero = operands
        return f"w{result[0]} = lanes_load(arg[{index}] + {nonzero}*L);"
    if op == ca.OP_OUTPUT:
        index, nonzero = result
        return f"if (res[{index}]) lanes_store(res[{index}] + {nonzero}*L, w{operands[0]});"
    w = f"w{result[0]}"
    a = [f"w{i}" for i in operands]
    if op == ca.OP_CONST:
        return f"{w} = lanes_fill({_literal(function.instruction_constant(k))});"
    if op == ca.OP_CONSTPOW and constants.get(operands[1]) in _CONSTANT_POWERS:
        return f"{w} = {_CONSTANT_POWERS[constants[operands[1]]]}({a[0]});"
    if op in _TEMPLATES:
        return f"{w} = {_TEMPLATES[op].format(*a)};"
    if op in _LANEWISE:
        return f"{w} = LANEWISE{len(a)}({_LANEWISE[op]}, {', '.join(a)});"
    raise ValueError(f"{function.name()}: no lane code for CasADi operation {op}")


def lane_source(function: ca.Function, lanes: int = DEFAULT_LANES) -> str:
    """C defining ``int NAME_lanes(const double **arg, double **res)`` for the SX function
    ``function`` (an MX one is expanded first), evaluating it on ``lanes`` inputs at once
    (module docstring's layout; a NULL ``res[i]`` skips output i). The text starts with its
    own includes and types; put it after any header that redefines the library functions
    (biogait/fast_libm.h)."""
    if not function.is_a("SXFunction"):
        function = function.expand()
    body, constants = [], {}  # constants: work index → the constant it holds now
    for k in range(function.n_instructions()):
        body.append(_statement(function, k, constants))
        if function.instruction_id(k) != ca.OP_OUTPUT:
            (written,) = function.instruction_output(k)
            if function.instruction_id(k) == ca.OP_CONST:
                constants[written] = function.instruction_constant(k)
            else:
                constants.pop(written, None)
    work = ", ".join(f"w{i}" for i in range(function.sz_w()))
    return (
        _prelude(lanes)
        + f"\nint {function.name()}_lanes(const double **arg, double **res) {{\n"
        + f"  enum {{ L = {lanes} }};\n"
        + (f"  lanes_t {work};\n" if work else "")
        + "".join(f"  {line}\n" for line in body)
        + "  return 0;\n}\n"
    )
