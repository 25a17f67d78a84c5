"""The banded backend's cold start: the closed-form guess moved, node by node, into its rows.

The closed-form guess (the bounded LIP solution over the ZMP reference,
:func:`optgait.nlp.build.initial_guess`) knows nothing of the legs' reach: on the seed 002
walk it leaves the stance and swing legs' annulus and hip-extension rows up to 0.1 (m, rad)
violated at nearly half of the nodes, and the interior point then spends its first ten
iterations, the steps cut to 0.1-0.6 by the fraction to the boundary, getting back inside.

:func:`project` moves the horizontal CoM of the guess before the solve. A uniform cubic
B-spline's weights sum to one, so shifting every control point by ``d`` shifts every node's
position by ``d`` and leaves its velocity and acceleration alone: the derivative of each
node's rows along such a shift is the sum of the window's x (or y) columns of the row
Jacobian. Per node, a few sweeps of projections onto the linearised violated rows (Kaczmarz's
method on the node's 2-D shift) give the shift that would put them :attr:`Projection.margin`
inside; the shifts are smoothed over :attr:`Projection.smoothing` seconds (a shift that
changes quickly accelerates the CoM and moves the ZMP, ``(c_z / g) d''``) and added to the
control points. A pass is kept only if it reduces the largest violation over all rows, both
at the control points it moves and at the point the solver starts from (where the linear
equalities it eliminates reset the end control points: a rest-to-rest guess's ends move
there), so the start is never worse by that measure than the guess; a guess that violates
no row is left as it is. It costs a few evaluations of the node functions, no factorisation.

Only the start moves: the problem, and so its solution, are unchanged (on the bundled
problems at 10 and 5 ms and the differential test's variants the objectives agree with the
unprojected solves to 1e-7 relative, 1.4e-6 on seed 001's section 4 walk at 5 ms, whose
objective 5.6e-4 the tolerance bounds in absolute terms; benchmarks/README.md).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from optgait.nlp.interior_point import WindowProblem, start_points

Array = NDArray[np.float64]


@dataclass(frozen=True)
class Projection:
    """How far and how smoothly the guess is moved (:func:`project`)."""

    margin: float = 0.01
    """How far inside its bound each violated row is aimed at (row units: m, rad). 0.003
    and 0.02 took 9 % and 4 % more iterations than 0.01 over the bundled problems and the
    differential test's variants (benchmarks/README.md)."""
    smoothing: float = 0.25
    """[s] Standard deviation of the smoothing of the per-node shifts over time (three box
    filters, about a Gaussian of this deviation).
    Shorter moves the ZMP out of the support polygons by the shift's acceleration, longer
    spreads the shift too thin to reach the rows: over the bundled problems and the
    differential test's variants 0.1 s took 6 % more iterations, 0.5 s 12 % more, 0.15-0.3 s
    about as many (benchmarks/README.md)."""
    passes: int = 1
    """Linearise, project, smooth and shift at most this many times. On the bundled problems
    and the differential test's variants a second pass never lowered the largest violation
    (the first one's shift moved the ZMP rows out), and so was never kept."""
    sweeps: int = 3
    """Sweeps over a node's rows per pass (each row's projection disturbs the others); 5 took
    about as many iterations, 2 and 10 took 2 % more over those problems."""

    def __post_init__(self) -> None:
        checks = {"margin": self.margin >= 0.0, "smoothing": self.smoothing >= 0.0,
                  "passes": self.passes >= 0, "sweeps": self.sweeps >= 1}
        bad = [name for name, ok in checks.items() if not ok]
        if bad:
            raise ValueError(f"start_projection.Projection: invalid {', '.join(bad)}")


def _rows(problem: WindowProblem, y: Array) -> tuple[Array, float]:
    """``c = sign (r - bound)`` at ``y`` (N, M) and the largest violation of an active row."""
    _, r = problem.evaluator.values(problem.structure.gather(y))
    c = problem.sign * (r - problem.bound)
    active = problem.sign != 0.0
    return c, float(np.max(-c[active], initial=0.0))


def _shift_gradients(problem: WindowProblem, y: Array) -> tuple[Array, Array]:
    """Derivatives of ``c`` (N, M) along a uniform shift of the control points in x and y."""
    st = problem.structure
    zero = np.zeros(problem.sign.shape)
    jac = problem.evaluator.derivatives(st.gather(y), zero, zero).jac  # (N, M, L), a buffer
    return (problem.sign * jac[:, :, 0::st.nb].sum(axis=2),
            problem.sign * jac[:, :, 1::st.nb].sum(axis=2))


def _node_shifts(c: Array, gx: Array, gy: Array, active: NDArray[np.bool_], margin: float,
                 sweeps: int) -> Array:
    """Per node, the 2-D shift that puts the linearised rows ``margin`` inside (N, 2)."""
    norm2 = gx * gx + gy * gy
    # rows that a shift of the position moves ((row unit / m)^2; the friction rows read
    # only accelerations, and rounding leaves them about 1e-30)
    reads = active & (norm2 > 1e-12)
    d = np.zeros((c.shape[0], 2))
    # Only nodes with a row short of the margin move (the others' shifts stay zero).
    nodes = np.flatnonzero(np.any(reads & (c < margin), axis=1))
    if not len(nodes):
        return d
    c, gx, gy, reads = c[nodes], gx[nodes], gy[nodes], reads[nodes]
    inverse = np.where(reads, 1.0 / np.where(reads, norm2[nodes], 1.0), 0.0)
    dx, dy = np.zeros(len(nodes)), np.zeros(len(nodes))
    for _ in range(sweeps):
        for j in range(c.shape[1]):
            step = margin - (c[:, j] + gx[:, j] * dx + gy[:, j] * dy)
            np.maximum(step, 0.0, out=step)
            step *= inverse[:, j]
            dx += step * gx[:, j]
            dy += step * gy[:, j]
    d[nodes, 0], d[nodes, 1] = dx, dy
    return d


def _smooth(d: Array, sigma: float) -> Array:
    """``d`` (N, 2) smoothed along the nodes by about a Gaussian of ``sigma`` nodes.

    As three box filters (their variance adds up to sigma^2): O(N) for any width, where the
    direct Gaussian took 34 ms at 16,001 nodes and sigma 200.
    """
    if sigma <= 0.0:
        return d
    width = max(1, round(math.sqrt(4.0 * sigma * sigma + 1.0)))  # 3 (w^2 - 1) / 12 = s^2
    # (an even width centres each box half a node late, 1.5 nodes for the three: small
    # beside sigma, and the constants were chosen with it)
    for _ in range(3):
        d = _box(d, width)
    return d


def _box(d: Array, width: int) -> Array:
    """The mean of ``width`` nodes around each node, the ends repeated (``d`` (N, 2)).

    Node i averages nodes i - width // 2 .. i - width // 2 + width - 1 (SciPy's
    ``uniform_filter1d`` with ``mode="nearest"``, whose import would add to the command's
    start-up what this sum of differences does in NumPy).
    """
    padded = np.pad(d, ((width // 2, width - 1 - width // 2), (0, 0)), mode="edge")
    sums = np.concatenate([np.zeros((1, d.shape[1])), np.cumsum(padded, axis=0)])
    return (sums[width:] - sums[:-width]) / width


def _control_point_shifts(d: Array) -> Array:
    """Shifts of the control points (N + 3, 2) from the nodes' (N, 2), N >= 2.

    Control point b is node b - 1's own (its weight 4/6): the nodes' shifts, extended
    linearly by one point before the first node and two after the last. A shift linear in
    time moves the spline's positions alike and leaves its accelerations alone; the ends'
    shifts repeated instead would put a kink into the control polygon there, an acceleration
    of ``d' / h`` (200 m/s^2 on the seed 002 walk at 1 ms).
    """
    n = len(d)
    out = np.empty((n + 3, 2))
    out[1:n + 1] = d
    out[0] = 2.0 * d[0] - d[1]
    out[n + 1] = 2.0 * d[n - 1] - d[n - 2]
    out[n + 2] = 3.0 * d[n - 1] - 2.0 * d[n - 2]
    return out


def project(problem: WindowProblem, y0: Array, h: float,
            settings: Projection | None = None) -> Array:
    """The control points ``y0`` (flat, (N + 3) nb) moved into the rows' reach (a copy).

    ``h`` is the grid step [s]. Returns ``y0`` itself where it violates no row or no pass
    reduces the largest violation.
    """
    opts = settings or Projection()
    st = problem.structure
    n, nb = st.n_nodes, st.nb
    active = problem.sign != 0.0
    sigma = opts.smoothing / h
    best = np.asarray(y0, float)
    c, worst = _rows(problem, best)
    if n < 2 or not worst > 0.0 or not np.isfinite(worst):
        return best
    start_point = start_points(problem)
    _, start_worst = _rows(problem, start_point(best))
    for _ in range(opts.passes):
        gx, gy = _shift_gradients(problem, best)
        d = _node_shifts(c, gx, gy, active, opts.margin, opts.sweeps)
        d = _smooth(d, sigma)
        trial = best.reshape(n + 3, nb).copy()
        trial[:, :2] += _control_point_shifts(d)
        y = trial.ravel()
        if not np.all(np.isfinite(y)):
            break
        c_new, worst_new = _rows(problem, y)
        _, start_new = _rows(problem, start_point(y))
        if not (worst_new < worst and start_new <= start_worst):  # (or not finite there)
            break
        best, c, worst, start_worst = y, c_new, worst_new, start_new
    return best
