"""The gait NLP's exact derivatives, assembled from the compiled point functions: Ipopt's
``jac_g`` (the constant Jacobian of the constraints' linear form plus the point Jacobians,
mapped over the points and scattered into place) and ``hess_lag`` (the point Hessians
summed into the NLP's sparsity). :class:`~.problem.GaitProblem` builds each once, on first
use."""

from __future__ import annotations

import casadi as ca
import numpy as np


def scattered(shape: tuple[int, int], rows: np.ndarray, cols: np.ndarray, values) -> ca.MX:
    """The sparse MX matrix with ``values[m]`` added at (rows[m], cols[m]) for every m
    whose row is not negative (dropped); entries landing on one element are summed. The
    pattern and the summing matrix are built once, here."""
    kept = np.flatnonzero(rows >= 0)
    n_rows = shape[0]
    keys, target = np.unique(cols[kept] * n_rows + rows[kept], return_inverse=True)
    pattern = ca.Sparsity.triplet(*shape, (keys % n_rows).tolist(), (keys // n_rows).tolist())
    summation = ca.DM(ca.Sparsity.triplet(len(keys), len(rows), target.tolist(),
                                          kept.tolist()), 1.0)
    return ca.MX(pattern, ca.mtimes(summation, values))


def assemble_jacobian(problem) -> ca.Function:
    """:meth:`~.problem.GaitProblem.jacobian_function`, built."""
    L, n_a = problem.layout, problem.n_joints
    point_jacobian = problem.point_functions.jacobian
    z, p = problem.nlp["x"], ca.MX.sym("p", 0)
    c, r = z[L.controller], ca.reshape(z[L.coefficients], *L.coefficient_shape)
    placeholders = ca.vertcat(*[ca.vec(P) for P in problem.placeholders])
    constant = ca.Function("constant", [z] + problem.placeholders, [
        ca.jacobian(problem.linear_g, z), ca.jacobian(problem.linear_g, placeholders)])
    linear_z, linear_v = constant(np.zeros(L.size), *[np.zeros(P.shape)
                                                      for P in problem.placeholders])
    offsets = np.cumsum([0] + [P.numel() for P in problem.placeholders])
    local_rows, local_cols = (np.array(i) for i in
                              point_jacobian.sparsity_out(0).get_triplet())
    rate_entry = local_rows < L.n_state
    values, rows, cols = [], [], []
    for i, segment in enumerate(problem.segments):
        k = segment.n_points - 1
        blocks = point_jacobian.map(k)(problem.segment_states(z, i)[:, 1:], segment.times[None, 1:],
                                       c, r, segment.push[None, :])
        values.append(blocks.nz[:])
        point = np.arange(k)[:, None]
        row = np.where(rate_entry, offsets[i] + point * L.n_state + local_rows,
                       offsets[-2] + point * n_a + local_rows - L.n_state)
        kept = np.broadcast_to(rate_entry | (i == 0), row.shape)
        rows.append(np.where(kept, row, -1).ravel())
        cols.append(L.point_variables(i)[:, local_cols].ravel())
    # rows −1: the scenarios' reference distances, which no constraint uses
    outputs_z = scattered((int(offsets[-1]), L.size), np.concatenate(rows),
                          np.concatenate(cols), ca.vertcat(*values))
    jacobian = ca.sparsify(linear_z) + ca.mtimes(ca.sparsify(linear_v), outputs_z)
    return ca.Function("jac_g", [z, p], [problem.nlp["g"], jacobian], ["x", "p"],
                       ["g", "jac_g_x"])


def assemble_hessian(problem) -> ca.Function:
    """:meth:`~.problem.GaitProblem.hessian_function`, built."""
    L, w = problem.layout, problem.weights
    point_hessian = problem.point_functions.hessian
    z, p = problem.nlp["x"], ca.MX.sym("p", 0)
    lam_f, lam_g = ca.MX.sym("lam_f"), ca.MX.sym("lam_g", problem.nlp["g"].shape[0])
    c, r = z[L.controller], ca.reshape(z[L.coefficients], *L.coefficient_shape)
    local_rows, local_cols = point_hessian.sparsity_out(0).get_triplet()
    values, rows, cols = [], [], []
    for i, segment in enumerate(problem.segments):
        k = segment.n_points - 1
        lam = ca.reshape(lam_g[problem.rows[("collocation", i)]], L.n_state, k)
        quadrature = ca.DM(segment.quadrature).T
        blocks = point_hessian.map(k)(
            problem.segment_states(z, i)[:, 1:], segment.times[None, 1:], c, r,
            segment.push[None, :],
            ca.mtimes(lam, ca.diag(ca.DM(-segment.steps))),
            lam_f * w.tracking * quadrature, lam_f * w.energy * quadrature,
            ca.mtimes(lam_g[problem.rows["own"]], quadrature), lam_f * w.contact * quadrature)
        values.append(blocks.nz[:])
        index = L.point_variables(i)
        first, second = index[:, local_rows], index[:, local_cols]
        rows.append(np.minimum(first, second).ravel())
        cols.append(np.maximum(first, second).ravel())
    # the points' shares of the c and r blocks land on the same elements: summed
    hessian = scattered((L.size, L.size), np.concatenate(rows), np.concatenate(cols),
                        ca.vertcat(*values))
    if problem.prior is not None:  # the regularization's 2ρ on the controller's diagonal
        entries = list(range(L.controller.start, L.controller.stop))
        hessian += lam_f * ca.DM(ca.Sparsity.triplet(L.size, L.size, entries, entries),
                                 2 * problem.regularization)
    return ca.Function("hess_lag", [z, p, lam_f, lam_g], [hessian],
                       ["x", "p", "lam_f", "lam_g"], ["triu_hess_gamma_x_x"])
