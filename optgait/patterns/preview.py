"""ZMP preview control of the cart-table model (Kajita et al., ICRA 2003).

Reference: S. Kajita, F. Kanehiro, K. Kaneko, K. Fujiwara, K. Harada, K. Yokoi and
H. Hirukawa, "Biped walking pattern generation by using preview control of zero-moment
point", ICRA 2003. The gain formulas are those of the preview servo of Katayama et al.
(1985) that the paper builds on.

Each horizontal axis is handled on its own, with the same gains (the model is decoupled):

* Cart-table model: a cart of the robot's mass runs on a massless table of height
  ``z_c``; its ZMP is ``p = c - (z_c / g) c''`` (the paper's ZMP equation of the
  cart-table, the linear inverted pendulum written with the CoM as the state).
* State ``x = (c, c', c'')`` [m, m/s, m/s^2], input the CoM jerk ``u = c'''`` [m/s^3]
  (the paper's state-space form with the jerk as input). With the jerk held over each
  sampling period ``dt`` the triple integrator discretises exactly to
  ``x(k+1) = A x(k) + B u(k)``, ``p(k) = C x(k)`` with
  ``A = [[1, dt, dt^2/2], [0, 1, dt], [0, 0, 1]]``, ``B = (dt^3/6, dt^2/2, dt)`` and
  ``C = (1, 0, -z_c / g)``.
* Servo formulation: with the tracking error ``e(k) = p(k) - p_ref(k)`` and the increments
  ``dx(k) = x(k) - x(k-1)``, ``du(k) = u(k) - u(k-1)``, the augmented state
  ``X(k) = (e(k), dx(k))`` obeys ``X(k+1) = At X(k) + Bt du(k) - (1, 0, 0, 0) dp_ref(k+1)``
  with ``At = [[1, C A], [0, A]]`` and ``Bt = (C B, B)``. The performance index is the
  paper's ``J = sum_i Qe e(i)^2 + dx(i)^T Qx dx(i) + R du(i)^2``; with
  ``Qt = diag(Qe, Qx)`` its Riccati matrix ``P`` solves the discrete algebraic Riccati
  equation ``P = At^T P At - At^T P Bt (R + Bt^T P Bt)^-1 Bt^T P At + Qt``.
* Control law (the paper's preview controller): summing the optimal increments gives
  ``u(k) = -G_i sum_{i<=k} e(i) - G_x x(k) - sum_{j=1..N_L} G_p(j) p_ref(k+j)`` with
  ``[G_i, G_x] = (R + Bt^T P Bt)^-1 Bt^T P At`` and
  ``G_p(j) = (R + Bt^T P Bt)^-1 Bt^T (Ac^T)^(j-1) P (-1, 0, 0, 0)``,
  ``Ac = At - Bt [G_i, G_x]`` (so ``G_p(1) = -G_i``). ``N_L`` is the preview time over ``dt``.

Everything is plain NumPy (SciPy only for the Riccati equation); the gains depend on the
model and the weights, never on the reference.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.linalg import solve_discrete_are

Array = NDArray[np.float64]


def _frozen(a: ArrayLike) -> Array:
    """A read-only float copy of ``a``."""
    out = np.array(a, dtype=float)
    out.setflags(write=False)
    return out


@dataclass(frozen=True, eq=False)
class PreviewGains:
    """Preview-servo gains of one cart-table model (arrays are read-only)."""

    dt: float
    """Sampling time [s]."""
    com_height: float
    """Table height z_c, the constant CoM height [m]."""
    gravity: float
    """Gravitational acceleration g [m/s^2]."""
    n_preview: int
    """Preview horizon N_L in samples."""
    q_e: float
    """Weight Qe on the squared ZMP tracking error [1/m^2, relative to R]."""
    q_x: Array
    """Weight Qx (3, 3) on the state increments dx^T Qx dx."""
    r: float
    """Weight R on the squared jerk increments."""
    a: Array
    """Discrete cart-table state matrix A (3, 3)."""
    b: Array
    """Discrete cart-table input vector B (3,) [m, m/s, m/s^2 per m/s^3 of jerk]."""
    c: Array
    """ZMP output row C = (1, 0, -z_c / g) (3,) [-, s, s^2]."""
    riccati: Array
    """Solution P (4, 4) of the discrete algebraic Riccati equation of the servo system."""
    gi: float
    """Integral gain G_i on the summed ZMP error [1/s^3, per m of summed error]."""
    gx: Array
    """State feedback gain G_x (3,) on (c, c', c'') [1/s^3, 1/s^2, 1/s]."""
    gp: Array
    """Preview gains G_p(j), j = 1..N_L, (N_L,) on p_ref(k + j) [1/s^3]."""

    @property
    def preview_time(self) -> float:
        """Preview horizon N_L dt [s]."""
        return self.n_preview * self.dt


@dataclass(frozen=True, eq=False)
class PreviewResult:
    """Cart-table motion under preview control, sampled at the reference's instants.

    Each array has the reference's shape, (N,) or (N, M) for M axes.
    """

    com: Array
    """CoM position c [m]."""
    com_vel: Array
    """CoM velocity c' [m/s]."""
    com_acc: Array
    """CoM acceleration c'' [m/s^2]."""
    com_jerk: Array
    """Applied input u, the CoM jerk held over [t_k, t_k + dt) [m/s^3]."""
    zmp: Array
    """ZMP of the cart-table model p = C x = c - (z_c / g) c'' [m]."""


def cart_table(dt: float, com_height: float, gravity: float = 9.81) -> tuple[Array, Array,
                                                                             Array]:
    """Exact zero-order-hold discretisation (A, B, C) of the cart-table model.

    The state is (c, c', c'') [m, m/s, m/s^2], the input the jerk held over ``dt`` [s];
    the output the ZMP p = c - (z_c / g) c'' [m] of the cart on a table of height
    ``com_height`` [m] under ``gravity`` [m/s^2].
    """
    _check_positive(dt=dt, com_height=com_height, gravity=gravity)
    a = np.array([[1.0, dt, dt * dt / 2.0],
                  [0.0, 1.0, dt],
                  [0.0, 0.0, 1.0]])
    b = np.array([dt ** 3 / 6.0, dt * dt / 2.0, dt])
    c = np.array([1.0, 0.0, -com_height / gravity])
    return a, b, c


def preview_gains(dt: float, com_height: float, gravity: float = 9.81,
                  preview_time: float = 1.6, q_e: float = 1.0, r: float = 1e-6,
                  q_x: ArrayLike = 0.0) -> PreviewGains:
    """Gains of the ZMP preview servo (Kajita et al. 2003, after Katayama et al. 1985).

    Args:
        dt: sampling time [s].
        com_height: CoM (table) height z_c [m].
        gravity: g [m/s^2].
        preview_time: preview horizon [s]; N_L = round(preview_time / dt) >= 1 samples.
        q_e: weight Qe on the squared ZMP error e(k)^2 (> 0).
        r: weight R on the squared jerk increment du(k)^2 (> 0). Only the ratios of the
            weights matter; the paper uses Qe = 1, R = 1e-6, Qx = 0.
        q_x: weight Qx on the state increments dx(k): a scalar (times the identity), the
            diagonal (3,) or a symmetric positive semi-definite (3, 3) matrix.

    Returns:
        The gains, the model and the Riccati solution, see :class:`PreviewGains`.

    Raises:
        ValueError: a non-positive or non-finite argument, a horizon under one sample or a
            Qx that is not symmetric positive semi-definite.

    """
    _check_positive(preview_time=preview_time, q_e=q_e, r=r)
    a, b, c = cart_table(dt, com_height, gravity)
    n_preview = round(preview_time / dt)
    if n_preview < 1:
        raise ValueError(f"preview_time = {preview_time:g} s is shorter than one sample "
                         f"(dt = {dt:g} s)")
    qx = _state_weight(q_x)

    # Servo system on X = (e, dx): e(k+1) = e(k) + C A dx(k) + C B du(k) - dp_ref(k+1).
    a_aug = np.zeros((4, 4))
    a_aug[0, 0] = 1.0
    a_aug[0, 1:] = c @ a
    a_aug[1:, 1:] = a
    b_aug = np.concatenate(([c @ b], b))[:, None]
    q_aug = np.zeros((4, 4))
    q_aug[0, 0] = q_e
    q_aug[1:, 1:] = qx
    r_mat = np.array([[r]])
    p = solve_discrete_are(a_aug, b_aug, q_aug, r_mat)
    p = 0.5 * (p + p.T)

    # Optimal increment du = -K X - sum_j G_p(j) dp_ref(k + j); K = (R + Bt'PBt)^-1 Bt'P At.
    s = float(r + (b_aug.T @ p @ b_aug).item())
    k_row = (b_aug.T @ p @ a_aug).ravel() / s
    a_closed = a_aug - b_aug @ k_row[None, :]
    # Costate of a unit reference increment j samples ahead: (Ac^T)^(j-1) P (-1, 0, 0, 0).
    gp = np.empty(n_preview)
    costate = -p[:, 0]
    for j in range(n_preview):
        gp[j] = float(b_aug[:, 0] @ costate) / s
        costate = a_closed.T @ costate
    return PreviewGains(dt=float(dt), com_height=float(com_height), gravity=float(gravity),
                        n_preview=n_preview, q_e=float(q_e), q_x=_frozen(qx), r=float(r),
                        a=_frozen(a), b=_frozen(b), c=_frozen(c), riccati=_frozen(p),
                        gi=float(k_row[0]), gx=_frozen(k_row[1:]), gp=_frozen(gp))


def preview_control(zmp_ref: ArrayLike, gains: PreviewGains,
                    x0: ArrayLike | None = None) -> PreviewResult:
    """Run the preview servo along a sampled ZMP reference.

    At sample k (time k dt) the controller applies the jerk
    ``u(k) = -G_i sum_{i=0..k} e(i) - G_x x(k) - sum_{j=1..N_L} G_p(j) p_ref(k + j)`` with
    ``e(i) = C x(i) - p_ref(i)``, and the cart-table moves on exactly to ``x(k + 1)``.
    Beyond the last sample the reference is held at its last value for the preview window.

    With a finite horizon ``G_x[0] + sum_j G_p(j)`` is not exactly zero (the truncated tail
    of the preview), so the law is not quite invariant to a shift of the origin. It is
    applied in coordinates centred on the first reference sample, ``p_ref(0)``: a standing
    start (reference constant, CoM at rest over it) then stays exactly at rest.

    Args:
        zmp_ref: reference ZMP, (N,) for one axis or (N, M) for M axes [m], sampled every
            ``gains.dt`` seconds.
        gains: from :func:`preview_gains`.
        x0: initial state (c, c', c'') [m, m/s, m/s^2], (3,) for a (N,) reference or
            (3, M) (one column per axis) for (N, M); default at rest over ``zmp_ref[0]``.

    Returns:
        The CoM position, velocity, acceleration, jerk and the model ZMP ``C x`` at the N
        sample instants, each shaped like ``zmp_ref``.

    Raises:
        ValueError: an empty, non-finite or badly shaped reference or initial state.

    """
    ref = np.asarray(zmp_ref, dtype=float)
    if ref.ndim not in (1, 2) or ref.shape[0] == 0:
        raise ValueError(f"zmp_ref must be (N,) or (N, M) with N >= 1, got {ref.shape}")
    if not np.all(np.isfinite(ref)):
        raise ValueError("zmp_ref has non-finite values")
    ref2 = ref.reshape(ref.shape[0], -1)  # (N, M)
    n, m = ref2.shape
    origin = ref2[0].copy()
    if x0 is None:
        state = np.zeros((3, m))
    else:
        state = np.array(x0, dtype=float)
        if state.shape != (3, *ref.shape[1:]):
            raise ValueError(f"x0 must have shape {(3, *ref.shape[1:])} for a zmp_ref of "
                             f"shape {ref.shape}, got {state.shape}")
        if not np.all(np.isfinite(state)):
            raise ValueError("x0 has non-finite values")
        state = state.reshape(3, m).copy()
        state[0] -= origin
    centred = ref2 - origin

    # Preview term f(k) = sum_{j=1..N_L} G_p(j) p_ref(k + j), the reference held at its end.
    n_l = gains.n_preview
    padded = np.concatenate((centred, np.repeat(centred[-1:], n_l, axis=0)))
    feedforward = np.empty((n, m))
    for axis in range(m):
        feedforward[:, axis] = np.correlate(padded[1:, axis], gains.gp, mode="valid")

    a, b, c = gains.a, gains.b, gains.c
    gi, gx = gains.gi, gains.gx
    states = np.empty((n, 3, m))
    jerk = np.empty((n, m))
    summed_error = np.zeros(m)
    for k in range(n):
        states[k] = state
        summed_error += c @ state - centred[k]
        u = -gi * summed_error - gx @ state - feedforward[k]
        jerk[k] = u
        state = a @ state + np.outer(b, u)

    com = states[:, 0, :] + origin
    vel = states[:, 1, :]
    acc = states[:, 2, :]
    zmp = com - (gains.com_height / gains.gravity) * acc
    shape = ref.shape
    return PreviewResult(com=com.reshape(shape), com_vel=vel.reshape(shape),
                         com_acc=acc.reshape(shape), com_jerk=jerk.reshape(shape),
                         zmp=zmp.reshape(shape))


def _check_positive(**values: float) -> None:
    """Raise ValueError unless every value is finite and > 0."""
    for name, value in values.items():
        if not (np.isfinite(value) and value > 0.0):
            raise ValueError(f"{name} must be finite and > 0, got {value!r}")


def _state_weight(q_x: ArrayLike) -> Array:
    """Qx as a symmetric positive semi-definite (3, 3) matrix."""
    q = np.asarray(q_x, dtype=float)
    if q.ndim == 0:
        q = float(q) * np.eye(3)
    elif q.shape == (3,):
        q = np.diag(q)
    if q.shape != (3, 3) or not np.all(np.isfinite(q)):
        raise ValueError(f"q_x must be a scalar, (3,) or (3, 3) finite, got shape {q.shape}")
    if not np.allclose(q, q.T, rtol=0.0, atol=1e-12 * max(1.0, float(np.abs(q).max()))):
        raise ValueError("q_x must be symmetric")
    if np.linalg.eigvalsh(q).min() < -1e-12 * max(1.0, float(np.abs(q).max())):
        raise ValueError("q_x must be positive semi-definite")
    return q
