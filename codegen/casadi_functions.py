"""From SymPy expressions to the CasADi functions of the public contract.

All derived expressions go through one SymPy common-subexpression elimination, then are
translated node by node into one shared CasADi SX graph; each contract function is a view
of that graph on its own inputs. Forward dynamics, by the model file's
``model.forward_dynamics``: the articulated-body recursion of ``articulated.py`` (O(n),
the default above 10 coordinates), or M q̈ = Sᵀτ + Jᵀf − h solved by a symbolic LDLᵀ
factorisation in an elimination order that causes no fill for a tree (every body's joint
before its parent's joint, the base last), skipping structural zeros.

Contract (dense outputs, column-major; n coordinates, a actuated, k points):

    mass_matrix(q, p) -> M (n×n)                bias(q, qd, p) -> h = V + G (n)
    coriolis(q, qd, p) -> V (n)                 gravity(q, p) -> G (n)
    points(q, qd, p) -> pos (2×k), vel (2×k), angle (1×k), omega (1×k)
    jacobians(q, p) -> J (3k×n), rows (ẋ, ẏ, ω) of each point
    forward_dynamics(q, qd, tau, f, p) -> qdd (n)
    inverse_dynamics(q, qd, qdd, f, p) -> Q (n), Q = M q̈ + h − Jᵀ f (= Sᵀτ when consistent)
    com(q, qd, p) -> pos (2), vel (2)            energy(q, qd, p) -> kinetic, potential
    default_parameters() -> p, the model file's values (for C users, who have no manifest)

``f`` stacks a planar wrench (fx, fy, mz) per point in the ground frame (3k), applied at
the point; ``tau`` holds the actuated joints' torques in coordinate order.
"""

from __future__ import annotations

import casadi as ca
import sympy as sp

from .articulated import articulated_forward_dynamics
from .derive import SymbolicModel
from .ldl import ldl_solve

FUNCTION_NAMES = (
    "mass_matrix",
    "bias",
    "coriolis",
    "gravity",
    "points",
    "jacobians",
    "forward_dynamics",
    "inverse_dynamics",
    "com",
    "energy",
    "default_parameters",
)


def _translate(expr: sp.Expr, env: dict) -> ca.SX:
    """SymPy expression → SX, with ``env`` mapping symbols (and already translated
    subexpressions) to SX."""
    if expr in env:
        return env[expr]
    if expr.is_Number:
        result = ca.SX(float(expr))
    elif expr.is_Add:
        args = [_translate(a, env) for a in expr.args]
        result = args[0]
        for a in args[1:]:
            result = result + a
    elif expr.is_Mul:
        coefficient, factors = expr.as_coeff_mul()
        result = None
        for f in factors:
            term = _translate(f, env)
            result = term if result is None else result * term
        if coefficient == -1:
            result = -result
        elif coefficient != 1:
            result = float(coefficient) * result
    elif expr.is_Pow:
        base, exponent = _translate(expr.base, env), expr.exp
        if exponent == 2:
            result = base * base
        elif exponent == -1:
            result = 1 / base
        elif exponent == sp.Rational(1, 2):
            result = ca.sqrt(base)
        else:
            result = base ** float(exponent)
    else:
        raise TypeError(f"cannot translate {type(expr).__name__}: {expr}")
    env[expr] = result
    return result


def elimination_order(sym: SymbolicModel) -> list[int]:
    """Coordinates leaves first: every joint before its parent's joint, the base last."""
    model = sym.model
    index = {c: i for i, c in enumerate(model.coordinates)}
    joints = [index[b.joint] for b in reversed(model.bodies) if b.joint is not None]
    return joints + [index[c] for c in model.base.coordinates]


def build_functions(sym: SymbolicModel) -> dict[str, ca.Function]:
    """Build the contract functions (see the module docstring), in FUNCTION_NAMES order."""
    model = sym.model
    n, k = len(model.coordinates), len(model.points)
    n_act = len(model.actuated)
    q, qd = ca.SX.sym("q", n), ca.SX.sym("qd", n)
    p = ca.SX.sym("p", len(sym.parameters))
    tau, f, qdd = ca.SX.sym("tau", n_act), ca.SX.sym("f", 3 * k), ca.SX.sym("qdd", n)

    env: dict = {}
    for i in range(n):
        env[sym.q[i]], env[sym.qd[i]] = q[i], qd[i]
    for i, par in enumerate(sym.parameters):
        env[par.symbol] = p[i]
    for body, (c, s) in sym.body_trig.items():
        angle = sum((q[j] for j in range(n) if sym.body_path[body][j]), ca.SX(0))
        env[c], env[s] = ca.cos(angle), ca.sin(angle)

    groups = {
        "M": sym.mass_matrix,
        "V": sym.coriolis,
        "G": sym.gravity,
        "pos": sym.point_positions,
        "vel": sym.point_velocities,
        "omega": sym.point_omegas,
        "J": sym.point_jacobians,
        "com": sym.com_position,
        "com_vel": sym.com_velocity,
        "ke": sp.Matrix([sym.kinetic_energy]),
        "pe": sp.Matrix([sym.potential_energy]),
    }
    flat = [e for m in groups.values() for e in m]  # row-major per matrix
    replacements, reduced = sp.cse(flat, symbols=sp.numbered_symbols("cse"), order="none")
    for symbol, expr in replacements:
        env[symbol] = _translate(expr, env)
    sx = {}
    offset = 0
    for name, m in groups.items():
        rows, cols = m.shape
        values = [_translate(e, env) for e in reduced[offset : offset + rows * cols]]
        offset += rows * cols
        sx[name] = ca.SX(rows, cols)
        for i in range(rows):
            for j in range(cols):
                sx[name][i, j] = values[i * cols + j]
        sx[name] = ca.densify(sx[name])

    angles = ca.SX(1, k)
    for j, pt in enumerate(model.points):
        path = sym.body_path[pt.body]
        angles[j] = sum((q[i] for i in range(n) if path[i]), ca.SX(0))
    angles = ca.densify(angles)

    h = sx["V"] + sx["G"]
    selection = ca.SX(n, n_act)
    for a, name in enumerate(model.actuated):
        selection[model.coordinates.index(name), a] = 1
    generalized_external = ca.mtimes(sx["J"].T, f) if k else ca.SX(n, 1)
    rhs = ca.mtimes(selection, tau) + generalized_external - h
    if model.forward_dynamics_method == "articulated-body":
        accel = articulated_forward_dynamics(
            model, q, qd, tau, f, p, [par.name for par in sym.parameters]
        )
    else:
        accel = ldl_solve(sx["M"], rhs, elimination_order(sym))
    inverse = ca.mtimes(sx["M"], qdd) + h - generalized_external

    opts = {"cse": True}
    F = ca.Function
    functions = [
        F("mass_matrix", [q, p], [sx["M"]], ["q", "p"], ["M"], opts),
        F("bias", [q, qd, p], [h], ["q", "qd", "p"], ["h"], opts),
        F("coriolis", [q, qd, p], [sx["V"]], ["q", "qd", "p"], ["V"], opts),
        F("gravity", [q, p], [sx["G"]], ["q", "p"], ["G"], opts),
        F(
            "points",
            [q, qd, p],
            [sx["pos"], sx["vel"], angles, sx["omega"]],
            ["q", "qd", "p"],
            ["pos", "vel", "angle", "omega"],
            opts,
        ),
        F("jacobians", [q, p], [sx["J"]], ["q", "p"], ["J"], opts),
        F(
            "forward_dynamics",
            [q, qd, tau, f, p],
            [accel],
            ["q", "qd", "tau", "f", "p"],
            ["qdd"],
            opts,
        ),
        F(
            "inverse_dynamics",
            [q, qd, qdd, f, p],
            [ca.densify(inverse)],
            ["q", "qd", "qdd", "f", "p"],
            ["Q"],
            opts,
        ),
        F("com", [q, qd, p], [sx["com"], sx["com_vel"]], ["q", "qd", "p"], ["pos", "vel"], opts),
        F(
            "energy",
            [q, qd, p],
            [sx["ke"], sx["pe"]],
            ["q", "qd", "p"],
            ["kinetic", "potential"],
            opts,
        ),
        F("default_parameters", [], [ca.DM([par.default for par in sym.parameters])], [], ["p"]),
    ]
    assert tuple(fn.name() for fn in functions) == FUNCTION_NAMES
    return {fn.name(): fn for fn in functions}
