"""Smooth functions of the contact law, the phase weights and the step edge, written in
the forms that compile cheaply.

Each equals its textbook form to rounding (the tests compare them), but calls cheaper
functions of the C library: glibc's ``tanh`` and ``pow`` take about 40 ns each on this
project's machines, ``exp`` about 15 ns and an inlined ``sqrt`` about 1 ns, and the closed
loop evaluates them for every contact sphere at every stage of every step. Numbers, SX
and MX alike.
"""

from __future__ import annotations

import casadi as ca

# Below −20, ½ + ½ tanh(z) < 5e-18: the switch is 0 to double precision. Clamping there
# keeps exp(−2z) finite, so the derivative 2e/(1 + e)² is never ∞/∞.
_FLOOR = -20.0


def half_tanh_step(z):
    """½ + ½ tanh(z) = 1 / (1 + exp(−2z)): a smooth step from 0 to 1 around z = 0, of
    slope ½ there; z below −20 is taken as −20 (the value then < 5e-18)."""
    return 1 / (1 + ca.exp(-2 * ca.fmax(z, _FLOOR)))


def three_quarter_power(s):
    """s^(3/4) = √(s √s) for s ≥ 0."""
    return ca.sqrt(s * ca.sqrt(s))
