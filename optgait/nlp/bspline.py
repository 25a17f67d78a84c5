"""The CoM trajectory of the gait NLP as a uniform cubic B-spline.

The NLP's transcription holds the jerk constant over each interval and integrates the
triple integrator exactly (:mod:`optgait.nlp.constraints.integrator`), so its trajectories
are exactly the C^2 cubic splines on the node grid. A uniform cubic B-spline with control
points ``P_{-1} .. P_{N+1}`` spans the same space without any equality constraint: at node
``k`` (time ``k h``) position, velocity and acceleration are fixed combinations of the three
control points ``P_{k-1}, P_k, P_{k+1}``, and the jerk over interval ``k`` of the four
``P_{k-1} .. P_{k+2}``:

    c_k = (P_{k-1} + 4 P_k + P_{k+1}) / 6
    v_k = (P_{k+1} - P_{k-1}) / (2 h)
    a_k = (P_{k-1} - 2 P_k + P_{k+1}) / h^2
    j_k = (-P_{k-1} + 3 P_k - 3 P_{k+1} + P_{k+2}) / h^3

Control point ``P_j`` is stored at array index ``j + 1`` (``N + 3`` points for ``N`` nodes), so
node ``k``'s window is the array slice ``k .. k + 3``. ``P_{N+1}`` only enters the jerk of
the last node, which starts no interval: the NLP fixes that jerk to zero, and the spline
form reaches the same by letting the jerk cost drive it to zero.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from optgait import linalg

if TYPE_CHECKING:
    import scipy.sparse as sp

Array = NDArray[np.float64]

WINDOW = 4
"""Control points in one node's window."""


def node_weights(h: float) -> Array:
    """Rows position, velocity, acceleration, jerk; columns the window ``P_{k-1} .. P_{k+2}``."""
    return np.array([[1.0 / 6.0, 4.0 / 6.0, 1.0 / 6.0, 0.0],
                     [-0.5 / h, 0.0, 0.5 / h, 0.0],
                     [1.0 / h**2, -2.0 / h**2, 1.0 / h**2, 0.0],
                     [-1.0 / h**3, 3.0 / h**3, -3.0 / h**3, 1.0 / h**3]])


def windows(points: Array, n: int) -> Array:
    """The (n, 4, ...) windows of control points ``points`` (n + 3, ...), as a view."""
    view = np.lib.stride_tricks.sliding_window_view(points, WINDOW, axis=0)[:n]
    return np.moveaxis(view, -1, 1)


def node_states(points: Array, h: float) -> tuple[Array, Array, Array, Array]:
    """Position, velocity, acceleration and jerk (n, ...) at the nodes of ``points``.

    ``points`` has n + 3 rows (one per control point, any trailing shape); the jerk of the
    last node is the spline's, which the NLP's form holds at zero.
    """
    n = points.shape[0] - 3
    win = windows(points, n)
    weights = node_weights(h)
    out = np.tensordot(weights, win, axes=([1], [1]))  # (4, n, ...)
    return out[0], out[1], out[2], out[3]


def evaluate(points: Array, h: float, t: Array) -> tuple[Array, Array]:
    """Position and velocity (m, ...) of the spline ``points`` at times ``t`` (m,).

    The knots are at ``k h``; ``t`` lies in ``[0, (n - 1) h]``.
    """
    n = points.shape[0] - 3
    k = np.clip(np.floor(np.asarray(t, float) / h).astype(np.int64), 0, n - 1)
    u = np.asarray(t, float) / h - k
    basis = np.stack([(1 - u) ** 3, 3 * u**3 - 6 * u**2 + 4, -3 * u**3 + 3 * u**2 + 3 * u + 1,
                      u**3], axis=1) / 6.0
    slope = np.stack([-3 * (1 - u) ** 2, 9 * u**2 - 12 * u, -9 * u**2 + 6 * u + 3,
                      3 * u**2], axis=1) / (6.0 * h)
    win = np.stack([points[k + i] for i in range(WINDOW)], axis=1)  # (m, 4, ...)
    return (np.einsum("mi,mi...->m...", basis, win), np.einsum("mi,mi...->m...", slope, win))


def refine(points: Array, h: float, factor: int) -> Array:
    """The same spline (knots ``k h``) on the grid ``h / factor``: its control points there.

    Exact on the grid's span: the coarse knots are fine knots, so the coarse spline lies in
    the fine spline space (the fine one's last node jerk, beyond the end, is set to zero).
    """
    n = points.shape[0] - 3
    fine = h / factor
    t = np.arange((n - 1) * factor + 1) * fine
    position, velocity = evaluate(points, h, t)
    return fit(position, velocity, fine)


def _operator(n: int, h: float, row: int) -> sp.csr_matrix:
    """The sparse (n, n + 3) map from control points to one node quantity (0: position...)."""
    import scipy.sparse as sp  # (only the periodic and min_jerk heights: SciPy's import)

    w = node_weights(h)[row]
    diagonals = [np.full(n, w[i]) for i in range(WINDOW)]
    return sp.diags(diagonals, offsets=list(range(WINDOW)), shape=(n, n + 3), format="csr")


def fit(position: Array, velocity: Array, h: float) -> Array:
    """Control points (n + 3, d) of the spline through ``position`` (n, d) at the nodes.

    The two end velocities fix the spline's two free end conditions, and the jerk of the
    last node is zero. Used to bring an initial guess in the NLP's layout into spline form.
    """
    position = np.asarray(position, float)
    velocity = np.asarray(velocity, float)
    n = position.shape[0]
    weights = node_weights(h)
    # The rows in the order first velocity, positions, last velocity, last jerk: row i then
    # reads control points i - 3 .. i + 2, a band LAPACK solves in O(n).
    lower, upper = 3, 2
    band = np.zeros((lower + upper + 1, n + 3))
    for c in range(WINDOW - 1):  # row k + 1: node k's position, from P_{k-1+c}
        band[upper + 1 - c, c:c + n] = weights[0][c]
    for i, node, coefs in ((0, 0, weights[1]), (n + 1, n - 1, weights[1]),
                           (n + 2, n - 1, weights[3])):
        for c in range(WINDOW):
            if coefs[c] != 0.0:
                band[upper + i - (node + c), node + c] = coefs[c]
    rhs = np.concatenate([velocity[:1], position, velocity[-1:],
                          np.zeros((1, *position.shape[1:]))])
    return linalg.solve_banded(lower, upper, band, rhs)


HEIGHT_ENDS = ("rest", "periodic", "min_jerk")
"""How :func:`interpolate_heights` settles the spline's two free end conditions."""


def interpolate_heights(values: Array, h: float, ends: str) -> Array:
    """Control points (n + 3,) of the spline through ``values`` (n,), its ends settled by ``ends``.

    Through n prescribed node values the spline keeps two free end conditions (and the
    last node's jerk, which starts no interval: zero). ``"rest"``: the velocity is zero at the
    first and the last node (the clamped spline). ``"periodic"``: the first and last node's
    velocity and acceleration agree. ``"min_jerk"``: the sum of squared interval jerks is
    least. The map from ``values`` to the points is linear and keeps constants. ``"rest"``
    is :func:`fit` with zero end velocities (a band solve); the other two solve sparse
    systems by SciPy, imported then.
    """
    if ends not in HEIGHT_ENDS:
        raise ValueError(f"ends must be one of {', '.join(HEIGHT_ENDS)}, got {ends!r}")
    values = np.asarray(values, float)
    n = len(values)
    if np.all(values == values[0]):  # a constant height: the constant spline, no jerk
        return np.full(n + 3, values[0])
    if ends == "rest":
        return fit(values[:, None], np.zeros((n, 1)), h)[:, 0]
    import scipy.sparse as sp
    import scipy.sparse.linalg as spla

    pos, vel = _operator(n, h, 0), _operator(n, h, 1)
    acc, jerk = _operator(n, h, 2), _operator(n, h, 3)
    if ends == "min_jerk":
        # min |J P|^2 s.t. pos P = values: the KKT system [J^T J, pos^T; pos, 0].
        kkt = sp.bmat([[jerk.T @ jerk, pos.T], [pos, None]], format="csc")
        rhs = np.concatenate([np.zeros(n + 3), values])
        return np.asarray(spla.spsolve(kkt, rhs))[: n + 3]
    conditions = sp.vstack([vel[[n - 1]] - vel[[0]], acc[[n - 1]] - acc[[0]]])  # periodic
    rows = sp.vstack([pos, conditions, jerk[[n - 1]]], format="csc")
    rhs = np.concatenate([values, [0.0, 0.0, 0.0]])
    return np.asarray(spla.spsolve(rows, rhs))
