"""A primal-dual interior-point method for NLPs whose rows each read one window of variables.

The problems it takes: minimise ``sum_k f_k(y_k)`` subject to ``lb_k <= r_k(y_k) <= ub_k`` at
nodes ``k = 0 .. N-1`` and a few linear equalities ``A y = b``, where ``y_k`` is the window
``y[k nb : k nb + L]`` of the variable vector (``L = WINDOW nb``): node k's window overlaps
its neighbours'. The gait NLP in B-spline form (:mod:`optgait.nlp.banded`) is of this kind.

Every Newton matrix ``H + J^T Sigma J`` is then banded with half-bandwidth ``L - 1`` and is
assembled by strided additions: O(N) work with a small constant, where a general sparse
LDL^T (Ipopt with MUMPS) spends most of its time. It is factorised by LAPACK's banded
Cholesky (``pbtrf``), or, when the problem names stiff rows (terms so heavy that the matrix
is too ill-conditioned for any factorisation of it, the jerk on fine grids), by banded LU
(``gbtrf``) of the matrix augmented by those rows (:class:`_AugmentedFactor`). The linear
equalities enter through a Schur complement of size ``len(b)``.

Every row is one-sided, ``c = sign (r - bound) >= 0``. The method is Mehrotra's
predictor-corrector on the slack form ``c(y) = s``, ``s >= 0``, with

- Hessian regularisation grown by factors of 8 from the last successful value, as in
  Ipopt's inertia correction, until the Cholesky factorisation succeeds or (LU, which shows
  no inertia) the curvature along the Newton step is positive;
- the centring target held at the constraint violation while the rows are far from met;
- the fraction-to-the-boundary rule on slacks and multipliers, separate primal and dual
  steps, and no line search: a backtracking search on an l1 merit function, tried on the
  seed 002 walk, cut the steps so much that it needed 300 iterations where full steps needed
  about 45 (an earlier version; now about 20);
- a convergence test in the spirit of Ipopt's (constraint violation, complementarity, each
  below ``tol``) with stationarity measured as the Newton decrement, which does not depend
  on the coordinates, plus a bound on the total complementarity (see :func:`solve`).

Problems it cannot solve are reported in ``Result.status``; Ipopt remains the general path.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np
import scipy.linalg as sla
from numpy.typing import NDArray

Array = NDArray[np.float64]

WINDOW = 4
"""Blocks of ``nb`` variables in one node's window."""

SLACK_FLOOR = 0.1
"""Initial slacks are at least this: rows violated or nearly active at the initial guess
start inside (a floor of 0.01 left the first steps cut to a few per cent by the
fraction-to-the-boundary rule on the seed 002 walk; 1 never met the tolerance)."""

CENTRING_VIOLATION = 0.05
"""While some row is violated by more than this (m for the distance rows, rad for the hip
angles), the centring target is held at the violation. On the seed 002 walk at 10 ms
(iterations, with an earlier stopping test): never 300+ (stalled), always 54, above 0.01: 22,
above 0.1: 22."""

MU_INIT = 0.01
"""Initial complementarity ``s lam`` of every row (Ipopt's ``mu_init`` is 0.1). Iterations on
the seed 002 walk at 10 and 5 ms, seed 000 and seed 001 at 10 ms and seed 002 at 40 ms: 19,
22, 7, 9, 16 with 0.01; 23, 24, 8, 10, 16 with 0.1; 23, 23, 7, 10, 21 with 1."""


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

    def band(self, upper: Array) -> Array:
        """Upper band storage (LAPACK ``ab``, L rows) of a sum of window matrices.

        The per-window symmetric matrices come as their upper triangles, row by row
        (N, L (L + 1) / 2).
        """
        width = self.width
        out = np.zeros((width, self.n_vars))
        span = self.nb * self.n_nodes
        entry = 0
        for a in range(width):
            for b in range(a, width):
                out[width - 1 - (b - a), b:b + span:self.nb] += upper[:, entry]
                entry += 1
        return out


@dataclass(frozen=True)
class Evaluation:
    """Node values and derivatives at one point.

    For multipliers ``lam`` and weights ``sigma`` on the rows, both (N, M).
    """

    f: Array
    """Node costs (N,)."""
    r: Array
    """Node rows (N, M)."""
    jac: Array
    """Row Jacobians (N, M, L)."""
    grad_lagrangian: Array
    """``grad f_k - J_k^T lam_k`` (N, L)."""
    newton: Array
    """``hess(f_k - lam_k . r_k) + J_k^T diag(sigma_k) J_k``, its upper triangle row by row
    (N, L (L + 1) / 2)."""


class Evaluator(Protocol):
    """The node functions of a :class:`WindowProblem`."""

    def values(self, windows: Array) -> tuple[Array, Array]:
        """Node costs (N,) and rows (N, M) at the windows (N, L)."""
        ...

    def derivatives(self, windows: Array, lam: Array, sigma: Array) -> Evaluation:
        """Everything :class:`Evaluation` holds at the windows."""
        ...


@dataclass
class WindowProblem:
    """A problem for :func:`solve`: ``sign (r - bound) >= 0`` where ``active``."""

    structure: WindowStructure
    sign: Array
    """+1 for a lower bound, -1 for an upper bound, 0 where the node has no such row (N, M)."""
    bound: Array
    """The bound (N, M); 0 where inactive."""
    evaluator: Evaluator
    eq_matrix: Array
    """Linear equalities ``A`` (me, n)."""
    eq_rhs: Array
    """``b`` (me,)."""
    fixed: NDArray[np.int_] = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    """Variables that no node reads (held at their initial value)."""
    stiff: Array = field(default_factory=lambda: np.zeros((0, 0)))
    """Stiff rows ``S`` (p, L), the same at every node, whose weighted squares
    ``w_k (S y_k)^2 / 2`` belong to the cost but not to ``Evaluation.newton``: the solver
    factorises them in augmented form (:class:`_AugmentedFactor`, banded LU). Without them
    (p = 0) ``K`` is factorised by banded Cholesky (:class:`_CholeskyFactor`), about ten
    times faster, which suits a well-conditioned ``K``."""
    stiff_weight: Array = field(default_factory=lambda: np.zeros((0, 0)))
    """``w_k`` (N, p)."""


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
    lam: Array
    """Multipliers of the one-sided rows (N, M), >= 0 (0 where inactive)."""
    nu: Array
    """Multipliers of ``A y = b``."""
    objective: float
    status: str
    """``Solve_Succeeded`` or the reason it stopped."""
    iterations: int
    error: float
    """Optimality error at the last iterate."""


class _Equalities:
    """``[K A^T; A 0]`` solved from a factorised ``K`` through the Schur complement of ``A``.

    Subclasses factorise ``K`` and provide ``_solve_k``; ``schur_factor`` and
    ``schur_solve`` factorise and solve the small Schur complement ``A K^-1 A^T``.
    """

    eq: Array

    def _solve_k(self, rhs: Array) -> Array:
        raise NotImplementedError

    def _factor_equalities(self, eq: Array, schur_factor: Callable[[Array], Any],
                           schur_solve: Callable[[Any, Array], Array]) -> None:
        self.eq = eq
        self._schur_solve = schur_solve
        if len(eq):
            self.k_inv_at = self._solve_k(eq.T)
            self.schur = schur_factor(eq @ self.k_inv_at)

    def solve(self, rhs: Array, eq_rhs: Array) -> tuple[Array, Array]:
        """``[K A^T; A 0] [dy; dnu] = [rhs; eq_rhs]``."""
        dy = self._solve_k(rhs)
        if not len(self.eq):
            return dy, np.zeros(0)
        dnu = self._schur_solve(self.schur, self.eq @ dy - eq_rhs)
        return dy - self.k_inv_at @ dnu, dnu


class _CholeskyFactor(_Equalities):
    """Banded Cholesky of ``K`` (Jacobi-scaled) and the Schur complement of the equalities."""

    def __init__(self, st: WindowStructure, upper: Array, diagonal: Array, eq: Array) -> None:
        band = st.band(upper)
        band[-1] += diagonal
        width = band.shape[0]
        # Scaled to a unit diagonal first: the diagonal spans many decades (barrier terms of
        # nearly active rows against the rest), which the factorisation tolerates badly.
        self.d = 1.0 / np.sqrt(np.maximum(band[-1], 1e-300))
        for k in range(width):
            off = width - 1 - k
            band[k, off:] *= self.d[: len(self.d) - off] * self.d[off:]
        self.chol = sla.cholesky_banded(band, lower=False, check_finite=False)
        self._factor_equalities(eq, sla.cho_factor, sla.cho_solve)

    def _solve_k(self, rhs: Array) -> Array:
        d = self.d.reshape((-1,) + (1,) * (rhs.ndim - 1))
        return d * sla.cho_solve_banded((self.chol, False), d * rhs, check_finite=False)


class _AugmentedFactor(_Equalities):
    """LU factors of the Newton matrix augmented by the stiff rows, with the equalities.

    The equalities enter by their Schur complement.

    ``K = sum_k K_k + sum_k S^T diag(w_k) S`` is factorised in the augmented form
    ``[[K0, S^T], [S, -I]]`` with ``S`` scaled by ``sqrt(w_k)``, each block's auxiliary
    variables after its own variables, so the band stays narrow. For the gait the stiff rows
    are the jerk's: their weight 2 w_jerk h / h^6 makes the reduced matrix ``K`` as
    ill-conditioned as 1e17 on a 1 ms grid, beyond any factorisation in double precision,
    while the augmented matrix stays as well conditioned as Ipopt's KKT matrix. LAPACK's banded
    LU with partial pivoting (``gbtrf``) takes it.
    """

    def __init__(self, st: WindowStructure, upper: Array, diagonal: Array, stiff: Array,
                 weight: Array, eq: Array) -> None:
        nb, width, n_nodes = st.nb, st.width, st.n_nodes
        p = stiff.shape[0]
        block = nb + p
        n_blocks = n_nodes + WINDOW - 1
        size = n_blocks * block
        # The widest coupling: a window's first and last variable, 3 blocks and nb - 1 apart
        # (an auxiliary sits inside its own window's span).
        self.kl = self.ku = (WINDOW - 1) * block + nb - 1
        kl, ku = self.kl, self.ku
        ab = np.zeros((2 * kl + ku + 1, size))
        blocks = np.arange(st.n_vars) // nb
        self.position = blocks * block + np.arange(st.n_vars) % nb
        # Symmetric diagonal scaling to a unit diagonal of K: the barrier terms of nearly
        # active rows reach 1e12 beside entries of order 1, which partial pivoting alone
        # resolves badly (the dual residual stalled at 3e-2 instead of 2e-7 at 10 ms).
        rows_u, cols_u = np.triu_indices(width)
        local_diag = upper[:, rows_u == cols_u]
        if p:
            local_diag = local_diag + weight @ stiff**2
        k_diag = st.scatter(local_diag) + diagonal
        self.scale = np.ones(size)
        self.scale[self.position] = 1.0 / np.sqrt(np.maximum(np.abs(k_diag), 1e-300))
        sc = self.scale

        def add(i0: int, j0: int, values: Array | float) -> None:
            """``A[i0 + k block, j0 + k block] += values[k]`` for every node k (scaled)."""
            step = slice(None, block * n_nodes, block)
            ab[kl + ku + i0 - j0, j0:j0 + block * n_nodes:block] += (
                values * sc[i0:][step] * sc[j0:][step])

        def base(a: int) -> int:
            return (a // nb) * block + a % nb

        entry = 0
        for a in range(width):
            for b in range(a, width):
                add(base(a), base(b), upper[:, entry])
                if a != b:
                    add(base(b), base(a), upper[:, entry])
                entry += 1
        scale = np.sqrt(weight)
        for q in range(p):
            for col in np.flatnonzero(stiff[q]).tolist():
                add(nb + q, base(col), stiff[q, col] * scale[:, q])
                add(base(col), nb + q, stiff[q, col] * scale[:, q])
            add(nb + q, nb + q, -1.0)
        ab[kl + ku, self.position] += diagonal * sc[self.position] ** 2
        for j in range(n_nodes, n_blocks):  # auxiliaries of blocks that start no node
            ab[kl + ku, j * block + nb:(j + 1) * block] = 1.0
        self.lu, self.piv, info = sla.lapack.dgbtrf(ab, kl, ku, overwrite_ab=True)
        if info != 0:
            raise np.linalg.LinAlgError(f"singular Newton matrix (gbtrf info {info})")
        self.size = size
        self._factor_equalities(eq, sla.lu_factor, sla.lu_solve)

    def _solve_k(self, rhs: Array) -> Array:
        full = np.zeros((self.size, *rhs.shape[1:]))
        scale = self.scale.reshape((-1,) + (1,) * (rhs.ndim - 1))
        full[self.position] = rhs
        x, _ = sla.lapack.dgbtrs(self.lu, self.kl, self.ku,
                                 (scale * full).reshape(self.size, -1), self.piv)
        return (scale * np.asarray(x).reshape(full.shape))[self.position]


def _curvature(st: WindowStructure, upper: Array, diagonal: Array, stiff: Array,
               weight: Array, dy: Array) -> float:
    """``dy^T K dy`` from the node blocks (the inertia-free test of Chiang and Zavala)."""
    windows = st.gather(dy)
    rows, cols = np.triu_indices(st.width)
    twice = np.where(rows == cols, 1.0, 2.0)
    value = float(np.sum(upper * windows[:, rows] * windows[:, cols] * twice))
    if stiff.shape[0]:
        value += float(np.sum(weight * (windows @ stiff.T) ** 2))
    return value + float(np.sum(diagonal * dy**2))


Factor = _CholeskyFactor | _AugmentedFactor


def _regularised_factor(st: WindowStructure, problem: WindowProblem, ev: Evaluation,
                        diagonal: Array, delta: float, rd: Array,
                        re: Array) -> tuple[Factor | None, float, Array]:
    """The Newton matrix factorised and regularised until it is positive definite.

    ``trial`` I is added to ``diagonal`` (Ipopt's inertia correction) until the Cholesky
    factorisation succeeds, or, in the augmented form, the curvature along the step
    ``probe = -K^-1 rd`` is positive (the
    inertia-free test of Chiang and Zavala, since an LU factorisation shows no inertia).
    """
    trial = delta
    probe = np.zeros(st.n_vars)
    augmented = problem.stiff.shape[0] > 0
    for _ in range(40):
        factor: Factor | None
        try:
            if augmented:
                factor = _AugmentedFactor(st, ev.newton, diagonal + trial, problem.stiff,
                                          problem.stiff_weight, problem.eq_matrix)
            else:
                factor = _CholeskyFactor(st, ev.newton, diagonal + trial, problem.eq_matrix)
        except np.linalg.LinAlgError:
            factor = None
        if factor is not None:
            probe = factor.solve(-rd, -re)[0]
            if not augmented or not probe.any() or _curvature(
                    st, ev.newton, diagonal + trial, problem.stiff, problem.stiff_weight,
                    probe) > 1e-12 * float(probe @ probe):
                return factor, trial, probe
        trial = 1e-4 if trial == 0.0 else 8.0 * trial
    return None, trial, probe


def _max_step(value: Array, step: Array, tau: float) -> float:
    """Largest alpha <= 1 with value + alpha step >= (1 - tau) value (value > 0)."""
    neg = step < 0.0
    if not neg.any():
        return 1.0
    return float(min(1.0, np.min(-tau * value[neg] / step[neg])))


@dataclass(frozen=True)
class _Rows:
    """The active one-sided rows among the (N, M) node rows."""

    active: NDArray[np.bool_]
    sign: Array
    """Sign of each active row."""
    bound: Array

    def values(self, r: Array) -> Array:
        """``c = sign (r - bound)`` of the active rows."""
        return self.sign * (r[self.active] - self.bound)

    def place(self, values: Array) -> Array:
        """Active-row values to the (N, M) layout, zero elsewhere."""
        out = np.zeros(self.active.shape)
        out[self.active] = values
        return out

    def spread(self, values: Array) -> Array:
        """Active-row values to the (N, M) layout, signed (the rows' derivative factor)."""
        return self.place(self.sign * values)

    def jt(self, weights: Array, jac: Array) -> Array:
        """``sum_i w_i grad c_i`` per node: (N, L)."""
        return (self.spread(weights)[:, None, :] @ jac)[:, 0, :]


@dataclass(frozen=True)
class _Newton:
    """One iteration's linearisation: residuals and the factorised Newton matrix."""

    st: WindowStructure
    rows: _Rows
    factor: Factor
    jac: Array
    rd: Array
    """Gradient of the Lagrangian."""
    rp: Array
    """``c - s``."""
    re: Array
    """``A y - b``."""
    s: Array
    lam: Array
    fixed: NDArray[np.int_]

    def direction(self, rc: Array) -> tuple[Array, Array, Array, Array]:
        """Steps of y, nu, s and lam for the complementarity residual ``rc``.

        The predictor's residual is ``s lam``.
        """
        st, s, lam = self.st, self.s, self.lam
        rhs = -self.rd - st.scatter(self.rows.jt((rc + lam * self.rp) / s, self.jac))
        rhs[self.fixed] = 0.0
        dy, dnu = self.factor.solve(rhs, -self.re)
        dc = (self.jac @ st.gather(dy)[:, :, None])[:, :, 0]
        ds = self.rows.sign * dc[self.rows.active] + self.rp
        return dy, dnu, ds, -(rc + lam * ds) / s


def solve(problem: WindowProblem, y0: Array, options: Options | None = None) -> Result:
    """Minimise ``problem`` from ``y0``."""
    opts = options or Options()
    start = time.perf_counter()
    st = problem.structure
    active = problem.sign != 0.0
    rows = _Rows(active, problem.sign[active], problem.bound[active])
    m = int(active.sum())
    A, b = problem.eq_matrix, problem.eq_rhs
    fixed = problem.fixed
    evaluator = problem.evaluator
    fixed_diagonal = np.zeros(st.n_vars)  # unit diagonal of the variables no node reads
    fixed_diagonal[fixed] = 1.0

    y = np.array(y0, float)
    _, r0 = evaluator.values(st.gather(y))
    s = np.maximum(rows.values(r0), SLACK_FLOOR)
    lam = MU_INIT / s
    nu = np.zeros(len(b))
    delta = 0.0
    status, it, err = "Maximum_Iterations_Exceeded", 0, math.inf
    objective = math.nan

    for it in range(opts.max_iter + 1):
        Y = st.gather(y)
        ev = evaluator.derivatives(Y, rows.spread(lam), rows.place(lam / s))
        objective = float(ev.f.sum())
        c = rows.values(ev.r)
        rd = st.scatter(ev.grad_lagrangian) + A.T @ nu
        rd[fixed] = 0.0
        rp = c - s
        re = A @ y - b
        comp = s * lam
        mu = float(comp.sum() / max(m, 1))
        scale_d = max(1.0, (lam.sum() + np.abs(nu).sum()) / max(m + len(b), 1) / 100.0)
        viol = float(max(np.max(np.abs(rp), initial=0.0), np.max(np.abs(re), initial=0.0)))
        bound_viol = float(np.max(-c, initial=0.0))
        if time.perf_counter() - start > opts.max_wall_time:
            status = "Maximum_WallTime_Exceeded"
            break

        factor, trial, probe = _regularised_factor(st, problem, ev, fixed_diagonal, delta, rd,
                                                   re)
        if factor is None:
            status = "Error_In_Step_Computation"
            break
        delta = trial / 3.0 if trial > 1e-20 else 0.0
        newton = _Newton(st, rows, factor, ev.jac, rd, rp, re, s, lam, fixed)
        # Predictor (affine scaling) step, then Mehrotra's centring and corrector.
        _, _, ds, dl = newton.direction(comp)
        # Stationarity as the Newton decrement rd^T K^-1 rd: the objective decrease a
        # Newton step on the Lagrangian promises. Unlike |rd|, it does not depend on the
        # coordinates: in control points the gradient sums terms of order 1/h^3 whose
        # rounding alone leaves |rd| far above any useful tolerance on fine grids. Its
        # blind spot: the barrier metric weighs a nearly active row's multiplier error by
        # s / lam, so the multipliers of such rows are less certain than the primal point.
        # Bounding the predictor's multiplier step as well was tried and never converged
        # below 2 ms: for rows with s near 1e-13 that step is rounding noise.
        decrement = max(float(-rd @ probe), 0.0)
        scale_f = max(1.0, abs(objective))
        err = max(decrement / scale_f, viol, float(np.max(comp, initial=0.0)) / scale_d)
        if opts.print_level:
            print(f"{it:4d} f={objective:.10e} decrement={decrement:.2e} inf_pr={viol:.2e} "
                  f"mu={mu:.2e} delta={delta:.1e}")
        # The objective's distance to the optimum is about the total complementarity (the
        # duality gap of the convex part) plus half the decrement: bound both, as Ipopt's
        # superlinear decrease of mu does implicitly.
        if (err <= opts.tol and bound_viol <= opts.constr_viol_tol
                and float(comp.sum()) <= 10.0 * opts.tol * scale_f):
            status = "Solve_Succeeded"
            break
        if it == opts.max_iter:
            break
        a_p, a_d = _max_step(s, ds, 1.0), _max_step(lam, dl, 1.0)
        mu_aff = float(((s + a_p * ds) * (lam + a_d * dl)).sum() / max(m, 1))
        target = min(1.0, (mu_aff / mu) ** 3) * mu if mu > 0 else 0.0
        # Mehrotra's rule alone drives mu to zero while the nonlinear rows are still far from
        # feasible, and the iterates then creep along the boundary: keep the target at the
        # constraint violation while it is large.
        if viol > CENTRING_VIOLATION:
            target = max(target, min(mu, viol))
        # No lower than a tenth of the complementarity the stopping test needs (Ipopt's
        # mu_min): per row below tol scale_d, in all below 10 tol max(1, |f|).
        target = max(target, 0.1 * opts.tol * min(scale_d, scale_f / max(m, 1)))
        dy, dnu, ds, dl = newton.direction(comp + ds * dl - target)
        tau = max(0.99, 1.0 - mu)
        a_p, a_d = _max_step(s, ds, tau), _max_step(lam, dl, tau)
        y = y + a_p * dy
        s = np.maximum(s + a_p * ds, 1e-20)

        lam = np.maximum(lam + a_d * dl, 1e-20)
        nu = nu + a_d * dnu

    return Result(y=y, lam=rows.place(lam), nu=nu, objective=objective, status=status,
                  iterations=it, error=err)
