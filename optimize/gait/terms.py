"""The gait objective's terms: one registry, :data:`TERMS`.

    J = Σ_terms w[term.weight] · (1/T) ∫ term.integrand dt

Each term names its integrand (a function of one point's :class:`~.points.PointQuantities`),
the key of its weight in a weights file (``[objective]``), its unit and the name it has in
reports. The point functions, their derivatives, the weights, the solution's figures and
metrics.json all iterate over a problem's terms (:attr:`~.problem.GaitProblem.terms`, this
registry by default), never over positions: a new shipped term is one more entry here, and a
problem of one's own may add a :class:`Term` of its own (``biogait/examples/custom_term.py``).

The objective is deliberately smooth. The paper's mechanical energy Σ_j |τ_j q̇_j| has a
kink wherever a joint's power changes sign, which no Newton method resolves; its stand-in
is √(P² + ε²) − ε per joint, with ε reached by continuation (:class:`~.problem.GaitProblem`),
and the exact Σ|τ q̇| is reported beside it. The friction's dissipated power counts with the
same weight as the joints' (feet that slide cost energy), and a small effort term, Σ (τ/m)²,
keeps the torques free of impulses that the work term does not see where q̇ ≈ 0.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import casadi as ca


@dataclass(frozen=True)
class Term:
    """One objective term: ``integrand`` of a point's quantities (SX), weighted by the
    weights file's ``weight`` entry; ``unit`` that of the integrand's cycle mean."""

    name: str  # in reports and metrics.json
    weight: str  # its weight's key in [objective]
    unit: str
    description: str
    integrand: Callable


TERMS = (
    Term(
        "tracking",
        "tracking",
        "deg²",
        "Σ_j (q_j − d_j)²: the joints against the human data",
        lambda p: ca.sumsqr(p.joint_error_deg),
    ),
    Term(
        "energy",
        "energy",
        "W",
        "Σ_j √((τ_j q̇_j)² + ε²) − ε: the joints' absolute power, smoothed",
        lambda p: ca.sum1(ca.sqrt(p.joint_power**2 + p.smoothing**2) - p.smoothing),
    ),
    Term(
        "friction",
        "friction",
        "W",
        "Σ_spheres −f·v_t: the power the feet's friction dissipates",
        lambda p: p.friction_power,
    ),
    Term(
        "contact",
        "contact",
        "BW²",
        "Σ_feet (F_y − H)²: each foot's vertical ground force "
        "against the typical human one over a normative stance",
        lambda p: ca.sumsqr(p.vertical_grf_bw - p.human_grf_bw),
    ),
    Term(
        "effort",
        "effort",
        "(N m/kg)²",
        "Σ_j (τ_j / m)²: joint moments per body mass",
        lambda p: ca.sumsqr(p.joint_torque / p.body_mass),
    ),
)
TERM_NAMES = tuple(term.name for term in TERMS)
WEIGHT_KEYS = tuple(dict.fromkeys(term.weight for term in TERMS))  # each key once, in order


def term_weights(weights: dict[str, float], terms: tuple[Term, ...] = TERMS) -> list[float]:
    """Each term's weight, in the order of ``terms``, from weights by key."""
    return [weights[term.weight] for term in terms]
