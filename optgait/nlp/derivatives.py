"""Constraint Jacobian and Lagrangian Hessian assembled from per-node derivatives.

Every constraint row and every cost term of the gait NLP depends on at most two nodes (a node
and its partner) and the few global variables. Differentiating the small per-node SX
function once and mapping its derivative over the nodes is therefore exact and much cheaper
than differentiating the whole-trajectory graph, whose coloured sweeps cost about
(number of colours) x N evaluations and whose Hessian construction dominated the set-up time
(``benchmarks/nlp_scaling.py`` measures both). The per-node blocks are scattered into the
global sparse matrices by a constant summation matrix, which also adds up the overlapping
contributions of neighbouring nodes.

The functions follow CasADi's ``nlpsol`` conventions, ``jac_g: (x, p) -> (g, jac_g_x)`` and
``hess_lag: (x, p, lam_f, lam_g) -> triu(hess_gamma_x_x)``, and are passed to Ipopt
through the ``jac_g`` and ``hess_lag`` options.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np
from numpy.typing import NDArray

from optgait.nlp.layout import Layout, columns

IntArray = NDArray[np.int_]


@dataclass(frozen=True)
class Block:
    """One family's rows in ``g`` (or the cost when ``row_offset`` is None)."""

    name: str
    fun: ca.Function
    """Per-node SX function (x, q, z, x_partner, q_partner) -> residual (m,)."""
    nodes: IntArray
    partners: IntArray
    row_offset: int | None
    """First row of the block in ``g``; rows are node-major (m rows per node)."""
    m: int

    def rows(self) -> IntArray:
        """The block's rows of ``g``, (nodes, m)."""
        if self.row_offset is None:
            raise ValueError(f"block {self.name!r} is the cost: it has no rows in g")
        return (self.row_offset + np.arange(len(self.nodes), dtype=np.int64)[:, None] * self.m
                + np.arange(self.m))


def _split_symbols(layout: Layout) -> tuple[list[ca.SX], ca.SX, ca.SX]:
    ns = layout.stage.size
    x, xp = ca.SX.sym("x", ns), ca.SX.sym("xp", ns)
    q, qp = ca.SX.sym("q", layout.node_params.size), ca.SX.sym("qp", layout.node_params.size)
    zp, zv = ca.SX.sym("zp", layout.global_params.size), ca.SX.sym("zv", layout.globals.size)
    return [x, q, zp, zv, xp, qp], ca.vertcat(x, xp, zv), ca.vertcat(zp, zv)


def _global_columns(layout: Layout, nodes: IntArray, partners: IntArray, local: IntArray) -> (
        IntArray):
    """Global variable index of local derivative index ``local`` at each node: (n, len)."""
    ns = layout.stage.size
    nodes = nodes[:, None]
    partners = partners[:, None]
    return np.where(local < ns, nodes * ns + local,
                    np.where(local < 2 * ns, partners * ns + (local - ns),
                             ns * layout.n + (local - 2 * ns)))


def _assemble(rows: IntArray, cols: IntArray, shape: tuple[int, int]) -> tuple[ca.Sparsity,
                                                                                 ca.DM]:
    """Sparsity of the summed matrix and the summation matrix from contributions."""
    keys = cols.astype(np.int64) * shape[0] + rows.astype(np.int64)
    unique, inverse = np.unique(keys, return_inverse=True)
    u_rows = (unique % shape[0]).astype(np.int64)
    u_cols = (unique // shape[0]).astype(np.int64)
    colind = np.searchsorted(u_cols, np.arange(shape[1] + 1)).astype(np.int64)
    sparsity = ca.Sparsity(shape[0], shape[1], colind.tolist(), u_rows.tolist())
    import scipy.sparse as sp  # only Ipopt's derivatives: every build imports Block from here

    summation = sp.csc_matrix((np.ones(len(inverse)), (inverse, np.arange(len(inverse)))),
                              shape=(len(unique), len(inverse)))
    pattern = ca.Sparsity(summation.shape[0], summation.shape[1], summation.indptr.tolist(),
                          summation.indices.tolist())
    return sparsity, ca.DM(pattern, summation.data.tolist())


def derivative_functions(layout: Layout, blocks: list[Block], w: ca.MX, p: ca.MX,
                         g: ca.MX) -> dict[str, ca.Function]:
    """``jac_g`` and ``hess_lag`` for ``nlpsol`` options."""
    stage = layout.stage_matrix(w)
    node_par = layout.node_param_matrix(p)
    zp = p[layout.node_params.size * layout.n:]
    zv = w[layout.stage.size * layout.n:]
    lam_f = ca.MX.sym("lam_f")
    lam_g = ca.MX.sym("lam_g", g.shape[0])
    n_rows, n_vars = int(g.shape[0]), layout.nw

    jac_rows: list[IntArray] = []
    jac_cols: list[IntArray] = []
    jac_vals: list[ca.MX] = []
    hes_rows: list[IntArray] = []
    hes_cols: list[IntArray] = []
    hes_vals: list[ca.MX] = []
    for block in blocks:
        args, v, z = _split_symbols(layout)
        x, q, _, _, xp, qp = args
        residual = block.fun(x, q, z, xp, qp)
        n = len(block.nodes)
        inputs = [columns(stage, block.nodes), columns(node_par, block.nodes), zp, zv,
                  columns(stage, block.partners), columns(node_par, block.partners)]
        if block.row_offset is not None:
            jac = ca.jacobian(residual, v)
            r_loc, c_loc = (np.array(a, dtype=np.int64) for a in jac.sparsity().get_triplet())
            if len(r_loc):
                fun = ca.Function(f"{block.name}_jac", args, [jac.nz[:]])
                jac_vals.append(ca.vec(fun.map(n)(*inputs)))
                jac_rows.append(block.rows()[:, r_loc].ravel())
                jac_cols.append(_global_columns(layout, block.nodes, block.partners,
                                                c_loc[None, :]).ravel())
            lam = ca.SX.sym("lam", block.m)
            multipliers: ca.MX = ca.reshape(lam_g[block.row_offset:block.row_offset + block.m * n],
                                     block.m, n)
        else:
            lam = ca.SX.sym("lam", 1)
            multipliers = ca.repmat(lam_f, 1, n)
        hess = ca.triu(ca.hessian(ca.dot(lam, residual), v)[0])
        r_loc, c_loc = (np.array(a, dtype=np.int64) for a in hess.sparsity().get_triplet())
        if len(r_loc):
            fun = ca.Function(f"{block.name}_hess", [*args, lam], [hess.nz[:]])
            hes_vals.append(ca.vec(fun.map(n)(*inputs, multipliers)))
            gr = _global_columns(layout, block.nodes, block.partners, r_loc[None, :]).ravel()
            gc = _global_columns(layout, block.nodes, block.partners, c_loc[None, :]).ravel()
            hes_rows.append(np.minimum(gr, gc))
            hes_cols.append(np.maximum(gr, gc))

    jac_sp, jac_sum = _assemble(np.concatenate(jac_rows), np.concatenate(jac_cols),
                                (n_rows, n_vars))
    jac_g = ca.MX(jac_sp, ca.mtimes(jac_sum, ca.vertcat(*jac_vals)))
    hes_sp, hes_sum = _assemble(np.concatenate(hes_rows), np.concatenate(hes_cols),
                                (n_vars, n_vars))
    hess_lag = ca.MX(hes_sp, ca.mtimes(hes_sum, ca.vertcat(*hes_vals)))
    return {
        "jac_g": ca.Function("nlp_jac_g", [w, p], [g, jac_g], ["x", "p"], ["g", "jac_g_x"]),
        "hess_lag": ca.Function("nlp_hess_l", [w, p, lam_f, lam_g], [hess_lag],
                                ["x", "p", "lam_f", "lam_g"], ["triu_hess_gamma_x_x"]),
    }

