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

Every row is one-sided, ``c = sign (r - bound) >= 0``. The method (:func:`solve`) is
Mehrotra's predictor-corrector on the slack form ``c(y) = s``, ``s >= 0``, globalised as
Ipopt is (Waechter and Biegler 2006, "On the implementation of an interior-point filter
line-search algorithm", Math. Program. 106; equation numbers below are theirs):

- the direction (:meth:`_Solver.compute_direction`): the Newton matrix regularised by
  ``delta I`` grown from the last successful value until the Cholesky factorisation succeeds
  or (augmented form) the curvature along the Newton step is positive (Ipopt's inertia
  correction, section 3.1; the inertia-free test of Chiang and Zavala), then Mehrotra's
  predictor, centring target and corrector;
- the step (:meth:`_Solver.line_search`): the fraction-to-the-boundary rule (eq. 15) on
  slacks and multipliers, then a backtracking filter line search on the primal step
  (section 2.3): a trial point is accepted if it reduces the constraint violation
  ``theta = |c - s|_1 + |A y - b|_1`` or the barrier objective ``phi = f - mu sum log s``
  enough (eq. 18), or, near feasibility along a descent direction of ``phi`` (the switching
  condition, eq. 19), if ``phi`` meets Armijo's condition (eq. 20); a second-order correction
  (section 2.4) is tried when the full step increases ``theta``. ``mu`` is the centring
  target of the iteration, which changes every iteration, so the filter is reset every
  iteration as in Ipopt's free-mu mode; :class:`Options` holds the constants, Ipopt's
  defaults;
- the multipliers kept within a factor ``kappa_sigma`` of ``mu / s`` (eq. 16);
- a convergence test in the spirit of Ipopt's (constraint violation, complementarity, each
  below ``tol``) with stationarity measured as the Newton decrement, which does not depend
  on the coordinates, plus a bound on the total complementarity;
- a feasibility phase (:meth:`_Solver.feasibility_phase`, the role of Ipopt's restoration
  phase, section 3.3) where no step size above ``alpha_min`` (eq. 23) is acceptable, and
  after any other failure: it minimises the squared violation ``|min(c, 0)|^2 / 2`` subject
  to ``A y = b`` by Gauss-Newton steps on the same banded factorisation (``J^T J`` has the
  band of the Newton matrix). It returns to the interior point once the violation is down
  to a fraction of what it was; at a stationary point of the violation that is not feasible
  (its Gauss-Newton decrement a negligible fraction of the violation itself) the problem is
  reported ``Infeasible_Problem_Detected``.
- a warm start for a problem whose parameters changed (:class:`WarmStart`, the last
  solve's slacks and multipliers, each pushed from zero as Ipopt's
  ``warm_start_slack_bound_push`` and ``warm_start_mult_bound_push`` do): the iterate was
  central for the old rows, and the new rows' residual ``c - s`` is their change.

Every iterate is checked for non-finite values: the method never returns NaN or inf, and
every exception inside it becomes a failed status with a one-line reason. On failure (or
infeasibility) the least infeasible iterate is returned, not the last.

Problems it cannot solve are reported in ``Result.status``; Ipopt remains the general path.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from optgait.nlp import kernels

Array = NDArray[np.float64]

WINDOW = 4
"""Blocks of ``nb`` variables in one node's window."""

SUCCEEDED = "Solve_Succeeded"
INFEASIBLE = "Infeasible_Problem_Detected"
"""The feasibility phase stopped at a stationary point of the violation that is not
feasible (Ipopt's status for a converged restoration phase with nonzero violation)."""
RESTORATION_FAILED = "Restoration_Failed"
"""The start of every status of a feasibility phase that found no feasible point and proved
nothing (followed by ``: <why>``)."""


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
        y = np.ascontiguousarray(y, dtype=np.float64)
        if y.ndim != 1 or (self.n_nodes and len(y) < (self.n_nodes - 1) * self.nb + self.width):
            raise ValueError(f"gather: a vector of at least {self.n_vars} entries is needed, "
                             f"not {y.shape}")
        # (as_strided directly: sliding_window_view's checks cost more than the copy here)
        view = np.lib.stride_tricks.as_strided(
            y, shape=(self.n_nodes, self.width), strides=(self.nb * y.itemsize, y.itemsize),
            writeable=False)
        return view.copy()

    def scatter(self, local: Array) -> Array:
        """The sum of per-window vectors (N, L) placed in the variable vector."""
        return kernels.window_scatter(local, self.nb, self.n_vars, compiled=False)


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
        """Everything :class:`Evaluation` holds at the windows.

        The solver reuses the arrays it passes: an evaluator must not keep them.
        """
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
    """Stopping rules, the barrier path's start, the globalisation's constants.

    Row values, slacks and violations are in each row's own unit (m for the distance rows,
    rad for the hip angles, N for forces); complementarities and ``mu`` in the row's unit
    times the cost's. The line-search constants are Ipopt's options of the same names, with
    Ipopt's defaults (Waechter and Biegler 2006, equation numbers in each docstring).
    """

    tol: float = 1e-7
    """Optimality tolerance: scaled decrement, violation and complementarity (:func:`solve`)."""
    constr_viol_tol: float = 1e-7
    """Largest violation of a row at a solution (row units); also the violation above which
    a stationary point of the violation is called infeasible."""
    max_iter: int = 300
    """Interior-point iterations (the feasibility phase's are counted apart)."""
    max_wall_time: float = 600.0
    """[s] for the whole solve."""
    print_level: int = 0
    """1: one line per iteration."""
    compiled: bool = True
    """Assemble and factorise the Newton matrices with the compiled kernels
    (:mod:`optgait.nlp.kernels`, banded LDL^T) where a C compiler can build them; False, or
    without a compiler: NumPy and LAPACK (banded Cholesky, or LU for the augmented form)."""

    slack_floor: float = 0.1
    """Initial slacks are at least this (row units): rows violated or nearly active at the
    initial guess start inside. Smaller floors left the first steps cut to a few per cent
    by the fraction-to-the-boundary rule on the seed 002 walk; larger ones converged slowly
    (benchmarks/README.md)."""
    mu_init: float = 0.01
    """Initial complementarity ``s lam`` of every row (Ipopt's ``mu_init`` is 0.1; this one
    took fewest iterations over the bundled problems, benchmarks/README.md)."""
    warm_slack_push: float = 1e-4
    """A start from a previous solve's slacks and multipliers (:class:`WarmStart`) takes
    its slacks at least this (row units; Ipopt's ``warm_start_slack_bound_push``): a row
    that was active keeps a slack the first steps can move, where the last iterate's,
    near zero, would hold them still by the fraction-to-the-boundary rule (the value took
    fewest iterations over the bundled re-solves, benchmarks/README.md)."""
    warm_mu: float = 1e-6
    """A warm start's multipliers are at least this over their slacks, so that every row's
    complementarity ``s lam`` starts at least here (the cost's unit times the row's; Ipopt's
    ``warm_start_mult_bound_push``, here relative to the slack): near the end of the
    previous barrier path, not at its start (:attr:`mu_init`); smaller values took more
    iterations (benchmarks/README.md)."""
    centring_violation: float = 0.05
    """While the violation ``|c - s|`` exceeds this (row units), the centring target is held
    at least at the violation: Mehrotra's rule alone drives ``mu`` to zero while the
    nonlinear rows are far from met, and the iterates then creep along the boundary."""
    tau_min: float = 0.99
    """Fraction-to-the-boundary parameter ``tau = max(tau_min, 1 - mu)`` (eq. 15; Ipopt's
    ``tau_min``)."""
    kappa_sigma: float = 1e10
    """Multipliers are kept in ``[mu / (kappa_sigma s), kappa_sigma mu / s]`` after each step
    (eq. 16), so that the primal-dual Hessian does not drift from the primal one."""

    regularisation_first: float = 1e-4
    """The first Hessian regularisation ``delta`` tried (Ipopt's ``first_hessian_perturbation``),
    in the cost's unit per squared variable unit, before the Newton matrix's Jacobi scaling."""
    regularisation_growth: float = 8.0
    """``delta`` grows by this factor until the factorisation succeeds (Ipopt's
    ``perturb_inc_fact``)."""
    regularisation_decrease: float = 3.0
    """The next iteration starts from the last successful ``delta`` divided by this (Ipopt's
    ``perturb_dec_fact`` is 1/3)."""
    regularisation_tries: int = 40
    """Factorisations per iteration before ``Error_In_Step_Computation`` (8^40 1e-4 = 1e32)."""
    ldl_residual: float = 1e-12
    """Largest backward error ``|M x - b| / (|M| |x| + |b|)`` (max norms) of the augmented
    LDL^T's first solve before the factorisation is redone by banded LU with partial
    pivoting (without pivoting the multipliers of the LDL^T can grow)."""

    line_search: bool = True
    """The filter line search; False takes the fraction-to-the-boundary step as it is (the
    method before, kept for comparison)."""
    theta_max_fact: float = 1e4
    """A trial point whose violation exceeds ``theta_max_fact max(1, theta_0)`` is rejected
    (eq. 21)."""
    theta_min_fact: float = 1e-4
    """Armijo's condition (f-type steps) is used only where the violation is below
    ``theta_min_fact max(1, theta_0)`` (paragraph before eq. 19)."""
    gamma_theta: float = 1e-5
    """Sufficient decrease of the violation, ``theta+ <= (1 - gamma_theta) theta`` (eq. 18b)."""
    gamma_phi: float = 1e-8
    """Sufficient decrease of the barrier objective, ``phi+ <= phi - gamma_phi theta``
    (eq. 18a)."""
    eta_phi: float = 1e-8
    """Armijo's constant, ``phi+ <= phi + eta_phi alpha grad phi^T d`` (eq. 20)."""
    delta_switch: float = 1.0
    """The switching condition ``alpha (-grad phi^T d)^s_phi > delta theta^s_theta`` (eq. 19;
    Ipopt's ``delta``)."""
    s_phi: float = 2.3
    """Exponent of the barrier objective's model decrease in eq. 19."""
    s_theta: float = 1.1
    """Exponent of the violation in eq. 19."""
    alpha_min_frac: float = 0.05
    """Safety factor of the smallest step size before the feasibility phase (eq. 23's
    ``gamma_alpha``)."""
    backtrack: float = 0.5
    """Step size reduction per rejected trial point."""
    max_soc: int = 4
    """Second-order corrections tried when the first trial point increases the violation
    (section 2.4; 0 turns them off)."""
    kappa_soc: float = 0.99
    """A further correction is tried only if the last one reduced the violation by this
    factor."""
    obj_max_inc: float = 5.0
    """Trial points that raise the barrier objective by more than this many orders of
    magnitude are rejected (Ipopt's ``obj_max_inc``)."""

    feasibility_max_iter: int = 100
    """Iterations of one feasibility phase."""
    feasibility_penalty: float = 1e4
    """The penalty weight ``S`` starts at this times ``max(1, |f|)`` over the squared
    violation: the violation term outweighs the cost by this factor."""
    penalty_growth: float = 100.0
    """``S`` grows, and the smoothing's square shrinks, by this factor at each stationary
    point of the penalty function."""
    feasibility_smoothing: float = 0.1
    """The penalty's ``min(c, 0)`` is smoothed to ``(c - sqrt(c^2 + 4 eps^2)) / 2`` with
    ``eps`` this times the largest violation at entry (row units), so that the Newton model
    sees the rows within about ``eps`` of their bounds, not only the violated ones."""
    infeasibility_ratio: float = 0.5
    """Locally infeasible when a growth of ``S`` leaves more than this fraction of the
    violation ``|min(c, 0)|_2`` at the penalty's stationary point (a feasible problem's
    violation falls by ``penalty_growth``)."""
    dual_follows_primal: bool = True
    """The multipliers' step is cut back with the primal one (the line search's fraction of
    the fraction-to-the-boundary step): a full multiplier step beside a cut primal step
    moves them towards a point the iterate does not reach (Ipopt's ``alpha_for_y``: the
    rows' multipliers here are also those of ``c(y) = s``)."""
    mu_max_fact: float = 1e3
    """An average complementarity above this times the first iterate's means the multipliers
    left the barrier path (the line search cuts the primal steps while the multipliers grow):
    the feasibility phase takes over (Ipopt's ``mu_max_fact`` bounds its ``mu`` alike)."""
    max_multiplier: float = 1e30
    """A multiplier or barrier parameter beyond this (diverging iterates) stops the
    interior point; the feasibility phase then judges the least infeasible iterate."""

    def __post_init__(self) -> None:
        checks = {"tol": self.tol > 0, "constr_viol_tol": self.constr_viol_tol > 0,
                  "max_iter": self.max_iter >= 0, "slack_floor": self.slack_floor > 0,
                  "mu_init": self.mu_init > 0, "tau_min": 0 < self.tau_min < 1,
                  "warm_slack_push": self.warm_slack_push > 0, "warm_mu": self.warm_mu > 0,
                  "kappa_sigma": self.kappa_sigma >= 1, "mu_max_fact": self.mu_max_fact > 1,
                  "regularisation_first": self.regularisation_first > 0,
                  "regularisation_growth": self.regularisation_growth > 1,
                  "regularisation_decrease": self.regularisation_decrease >= 1,
                  "regularisation_tries": self.regularisation_tries >= 1,
                  "backtrack": 0 < self.backtrack < 1, "max_soc": self.max_soc >= 0,
                  "feasibility_penalty": self.feasibility_penalty > 0,
                  "penalty_growth": self.penalty_growth > 1,
                  "feasibility_smoothing": self.feasibility_smoothing > 0,
                  "infeasibility_ratio": 0 < self.infeasibility_ratio < 1}
        bad = [name for name, ok in checks.items() if not ok]
        if bad:
            raise ValueError(f"interior_point.Options: invalid {', '.join(bad)}")


@dataclass(frozen=True)
class WarmStart:
    """A solve's final slacks and multipliers: the start of a solve of a nearby problem.

    :func:`solve` returns one with every success (``Result.warm``) and takes one for a
    problem with the same rows (the same active rows and equalities; else it is ignored):
    its slacks and multipliers then start there, pushed from zero by
    :attr:`Options.warm_slack_push` and :attr:`Options.warm_mu`, instead of at
    :attr:`Options.slack_floor` and :attr:`Options.mu_init`. Only parameters may differ:
    the iterate was central for the old rows, and the new rows' residual ``c - s`` is
    their change.
    """

    index: NDArray[np.int_]
    """The active rows (flat indices into the (N, M) rows)."""
    s: Array
    """The active rows' slacks (row units)."""
    lam: Array
    """The active rows' multipliers (>= 0)."""
    nu: Array
    """The multipliers of the equalities the solver keeps (those it does not eliminate)."""
    n_eq: int
    """Rows of ``A y = b`` (all of them)."""


@dataclass(frozen=True)
class Result:
    """What the method returned."""

    y: Array
    """The solution; after a failure or infeasibility, the least infeasible iterate (always
    finite)."""
    lam: Array
    """Multipliers of the one-sided rows (N, M), >= 0 (0 where inactive)."""
    nu: Array
    """Multipliers of ``A y = b``."""
    objective: float
    """Cost at ``y`` (finite)."""
    status: str
    """``Solve_Succeeded``, ``Infeasible_Problem_Detected`` or the reason it stopped (one
    line: ``Error_In_Step_Computation: <reason>``, ``Maximum_Iterations_Exceeded``, ...)."""
    iterations: int
    error: float
    """Optimality error at the last iterate (inf if none was computed)."""
    violation: float = 0.0
    """Largest violation of a row or equality at ``y`` (row units)."""
    feasibility_iterations: int = 0
    """Iterations spent in feasibility phases."""
    trial_evaluations: int = 0
    """Evaluations of values at trial points (line search, corrections, feasibility phase)."""
    warm: WarmStart | None = None
    """The final iterate's slacks and multipliers (a success only): the start of a solve of
    the same rows with changed parameters."""
    warm_started: bool = False
    """The solve started from a :class:`WarmStart` it was given."""

    @property
    def infeasible(self) -> bool:
        """The problem was found locally infeasible."""
        return self.status == INFEASIBLE


def _sla() -> Any:
    """``scipy.linalg``, imported where a solve first needs it.

    The equalities' Schur complements (periodic walks) and the LAPACK fallbacks (no
    compiler, a failed LDL^T): a process whose solves need none of them (the seed 002 walk's
    ``optgait solve``) does not pay SciPy's import, a large share of its start-up.
    """
    import scipy.linalg

    return scipy.linalg


def _cho_factor(matrix: Array) -> Any:
    return _sla().cho_factor(matrix)


def _cho_solve(factor: Any, rhs: Array) -> Array:
    return np.asarray(_sla().cho_solve(factor, rhs))


def _lu_factor(matrix: Array) -> Any:
    return _sla().lu_factor(matrix)


def _lu_solve(factor: Any, rhs: Array) -> Array:
    return np.asarray(_sla().lu_solve(factor, rhs))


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
    assembles in C as well, which halves the factorisation's time (benchmarks/README.md).
    """

    def __init__(self, layout: _FoldedLayout, upper: Array, diagonal: Array,
                 eq: Array) -> None:
        st = layout.st
        self.layout, self.generation = layout, layout.refill()
        band = layout.band
        # Scaled to a unit diagonal first: the diagonal spans many decades (barrier terms of
        # nearly active rows against the rest), which the factorisation tolerates badly.
        # Compiled in one call (kernels.folded_assemble: the compiled passes it replaced, to
        # the bit); without a compiler by NumPy.
        d = kernels.folded_assemble(band, layout.pairs, upper, st.nb, diagonal) if (
            layout.ldl) else self._assemble(band, upper, diagonal)
        if d is None:
            raise np.linalg.LinAlgError("K is not positive definite (its diagonal)")
        self.d = d
        self.ldl: kernels.BandLdl | None = None
        if layout.ldl:
            self.ldl = kernels.BandLdl(band)
            if self.ldl.negative:
                raise np.linalg.LinAlgError("K is not positive definite (a negative pivot)")
        else:  # LAPACK's lower band storage, ab[d, j] = M[j + d, j], is ours transposed
            self.chol = _sla().cholesky_banded(band.T, lower=True, check_finite=False)
        self._factor_equalities(eq, _cho_factor, _cho_solve)

    def _assemble(self, band: Array, upper: Array, diagonal: Array) -> Array | None:
        """The scaled matrix into ``band`` by NumPy (no compiler); None if not positive."""
        st = self.layout.st
        band[:] = 0.0
        kernels.add_windows(band, self.layout.pairs, upper, st.nb, False)
        band[:, 0] += diagonal
        if not np.all(band[:, 0] > 0.0):
            return None
        d = 1.0 / np.sqrt(band[:, 0])
        kernels.scale_symmetric(band, d, False)
        return d

    def _solve_k(self, rhs: Array) -> Array:
        d = self.d.reshape((-1,) + (1,) * (rhs.ndim - 1))
        if self.ldl is not None:
            self.layout.check(self.generation)
            return d * self.ldl.solve(d * rhs)
        return d * _sla().cho_solve_banded((self.chol, True), d * rhs, check_finite=False)


class _AugmentedLayout(_Buffer):
    """Where the node blocks and stiff rows go in the augmented band (fixed for one solve).

    Holds the band buffer that every factorisation of the solve fills anew: the lower band
    by columns (``band[c, d] = M[c + d, c]``), the storage of :class:`~optgait.nlp.kernels.
    BandLdl`, and a copy of the matrix for the check of the factorisation's first solve.
    """

    def __init__(self, st: WindowStructure, stiff: Array, weight: Array, ldl: bool,
                 ldl_residual: float = Options.ldl_residual) -> None:
        nb, width = st.nb, st.width
        p = stiff.shape[1]
        self.st, self.nb, self.ldl = st, nb, ldl
        self.ldl_residual = ldl_residual
        """See :attr:`Options.ldl_residual`."""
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
    zero pivot, or where its first solve's backward error exceeds :attr:`Options.ldl_residual`, by
    LAPACK's banded LU with partial pivoting (``gbtrf``).
    """

    largest = math.nan
    """The largest ``|entry|`` of the scaled matrix (compiled assembly), for the check."""

    def __init__(self, layout: _AugmentedLayout, upper: Array, diagonal: Array,
                 eq: Array) -> None:
        self.layout = lay = layout
        self.generation = lay.refill()
        self.ldl: kernels.BandLdl | None = None
        self._assemble(upper, diagonal)
        if lay.ldl:  # (the compiled assembly has copied the matrix for the check)
            try:
                self.ldl = kernels.BandLdl(lay.band)
            except np.linalg.LinAlgError:
                pass
            self._unchecked = self.ldl is not None
        if self.ldl is None:
            self._lu(lay.matrix if lay.ldl else lay.band)
        self._factor_equalities(eq, _lu_factor, _lu_solve)

    def _lu(self, lower: Array) -> None:
        """LAPACK's banded LU with partial pivoting of the matrix in ``lower``."""
        lay = self.layout
        self.ldl = None
        self.lu, self.piv, info = _sla().lapack.dgbtrf(lay.general_band(lower), lay.k, lay.k)
        if info != 0:
            raise np.linalg.LinAlgError(f"singular Newton matrix (gbtrf info {info})")

    def _assemble(self, upper: Array, diagonal: Array) -> None:
        """The scaled augmented matrix into the layout's band (and, compiled, its copy).

        Compiled, in one call (:func:`optgait.nlp.kernels.augmented_assemble`, equal to the
        bit to the separate compiled kernels it replaced); without a compiler by the NumPy
        passes below (whose additions, pair by pair, round in another order).
        """
        lay = self.layout
        st, nb, n_blocks, block = lay.st, lay.nb, lay.n_blocks, lay.block
        band = lay.band
        if lay.ldl:
            self.scale, self.largest = kernels.augmented_assemble(
                band, lay.matrix, st.n_nodes, nb, block, upper, lay.upper_pairs,
                lay.stiff_scaled, lay.stiff_pairs, lay.diagonal_entries, lay.stiff_diagonal,
                diagonal)
            return
        band[:] = 0.0
        kernels.add_windows(band, lay.upper_pairs, np.ascontiguousarray(upper), block, False)
        kernels.add_windows(band, lay.stiff_pairs, lay.stiff_scaled, block, False)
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
        kernels.scale_symmetric(band, self.scale, False)

    def _variables(self, full: Array) -> Array:
        """The original variables' entries of augmented vectors (size, k), as a view."""
        lay = self.layout
        return full.reshape(lay.n_blocks, lay.block, -1)[:, :lay.nb]

    def _solve_k(self, rhs: Array) -> Array:
        if self.ldl is not None:
            return self._solve_ldl(rhs)
        lay = self.layout
        columns = rhs.reshape(len(rhs), -1)
        k = columns.shape[1]
        full = np.zeros((lay.size, k))
        self._variables(full)[:] = columns.reshape(lay.n_blocks, lay.nb, k)
        full *= self.scale[:, None]
        lay.check(self.generation)
        x, _ = _sla().lapack.dgbtrs(self.lu, lay.k, lay.k, full, self.piv, overwrite_b=True)
        x *= self.scale[:, None]
        return self._variables(x).reshape(rhs.shape)

    def _solve_ldl(self, rhs: Array) -> Array:
        """:meth:`_solve_k` by the LDL^T, its vectors moved and scaled by compiled kernels.

        The same values to the bit as the passes of :meth:`_solve_k`; the first solve
        checks the backward error and, where it is too large, solves by LU instead.
        """
        lay = self.layout
        assert self.ldl is not None
        lay.check(self.generation)
        check, self._unchecked = self._unchecked, False
        x, full = kernels.block_spread(rhs, self.scale, lay.nb, lay.block, keep=check)
        self.ldl.solve_columns(x)
        if full is not None:  # the first solve checks the factorisation's backward error
            # max |M x - b| over the columns, max |M| max |x| + max |b| (NaN propagates)
            # (every column in one pass over the band: it is read once)
            parts = kernels.backward_error_columns(lay.matrix, x, full)
            residual = float(np.max([part[0] for part in parts]))  # (NaN propagates)
            size = self.largest * float(np.max([part[1] for part in parts])) + float(
                np.max([part[2] for part in parts]))
            if not residual <= lay.ldl_residual * size:
                self._lu(lay.matrix)
                lu, _ = _sla().lapack.dgbtrs(self.lu, lay.k, lay.k, full.T, self.piv,
                                          overwrite_b=True)
                x = np.ascontiguousarray(lu.T)
        return kernels.block_gather(x, self.scale, lay.nb, lay.block).reshape(rhs.shape)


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
        rest = np.ones(len(A), dtype=bool)  # np.setdiff1d (np.unique imports numpy.ma)
        rest[done] = False
        self.rest = np.flatnonzero(rest)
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
        self.nodes = np.flatnonzero(np.bincount(place_node))  # np.unique imports numpy.ma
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
        self._upper = np.triu_indices(width)
        """The window's upper triangle (rows, columns), the layout of the Newton blocks."""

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
        rows, cols = self._upper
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
    # upper windows_rows windows_cols twice, left to right, in one buffer (no temporaries)
    terms = np.multiply(upper, np.take(windows, rows, axis=1))
    terms *= np.take(windows, cols, axis=1)
    terms *= twice
    value = float(np.sum(terms))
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
                        eq_rhs: Array, opts: Options
                        ) -> tuple[Factor | None, float, Array, Array]:
    """The Newton matrix factorised and regularised until it is positive definite.

    ``trial`` I is added to the diagonal (Ipopt's inertia correction) until the Cholesky
    factorisation succeeds, or, in the augmented form, the curvature along the first
    right-hand side's solution (the step ``-K^-1 rd``) is positive (the inertia-free test of
    Chiang and Zavala: the LU shows no inertia). The LDL^T's pivots do show it, but
    demanding a positive definite K there (K's inertia) led the seed 002 walk at 1 ms to a
    local optimum 1 % worse (benchmarks/README.md). The regularisation starts from
    ``delta``, grows by :attr:`Options.regularisation_growth` from
    :attr:`Options.regularisation_first`, for at most :attr:`Options.regularisation_tries`
    factorisations. Returns the factor, the regularisation and the solutions for the
    right-hand sides (n, k) and (me, k).
    """
    st = system.st
    trial = delta
    dy, dnu = np.zeros(rhs.shape), np.zeros(eq_rhs.shape)
    for _ in range(opts.regularisation_tries):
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
            threshold = 1e-12 * _dot(probe, probe)
            from_solve = _dot(probe, rhs[:, 0]) - (
                _dot(eq_rhs[:, 0], dnu[:, 0]) if len(system.eq) else 0.0)
            if from_solve > threshold or _curvature(
                    st, ev.newton, diagonal, system.stiff, system.weight, probe) > threshold:
                return factor, trial, dy, dnu
        trial = (opts.regularisation_first if trial == 0.0
                 else opts.regularisation_growth * trial)
    return None, trial, dy, dnu


def _max_step(value: Array, step: Array, tau: float, compiled: bool) -> float:
    """Largest alpha <= 1 with value + alpha step >= (1 - tau) value (value > 0)."""
    # (One quotient over all entries is ten times faster than masking the negative steps.)
    ratio = kernels.min_ratio(step, value, compiled)
    return 1.0 if ratio >= 0.0 else min(1.0, -tau / ratio)


class _Rows:
    """The active one-sided rows among the (N, M) node rows (by flat index)."""

    def __init__(self, active: NDArray[np.bool_], sign: Array, bound: Array) -> None:
        self.shape = active.shape
        self.index = np.flatnonzero(active.ravel())
        self.sign = sign[active]
        """Sign of each active row."""
        self.bound = bound[active]
        self._spread = np.zeros(self.shape)
        """The (N, M) buffer of :meth:`jt` (zero at the inactive rows)."""

    def values(self, r: Array) -> Array:
        """``c = sign (r - bound)`` of the active rows."""
        return self.sign * (np.take(r, self.index) - self.bound)

    def place(self, values: Array, out: Array | None = None, signed: bool = False,
              compiled: bool = False) -> Array:
        """Active-row values (times their signs if ``signed``) to the (N, M) layout.

        Zero elsewhere; into ``out`` (its inactive entries left as they are, zero) where
        given, by the compiled loop if ``compiled`` (:func:`optgait.nlp.kernels.place`).
        """
        if out is None:
            out = np.zeros(self.shape)
        return kernels.place(values, self.index, out, self.sign if signed else None, compiled)

    def jt(self, lam: Array, rp: Array, rc: Array, s: Array, jac_t: Array,
           compiled: bool = False) -> Array:
        """``sum_i w_i grad c_i`` per node (N, L) for ``w = (lam rp + rc) / s``.

        From the transposed Jacobians (N, L, M), by NumPy's batched product (BLAS); the
        weights placed by the compiled pass if ``compiled``
        (:func:`optgait.nlp.kernels.rhs_weights`).
        """
        spread = kernels.rhs_weights(self.index, self.sign, lam, rp, rc, s, self._spread,
                                     compiled)
        return (jac_t @ spread[:, :, None])[:, :, 0]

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
    compiled: bool
    """The steps by the compiled kernel (:func:`optgait.nlp.kernels.row_steps`)."""

    def rhs(self, rc: Array) -> Array:
        """The Newton system's right-hand side for the complementarity residual ``rc``.

        The predictor's residual is ``s lam``.
        """
        local = self.rows.jt(self.lam, self.rp, rc, self.s, self.jac_t, self.compiled)
        return kernels.scatter_rhs(local, self.st.nb, self.rd, self.fixed, self.compiled)

    def steps(self, dy: Array, rc: Array) -> tuple[Array, Array]:
        """Steps of s and lam that go with the step ``dy`` for the residual ``rc``."""
        rows = self.rows
        return kernels.row_steps(self.jac_t, dy, self.st.nb, rows.index, rows.sign, self.rp,
                                 self.lam, self.s, rc, self.compiled)


class _Stop(Exception):
    """Ends the interior point with a failed status (a one-line reason)."""

    def __init__(self, status: str) -> None:
        super().__init__(status)
        self.status = status


def _compare_le(lhs: float, rhs: float, base: float) -> bool:
    """``lhs <= rhs`` up to rounding relative to ``base`` (Ipopt's ``Compare_le``)."""
    return bool(lhs - rhs <= 10.0 * float(np.finfo(float).eps) * abs(base))


@dataclass
class _Iterate:
    """Primal and dual variables: ``y`` (expanded), slacks, row and equality multipliers."""

    y: Array
    s: Array
    lam: Array
    nu: Array
    log_s_sum: float | None = None
    """``sum(log s)`` where a trial point computed it (the barrier term of the next line
    search's reference, the same number)."""


@dataclass(frozen=True)
class _Point:
    """One iteration's linearisation at an iterate (Nocedal-Wright 19.2's residuals)."""

    iterate: _Iterate
    objective: float
    ev: Evaluation
    rd: Array
    """Dual residual, the gradient of the Lagrangian."""
    rp: Array
    """Primal residual ``c - s``."""
    re: Array
    """Equality residual ``A y - b``."""
    comp: Array
    """Complementarity ``s lam``."""
    comp_sum: float
    """``sum(comp)``."""
    comp_max: float
    """``max(comp)``, at least 0."""
    lam_sum: float
    """The sum of the rows' multipliers."""
    mu: float
    """Average complementarity."""
    theta: float
    """Violation of the slack form, ``|c - s|_1 + |A y - b|_1`` (the filter's measure)."""
    viol: float
    """``max(|c - s|, |A y - b|)``."""
    bound_viol: float
    """Largest violation of a row, ``max(-c)``."""
    newton: _Newton


@dataclass(frozen=True)
class _Direction:
    """A factorised Newton matrix and a step of every variable."""

    factor: Factor
    dy: Array
    ds: Array
    dl: Array
    dnu: Array
    target: float
    """The barrier parameter the step aims at (0 for the predictor)."""
    decrement: float
    """``rd^T K^-1 rd``, the objective decrease a Newton step on the Lagrangian promises."""


@dataclass
class _Filter:
    """Ipopt's filter: pairs ``(theta, phi)`` a trial point must improve on in one of the two.

    Eq. 18, the margins included in the stored pairs. Reset when the barrier parameter
    changes (Ipopt's ``BacktrackingLineSearch::Reset``).
    """

    mu: float = math.nan
    entries: list[tuple[float, float]] = field(default_factory=list)

    def reset_for(self, mu: float) -> None:
        """Empty the filter if ``mu`` is not the barrier parameter of its entries."""
        if mu != self.mu:
            self.mu, self.entries = mu, []

    def acceptable(self, theta: float, phi: float) -> bool:
        """Whether ``(theta, phi)`` is not dominated by an entry."""
        return all(theta <= t or phi <= p for t, p in self.entries)

    def augment(self, theta: float, phi: float) -> None:
        """Add an entry (already with its margins)."""
        self.entries.append((theta, phi))


@dataclass
class _Best:
    """The least infeasible iterate seen (among feasible ones, the latest)."""

    tol: float
    y: Array | None = None
    lam: Array | None = None
    nu: Array | None = None
    violation: float = math.inf

    def offer(self, violation: float, y: Array, lam: Array | None, nu: Array | None) -> None:
        """Keep ``y`` if it is less infeasible (or feasible, and later).

        The arrays are kept, not copied: the solver makes new ones for every iterate.
        """
        if not math.isfinite(violation):
            return
        if violation < self.violation or (violation <= self.tol and self.violation <= self.tol):
            self.y, self.violation, self.lam, self.nu = y, violation, lam, nu


def _dot(a: Array, b: Array) -> float:
    """``a . b`` without BLAS."""
    # A BLAS dot of long vectors may start threads: on a loaded machine ddot of 18,000
    # entries took 6-15 ms (the whole iteration 12 ms); the sum of products takes 20 us.
    return float(np.einsum("i,i->", a, b))


def _finite(*arrays: Array) -> bool:
    """Every entry finite (a sum is NaN or inf where an entry is, and costs no copy)."""
    return all(math.isfinite(float(np.sum(a))) for a in arrays)


class _Solver:
    """One solve's state: the problem's fixed structures, counters and the best iterate."""

    def __init__(self, problem: WindowProblem, opts: Options) -> None:
        self.problem, self.opts = problem, opts
        self.start = time.perf_counter()
        self.st = st = problem.structure
        active = problem.sign != 0.0
        self.rows = _Rows(active, problem.sign, problem.bound)
        self.m = int(active.sum())
        self.sub = sub = _Substitution(st, problem.eq_matrix, problem.eq_rhs)
        self.A, self.b = sub.eq, sub.eq_rhs
        fixed_diagonal = np.zeros(st.n_vars)  # unit diagonal of the variables no node reads
        fixed_diagonal[problem.fixed] = 1.0
        fixed_diagonal[sub.elim] = 1.0
        self.fixed = np.flatnonzero(fixed_diagonal)  # np.union1d (np.unique imports numpy.ma)
        stiff = sub.stiff(problem.stiff, st.n_nodes)
        self.compiled = ldl = opts.compiled and kernels.available()
        self.system = _System(st, fixed_diagonal, stiff, problem.stiff_weight, self.A, self.b,
                              _AugmentedLayout(st, stiff, problem.stiff_weight, ldl,
                                               opts.ldl_residual)
                              if len(problem.stiff) else None,
                              _FoldedLayout(st, ldl and not len(problem.stiff)))
        self.best = _Best(opts.constr_viol_tol)
        self.delta = 0.0
        self.filter = _Filter()
        self.theta_max = self.theta_min = math.nan
        self.iterations = self.feasibility_iterations = self.trial_evaluations = 0
        self.skipped = self.feasibility_runs = 0
        self.pending: tuple[_Iterate, Evaluation, kernels.RowResiduals | None] | None = None
        """The derivatives at the full step's trial point, the iterate it would be, and its
        rows' residuals (None until computed)."""
        self.error = math.inf
        self.warm_started = False
        self._lam_rows, self._sigma_rows = np.zeros(active.shape), np.zeros(active.shape)

    # -- evaluations -----------------------------------------------------------------------

    def derivatives(self, y: Array, lam: Array, sigma: Array) -> Evaluation:
        """The evaluator's derivatives at ``y`` for the active rows' ``lam`` and ``sigma``.

        ``lam`` signed (the rows' derivative factor); both placed into the (N, M) layout in
        two buffers of this solve (zero at the inactive rows), which the evaluator copies.
        """
        rows = self.rows
        return self.problem.evaluator.derivatives(
            self.st.gather(y), rows.place(lam, self._lam_rows, True, self.compiled),
            rows.place(sigma, self._sigma_rows, compiled=self.compiled))

    def values(self, y: Array) -> tuple[float, Array]:
        """Cost and node rows at ``y`` (counted as a trial evaluation)."""
        f, r = self.problem.evaluator.values(self.st.gather(y))
        self.trial_evaluations += 1
        return float(np.sum(f)), r

    def violation(self, r: Array, y: Array) -> float:
        """Largest violation of a row or an equality [row units]."""
        c = self.rows.values(r)
        return float(max(np.max(-c, initial=0.0),
                         np.max(np.abs(self.A @ y - self.b), initial=0.0)))

    def elapsed(self) -> bool:
        """The wall time is used up."""
        return time.perf_counter() - self.start > self.opts.max_wall_time

    # -- the interior point ----------------------------------------------------------------

    def run(self, y0: Array, warm: WarmStart | None = None) -> Result:
        """Iterate from ``y0``: linearise, factorise, test, step.

        With ``warm`` (for these rows: :meth:`fits`) the slacks and multipliers start from
        it, else from the rows at ``y0``.
        """
        opts = self.opts
        y = self.sub.expand(np.array(y0, float))
        if not _finite(y):
            raise _Stop("Invalid_Number_Detected: the initial point is not finite")
        f, r = self.values(y)
        if not (math.isfinite(f) and _finite(r)):
            raise _Stop("Invalid_Number_Detected: the rows at the initial point are not finite")
        self.best.offer(self.violation(r, y), y, None, None)
        if warm is not None and self.fits(warm):
            self.warm_started = True
            s = np.maximum(warm.s, opts.warm_slack_push)
            state = _Iterate(y, s, np.maximum(warm.lam, opts.warm_mu / s), warm.nu.copy())
        else:
            s = np.maximum(self.rows.values(r), opts.slack_floor)
            state = _Iterate(y, s, opts.mu_init / s, np.zeros(len(self.b)))
        status = "Maximum_Iterations_Exceeded"
        restarts = 0
        mu_max = math.inf
        for it in range(opts.max_iter + 1):
            self.iterations = it
            point = self.linearise(state)
            if self.elapsed():
                status = "Maximum_WallTime_Exceeded"
                break
            predictor = self.factorise(point)
            if self.converged(point, predictor):
                return self.result(point.iterate, SUCCEEDED, point.objective,
                                   self.violation(point.ev.r, point.iterate.y))
            if it == opts.max_iter:
                break
            if it == 0:
                mu_max = opts.mu_max_fact * point.mu
            direction = self.compute_direction(point, predictor)
            # No acceptable step size, or multipliers running away from the barrier path:
            # restore feasibility or prove there is none.
            step = self.line_search(point, direction) if point.mu <= mu_max else None
            if step is None:
                outcome, y = self.feasibility_phase(point.iterate.y)
                restarts += 1
                if outcome != "restored" or restarts > 5:
                    status = outcome if outcome != "restored" else (
                        f"{RESTORATION_FAILED}: no acceptable step after 5 feasibility phases")
                    break
                step = self.restart(y, min(point.mu, mu_max))
            state = step
        return self.failed(status)

    def fits(self, warm: WarmStart) -> bool:
        """``warm`` is of these rows: the same active rows and equalities, finite values."""
        return (warm_fits(self.problem, warm) and len(warm.nu) == len(self.b)
                and _finite(warm.s, warm.lam, warm.nu))

    def linearise(self, it: _Iterate) -> _Point:
        """Derivatives and residuals at an iterate."""
        st, rows, sub = self.st, self.rows, self.sub
        pending, self.pending = self.pending, None
        if pending is not None and pending[0] is not it:
            pending = None
        ev = (pending[1] if pending is not None
              else self.derivatives(it.y, it.lam, it.lam / it.s))
        # (A non-finite Jacobian entry reaches the Lagrangian's gradient: 0 NaN is NaN. The
        # full step's costs and rows were checked as its trial point's, the same arrays.)
        if not _finite(*(() if pending is not None else (ev.f, ev.r)), ev.grad_lagrangian,
                       ev.newton):
            raise _Stop(f"Invalid_Number_Detected: a node function is not finite at "
                        f"iteration {self.iterations}")
        # (the full step's residuals were computed by its trial point: the same numbers)
        res = pending[2] if pending is not None and pending[2] is not None else (
            kernels.row_residuals(ev.r, rows.index, rows.sign, rows.bound, it.s, it.lam,
                                  self.compiled))
        re = self.A @ it.y - self.b
        bound_viol = res.bound_viol
        self.best.offer(max(bound_viol, float(np.max(np.abs(re), initial=0.0))), it.y,
                        it.lam, it.nu)
        sub.transform(ev)
        rd = kernels.window_scatter(ev.grad_lagrangian, st.nb, st.n_vars, self.compiled) + (
            self.A.T @ it.nu)
        rd[self.fixed] = 0.0
        rp, comp = res.rp, res.comp
        mu = float(res.comp_sum / max(self.m, 1))
        if not mu <= self.opts.max_multiplier or not res.lam_max <= self.opts.max_multiplier:
            raise _Stop(f"Diverging_Iterates: multipliers above {self.opts.max_multiplier:.0e}"
                        f" at iteration {self.iterations}")
        # The evaluator's buffers (a view): the line search's first trial point overwrites
        # them, and a second-order correction restores them first (:meth:`_relinearise`).
        newton = _Newton(st, rows, np.ascontiguousarray(ev.jac.transpose(0, 2, 1)), rd, rp,
                         it.s, it.lam, self.fixed, self.compiled)
        return _Point(
            iterate=it, objective=float(ev.f.sum()), ev=ev, rd=rd, rp=rp, re=re, comp=comp,
            comp_sum=res.comp_sum, comp_max=res.comp_max, lam_sum=res.lam_sum, mu=mu,
            theta=float(np.float64(res.rp_abs_sum) + np.abs(re).sum()),
            viol=float(max(np.float64(res.rp_abs_max), np.max(np.abs(re), initial=0.0))),
            bound_viol=bound_viol, newton=newton)

    def factorise(self, point: _Point) -> _Direction:
        """The regularised Newton matrix, the probe ``-K^-1 rd`` and the predictor.

        One solve with two right-hand sides gives the probe (the curvature test, the
        decrement) and the predictor (affine scaling) step.
        """
        factor, trial, sol, dnu = _regularised_factor(
            self.system, point.ev, self.delta,
            np.column_stack([-point.rd, point.newton.rhs(point.comp)]),
            np.column_stack([-point.re, -point.re]), self.opts)
        if factor is None:
            raise _Stop(f"Error_In_Step_Computation: the Newton matrix is not positive "
                        f"definite with a regularisation up to {trial:.1e}")
        if not _finite(sol, dnu):
            raise _Stop("Error_In_Step_Computation: the Newton step is not finite")
        opts = self.opts
        self.delta = trial / opts.regularisation_decrease if trial > 1e-20 else 0.0
        ds, dl = point.newton.steps(sol[:, 1], point.comp)
        # Stationarity as the Newton decrement rd^T K^-1 rd: the objective decrease a
        # Newton step on the Lagrangian promises. Unlike |rd|, it does not depend on the
        # coordinates: in control points the gradient sums terms of order 1/h^3 whose
        # rounding alone leaves |rd| far above any useful tolerance on fine grids. Its
        # blind spot: the barrier metric weighs a nearly active row's multiplier error by
        # s / lam, so the multipliers of such rows are less certain than the primal point.
        decrement = max(-_dot(point.rd, sol[:, 0]), 0.0)
        return _Direction(factor, sol[:, 1], ds, dl, dnu[:, 1] if dnu.ndim == 2 else dnu,
                          0.0, decrement)

    def converged(self, point: _Point, predictor: _Direction) -> bool:
        """Ipopt's test on the scaled errors, with the decrement for stationarity.

        The objective's distance to the optimum is about the total complementarity (the
        duality gap of the convex part) plus half the decrement: both are bounded, as Ipopt's
        superlinear decrease of mu does implicitly.
        """
        opts = self.opts
        scale_d = self._scale_d(point)
        scale_f = max(1.0, abs(point.objective))
        self.error = max(predictor.decrement / scale_f, point.viol, point.comp_max / scale_d)
        if opts.print_level:
            print(f"{self.iterations:4d} f={point.objective:.10e} decrement="
                  f"{predictor.decrement:.2e} inf_pr={point.viol:.2e} mu={point.mu:.2e} "
                  f"delta={self.delta:.1e}")
        return bool(self.error <= opts.tol and point.bound_viol <= opts.constr_viol_tol
                    and point.comp_sum <= 10.0 * opts.tol * scale_f)

    def _scale_d(self, point: _Point) -> float:
        """Ipopt's ``s_d``: the multipliers' average over 100, at least 1."""
        return float(max(1.0, (np.float64(point.lam_sum) + np.abs(point.iterate.nu).sum())
                         / max(self.m + len(self.b), 1) / 100.0))

    def compute_direction(self, point: _Point, predictor: _Direction) -> _Direction:
        """Mehrotra's centring target and corrector step from the predictor."""
        opts, it = self.opts, point.iterate
        mu = point.mu
        a_p = _max_step(it.s, predictor.ds, 1.0, self.compiled)
        a_d = _max_step(it.lam, predictor.dl, 1.0, self.compiled)
        mu_aff = kernels.affine_complementarity(it.s, predictor.ds, it.lam, predictor.dl, a_p,
                                                a_d, self.compiled) / max(self.m, 1)
        target = min(1.0, (mu_aff / mu) ** 3) * mu if mu > 0 else 0.0
        # Mehrotra's rule alone drives mu to zero while the nonlinear rows are still far from
        # feasible, and the iterates then creep along the boundary: keep the target at the
        # constraint violation while it is large.
        if point.viol > opts.centring_violation:
            target = max(target, min(mu, point.viol))
        # No lower than a tenth of the complementarity the stopping test needs (Ipopt's
        # mu_min): per row below tol scale_d, in all below 10 tol max(1, |f|).
        scale_d = self._scale_d(point)
        scale_f = max(1.0, abs(point.objective))
        target = max(target, 0.1 * opts.tol * min(scale_d, scale_f / max(self.m, 1)))
        rc = point.comp + predictor.ds * predictor.dl - target
        dy, dnu = predictor.factor.solve(point.newton.rhs(rc), -point.re)
        if not _finite(dy, dnu):
            raise _Stop("Error_In_Step_Computation: the corrector step is not finite")
        ds, dl = point.newton.steps(dy, rc)
        return _Direction(predictor.factor, dy, ds, dl, dnu, target, predictor.decrement)

    # -- the step ----------------------------------------------------------------------------

    def _trial(self, y: Array, s: Array, dy: Array, ds: Array, alpha: float, mu: float,
               nxt: _Iterate | None = None
               ) -> tuple[Array, Array, float, float, float, Array] | None:
        """The trial point's ``(y, s, theta, phi, f, r)``, None where it is not finite.

        With ``nxt`` (the iterate the trial point would become) the derivatives are
        evaluated there, not just the values, and kept for :meth:`linearise` (the full step
        is accepted in most iterations, and then costs no evaluation of its own), with its
        rows' residuals and ``sum(log s)``; its rows ``r`` are then the evaluator's buffer,
        which the next evaluation refills.
        """
        if nxt is None:
            y_t = self.sub.expand(y + alpha * dy)
            s_t = s + alpha * ds
            f_t, r_t = self.values(y_t)
        else:
            y_t, s_t = nxt.y, nxt.s
            ev = self.derivatives(y_t, nxt.lam, nxt.lam / s_t)
            self.pending = (nxt, ev, None)
            f_t, r_t = float(np.sum(ev.f)), ev.r  # (the buffer: copied before a refill)
            self.trial_evaluations += 1
        if not (math.isfinite(f_t) and _finite(r_t)) or not np.all(s_t > 0.0):
            return None
        rows = self.rows  # |c - s|_1 by the residuals' pass
        # (at the full step with the iterate's multipliers: its residuals are the next
        # linearisation's, the same numbers from the same rows)
        res = kernels.row_residuals(r_t, rows.index, rows.sign, rows.bound, s_t,
                                    s_t if nxt is None else nxt.lam, self.compiled)
        if nxt is not None:
            self.pending = (nxt, ev, res)
        theta = float(np.float64(res.rp_abs_sum) + np.abs(self.A @ y_t - self.b).sum())
        log_s_sum = float(np.log(s_t).sum())
        if nxt is not None:  # (the next line search's barrier term, if this step is taken)
            nxt.log_s_sum = log_s_sum
        phi = f_t - mu * log_s_sum
        if not (math.isfinite(theta) and math.isfinite(phi)):
            return None
        return y_t, s_t, theta, phi, f_t, r_t

    def _acceptable(self, theta: float, phi: float, alpha: float, ref: tuple[float, float, float]
                    ) -> tuple[bool, bool]:
        """Ipopt's test of a trial point (``FilterLSAcceptor::CheckAcceptabilityOfTrialPoint``).

        ``ref`` is the current iterate's ``(theta, phi, grad phi^T d)``. Returns whether
        the point is accepted and whether by Armijo's condition (an f-type step, which does
        not augment the filter).
        """
        opts = self.opts
        theta0, phi0, gphi = ref
        if theta > self.theta_max:
            return False, False
        ftype = (gphi < 0.0 and alpha * (-gphi) ** opts.s_phi
                 > opts.delta_switch * theta0 ** opts.s_theta and theta0 <= self.theta_min)
        if ftype:  # eq. 20
            accept = _compare_le(phi - phi0, opts.eta_phi * alpha * gphi, phi0)
        else:  # eq. 18, with Ipopt's bound on the increase of phi
            base = math.log10(abs(phi0)) if abs(phi0) > 10.0 else 1.0
            if phi > phi0 and math.log10(phi - phi0) > opts.obj_max_inc + base:
                return False, False
            accept = (_compare_le(theta, (1.0 - opts.gamma_theta) * theta0, theta0)
                      or _compare_le(phi - phi0, -opts.gamma_phi * theta0, phi0))
        return bool(accept and self.filter.acceptable(theta, phi)), ftype

    def _alpha_min(self, theta0: float, gphi: float) -> float:
        """The smallest step size before the feasibility phase (eq. 23)."""
        opts = self.opts
        alpha_min = opts.gamma_theta
        if gphi < 0.0:
            alpha_min = min(alpha_min, opts.gamma_phi * theta0 / -gphi)
            if theta0 <= self.theta_min:
                alpha_min = min(alpha_min, opts.delta_switch * theta0 ** opts.s_theta
                                / (-gphi) ** opts.s_phi)
        return opts.alpha_min_frac * alpha_min

    def line_search(self, point: _Point, d: _Direction) -> _Iterate | None:
        """The filter line search on the primal step (Waechter-Biegler section 2.3).

        Backtracks from the fraction-to-the-boundary step size until a trial point is
        acceptable, with second-order corrections after a first trial point that increases
        the violation; None where the step size falls below ``alpha_min`` (the caller starts
        the feasibility phase). The multipliers take a step size of their own, the
        fraction to the boundary of the rows' multipliers (Ipopt's ``alpha_dual``).
        """
        opts, it = self.opts, point.iterate
        tau = max(opts.tau_min, 1.0 - point.mu)
        alpha_max = _max_step(it.s, d.ds, tau, self.compiled)
        if not opts.line_search:
            return self._accept(point, d.dy, d.ds, d.dl, d.dnu, alpha_max, d.target, tau)
        mu = d.target
        phi0 = point.objective - mu * (float(np.log(it.s).sum()) if it.log_s_sum is None
                                       else it.log_s_sum)
        theta0 = point.theta
        # grad phi^T d: grad f^T dy from the Lagrangian's gradient (J_c dy = ds - rp, A dy
        # = -re), less the barrier's mu sum ds / s.
        gphi = (_dot(point.rd, d.dy) + _dot(it.nu, point.re) + _dot(it.lam, d.ds - point.rp)
                - mu * kernels.quotient_sum(d.ds, it.s, self.compiled))
        if math.isnan(self.theta_max):
            self.theta_max = opts.theta_max_fact * max(1.0, theta0)
            self.theta_min = opts.theta_min_fact * max(1.0, theta0)
        self.filter.reset_for(mu)
        ref = (theta0, phi0, gphi)
        alpha_min = max(self._alpha_min(theta0, gphi), 1e-14 * alpha_max)
        alpha = alpha_max
        first = True
        full = self._accept(point, d.dy, d.ds, d.dl, d.dnu, alpha, mu, tau)
        while first or alpha >= alpha_min:
            trial = self._trial(it.y, it.s, d.dy, d.ds, alpha, mu, full if first else None)
            accepted, ftype = (False, False) if trial is None else self._acceptable(
                trial[2], trial[3], alpha, ref)
            if accepted:
                if not ftype:
                    self.filter.augment((1.0 - opts.gamma_theta) * theta0,
                                        phi0 - opts.gamma_phi * theta0)
                self.skipped = 0
                return full if first else self._accept(point, d.dy, d.ds, d.dl, d.dnu, alpha,
                                                       mu, tau, alpha / alpha_max)
            if first and trial is not None and trial[2] >= theta0 and opts.max_soc:
                trial = (*trial[:5], trial[5].copy())  # (the evaluator's buffer, refilled now)
                self._relinearise(point)
                soc = self.second_order_correction(point, d, alpha, trial, ref, tau)
                if soc is not None:
                    self.skipped = 0
                    return soc
            first = False
            alpha *= opts.backtrack
        # No acceptable step. At a point that meets every row (the violation below the
        # tolerance) the feasibility phase has nothing to restore: the step is taken as it
        # is (a rounding-level direction near the optimum), a few times at most.
        if point.bound_viol <= opts.constr_viol_tol and float(np.max(
                np.abs(point.re), initial=0.0)) <= opts.constr_viol_tol and self.skipped < 5:
            self.skipped += 1
            return self._accept(point, d.dy, d.ds, d.dl, d.dnu, alpha_max, mu, tau)
        return None

    def _relinearise(self, point: _Point) -> None:
        """The current point's Jacobians back in the evaluator's buffers.

        ``point.newton`` reads them; the first trial point's derivatives took their place.
        """
        it = point.iterate
        self.pending = None
        ev = self.derivatives(it.y, it.lam, it.lam / it.s)
        self.sub.transform(ev)
        if not np.shares_memory(ev.jac, point.newton.jac_t):  # an evaluator with fresh arrays
            np.copyto(point.newton.jac_t, ev.jac.transpose(0, 2, 1))

    def second_order_correction(self, point: _Point, d: _Direction, alpha: float,
                                trial: tuple[Array, Array, float, float, float, Array],
                                ref: tuple[float, float, float], tau: float
                                ) -> _Iterate | None:
        """Ipopt's second-order correction (section 2.4, ``TrySecondOrderCorrection``).

        The step that meets the accumulated residual ``c_soc = alpha_soc c_soc + (c - s)(x+)``
        with the same factorisation, accepted against the original step size.
        """
        opts, it = self.opts, point.iterate
        rp_soc, re_soc = point.rp.copy(), point.re.copy()
        alpha_soc, theta_old, theta_trial = alpha, 0.0, trial[2]
        rc = point.comp - d.target
        for count in range(opts.max_soc):
            if count and theta_trial > opts.kappa_soc * theta_old:
                break
            theta_old = theta_trial
            y_t, s_t = trial[0], trial[1]
            rp_soc = alpha_soc * rp_soc + (self.rows.values(trial[5]) - s_t)
            re_soc = alpha_soc * re_soc + (self.A @ y_t - self.b)
            newton = replace(point.newton, rp=rp_soc)
            dy, dnu = d.factor.solve(newton.rhs(rc), -re_soc)
            if not _finite(dy, dnu):
                return None
            ds, dl = newton.steps(dy, rc)
            alpha_soc = _max_step(it.s, ds, tau, self.compiled)
            nxt = self._trial(it.y, it.s, dy, ds, alpha_soc, d.target)
            if nxt is None:
                return None
            accepted, ftype = self._acceptable(nxt[2], nxt[3], alpha, ref)
            if accepted:
                if not ftype:
                    self.filter.augment((1.0 - opts.gamma_theta) * ref[0],
                                        ref[1] - opts.gamma_phi * ref[0])
                return self._accept(point, dy, ds, dl, dnu, alpha_soc, d.target, tau)
            trial, theta_trial = nxt, nxt[2]
        return None

    def _accept(self, point: _Point, dy: Array, ds: Array, dl: Array, dnu: Array,
                alpha: float, mu: float, tau: float, cut: float = 1.0) -> _Iterate:
        """The next iterate: the primal step ``alpha`` and the multipliers' own.

        The multipliers' step size is the fraction to their boundary (times ``cut``, the
        line search's reduction, see :attr:`Options.dual_follows_primal`); they are then
        kept near ``mu / s`` (eq. 16).
        """
        it, opts = point.iterate, self.opts
        a_d = _max_step(it.lam, dl, tau, self.compiled)
        if opts.dual_follows_primal:
            a_d *= cut
        y = self.sub.expand(it.y + alpha * dy)
        s, lam = kernels.accept_rows(it.s, ds, it.lam, dl, alpha, a_d, mu, opts.kappa_sigma,
                                     self.compiled)
        return _Iterate(y, s, lam, it.nu + a_d * dnu)

    def restart(self, y: Array, mu: float) -> _Iterate:
        """The interior point's iterate at the feasibility phase's point.

        Slacks at the rows (at least ``mu``), multipliers ``mu / s``, the equalities'
        multipliers zero.
        """
        _, r = self.values(y)
        mu = max(mu, self.opts.tol)
        s = np.maximum(self.rows.values(r), mu)
        return _Iterate(y, s, mu / s, np.zeros(len(self.b)))

    # -- feasibility -------------------------------------------------------------------------

    def feasibility_phase(self, y: Array) -> tuple[str, Array]:
        """The quadratic penalty method on the violation from ``y`` (Nocedal-Wright 17.1).

        Newton steps, with the interior point's regularised factorisation, on
        ``P(y) = f(y) + (S / 2) |min(c(y), 0)|^2`` subject to ``A y = b`` (its Hessian,
        ``H_f + S sum_V (J_i^T J_i + c_i hess c_i)`` over the violated rows V, has the band
        of the Newton matrix: it is the Newton matrix with multipliers ``-S c`` and weights
        ``S`` on V), cut back until Armijo's condition on ``P`` holds. ``S`` starts at
        ``feasibility_penalty`` times the objective over the squared violation and grows by
        ``penalty_growth`` whenever ``P`` is stationary. A feasible problem's penalty
        minimisers have violations ``|lam| / S`` (bounded multipliers ``lam``), so each
        growth divides the violation; limit points of an infeasible one are stationary
        points of the violation with a nonzero violation (Nocedal-Wright, theorem 17.2): a
        growth that leaves more than ``infeasibility_ratio`` of the violation ``|min(c,
        0)|_2`` says the problem is locally infeasible.

        Returns ``("restored", y)`` once the violation is within ``constr_viol_tol`` (a point
        that is only less infeasible led back to the same failure of the line search, phase
        after phase), ``(INFEASIBLE, y)``, or a failed status.
        """
        opts, st, rows = self.opts, self.st, self.rows
        self.feasibility_runs += 1
        self.pending = None  # its derivatives overwrite the evaluator's buffers
        penalty = smooth = math.nan
        previous = math.inf
        delta = 0.0

        def soft(c: Array) -> tuple[Array, Array, Array]:
            """``rho(c) = (c - sqrt(c^2 + 4 smooth)) / 2`` and its two derivatives."""
            q = np.sqrt(c * c + 4.0 * smooth)
            return 0.5 * (c - q), 0.5 * (1.0 - c / q), -2.0 * smooth / q**3

        def merit(f: float, c: Array) -> float:
            rho = soft(c)[0]
            return f + 0.5 * penalty * _dot(rho, rho)

        for k in range(opts.feasibility_max_iter):
            if self.elapsed():
                return "Maximum_WallTime_Exceeded", y
            f0, r0 = self.values(y)
            c = rows.values(r0)
            v = np.minimum(c, 0.0)
            re = self.A @ y - self.b
            squared = _dot(v, v)
            worst = float(max(np.max(-v, initial=0.0), np.max(np.abs(re), initial=0.0)))
            if k == 0:
                penalty = opts.feasibility_penalty * max(1.0, abs(f0)) / max(squared, 1e-300)
                smooth = (opts.feasibility_smoothing * worst) ** 2
            if worst <= opts.constr_viol_tol:
                return "restored", y
            rho, d_rho, dd_rho = soft(c)
            ev = self.derivatives(y, -penalty * rho * d_rho,
                                  penalty * (d_rho * d_rho + rho * dd_rho))
            if not _finite(ev.f, ev.r, ev.jac, ev.grad_lagrangian, ev.newton):
                return f"{RESTORATION_FAILED}: a node function is not finite", y
            self.sub.transform(ev)
            grad = st.scatter(ev.grad_lagrangian)
            grad[self.fixed] = 0.0
            factor, trial, step, _ = _regularised_factor(
                self.system, ev, delta, -grad[:, None], -re[:, None], opts)
            if factor is None or not _finite(step):
                return f"{RESTORATION_FAILED}: no positive definite penalty Hessian", y
            delta = trial / opts.regularisation_decrease if trial > 1e-20 else 0.0
            d = step[:, 0]
            decrement = max(-_dot(grad, d), 0.0)
            p0 = merit(f0, c)
            self.feasibility_iterations += 1
            if opts.print_level:
                print(f"   feasibility {k:3d} |v|={math.sqrt(squared):.3e} max={worst:.3e} "
                      f"S={penalty:.1e} smoothing={math.sqrt(smooth):.1e} "
                      f"decrement={decrement:.2e}")
            alpha = 1.0
            if decrement > opts.tol * max(1.0, abs(p0)):
                while alpha >= 1e-6:
                    y_t = self.sub.expand(y + alpha * d)
                    f_t, r_t = self.values(y_t)
                    if math.isfinite(f_t) and _finite(r_t) and merit(
                            f_t, rows.values(r_t)) <= p0 - 1e-4 * alpha * decrement:
                        break
                    alpha *= 0.5
            else:
                alpha = 0.0
            if alpha >= 1e-6:
                y = y_t
                self.best.offer(self.violation(r_t, y), y, None, None)
                continue
            # P is stationary (or no step decreases it): judge the violation, then tighten.
            norm = math.sqrt(squared)
            if norm > opts.infeasibility_ratio * previous:
                return INFEASIBLE, y
            previous = norm
            penalty *= opts.penalty_growth
            smooth /= opts.penalty_growth
        return f"{RESTORATION_FAILED}: the feasibility phase reached its iteration limit", y

    # -- the result --------------------------------------------------------------------------

    def result(self, it: _Iterate, status: str, objective: float, violation: float) -> Result:
        """The result at an iterate (with its :class:`WarmStart` on success)."""
        warm = (WarmStart(index=self.rows.index, s=it.s, lam=it.lam, nu=it.nu,
                          n_eq=len(self.problem.eq_rhs)) if status == SUCCEEDED else None)
        return Result(y=it.y, lam=self.rows.place(it.lam),
                      nu=self.sub.multipliers(it.nu, len(self.problem.eq_rhs)),
                      objective=objective, status=status, iterations=self.iterations,
                      error=self.error, violation=violation,
                      feasibility_iterations=self.feasibility_iterations,
                      trial_evaluations=self.trial_evaluations, warm=warm,
                      warm_started=self.warm_started)

    def failed(self, status: str) -> Result:
        """The least infeasible iterate, after the feasibility phase has judged it.

        A failure that leaves every iterate infeasible may be the problem's: the feasibility
        phase, from the least infeasible iterate, tells a locally infeasible problem apart
        (unless one has judged already).
        """
        opts = self.opts
        if status != INFEASIBLE and self.best.y is not None and not self.feasibility_runs and (
                self.best.violation > opts.constr_viol_tol) and not self.elapsed():
            try:
                outcome, _ = self.feasibility_phase(self.best.y)
            except Exception:  # the diagnosis is optional; the status stands
                outcome = status
            if outcome == INFEASIBLE:
                status = INFEASIBLE
        best = self.best
        if best.y is None:
            raise _Stop(status)
        objective, r = self.values(best.y)
        if not math.isfinite(objective):
            objective = 0.0
        lam = np.zeros(self.m) if best.lam is None else best.lam
        nu = np.zeros(len(self.b)) if best.nu is None else best.nu
        return self.result(_Iterate(best.y, np.ones(self.m), lam, nu), status, objective,
                           self.violation(r, best.y))


def start_points(problem: WindowProblem) -> Callable[[Array], Array]:
    """The map from a point to the one :func:`solve` starts from there (a copy).

    The variables that the linear equalities it eliminates (:class:`_Substitution`) tie are
    computed from the others.
    """
    sub = _Substitution(problem.structure, problem.eq_matrix, problem.eq_rhs)
    return lambda y: sub.expand(np.asarray(y, float))


def warm_fits(problem: WindowProblem, warm: WarmStart) -> bool:
    """Whether :func:`solve` starts from ``warm`` on ``problem``.

    It does where ``warm`` is of the problem's rows: the same active rows and equalities.
    """
    return bool(np.array_equal(warm.index, np.flatnonzero((problem.sign != 0.0).ravel()))
                and warm.n_eq == len(problem.eq_rhs))


def solve(problem: WindowProblem, y0: Array, options: Options | None = None,
          warm: WarmStart | None = None) -> Result:
    """Minimise ``problem`` from ``y0`` (see the module's docstring for the method).

    ``warm``: slacks and multipliers to start from (a previous solve's ``Result.warm``;
    ignored unless it is of this problem's rows, ``Result.warm_started`` says).

    Never raises for a numerical failure and never returns a non-finite value: a failure is
    a status, with the least infeasible iterate (``y0`` if nothing better).
    """
    opts = options or Options()
    with np.errstate(all="ignore"):  # every value is checked; no warnings leak
        solver: _Solver | None = None
        try:
            solver = _Solver(problem, opts)
            return solver.run(y0, warm)
        except _Stop as stop:
            status = stop.status
        except Exception as exc:  # every failure inside becomes a status
            status = f"Error_In_Step_Computation: {type(exc).__name__}: {_one_line(exc)}"
        if solver is not None:
            try:
                return solver.failed(status)
            except Exception:  # fall through to the initial point
                pass
        return _initial_result(problem, y0, status, solver)


def _one_line(exc: BaseException) -> str:
    """An exception's message on one line, shortened."""
    text = " ".join(str(exc).split())
    return text[:200] if text else "(no message)"


def _initial_result(problem: WindowProblem, y0: Array, status: str,
                    solver: _Solver | None) -> Result:
    """The failed result at ``y0`` (finite: non-finite entries are zeroed)."""
    y = np.nan_to_num(np.array(y0, float), nan=0.0, posinf=0.0, neginf=0.0)
    shape = problem.sign.shape
    return Result(y=y, lam=np.zeros(shape), nu=np.zeros(len(problem.eq_rhs)), objective=0.0,
                  status=status, iterations=0 if solver is None else solver.iterations,
                  error=math.inf, violation=math.inf)
