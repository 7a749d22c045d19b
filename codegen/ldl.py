"""Symbolic LDLᵀ solve over CasADi SX that skips structural zeros."""

from __future__ import annotations

import casadi as ca


def ldl_solve(M: ca.SX, b: ca.SX, order: list[int]) -> ca.SX:
    """Solve M x = b for symmetric positive definite M by LDLᵀ of M permuted to ``order``,
    skipping entries that are structurally zero."""
    n = len(order)
    A = [[M[order[i], order[j]] for j in range(n)] for i in range(n)]
    L = [[None] * n for _ in range(n)]
    D = [None] * n
    for k in range(n):
        d = A[k][k]
        for i in range(k):
            if L[k][i] is not None:
                d = d - L[k][i] * L[k][i] * D[i]
        D[k] = d
        for j in range(k + 1, n):
            s = A[j][k]
            for i in range(k):
                if L[j][i] is not None and L[k][i] is not None:
                    s = s - L[j][i] * L[k][i] * D[i]
            if not (isinstance(s, ca.SX) and s.is_zero()):
                L[j][k] = s / D[k]
    y = [b[order[i]] for i in range(n)]
    for i in range(n):
        for j in range(i):
            if L[i][j] is not None:
                y[i] = y[i] - L[i][j] * y[j]
    x = [y[i] / D[i] for i in range(n)]
    for i in reversed(range(n)):
        for j in range(i + 1, n):
            if L[j][i] is not None:
                x[i] = x[i] - L[j][i] * x[j]
    result = [None] * n
    for i, k in enumerate(order):
        result[k] = x[i]
    return ca.vertcat(*result)
