"""C for a CasADi SX function evaluated on several inputs at once, side by side in the lanes
of GCC's vector types: one call of the emitted function ``NAME_lanes`` evaluates the
function on ``lanes`` inputs, each arithmetic instruction on all of them in one vector
operation.

The emitted code follows the function's own instruction list (``Function.instruction_id``
and its operands), one statement per instruction, in CasADi's order and with CasADi's
spelling of each operation (x² as x·x, 2x as 2·x, 1/x as 1./x, a comparison as 1 or 0,
``if_else_zero`` as c ? x : 0), so that lane i gives what the function's own generated C
gives for input i. Arithmetic and comparisons act on whole vectors; the library functions
(sin, cos, exp, sqrt, tanh, pow, fmax, ...) are called lane by lane, the same functions
the scalar code calls.

Layout: every input and output is lane-interleaved, ``lanes`` doubles per nonzero (nonzero
j of lane l at ``[j * lanes + l]``, nonzeros in CasADi's column-major order).
"""

from __future__ import annotations

from pathlib import Path

import casadi as ca

# the lanes of a vector: 8 doubles fill an AVX-512 register, two AVX2 ones
DEFAULT_LANES = 8

_BINARY = {ca.OP_ADD: "+", ca.OP_SUB: "-", ca.OP_MUL: "*", ca.OP_DIV: "/"}
_COMPARISON = {ca.OP_LT: "<", ca.OP_LE: "<=", ca.OP_EQ: "==", ca.OP_NE: "!="}
# functions of all lanes at once (the prelude's)
_VECTOR = {
    ca.OP_EXP: "LANES_EXP",
    ca.OP_SIN: "LANES_SIN",
    ca.OP_COS: "LANES_COS",
    ca.OP_TANH: "lanes_tanh",
    ca.OP_FMAX: "FMAX",
    ca.OP_FMIN: "FMIN",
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
    if op == ca.OP_ASSIGN:
        return f"{w} = {a[0]};"
    if op in _BINARY:
        return f"{w} = {a[0]} {_BINARY[op]} {a[1]};"
    if op == ca.OP_NEG:
        return f"{w} = -{a[0]};"
    if op == ca.OP_SQ:
        return f"{w} = {a[0]} * {a[0]};"
    if op == ca.OP_TWICE:
        return f"{w} = 2. * {a[0]};"
    if op == ca.OP_INV:
        return f"{w} = 1. / {a[0]};"
    if op in _COMPARISON:
        return f"{w} = COMPARE({_COMPARISON[op]}, {a[0]}, {a[1]});"
    if op == ca.OP_IF_ELSE_ZERO:
        return f"{w} = IF_ELSE_ZERO({a[0]}, {a[1]});"
    if op == ca.OP_NOT:
        return f"{w} = NOT({a[0]});"
    if op in (ca.OP_AND, ca.OP_OR):
        return f"{w} = {'AND' if op == ca.OP_AND else 'OR'}({a[0]}, {a[1]});"
    if op == ca.OP_SIGN:
        return f"{w} = SIGN({a[0]});"
    if op in _VECTOR:
        return f"{w} = {_VECTOR[op]}({', '.join(a)});"
    if op == ca.OP_CONSTPOW and constants.get(operands[1]) in _CONSTANT_POWERS:
        return f"{w} = {_CONSTANT_POWERS[constants[operands[1]]]}({a[0]});"
    if op in _LANEWISE:
        arity = "2" if len(a) == 2 else "1"
        return f"{w} = LANEWISE{arity}({_LANEWISE[op]}, {', '.join(a)});"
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
