"""The window interior point against general solvers on small problems of its form."""

from dataclasses import dataclass

import numpy as np
import proxsuite
import pytest
from scipy.optimize import minimize

from optgait.nlp import interior_point as ip

N = 12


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
