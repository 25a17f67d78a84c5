"""The window interior point against general solvers on small problems of its form."""

from dataclasses import dataclass

import numpy as np
import proxsuite
import pytest
from scipy.optimize import minimize

from optgait.nlp import interior_point as ip
from optgait.nlp import kernels

N = 12


@pytest.fixture(autouse=True)
def _cache(tmp_path_factory: pytest.TempPathFactory, monkeypatch: pytest.MonkeyPatch) -> None:
    """Compiled libraries go to a session directory, not the user's cache."""
    monkeypatch.setenv("OPTGAIT_CACHE_DIR", str(tmp_path_factory.getbasetemp() / "cache"))


def _needs_kernels(ldl: bool) -> None:
    if ldl and not kernels.available():
        pytest.skip("no C compiler for optgait.nlp.kernels")


def _upper(matrices: np.ndarray) -> np.ndarray:
    """Upper triangles row by row, the form the solver reads."""
    rows, cols = np.triu_indices(matrices.shape[-1])
    return matrices[:, rows, cols]


@dataclass
class Quadratic:
    """Per node: 1/2 |B y_k - t_k|^2 + 1/2 w (D y_k)^2, rows ``E y_k`` (one per node)."""

    B: np.ndarray
    D: np.ndarray
    E: np.ndarray
    t: np.ndarray
    w: float

    def values(self, windows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        res = windows @ self.B.T - self.t
        f = 0.5 * np.sum(res**2, axis=1) + 0.5 * self.w * (windows @ self.D) ** 2
        return f, (windows @ self.E)[:, None]

    def derivatives(self, windows: np.ndarray, lam: np.ndarray,
                    sigma: np.ndarray) -> ip.Evaluation:
        f, r = self.values(windows)
        n = len(windows)
        hess = self.B.T @ self.B + self.w * np.outer(self.D, self.D)
        grad = ((windows @ self.B.T - self.t) @ self.B
                + self.w * (windows @ self.D)[:, None] * self.D)
        jac = np.broadcast_to(self.E, (n, 1, len(self.E))).copy()
        newton = hess[None] + sigma[:, 0, None, None] * np.outer(self.E, self.E)[None]
        return ip.Evaluation(f=f, r=r, jac=jac, grad_lagrangian=grad - lam[:, :1] * self.E,
                             newton=_upper(newton))


def _dense(problem: Quadratic, st: ip.WindowStructure) -> tuple[np.ndarray, ...]:
    """The same QP assembled densely: 1/2 y^T H y + g^T y, rows G y, equalities."""
    n = st.n_vars
    H = np.zeros((n, n))
    g = np.zeros(n)
    G = np.zeros((N, n))
    hess = problem.B.T @ problem.B + problem.w * np.outer(problem.D, problem.D)
    for k in range(N):
        sl = slice(k, k + st.width)
        H[sl, sl] += hess
        g[sl] -= problem.t[k] @ problem.B
        G[k, sl] = problem.E
    return H, g, G


VELOCITY = np.array([-0.5, 0.0, 0.5])
"""A node's velocity from its first three control points (h = 1)."""
ACCELERATION = np.array([1.0, -2.0, 1.0])


def _equalities(kind: str, n_vars: int) -> tuple[np.ndarray, np.ndarray]:
    """Rows A y = b: the first node's velocity zero (``start``); zero velocity and
    acceleration at both ends (``rest``, which the solver eliminates) plus a position row
    coupling the ends (``rest+coupled``, which stays a Schur complement)."""
    rows = [(0, VELOCITY, 0.0)]
    if kind.startswith("rest"):
        rows += [(0, ACCELERATION, 0.0), (N - 1, VELOCITY, 0.0), (N - 1, ACCELERATION, 0.0)]
    eq = np.zeros((len(rows), n_vars))
    for i, (node, coefs, _) in enumerate(rows):
        eq[i, node:node + 3] = coefs
    rhs = np.array([r[2] for r in rows])
    if kind == "rest+coupled":  # the last node's position 0.3 above the first's
        row = np.zeros(n_vars)
        row[:3] -= [1 / 6, 4 / 6, 1 / 6]
        row[N - 1:N + 2] += [1 / 6, 4 / 6, 1 / 6]
        eq, rhs = np.vstack([eq, row]), np.append(rhs, 0.3)
    return eq, rhs


@pytest.mark.parametrize("kind", ["start", "rest", "rest+coupled"])
def test_quadratic_program_matches_proxsuite(kind: str) -> None:
    """Primal point and both kinds of multipliers against proxsuite's, with equality rows
    eliminated by substitution and kept in a Schur complement."""
    rng = np.random.default_rng(2)
    weights = np.array([1 / 6, 4 / 6, 1 / 6, 0.0])
    problem = Quadratic(B=weights[None, :], D=np.array([-1.0, 3.0, -3.0, 1.0]),
                        E=weights.copy(), t=np.sin(np.linspace(0, 3, N))[:, None] * 2, w=0.3)
    st = ip.WindowStructure(N, 1)
    upper = 1.2
    sign = -np.ones((N, 1))
    bound = np.full((N, 1), upper)
    eq, rhs = _equalities(kind, st.n_vars)
    result = ip.solve(ip.WindowProblem(st, sign, bound, problem, eq, rhs),
                      rng.standard_normal(st.n_vars), ip.Options(tol=1e-10))
    assert result.status == "Solve_Succeeded"

    H, g, G = _dense(problem, st)
    qp = proxsuite.proxqp.dense.QP(st.n_vars, len(rhs), N)
    qp.settings.eps_abs = 1e-12
    qp.init(H, g, eq, rhs, G, np.full(N, -1e20), np.full(N, upper))
    qp.solve()
    np.testing.assert_allclose(result.y, qp.results.x, atol=1e-7)
    np.testing.assert_allclose(eq @ result.y, rhs, atol=1e-10)
    # The bound is active somewhere and the multipliers are the QP's (same sign convention).
    assert np.max(G @ result.y) == pytest.approx(upper, abs=1e-8)
    np.testing.assert_allclose(result.lam[:, 0], np.maximum(qp.results.z, 0.0), atol=1e-6)
    np.testing.assert_allclose(result.nu, qp.results.y, rtol=1e-6, atol=1e-7)


@pytest.mark.parametrize("kind", ["start", "rest", "rest+coupled"])
def test_substitution_eliminates_the_end_rows(kind: str) -> None:
    """The rows at one end are solved for the variables outside one block of every reader's
    window, and the nodes see the eliminated variables through their local maps."""
    st = ip.WindowStructure(N, 1)
    eq, rhs = _equalities(kind, st.n_vars)
    sub = ip._Substitution(st, eq, rhs)
    assert len(sub.rest) == (1 if kind == "rest+coupled" else 0)
    z = np.random.default_rng(0).standard_normal(st.n_vars)
    y = sub.expand(z)
    np.testing.assert_allclose(eq[:len(eq) - len(sub.rest)] @ y, rhs[:len(eq) - len(sub.rest)],
                               atol=1e-12)
    windows = st.gather(y)
    zero_elim = z.copy()
    zero_elim[sub.elim] = 0.0  # the eliminated entries of z are never read
    local = st.gather(zero_elim)
    offset = st.gather(sub.expand(np.zeros(st.n_vars)))
    for n_index, j in enumerate(sub.nodes.tolist()):
        np.testing.assert_allclose(windows[j], sub.maps[n_index] @ local[j] + offset[j],
                                   atol=1e-12)


@dataclass
class Disc:
    """Points y_k (2D, nb = 2) pulled to targets and kept in the unit disc: a curved row."""

    t: np.ndarray

    def values(self, windows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        p = windows[:, 2:4]
        diff = windows[:, 2:4] - windows[:, 0:2]
        f = 0.5 * np.sum((p - self.t) ** 2, axis=1) + 0.5 * np.sum(diff**2, axis=1)
        return f, np.sum(p**2, axis=1)[:, None]

    def derivatives(self, windows: np.ndarray, lam: np.ndarray,
                    sigma: np.ndarray) -> ip.Evaluation:
        f, r = self.values(windows)
        n = len(windows)
        p = windows[:, 2:4]
        grad = np.zeros((n, 8))
        diff = windows[:, 2:4] - windows[:, 0:2]
        grad[:, 2:4] = p - self.t + diff
        grad[:, 0:2] = -diff
        jac = np.zeros((n, 1, 8))
        jac[:, 0, 2:4] = 2 * p
        hess = np.zeros((n, 8, 8))
        for prev, cur in ((0, 2), (1, 3)):
            hess[:, prev, prev] = 1.0
            hess[:, prev, cur] = hess[:, cur, prev] = -1.0
            hess[:, cur, cur] = 2.0 - 2.0 * lam[:, 0]
        newton = hess + sigma[:, 0, None, None] * jac[:, 0, :, None] * jac[:, 0, None, :]
        grad_l = grad - lam[:, :1] * jac[:, 0]
        return ip.Evaluation(f=f, r=r, jac=jac, grad_lagrangian=grad_l, newton=_upper(newton))


def test_curved_rows_match_slsqp() -> None:
    """A nonlinear row (|p| <= 1) with its Hessian in the Lagrangian, against SLSQP."""
    n = 8
    angle = np.linspace(0, np.pi, n)
    targets = 1.5 * np.column_stack([np.cos(angle), np.sin(angle)])
    problem = Disc(targets)
    st = ip.WindowStructure(n, 2)
    # Node k reads blocks k and k+1 (entries 0..3 of its window); blocks k+2, k+3 are
    # read by nobody but the last nodes' windows with zero weight: hold the unread ones.
    fixed = np.arange(2 * (n + 1), st.n_vars)
    result = ip.solve(ip.WindowProblem(st, -np.ones((n, 1)), np.ones((n, 1)), problem,
                                       np.zeros((0, st.n_vars)), np.zeros(0), fixed),
                      np.zeros(st.n_vars), ip.Options(tol=1e-10))
    assert result.status == "Solve_Succeeded"

    def total(y: np.ndarray) -> float:
        full = np.zeros(st.n_vars)
        full[: 2 * (n + 1)] = y
        return float(problem.values(st.gather(full))[0].sum())

    cons = [{"type": "ineq", "fun": (lambda y, k=k: 1.0 - y[2 * k + 2] ** 2 - y[2 * k + 3] ** 2)}
            for k in range(n)]
    ref = minimize(total, np.zeros(2 * (n + 1)), constraints=cons, method="SLSQP",
                   options={"ftol": 1e-14, "maxiter": 500})
    assert ref.success
    np.testing.assert_allclose(result.y[: 2 * (n + 1)], ref.x, atol=1e-6)
    assert result.objective == pytest.approx(ref.fun, rel=1e-8)
    # Every target lies outside the disc: every row is active, with a positive multiplier.
    assert np.all(result.lam[:, 0] > 1e-3)


def _dense_of_blocks(st: ip.WindowStructure, upper: np.ndarray) -> np.ndarray:
    """The sum of the per-node symmetric blocks (upper triangles row by row), dense."""
    rows, cols = np.triu_indices(st.width)
    H = np.zeros((st.n_vars, st.n_vars))
    for k in range(st.n_nodes):
        block = np.zeros((st.width, st.width))
        block[rows, cols] = upper[k]
        block[cols, rows] = upper[k]
        sl = slice(k * st.nb, k * st.nb + st.width)
        H[sl, sl] += block
    return H


@pytest.mark.parametrize("nb", [1, 2, 3])
def test_substitution_transforms_like_the_dense_chain_rule(nb: int) -> None:
    """With several variables per block (nb = 3 is the gait with its ZMP slack), rows on some
    of them at both ends: the transformed gradients, Jacobians and Newton blocks are the
    dense chain rule through ``y = T z + e``, and the multipliers make the gradient
    stationary at the eliminated variables."""
    n = 9
    st = ip.WindowStructure(n, nb)
    rows = []
    specs = [(VELOCITY, 0), (ACCELERATION, 0)] + ([(VELOCITY, nb - 1)] if nb > 1 else [])
    for first in (0, (n - 1) * nb):  # node 0's and node n-1's first three blocks
        for coefs, var in specs:
            row = np.zeros(st.n_vars)
            row[first + var:first + var + 3 * nb:nb] = coefs
            rows.append(row)
    A = np.array(rows)
    b = np.random.default_rng(1).standard_normal(len(A))
    sub = ip._Substitution(st, A, b)
    assert len(sub.rest) == 0 and len(sub.groups) == 2
    # T and e of y = T z + e, numerically from expand (it is affine).
    e = sub.expand(np.zeros(st.n_vars))
    T = np.column_stack([sub.expand(np.eye(st.n_vars)[j]) - e for j in range(st.n_vars)])
    np.testing.assert_allclose(A @ e, b, atol=1e-12)
    np.testing.assert_allclose(A @ T, 0.0, atol=1e-12)
    rng = np.random.default_rng(2)
    width = st.width
    grad = rng.standard_normal((n, width))
    jac = rng.standard_normal((n, 2, width))
    sym = rng.standard_normal((n, width, width))
    newton = _upper(sym + sym.transpose(0, 2, 1))
    ev = ip.Evaluation(f=np.zeros(n), r=np.zeros((n, 2)), jac=jac.copy(),
                       grad_lagrangian=grad.copy(), newton=newton.copy())
    sub.transform(ev)
    H_y = _dense_of_blocks(st, newton)
    np.testing.assert_allclose(_dense_of_blocks(st, ev.newton), T.T @ H_y @ T, atol=1e-9)
    np.testing.assert_allclose(st.scatter(ev.grad_lagrangian), T.T @ st.scatter(grad),
                               atol=1e-9)
    for k in range(n):  # each row's Jacobian through the node's own map
        J_y = np.zeros((2, st.n_vars))
        J_y[:, k * nb:k * nb + width] = jac[k]
        J_z = np.zeros((2, st.n_vars))
        J_z[:, k * nb:k * nb + width] = ev.jac[k]
        np.testing.assert_allclose(J_z, J_y @ T, atol=1e-9)
    # Stationarity at the eliminated variables with the recovered multipliers.
    nu = sub.multipliers(np.zeros(0), len(A))
    np.testing.assert_allclose((st.scatter(grad) + A.T @ nu)[sub.elim], 0.0, atol=1e-9)


@pytest.mark.parametrize("ldl", [True, False], ids=["ldl", "lu"])
@pytest.mark.parametrize("nb", [1, 2, 3])
def test_augmented_factor_solves_the_folded_system(nb: int, ldl: bool) -> None:
    """The banded LDL^T (or LU) of ``[[K0, sqrt(w) S^T], [sqrt(w) S, -I]]`` with a Schur
    complement for one equality row solves the dense KKT system of ``K0 + S^T diag(w) S``
    (stiff weights 1e9 beside blocks of order 1, as the jerk beside the tracking)."""
    _needs_kernels(ldl)
    n = 11
    st = ip.WindowStructure(n, nb)
    rng = np.random.default_rng(3)
    width = st.width
    half = rng.standard_normal((n, width, width))
    blocks = half @ half.transpose(0, 2, 1) / width + 0.1 * np.eye(width)
    stiff = np.zeros((n, 2, width))
    stiff[:, 0, 0::nb] = [-1.0, 3.0, -3.0, 1.0]  # a third difference of the first variable
    stiff[:, 1, nb - 1::nb] = [1.0, -2.0, 1.0, 0.0]
    weight = np.column_stack([np.full(n, 1e9), rng.uniform(1.0, 2.0, n)])
    diagonal = np.zeros(st.n_vars)
    diagonal[::5] = 0.5  # as the held variables' unit diagonal and the regularisation enter
    eq = np.zeros((1, st.n_vars))
    eq[0, 0] = eq[0, -1] = 1.0
    layout = ip._AugmentedLayout(st, stiff, weight, ldl)
    factor = ip._AugmentedFactor(layout, _upper(blocks), diagonal, eq)
    assert (factor.ldl is not None) == ldl
    # The reference: the same system with the auxiliaries u = sqrt(w) S y, dense (the folded
    # matrix K0 + S^T W S is too ill-conditioned for a dense solve to be a reference).
    K0 = _dense_of_blocks(st, _upper(blocks)) + np.diag(diagonal)
    S = np.zeros((2 * n, st.n_vars))
    for k in range(n):
        S[2 * k:2 * k + 2, k * nb:k * nb + width] = np.sqrt(weight[k])[:, None] * stiff[k]
    kkt = np.block([[K0, S.T, eq.T], [S, -np.eye(2 * n), np.zeros((2 * n, 1))],
                    [eq, np.zeros((1, 2 * n + 1))]])
    rhs = rng.standard_normal((st.n_vars, 2))
    eq_rhs = rng.standard_normal((1, 2))
    dy, dnu = factor.solve(rhs, eq_rhs)
    ref = np.linalg.solve(kkt, np.vstack([rhs, np.zeros((2 * n, 2)), eq_rhs]))
    np.testing.assert_allclose(dy, ref[:st.n_vars], rtol=1e-7, atol=1e-10)
    np.testing.assert_allclose(dnu, ref[-1:], rtol=1e-7, atol=1e-10)


@pytest.mark.parametrize("ldl", [True, False], ids=["ldl", "cholesky"])
def test_folded_factor_solves_the_dense_system_and_rejects_indefinite_ones(ldl: bool) -> None:
    """The compiled LDL^T and LAPACK's Cholesky of ``K`` (with one equality row through the
    Schur complement) solve the dense KKT system; an indefinite ``K`` is refused by both."""
    _needs_kernels(ldl)
    n, nb = 9, 2
    st = ip.WindowStructure(n, nb)
    rng = np.random.default_rng(11)
    half = rng.standard_normal((n, st.width, st.width))
    blocks = half @ half.transpose(0, 2, 1) + np.eye(st.width)
    diagonal = rng.uniform(0.0, 1e6, st.n_vars)  # barrier terms spanning decades
    eq = np.zeros((1, st.n_vars))
    eq[0, :3] = 1.0
    layout = ip._FoldedLayout(st, ldl)
    factor = ip._FoldedFactor(layout, _upper(blocks), diagonal, eq)
    assert (factor.ldl is not None) == ldl
    K = _dense_of_blocks(st, _upper(blocks)) + np.diag(diagonal)
    kkt = np.block([[K, eq.T], [eq, np.zeros((1, 1))]])
    rhs, eq_rhs = rng.standard_normal((st.n_vars, 2)), rng.standard_normal((1, 2))
    dy, dnu = factor.solve(rhs, eq_rhs)
    ref = np.linalg.solve(kkt, np.vstack([rhs, eq_rhs]))
    np.testing.assert_allclose(dy, ref[:-1], rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(dnu, ref[-1:], rtol=1e-9)
    # Indefinite with a positive diagonal: minus a multiple of u u^T over window 4, u
    # alternating in sign, which only the pivots can tell.
    u = np.where(np.arange(st.width) % 2 == 0, 1.0, -1.0) / np.sqrt(st.width)
    window = slice(4 * nb, 4 * nb + st.width)
    curvature = float(u @ K[window, window] @ u) - float(u @ np.diag(diagonal)[window,
                                                                              window] @ u)
    bad = blocks.copy()
    bad[4] -= (curvature + 1.0) * np.outer(u, u)
    K_bad = _dense_of_blocks(st, _upper(bad))
    assert np.all(np.diag(K_bad) > 0.0) and np.linalg.eigvalsh(K_bad).min() < 0.0
    with pytest.raises(np.linalg.LinAlgError, match="negative pivot" if ldl else None):
        ip._FoldedFactor(layout, _upper(bad), np.zeros(st.n_vars), eq)


def test_a_large_ldl_residual_sends_the_augmented_form_to_lu() -> None:
    """The first solve checks the LDL^T's backward error; above ``ldl_residual`` (here any)
    the factor is redone by LU and solves the dense system just the same. A factor whose
    buffer has been refilled since refuses to solve."""
    _needs_kernels(True)
    n, nb = 8, 2
    st = ip.WindowStructure(n, nb)
    rng = np.random.default_rng(4)
    half = rng.standard_normal((n, st.width, st.width))
    blocks = half @ half.transpose(0, 2, 1) / st.width + 0.1 * np.eye(st.width)
    stiff = np.zeros((n, 1, st.width))
    stiff[:, 0, 0::nb] = [-1.0, 3.0, -3.0, 1.0]
    weight = np.full((n, 1), 1e6)
    layout = ip._AugmentedLayout(st, stiff, weight, ldl=True)
    no_eq = np.zeros((0, st.n_vars))
    rhs = rng.standard_normal((st.n_vars, 1))
    reference = ip._AugmentedFactor(layout, _upper(blocks), np.zeros(st.n_vars), no_eq)
    assert reference.ldl is not None
    expected, _ = reference.solve(rhs, np.zeros((0, 1)))
    assert reference.ldl is not None  # its residual passed
    strict = ip._AugmentedLayout(st, stiff, weight, ldl=True, ldl_residual=-1.0)
    factor = ip._AugmentedFactor(strict, _upper(blocks), np.zeros(st.n_vars), no_eq)
    dy, _ = factor.solve(rhs, np.zeros((0, 1)))
    assert factor.ldl is None
    np.testing.assert_allclose(dy, expected, rtol=1e-9, atol=1e-12)
    reference = ip._AugmentedFactor(layout, _upper(blocks), np.zeros(st.n_vars), no_eq)
    ip._AugmentedFactor(layout, _upper(blocks), np.zeros(st.n_vars), no_eq)
    with pytest.raises(RuntimeError, match="refilled"):
        reference.solve(rhs, np.zeros((0, 1)))
