"""Linear inverted pendulum closed forms (seed 000 eqs. 4-7; seed 001 eq. 4).

c'' = omega^2 (c - p), omega = sqrt(g / z_c) = 1 / T_c.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from optgait import linalg

Array = NDArray[np.float64]


def free_motion(x0: float, v0: float, t: Array, height: float, gravity: float) -> tuple[Array,
                                                                                        Array]:
    """Position and velocity of the LIP over a fixed pivot at 0 (seed 000 eqs. 5-6) [m, m/s]."""
    tc = np.sqrt(height / gravity)  # eq. 7
    x = x0 * np.cosh(t / tc) + tc * v0 * np.sinh(t / tc)
    v = x0 / tc * np.sinh(t / tc) + v0 * np.cosh(t / tc)
    return x, v


def bounded_solution(p: Array, h: float, omega: float) -> Array:
    """The solution of c'' = omega^2 (c - p) that stays bounded in both time directions.

    It is the convolution c(t) = (omega / 2) int exp(-omega |t - s|) p(s) ds. On samples
    ``p`` (N, ...) with spacing ``h`` the kernel becomes (1 - d) / (1 + d) d^|m| with
    d = exp(-omega h), normalised to sum to one, and the signal is held constant beyond both
    ends (a standing start and end). It is evaluated in O(N) as a forward plus a backward
    first-order recursion, ``y_k = p_k + d y_(k-1)``, each solved as a bidiagonal system
    (:func:`optgait.linalg.solve_banded`, SciPy's to the bit; ``scipy.signal.lfilter``
    computes the same, tested, but importing scipy.signal took 0.6 s of a 0.7 s first solve
    at 10 ms).
    """
    p = np.asarray(p, dtype=float)
    d = float(np.exp(-omega * h))
    steady = d / (1.0 - d)  # the recursion's state after a constant signal: d / (1 - d) p
    forward = _recursion(p, d, steady * p[0])
    backward = _recursion(p[::-1], d, steady * p[-1])[::-1]
    return (1.0 - d) / (1.0 + d) * (forward + backward - p)


def _recursion(p: Array, d: float, start: Array) -> Array:
    """``y_0 = p_0 + start``, ``y_k = p_k + d y_(k-1)`` along the first axis of ``p``."""
    rhs = np.array(p, dtype=float)
    rhs[0] = rhs[0] + start
    bidiagonal = np.ones((2, len(p)))
    bidiagonal[1] = -d
    return linalg.solve_banded(1, 0, bidiagonal, rhs)
