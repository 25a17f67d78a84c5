"""A primal-dual interior-point method for NLPs whose rows each read one window of variables.

The problems it takes: minimise ``sum_k f_k(y_k)`` subject to ``lb_k <= r_k(y_k) <= ub_k`` at
nodes ``k = 0 .. N-1`` and a few linear equalities ``A y = b``, where ``y_k`` is the window
``y[k nb : k nb + L]`` of the variable vector (``L = WINDOW nb``): node k's window overlaps
its neighbours'. The gait NLP in B-spline form (:mod:`optgait.nlp.banded`) is of this kind.

Every Newton matrix ``H + J^T Sigma J`` is then banded with half-bandwidth ``L - 1`` and is
assembled by strided additions and factorised by LAPACK's banded Cholesky (``pbtrf``):
O(N) work with a small constant, where a general sparse LDL^T (Ipopt with MUMPS) spends most
of its time. The linear equalities enter through a Schur complement of size ``len(b)``.

The method is Mehrotra's predictor-corrector on the slack form ``r - lb = s_l``,
``ub - r = s_u``, ``s >= 0``, with

- Hessian regularisation when the Cholesky factorisation fails (a nonconvex iterate), grown
  by factors of 8 from the last successful value as in Ipopt's inertia correction;
- the centring target held at the constraint violation while the rows are violated;
- the fraction-to-the-boundary rule on slacks and multipliers, separate primal and dual
  steps, and no line search: a backtracking search on an l1 merit function, tried on the
  seed 002 walk, cut the steps so much that it needed 300 iterations where full steps need
  about 45;
- Ipopt's convergence test (dual infeasibility, constraint violation and complementarity
  below ``tol``), with the dual infeasibility relative to the size of the terms it sums and
  the total complementarity bounded as well (see :func:`solve`).

Problems it cannot solve are reported in ``Result.status``; Ipopt remains the general path.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg as sla
from numpy.typing import NDArray

Array = NDArray[np.float64]
Bool = NDArray[np.bool_]

WINDOW = 4
"""Blocks of ``nb`` variables in one node's window."""

SLACK_FLOOR = 0.1
"""Initial slacks are at least this: rows violated or nearly active at the initial guess
start inside (a floor of 0.01 left the first steps cut to a few per cent by the
fraction-to-the-boundary rule on the seed 002 walk; 1 never met the tolerance)."""

CENTRING_VIOLATION = 0.05
"""While some row is violated by more than this (m for the distance rows, rad for the hip
angles), the centring target is held at the violation. On the seed 002 walk at 10 ms
(iterations): never 300+ (stalled), always 54, above 0.01: 22, above 0.1: 22."""

MU_INIT = 0.1
"""Initial complementarity ``s lam`` of every row (Ipopt's ``mu_init``)."""


@dataclass(frozen=True)
class WindowStructure:
    """How the nodes' windows sit in the variable vector."""

    n_nodes: int
    nb: int
    """Variables per block; node k's window is blocks k .. k + WINDOW - 1."""

    @property
    def width(self) -> int:
        """Variables in one window (L)."""
        return WINDOW * self.nb

    @property
    def n_vars(self) -> int:
        """Length of the variable vector."""
        return (self.n_nodes + WINDOW - 1) * self.nb

    def gather(self, y: Array) -> Array:
        """The (N, L) windows of ``y`` (a copy)."""
        view = np.lib.stride_tricks.sliding_window_view(y, self.width)
        return np.ascontiguousarray(view[:: self.nb][: self.n_nodes])

    def scatter(self, local: Array) -> Array:
        """The sum of per-window vectors (N, L) placed in the variable vector."""
        out = np.zeros(self.n_vars)
        span = self.nb * self.n_nodes
        for a in range(self.width):
            out[a:a + span:self.nb] += local[:, a]
        return out

    def band(self, local: Array) -> Array:
        """Upper band storage (LAPACK ``ab``, L rows) of the sum of per-window matrices."""
        width = self.width
        out = np.zeros((width, self.n_vars))
        span = self.nb * self.n_nodes
        for a in range(width):
            for b in range(a, width):
                out[width - 1 - (b - a), b:b + span:self.nb] += local[:, a, b]
        return out


@dataclass(frozen=True)
class Evaluation:
    """Node values and (optionally) derivatives at one point."""

    f: Array
    """Node costs (N,)."""
    r: Array
    """Node rows (N, M)."""
    grad: Array | None = None
    """Cost gradients (N, L)."""
    jac: Array | None = None
    """Row Jacobians (N, M, L)."""
    hess: Array | None = None
    """Hessians of the Lagrangian ``f_k - lam_k . r_k`` (N, L, L)."""


@dataclass
class WindowProblem:
    """A problem for :func:`solve`."""

    structure: WindowStructure
    lb: Array
    """Row lower bounds (N, M); -inf where none."""
    ub: Array
    """Row upper bounds (N, M); +inf where none."""
    evaluate: Callable[[Array, Array | None], Evaluation]
    """``evaluate(windows, lam)``: values, and derivatives when ``lam`` (N, M) is given."""
    eq_matrix: Array
    """Linear equalities ``A`` (me, n)."""
    eq_rhs: Array
    """``b`` (me,)."""
    fixed: NDArray[np.int_] = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    """Variables that no node reads (held at their initial value)."""


@dataclass(frozen=True)
class Options:
    """Stopping rules."""

    tol: float = 1e-7
    constr_viol_tol: float = 1e-7
    max_iter: int = 300
    max_wall_time: float = 600.0
    print_level: int = 0


@dataclass(frozen=True)
class Result:
    """What the method returned."""

    y: Array
    lam_lower: Array
    """Multipliers of the lower bounds (N, M), >= 0."""
    lam_upper: Array
    """Multipliers of the upper bounds (N, M), >= 0."""
    nu: Array
    """Multipliers of ``A y = b``."""
    objective: float
    status: str
    """``Solve_Succeeded`` or the reason it stopped."""
    iterations: int
    error: float
    """Scaled optimality error at the last iterate."""


class _Factor:
    """Banded Cholesky of the Newton matrix with the Schur complement of the equalities."""

    def __init__(self, band: Array, eq: Array) -> None:
        self.chol = sla.cholesky_banded(band, lower=False, check_finite=False)
        self.eq = eq
        if len(eq):
            self.k_inv_at = sla.cho_solve_banded((self.chol, False), eq.T, check_finite=False)
            self.schur = sla.cho_factor(eq @ self.k_inv_at)

    def solve(self, rhs: Array, eq_rhs: Array) -> tuple[Array, Array]:
        """``[K A^T; A 0] [dy; dnu] = [rhs; eq_rhs]``."""
        dy = sla.cho_solve_banded((self.chol, False), rhs, check_finite=False)
        if not len(self.eq):
            return dy, np.zeros(0)
        dnu = sla.cho_solve(self.schur, self.eq @ dy - eq_rhs)
        return dy - self.k_inv_at @ dnu, dnu


def _rows_t(weights: Array, jac: Array) -> Array:
    """Per node ``J_k^T w_k``: (N, M) weights and (N, M, L) Jacobians to (N, L)."""
    return (weights[:, None, :] @ jac)[:, 0, :]


def _max_step(value: Array, step: Array, mask: Bool, tau: float) -> float:
    """Largest alpha <= 1 with value + alpha step >= (1 - tau) value on ``mask``."""
    neg = mask & (step < 0.0)
    if not neg.any():
        return 1.0
    return float(min(1.0, np.min(-tau * value[neg] / step[neg])))


def solve(problem: WindowProblem, y0: Array, options: Options | None = None) -> Result:
    """Minimise ``problem`` from ``y0``."""
    opts = options or Options()
    start = time.perf_counter()
    st = problem.structure
    lb, ub = problem.lb, problem.ub
    has_l, has_u = np.isfinite(lb), np.isfinite(ub)
    lbz, ubz = np.where(has_l, lb, 0.0), np.where(has_u, ub, 0.0)
    m = int(has_l.sum() + has_u.sum())
    A, b = problem.eq_matrix, problem.eq_rhs
    diag_fixed = np.zeros(st.n_vars)
    diag_fixed[problem.fixed] = 1.0

    y = np.array(y0, float)
    ev = problem.evaluate(st.gather(y), None)
    c_l, c_u = ev.r - lbz, ubz - ev.r
    s_l = np.where(has_l, np.maximum(c_l, SLACK_FLOOR), 1.0)
    s_u = np.where(has_u, np.maximum(c_u, SLACK_FLOOR), 1.0)
    lam_l = np.where(has_l, MU_INIT / s_l, 0.0)
    lam_u = np.where(has_u, MU_INIT / s_u, 0.0)
    nu = np.zeros(len(b))
    delta = 0.0
    status, it, err = "Maximum_Iterations_Exceeded", 0, math.inf

    for it in range(opts.max_iter + 1):
        Y = st.gather(y)
        ev = problem.evaluate(Y, lam_l - lam_u)
        assert ev.grad is not None and ev.jac is not None and ev.hess is not None
        J = ev.jac
        lam = lam_l - lam_u
        rd = st.scatter(ev.grad - _rows_t(lam, J)) + A.T @ nu
        rd[problem.fixed] = 0.0
        rp_l = np.where(has_l, ev.r - lbz - s_l, 0.0)
        rp_u = np.where(has_u, ubz - ev.r - s_u, 0.0)
        re = A @ y - b
        comp = np.where(has_l, s_l * lam_l, 0.0) + np.where(has_u, s_u * lam_u, 0.0)
        mu = float(comp.sum() / max(m, 1))
        s_max = 100.0
        scale_d = max(s_max, (np.abs(lam_l).sum() + np.abs(lam_u).sum() + np.abs(nu).sum())
                      / max(m + len(b), 1)) / s_max
        viol = float(max(np.max(np.abs(rp_l), initial=0.0), np.max(np.abs(rp_u), initial=0.0),
                         np.max(np.abs(re), initial=0.0)))
        bound_viol = float(max(np.max(np.where(has_l, lbz - ev.r, 0.0), initial=0.0),
                               np.max(np.where(has_u, ev.r - ubz, 0.0), initial=0.0)))
        # Stationarity relative to the size of the terms that cancel in it: in control-point
        # coordinates the gradient sums terms of order 1/h^3, whose rounding alone leaves an
        # absolute residual far above any useful tolerance on fine grids.
        magnitude = st.scatter(np.abs(ev.grad)
                               + _rows_t(np.abs(lam), np.abs(J))
                               + (np.abs(ev.hess) @ np.abs(Y)[:, :, None])[:, :, 0])
        dual = float(np.max(np.abs(rd) / (1.0 + magnitude)))
        err = max(dual / scale_d, viol,
                  float(np.max(comp, initial=0.0)) / scale_d)
        if opts.print_level:
            print(f"{it:4d} f={ev.f.sum():.8e} inf_du={np.max(np.abs(rd)):.2e} "
                  f"inf_pr={viol:.2e} mu={mu:.2e} delta={delta:.1e} dual={dual:.1e} "
                  f"sd={scale_d:.1e} comp={np.max(comp):.1e} bviol={bound_viol:.1e}")
        # The objective's distance to the optimum is about the total complementarity
        # (the duality gap of the convex part): bound it too, as Ipopt's superlinear decrease
        # of mu does implicitly.
        gap = float(comp.sum())
        if (err <= opts.tol and bound_viol <= opts.constr_viol_tol
                and gap <= 10.0 * opts.tol * max(1.0, abs(float(ev.f.sum())))):
            status = "Solve_Succeeded"
            break
        if it == opts.max_iter:
            break
        if time.perf_counter() - start > opts.max_wall_time:
            status = "Maximum_WallTime_Exceeded"
            break

        sig = np.where(has_l, lam_l / s_l, 0.0) + np.where(has_u, lam_u / s_u, 0.0)
        JS = J * sig[:, :, None]
        local = ev.hess + JS.transpose(0, 2, 1) @ J
        band = st.band(local)
        band[-1] += diag_fixed
        factor = None
        trial = delta
        for _ in range(40):
            try:
                shifted = band.copy()
                shifted[-1] += trial
                factor = _Factor(shifted, A)
                break
            except (np.linalg.LinAlgError, sla.LinAlgError):
                trial = 1e-4 if trial == 0.0 else 8.0 * trial
        if factor is None:
            status = "Search_Direction_Becomes_Too_Small"
            break
        delta = trial / 3.0 if trial > 0.0 else 0.0

        def direction(rc_l: Array, rc_u: Array, fac: _Factor = factor) -> tuple[Array, ...]:
            t_l = np.where(has_l, (rc_l + lam_l * rp_l) / s_l, 0.0)
            t_u = np.where(has_u, (rc_u + lam_u * rp_u) / s_u, 0.0)
            rhs = -rd - st.scatter(_rows_t(t_l - t_u, J))
            rhs[problem.fixed] = 0.0
            dy, dnu = fac.solve(rhs, -re)
            jdy = (J @ st.gather(dy)[:, :, None])[:, :, 0]
            ds_l = np.where(has_l, jdy + rp_l, 0.0)
            ds_u = np.where(has_u, -jdy + rp_u, 0.0)
            dl_l = np.where(has_l, -(rc_l + lam_l * ds_l) / s_l, 0.0)
            dl_u = np.where(has_u, -(rc_u + lam_u * ds_u) / s_u, 0.0)
            return dy, dnu, ds_l, ds_u, dl_l, dl_u

        # Predictor (affine scaling) step, then Mehrotra's centring and corrector.
        aff = direction(np.where(has_l, s_l * lam_l, 0.0), np.where(has_u, s_u * lam_u, 0.0))
        _, _, ds_l, ds_u, dl_l, dl_u = aff
        a_p = min(_max_step(s_l, ds_l, has_l, 1.0), _max_step(s_u, ds_u, has_u, 1.0))
        a_d = min(_max_step(lam_l, dl_l, has_l, 1.0), _max_step(lam_u, dl_u, has_u, 1.0))
        mu_aff = float((np.where(has_l, (s_l + a_p * ds_l) * (lam_l + a_d * dl_l), 0.0).sum()
                        + np.where(has_u, (s_u + a_p * ds_u) * (lam_u + a_d * dl_u), 0.0).sum())
                       / max(m, 1))
        centring = min(1.0, (mu_aff / mu) ** 3) if mu > 0 else 0.0
        target = centring * mu
        # Mehrotra's rule alone drives mu to zero while the nonlinear rows are still far from
        # feasible, and the iterates then creep along the boundary: keep the target at the
        # constraint violation while it is large.
        if viol > CENTRING_VIOLATION:
            target = max(target, min(mu, viol))
        rc_l = np.where(has_l, s_l * lam_l + ds_l * dl_l - target, 0.0)
        rc_u = np.where(has_u, s_u * lam_u + ds_u * dl_u - target, 0.0)
        dy, dnu, ds_l, ds_u, dl_l, dl_u = direction(rc_l, rc_u)
        tau = max(0.99, 1.0 - mu)
        a_p = min(_max_step(s_l, ds_l, has_l, tau), _max_step(s_u, ds_u, has_u, tau))
        a_d = min(_max_step(lam_l, dl_l, has_l, tau), _max_step(lam_u, dl_u, has_u, tau))

        if opts.print_level > 1:
            print(f"     a_p={a_p:.3e} a_d={a_d:.3e} centring={centring:.2e}")
        y = y + a_p * dy
        s_l = np.where(has_l, np.maximum(s_l + a_p * ds_l, 1e-20), 1.0)
        s_u = np.where(has_u, np.maximum(s_u + a_p * ds_u, 1e-20), 1.0)

        lam_l = np.where(has_l, np.maximum(lam_l + a_d * dl_l, 1e-20), 0.0)
        lam_u = np.where(has_u, np.maximum(lam_u + a_d * dl_u, 1e-20), 0.0)
        nu = nu + a_d * dnu

    final = problem.evaluate(st.gather(y), None)
    return Result(y=y, lam_lower=lam_l, lam_upper=lam_u, nu=nu,
                  objective=float(final.f.sum()), status=status, iterations=it, error=err)
