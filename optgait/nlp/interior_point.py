"""A primal-dual interior-point method for NLPs whose rows each read one window of variables.

The problems it takes: minimise ``sum_k f_k(y_k)`` subject to ``lb_k <= r_k(y_k) <= ub_k`` at
nodes ``k = 0 .. N-1`` and a few linear equalities ``A y = b``, where ``y_k`` is the window
``y[k nb : k nb + L]`` of the variable vector (``L = WINDOW nb``): node k's window overlaps
its neighbours'. The gait NLP in B-spline form (:mod:`optgait.nlp.banded`) is of this kind.

Every Newton matrix ``H + J^T Sigma J`` is then banded with half-bandwidth ``L - 1`` and is
assembled by strided additions: O(N) work with a small constant, where a general sparse
LDL^T (Ipopt with MUMPS) spends most of its time. It is factorised by a compiled banded
LDL^T (:mod:`optgait.nlp.kernels`; :class:`_FoldedFactor`), or, when the problem names stiff
rows (terms so heavy that the matrix is too ill-conditioned for any factorisation of it, the
jerk on fine grids), the matrix augmented by those rows is (:class:`_AugmentedFactor`).
Without a compiler LAPACK serves: banded Cholesky (``pbtrf``), banded LU (``gbtrf``). Linear
equalities that read only the first or only the last window are eliminated by substitution
(:class:`_Substitution`), the band unchanged; the others enter through a Schur complement of
their number.

Every row is one-sided, ``c = sign (r - bound) >= 0``. The method is Mehrotra's
predictor-corrector on the slack form ``c(y) = s``, ``s >= 0``, with

- Hessian regularisation grown by factors of 8 from the last successful value, as in
  Ipopt's inertia correction, until the Cholesky factorisation succeeds or (augmented form)
  the curvature along the Newton step is positive;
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

from optgait.nlp import kernels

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


LDL_RESIDUAL = 1e-12
"""Largest backward error ``|M x - b| / (|M| |x| + |b|)`` (max norms) of the augmented
LDL^T's first solve before the factorisation is redone by banded LU with partial pivoting.
Without pivoting the multipliers can grow (on the seed 002 walk at 1 ms up to 9e12, at the
last node's block), but the backward errors stayed at 2e-17 to 1e-16 over whole solves,
LU's 1e-17 to 8e-17 (2026-12-13)."""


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
    factorises them in augmented form (:class:`_AugmentedFactor`, banded LDL^T). Without them
    (p = 0) ``K`` is factorised by banded Cholesky (:class:`_FoldedFactor`), which is
    faster and suits a well-conditioned ``K``."""
    stiff_weight: Array = field(default_factory=lambda: np.zeros((0, 0)))
    """``w_k`` (N, p)."""


@dataclass(frozen=True)
class Options:
    """Stopping rules, the barrier path's start, the augmented form's factorisation."""

    tol: float = 1e-7
    constr_viol_tol: float = 1e-7
    max_iter: int = 300
    max_wall_time: float = 600.0
    print_level: int = 0
    slack_floor: float = SLACK_FLOOR
    """Initial slacks are at least this."""
    mu_init: float = MU_INIT
    """Initial complementarity of every row."""
    compiled: bool = True
    """Assemble and factorise the Newton matrices with the compiled kernels
    (:mod:`optgait.nlp.kernels`, banded LDL^T) where a C compiler can build them; False, or
    without a compiler: NumPy and LAPACK (banded Cholesky, or LU for the augmented form)."""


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


class _Buffer:
    """A band buffer that every factorisation of one solve refills.

    A compiled factor reads the buffer in its solves, so only the newest factor may solve:
    ``generation`` counts the fillings, and each factor checks that it is still current.
    """

    band: Array
    generation: int = 0

    def refill(self) -> int:
        """Start a new filling; its generation."""
        self.generation += 1
        return self.generation

    def check(self, generation: int) -> None:
        """Refuse a factor whose buffer was refilled since."""
        if generation != self.generation:
            raise RuntimeError("a banded factor was used after its buffer was refilled")


class _FoldedLayout(_Buffer):
    """Where the node blocks go in the band of ``K`` itself (fixed for one solve)."""

    def __init__(self, st: WindowStructure, ldl: bool) -> None:
        self.st, self.ldl = st, ldl
        rows, cols = np.triu_indices(st.width)
        self.pairs = np.column_stack([rows, cols - rows, np.arange(len(rows))]).astype(np.int64)
        """(column, distance below the diagonal, entry) of node 0's upper triangle."""
        self.band = np.zeros((st.n_vars, st.width))
        """The lower band by columns (``band[c, d] = M[c + d, c]``), the storage of
        :class:`~optgait.nlp.kernels.BandLdl` and, transposed, of LAPACK's lower band."""


class _FoldedFactor(_Equalities):
    """``K`` (Jacobi-scaled) factorised where positive definite, and the equalities' Schur.

    The stiff rows, if any, are folded into the node blocks. By the compiled banded LDL^T
    (:mod:`optgait.nlp.kernels`) with every pivot positive, the Cholesky factorisation in
    other terms (without its square roots; for a positive definite matrix it is as stable as
    Cholesky's), else by LAPACK's banded Cholesky of the same band. The compiled path
    assembles in C as well: on the seed 002 walk at 10 ms it took 0.2 ms per factorisation
    against 0.4 ms (2026-12-13).
    """

    def __init__(self, layout: _FoldedLayout, upper: Array, diagonal: Array,
                 eq: Array) -> None:
        st = layout.st
        self.layout, self.generation = layout, layout.refill()
        band = layout.band
        band[:] = 0.0
        kernels.add_windows(band, layout.pairs, upper, st.nb, layout.ldl)
        band[:, 0] += diagonal
        if not np.all(band[:, 0] > 0.0):
            raise np.linalg.LinAlgError("K is not positive definite (its diagonal)")
        # Scaled to a unit diagonal first: the diagonal spans many decades (barrier terms of
        # nearly active rows against the rest), which the factorisation tolerates badly.
        self.d = 1.0 / np.sqrt(band[:, 0])
        kernels.scale_symmetric(band, self.d, layout.ldl)
        self.ldl: kernels.BandLdl | None = None
        if layout.ldl:
            self.ldl = kernels.BandLdl(band)
            if self.ldl.negative:
                raise np.linalg.LinAlgError("K is not positive definite (a negative pivot)")
        else:  # LAPACK's lower band storage, ab[d, j] = M[j + d, j], is ours transposed
            self.chol = sla.cholesky_banded(band.T, lower=True, check_finite=False)
        self._factor_equalities(eq, sla.cho_factor, sla.cho_solve)

    def _solve_k(self, rhs: Array) -> Array:
        d = self.d.reshape((-1,) + (1,) * (rhs.ndim - 1))
        if self.ldl is not None:
            self.layout.check(self.generation)
            return d * self.ldl.solve(d * rhs)
        return d * sla.cho_solve_banded((self.chol, True), d * rhs, check_finite=False)


class _AugmentedLayout(_Buffer):
    """Where the node blocks and stiff rows go in the augmented band (fixed for one solve).

    Holds the band buffer that every factorisation of the solve fills anew: the lower band
    by columns (``band[c, d] = M[c + d, c]``), the storage of :class:`~optgait.nlp.kernels.
    BandLdl`, and a copy of the matrix for the check of the factorisation's first solve.
    """

    def __init__(self, st: WindowStructure, stiff: Array, weight: Array, ldl: bool) -> None:
        nb, width = st.nb, st.width
        p = stiff.shape[1]
        self.st, self.nb, self.ldl = st, nb, ldl
        self.block = block = nb + p
        self.n_blocks = st.n_nodes + WINDOW - 1
        self.size = self.n_blocks * block
        # The widest coupling: a window's first and last variable, 3 blocks and nb - 1 apart
        # (an auxiliary sits inside its own window's span).
        self.k = (WINDOW - 1) * block + nb - 1
        self.band = np.zeros((self.size, self.k + 1))
        self.matrix = np.zeros((self.size, self.k + 1)) if ldl else np.zeros((0, 0))
        """The matrix as assembled, kept while ``band`` holds its LDL^T factors."""

        def base(a: int) -> int:
            return (a // nb) * block + a % nb

        self.upper_rows, self.upper_cols = np.triu_indices(width)
        self.diagonal_entries = np.flatnonzero(self.upper_rows == self.upper_cols)
        # (column, distance below the diagonal, entry) of node 0's values: a <= b in the
        # window, so the entry sits at (base(b), base(a)) of the lower triangle.
        self.upper_pairs = np.array([(base(a), base(b) - base(a), entry) for entry, (a, b)
                                     in enumerate(zip(self.upper_rows.tolist(),
                                                      self.upper_cols.tolist(), strict=True))],
                                    dtype=np.int64).reshape(-1, 3)
        stiff_pairs = []
        for q in range(p):
            for a in np.flatnonzero(np.abs(stiff[:, q]).max(axis=0)).tolist():
                first, second = sorted((base(a), nb + q))
                stiff_pairs.append((first, second - first, q * width + a))
        self.stiff_pairs = np.array(stiff_pairs, dtype=np.int64).reshape(-1, 3)
        self.stiff_scaled = (stiff * np.sqrt(weight)[:, :, None]).reshape(st.n_nodes, -1)
        """``sqrt(w_k) S_k`` (N, p L): the stiff rows as they enter the augmented matrix."""
        self.stiff_diagonal = np.einsum("nq,nqa->na", weight, stiff**2)
        """Their share of the diagonal of K per node (N, L)."""

    def general_band(self, lower: Array) -> Array:
        """The matrix of the lower band ``lower`` in LAPACK's general band storage.

        ``ab[2k + i - j, j] = M[i, j]``; the first k rows are ``gbtrf``'s room for fill-in.
        """
        k, size = self.k, self.size
        ab = np.zeros((3 * k + 1, size))
        for d in range(k + 1):
            ab[2 * k + d, :size - d] = lower[:size - d, d]
            ab[2 * k - d, d:] = lower[:size - d, d]
        return ab


class _AugmentedFactor(_Equalities):
    """Factors of the Newton matrix augmented by the stiff rows, with the equalities.

    The equalities enter by their Schur complement.

    ``K = sum_k K_k + sum_k S^T diag(w_k) S`` is factorised in the augmented form
    ``[[K0, S^T], [S, -I]]`` with ``S`` scaled by ``sqrt(w_k)``, each block's auxiliary
    variables after its own variables, so the band stays narrow. For the gait the stiff rows
    are the jerk's: their weight 2 w_jerk h / h^6 makes the reduced matrix ``K`` as
    ill-conditioned as 1e17 on a 1 ms grid, beyond any factorisation in double precision,
    while the augmented matrix stays as well conditioned as Ipopt's KKT matrix. It is
    quasi-definite where ``K0`` is positive definite, and factorised by the compiled banded
    LDL^T (:mod:`optgait.nlp.kernels`) where the layout says so; else, where that meets a
    zero pivot, or where its first solve's backward error exceeds :data:`LDL_RESIDUAL`, by
    LAPACK's banded LU with partial pivoting (``gbtrf``).
    """

    def __init__(self, layout: _AugmentedLayout, upper: Array, diagonal: Array,
                 eq: Array) -> None:
        self.layout = lay = layout
        self.generation = lay.refill()
        self.ldl: kernels.BandLdl | None = None
        self._assemble(upper, diagonal)
        if lay.ldl:
            np.copyto(lay.matrix, lay.band)
            try:
                self.ldl = kernels.BandLdl(lay.band)
            except np.linalg.LinAlgError:
                pass
            self._unchecked = self.ldl is not None
        if self.ldl is None:
            self._lu(lay.matrix if lay.ldl else lay.band)
        self._factor_equalities(eq, sla.lu_factor, sla.lu_solve)

    def _lu(self, lower: Array) -> None:
        """LAPACK's banded LU with partial pivoting of the matrix in ``lower``."""
        lay = self.layout
        self.ldl = None
        self.lu, self.piv, info = sla.lapack.dgbtrf(lay.general_band(lower), lay.k, lay.k)
        if info != 0:
            raise np.linalg.LinAlgError(f"singular Newton matrix (gbtrf info {info})")

    def _assemble(self, upper: Array, diagonal: Array) -> None:
        """The scaled augmented matrix into the layout's band."""
        lay = self.layout
        st, nb, n_blocks, block = lay.st, lay.nb, lay.n_blocks, lay.block
        compiled = lay.ldl
        band = lay.band
        band[:] = 0.0
        kernels.add_windows(band, lay.upper_pairs, np.ascontiguousarray(upper), block, compiled)
        kernels.add_windows(band, lay.stiff_pairs, lay.stiff_scaled, block, compiled)
        diag = band[:, 0].reshape(n_blocks, block)
        diag[:st.n_nodes, nb:] = -1.0
        diag[st.n_nodes:, nb:] = 1.0  # auxiliaries of blocks that start no node
        diag[:, :nb] += diagonal.reshape(n_blocks, nb)
        # Symmetric diagonal scaling to a unit diagonal of K: the barrier terms of nearly
        # active rows reach 1e12 beside entries of order 1, which partial pivoting alone
        # resolves badly (the dual residual stalled at 3e-2 instead of 2e-7 at 10 ms).
        k_diag = st.scatter(upper[:, lay.diagonal_entries] + lay.stiff_diagonal) + diagonal
        self.scale = np.ones(lay.size)
        self._variables(self.scale)[:] = (1.0 / np.sqrt(np.maximum(np.abs(k_diag), 1e-300))
                                          ).reshape(n_blocks, nb, 1)
        kernels.scale_symmetric(band, self.scale, compiled)

    def _variables(self, full: Array) -> Array:
        """The original variables' entries of augmented vectors (size, k), as a view."""
        lay = self.layout
        return full.reshape(lay.n_blocks, lay.block, -1)[:, :lay.nb]

    def _solve_k(self, rhs: Array) -> Array:
        lay = self.layout
        columns = rhs.reshape(len(rhs), -1)
        k = columns.shape[1]
        full = np.zeros((lay.size, k))
        self._variables(full)[:] = columns.reshape(lay.n_blocks, lay.nb, k)
        full *= self.scale[:, None]
        lay.check(self.generation)
        x = None
        if self.ldl is not None:
            x = self.ldl.solve(full)
            if self._unchecked:  # the first solve checks the factorisation's backward error
                self._unchecked = False
                residual = max(float(np.max(np.abs(kernels.symv(lay.matrix, x[:, c])
                                                   - full[:, c]))) for c in range(k))
                size = float(np.max(np.abs(lay.matrix))) * float(np.max(np.abs(x))) + float(
                    np.max(np.abs(full)))
                if not residual <= LDL_RESIDUAL * size:
                    self._lu(lay.matrix)
                    x = None
        if x is None:
            x, _ = sla.lapack.dgbtrs(self.lu, lay.k, lay.k, full, self.piv, overwrite_b=True)
        x *= self.scale[:, None]
        return self._variables(x).reshape(rhs.shape)


@dataclass(frozen=True)
class _Group:
    """Equality rows solved for some of the variables they read: ``y[elim] = E y[keep] + e``."""

    rows: NDArray[np.int_]
    """Rows of ``A``."""
    elim: NDArray[np.int_]
    keep: NDArray[np.int_]
    E: Array
    e: Array
    a_elim: Array
    """``A[rows][:, elim]`` (square, invertible), to recover the rows' multipliers."""


class _Substitution:
    """The linear equalities that can be eliminated without widening the band.

    A group of rows that reads only the first (or only the last) few blocks, where one block
    of them, ``keep``, lies in the window of every node that reads the group, is solved for
    its other variables: ``y[elim] = E y[keep] + e``. The eliminated variables are then held
    (no node reads them any more) and each node that read them sees its window through a map
    ``y_k = M_k z_k + c_k`` within its own window, so its gradient, Jacobian, Newton block
    and stiff rows are transformed in place and the band keeps its width. The rest-to-rest
    rows of the gait (zero velocity and acceleration at both ends) are of this kind: they tie
    the spline's end control points, ``P_-1 = P_0 = P_1``. Solving them through the Schur
    complement instead cost a solve with eight right-hand sides per iteration, a quarter of
    the iteration's time on the 1 ms grid. The rows left (a periodic boundary couples the two
    ends) keep the Schur complement.
    """

    def __init__(self, st: WindowStructure, A: Array, b: Array) -> None:
        self.st = st
        reads = [np.flatnonzero(row) for row in A]
        head = [i for i, cols in enumerate(reads) if len(cols) and cols.max() < st.width]
        tail = [i for i, cols in enumerate(reads)
                if len(cols) and cols.min() >= st.n_vars - st.width and i not in head]
        self.groups: list[_Group] = []
        # A group is eliminated whole or not at all (a row that cannot be eliminated sends its
        # group's rows to the Schur complement); a group that reads a variable of the one
        # before (a grid of fewer than two windows) stays there too.
        taken: set[int] = set()
        for rows in (head, tail):
            group = self._group(np.array(rows, dtype=np.int64), A, b) if rows else None
            if group is not None and not taken & set(np.r_[group.elim, group.keep].tolist()):
                self.groups.append(group)
                taken |= set(np.r_[group.elim, group.keep].tolist())
        done = np.concatenate([g.rows for g in self.groups] + [np.zeros(0, dtype=np.int64)])
        self.rest = np.setdiff1d(np.arange(len(A)), done)
        self.elim = np.concatenate([g.elim for g in self.groups]
                                   + [np.zeros(0, dtype=np.int64)])
        # The remaining rows in the reduced variables: A (T z + e) = b.
        self.a_rest = A[self.rest]
        self.eq = self.a_rest.copy()
        self.eq_rhs = b[self.rest].copy()
        for g in self.groups:
            self.eq_rhs -= self.a_rest[:, g.elim] @ g.e
            self.eq[:, g.keep] += self.a_rest[:, g.elim] @ g.E
            self.eq[:, g.elim] = 0.0
        # Where the eliminated variables sit in the windows: (index in elim, node, position
        # in the node's window) for every window that holds one; the nodes and their maps.
        nb, width = st.nb, st.width
        places = np.array([(i, j, v - j * nb) for i, v in enumerate(self.elim.tolist())
                           for j in range(max(0, (v - width) // nb), min(st.n_nodes, v // nb + 1))
                           if 0 <= v - j * nb < width], dtype=np.int64).reshape(-1, 3)
        self._place_elim, place_node, self._place_pos = places.T
        self.nodes = np.unique(place_node)
        self._place_row = np.searchsorted(self.nodes, place_node)
        """Each place's row in ``nodes`` and ``maps``."""
        # Each eliminated variable's row of y[elim] = E y[keep] + e: the kept variables, E's row.
        solved_for = [(g.keep, g.E[i]) for g in self.groups for i in range(len(g.elim))]
        self.maps = np.repeat(np.eye(width)[None], len(self.nodes), axis=0)
        for i, j, row, a in zip(self._place_elim.tolist(), place_node.tolist(),
                                self._place_row.tolist(), self._place_pos.tolist(), strict=True):
            keep, coefs = solved_for[i]
            self.maps[row, a] = 0.0
            self.maps[row, a, keep - j * nb] = coefs
        self.rd_elim = np.zeros(len(self.elim))

    def _group(self, rows: NDArray[np.int_], A: Array, b: Array) -> _Group | None:
        st = self.st
        cols = np.flatnonzero(np.abs(A[rows]).max(axis=0))
        blocks = cols // st.nb
        nearby = range(max(0, (int(cols.min()) - st.width) // st.nb),
                       min(st.n_nodes, int(cols.max()) // st.nb + 1))
        readers = [j for j in nearby
                   if np.any((cols >= j * st.nb) & (cols < j * st.nb + st.width))]
        for keep_block in sorted(set(blocks.tolist())):
            if not all(j <= keep_block < j + WINDOW for j in readers):
                continue
            keep, elim = cols[blocks == keep_block], cols[blocks != keep_block]
            a_elim = A[np.ix_(rows, elim)]
            if len(elim) != len(rows) or np.linalg.cond(a_elim) > 1e10:
                continue
            inv = np.linalg.inv(a_elim)
            return _Group(rows=rows, elim=elim, keep=keep, E=-inv @ A[np.ix_(rows, keep)],
                          e=inv @ b[rows], a_elim=a_elim)
        return None

    def expand(self, z: Array) -> Array:
        """``y``: the eliminated variables computed from the others."""
        y = z.copy()
        for g in self.groups:
            y[g.elim] = g.E @ z[g.keep] + g.e
        return y

    def transform(self, ev: Evaluation) -> None:
        """Node derivatives in ``y`` to the reduced variables, in place.

        Keeps the Lagrangian's gradient at the eliminated variables, for the multipliers.
        """
        if not len(self.nodes):
            return
        width = self.st.width
        grad = ev.grad_lagrangian
        self.rd_elim[:] = 0.0
        np.add.at(self.rd_elim, self._place_elim,
                  grad[self.nodes[self._place_row], self._place_pos])
        M = self.maps
        grad[self.nodes] = np.einsum("nab,na->nb", M, grad[self.nodes])
        ev.jac[self.nodes] = ev.jac[self.nodes] @ M
        rows, cols = np.triu_indices(width)
        full = np.zeros((len(self.nodes), width, width))
        full[:, rows, cols] = ev.newton[self.nodes]
        full[:, cols, rows] = ev.newton[self.nodes]
        ev.newton[self.nodes] = (M.transpose(0, 2, 1) @ full @ M)[:, rows, cols]

    def stiff(self, stiff: Array, n_nodes: int) -> Array:
        """The stiff rows (p, L) of every node in the reduced variables (N, p, L)."""
        out = np.repeat(stiff[None], n_nodes, axis=0)
        if len(self.nodes) and stiff.shape[0]:
            out[self.nodes] = out[self.nodes] @ self.maps
        return out

    def multipliers(self, nu_rest: Array, n_rows: int) -> Array:
        """Every row's multiplier: the eliminated rows' from stationarity at their variables."""
        nu = np.zeros(n_rows)
        nu[self.rest] = nu_rest
        offset = 0
        for g in self.groups:
            rd = self.rd_elim[offset:offset + len(g.elim)] + self.a_rest[:, g.elim].T @ nu_rest
            nu[g.rows] = np.linalg.solve(g.a_elim.T, -rd)
            offset += len(g.elim)
        return nu


def _curvature(st: WindowStructure, upper: Array, diagonal: Array, stiff: Array,
               weight: Array, dy: Array) -> float:
    """``dy^T K dy`` from the node blocks (the inertia-free test of Chiang and Zavala)."""
    windows = st.gather(dy)
    rows, cols = np.triu_indices(st.width)
    twice = np.where(rows == cols, 1.0, 2.0)
    value = float(np.sum(upper * windows[:, rows] * windows[:, cols] * twice))
    if stiff.shape[1]:
        value += float(np.sum(weight * np.einsum("nqa,na->nq", stiff, windows) ** 2))
    return value + float(np.sum(diagonal * dy**2))


Factor = _FoldedFactor | _AugmentedFactor


@dataclass(frozen=True)
class _System:
    """What the Newton matrix holds besides the node blocks (fixed for one solve)."""

    st: WindowStructure
    fixed_diagonal: Array
    """Unit diagonal of the held variables."""
    stiff: Array
    """Per-node stiff rows (N, p, L)."""
    weight: Array
    eq: Array
    eq_rhs: Array
    augmented: _AugmentedLayout | None
    """The band layout when there are stiff rows (else ``folded``)."""
    folded: _FoldedLayout
    """The band layout of ``K`` itself, without stiff rows."""


def _regularised_factor(system: _System, ev: Evaluation, delta: float, rhs: Array,
                        eq_rhs: Array) -> tuple[Factor | None, float, Array, Array]:
    """The Newton matrix factorised and regularised until it is positive definite.

    ``trial`` I is added to the diagonal (Ipopt's inertia correction) until the Cholesky
    factorisation succeeds, or, in the augmented form, the curvature along the first
    right-hand side's solution (the step ``-K^-1 rd``) is positive (the inertia-free test of
    Chiang and Zavala: the LU shows no inertia). The LDL^T's pivots do show it, but
    demanding a positive definite K there (K's inertia) was measured worse: on the seed 002
    walk at 1 ms 20 fine iterations to an objective of 0.3104881, against 15 to 0.3071838
    with the curvature test (2026-12-13; the other five cases of ``banded.WARM_START`` alike
    to 1e-6). Returns the factor, the regularisation and the solutions for the right-hand
    sides (n, k) and (me, k).
    """
    st = system.st
    trial = delta
    dy, dnu = np.zeros(rhs.shape), np.zeros(eq_rhs.shape)
    for _ in range(40):
        factor: Factor | None
        diagonal = system.fixed_diagonal + trial
        try:
            if system.augmented is not None:
                factor = _AugmentedFactor(system.augmented, ev.newton, diagonal, system.eq)
            else:
                factor = _FoldedFactor(system.folded, ev.newton, diagonal, system.eq)
        except np.linalg.LinAlgError:
            factor = None
        if factor is not None:
            dy, dnu = factor.solve(rhs, eq_rhs)
            probe = dy[:, 0]
            if system.augmented is None or not probe.any():
                return factor, trial, dy, dnu
            # probe^T K probe, first from the solve itself (K probe = rhs - A^T nu), then,
            # where that is not clearly positive, from the node blocks. The two agree in exact
            # arithmetic; on the 1 ms grid they agree to 1e-6 (relative) in the first
            # iterations and disagree even in sign once the curvature is down to 1e-8 (both
            # sum terms of order 1e15 w |S probe|^2): a step either calls positive is taken.
            threshold = 1e-12 * float(probe @ probe)
            from_solve = float(probe @ rhs[:, 0]) - (
                float(eq_rhs[:, 0] @ dnu[:, 0]) if len(system.eq) else 0.0)
            if from_solve > threshold or _curvature(
                    st, ev.newton, diagonal, system.stiff, system.weight, probe) > threshold:
                return factor, trial, dy, dnu
        trial = 1e-4 if trial == 0.0 else 8.0 * trial
    return None, trial, dy, dnu


def _max_step(value: Array, step: Array, tau: float) -> float:
    """Largest alpha <= 1 with value + alpha step >= (1 - tau) value (value > 0)."""
    # (One quotient over all entries is ten times faster than masking the negative steps.)
    ratio = float(np.min(step / value, initial=0.0))
    return 1.0 if ratio >= 0.0 else min(1.0, -tau / ratio)


class _Rows:
    """The active one-sided rows among the (N, M) node rows (by flat index)."""

    def __init__(self, active: NDArray[np.bool_], sign: Array, bound: Array) -> None:
        self.shape = active.shape
        self.index = np.flatnonzero(active.ravel())
        self.sign = sign[active]
        """Sign of each active row."""
        self.bound = bound[active]

    def values(self, r: Array) -> Array:
        """``c = sign (r - bound)`` of the active rows."""
        return self.sign * (np.take(r, self.index) - self.bound)

    def place(self, values: Array) -> Array:
        """Active-row values to the (N, M) layout, zero elsewhere."""
        out = np.zeros(self.shape)
        out.ravel()[self.index] = values
        return out

    def spread(self, values: Array) -> Array:
        """Active-row values to the (N, M) layout, signed (the rows' derivative factor)."""
        return self.place(self.sign * values)

    def jt(self, weights: Array, jac_t: Array) -> Array:
        """``sum_i w_i grad c_i`` per node (N, L), from the transposed Jacobians (N, L, M)."""
        return (jac_t @ self.spread(weights)[:, :, None])[:, :, 0]

@dataclass(frozen=True)
class _Newton:
    """One iteration's linearisation: residuals, and the steps of its Newton solutions."""

    st: WindowStructure
    rows: _Rows
    jac_t: Array
    """The row Jacobians transposed (N, L, M), contiguous: the products below take them so
    (a transposed view costs a copy in every product, 18 MB on the 1 ms grid)."""
    rd: Array
    """Gradient of the Lagrangian."""
    rp: Array
    """``c - s``."""
    s: Array
    lam: Array
    fixed: NDArray[np.int_]

    def rhs(self, rc: Array) -> Array:
        """The Newton system's right-hand side for the complementarity residual ``rc``.

        The predictor's residual is ``s lam``.
        """
        weights = self.lam * self.rp
        weights += rc
        weights /= self.s
        rhs = self.st.scatter(self.rows.jt(weights, self.jac_t))
        rhs += self.rd
        np.negative(rhs, out=rhs)
        rhs[self.fixed] = 0.0
        return rhs

    def steps(self, dy: Array, rc: Array) -> tuple[Array, Array]:
        """Steps of s and lam that go with the step ``dy`` for the residual ``rc``."""
        dc = (self.st.gather(dy)[:, None, :] @ self.jac_t)[:, 0, :]
        ds = np.take(dc, self.rows.index)
        ds *= self.rows.sign
        ds += self.rp
        dl = self.lam * ds
        dl += rc
        dl /= self.s
        np.negative(dl, out=dl)
        return ds, dl


def solve(problem: WindowProblem, y0: Array, options: Options | None = None) -> Result:
    """Minimise ``problem`` from ``y0``."""
    opts = options or Options()
    start = time.perf_counter()
    st = problem.structure
    active = problem.sign != 0.0
    rows = _Rows(active, problem.sign, problem.bound)
    m = int(active.sum())
    sub = _Substitution(st, problem.eq_matrix, problem.eq_rhs)
    A, b = sub.eq, sub.eq_rhs
    fixed = np.union1d(problem.fixed, sub.elim).astype(np.int64)
    evaluator = problem.evaluator
    fixed_diagonal = np.zeros(st.n_vars)  # unit diagonal of the variables no node reads
    fixed_diagonal[fixed] = 1.0
    stiff = sub.stiff(problem.stiff, st.n_nodes)
    ldl = opts.compiled and kernels.available()
    system = _System(st, fixed_diagonal, stiff, problem.stiff_weight, A, b,
                     _AugmentedLayout(st, stiff, problem.stiff_weight, ldl)
                     if len(problem.stiff) else None,
                     _FoldedLayout(st, ldl and not len(problem.stiff)))

    y = sub.expand(np.array(y0, float))
    _, r0 = evaluator.values(st.gather(y))
    s = np.maximum(rows.values(r0), opts.slack_floor)
    lam = opts.mu_init / s
    nu = np.zeros(len(b))
    delta = 0.0
    status, it, err = "Maximum_Iterations_Exceeded", 0, math.inf
    objective = math.nan

    for it in range(opts.max_iter + 1):
        Y = st.gather(y)
        ev = evaluator.derivatives(Y, rows.spread(lam), rows.place(lam / s))
        sub.transform(ev)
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

        newton = _Newton(st, rows, np.ascontiguousarray(ev.jac.transpose(0, 2, 1)), rd, rp, s,
                         lam, fixed)
        # One solve gives the probe -K^-1 rd (the curvature test, the decrement) and the
        # predictor (affine scaling) step; Mehrotra's centring and corrector follow.
        factor, trial, sol, _ = _regularised_factor(
            system, ev, delta, np.column_stack([-rd, newton.rhs(comp)]),
            np.column_stack([-re, -re]))
        if factor is None:
            status = "Error_In_Step_Computation"
            break
        delta = trial / 3.0 if trial > 1e-20 else 0.0
        probe = sol[:, 0]
        ds, dl = newton.steps(sol[:, 1], comp)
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
        rc = comp + ds * dl - target
        dy, dnu = factor.solve(newton.rhs(rc), -re)
        ds, dl = newton.steps(dy, rc)
        tau = max(0.99, 1.0 - mu)
        a_p, a_d = _max_step(s, ds, tau), _max_step(lam, dl, tau)
        y = sub.expand(y + a_p * dy)
        s = np.maximum(s + a_p * ds, 1e-20)

        lam = np.maximum(lam + a_d * dl, 1e-20)
        nu = nu + a_d * dnu

    return Result(y=y, lam=rows.place(lam), nu=sub.multipliers(nu, len(problem.eq_rhs)),
                  objective=objective, status=status, iterations=it, error=err)
