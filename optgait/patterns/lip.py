"""Linear inverted pendulum closed forms (seed 000 eqs. 4-7; seed 001 eq. 4).

c'' = omega^2 (c - p), omega = sqrt(g / z_c) = 1 / T_c.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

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
    first-order filter.
    """
    from scipy.signal import lfilter  # imported here: scipy.signal costs ~1 s at start-up

    p = np.asarray(p, dtype=float)
    d = float(np.exp(-omega * h))
    a = [1.0, -d]
    forward = lfilter([1.0], a, p, axis=0, zi=(d / (1.0 - d) * p[:1]))[0]
    backward = lfilter([1.0], a, p[::-1], axis=0, zi=(d / (1.0 - d) * p[-1:]))[0][::-1]
    return (1.0 - d) / (1.0 + d) * (forward + backward - p)
