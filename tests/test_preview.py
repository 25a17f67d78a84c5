"""Kajita's ZMP preview control of the cart-table model (``optgait.patterns.preview``).

The discretisation is checked against the matrix exponential, the Riccati solution against
its equation, and the closed loop against what the servo must do: hold a standing start,
reject an initial offset, track a step with anticipation and track the seed 002 walk.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pytest
from scipy.linalg import expm

from optgait.patterns.preview import (
    PreviewGains,
    cart_table,
    preview_control,
    preview_gains,
)
from optgait.problem import load_problem
from optgait.schedule import build_schedule, support_centre

ROOT = Path(__file__).resolve().parent.parent
KAJITA_DT, KAJITA_ZC = 0.005, 0.8
"""The paper's example: 5 ms sampling, a 0.8 m table (its Fig. 6 uses 0.814 m)."""


@pytest.fixture(scope="module")
def kajita() -> PreviewGains:
    """Gains of the paper's example: Qe = 1, Qx = 0, R = 1e-6, 1.6 s preview."""
    return preview_gains(KAJITA_DT, KAJITA_ZC)


def test_discretisation_is_exact() -> None:
    # Van Loan: exp([[F, G], [0, 0]] dt) holds (A, B) of the zero-order hold.
    dt, zc, g = 0.01, 0.35, 9.81
    a, b, c = cart_table(dt, zc, g)
    m = np.zeros((4, 4))
    m[0, 1] = m[1, 2] = m[2, 3] = 1.0
    e = expm(m * dt)
    # expm is accurate to a few ulps of its entries (<= 1): 1e-14 is ample.
    np.testing.assert_allclose(a, e[:3, :3], rtol=0, atol=1e-14)
    np.testing.assert_allclose(b, e[:3, 3], rtol=0, atol=1e-14)
    np.testing.assert_array_equal(c, [1.0, 0.0, -zc / g])


def test_gain_structure(kajita: PreviewGains) -> None:
    assert kajita.n_preview == 320
    assert kajita.preview_time == pytest.approx(1.6)
    # G_p(1) = -G_i: both are the response to the error of the next sample (exact algebra,
    # both computed from the same Riccati solution: rounding only).
    assert kajita.gp[0] == pytest.approx(-kajita.gi, rel=1e-12)
    # The preview gains decay: the far future matters less (paper's Fig. 5).
    assert abs(kajita.gp[-1]) < 0.01 * abs(kajita.gp[0])
    # With an (almost) infinite horizon the preview sum cancels the position gain, so the
    # law becomes invariant to shifting the origin. The slowest closed-loop mode of this
    # model decays by about 0.948 per 10 ms sample; over 8 s the tail is ~1e-18 of G_x[0],
    # so 1e-9 bounds only the rounding of the sum.
    long = preview_gains(0.01, 0.35, preview_time=8.0)
    assert abs(long.gx[0] + long.gp.sum()) < 1e-9 * abs(long.gx[0])
    # At the paper's 1.6 s it does not quite cancel: the reason preview_control centres
    # its coordinates on the first reference sample.
    assert abs(kajita.gx[0] + kajita.gp.sum()) > 1e-3 * abs(kajita.gx[0])


def test_riccati_residual() -> None:
    for dt, zc, q_x in ((0.005, 0.8, 0.0), (0.01, 0.35, [1.0, 0.1, 0.01]), (0.001, 0.35, 0.0)):
        gains = preview_gains(dt, zc, q_x=q_x)
        a, b, c = cart_table(dt, zc)
        # Augmented servo system built here on its own, X = (e, dx).
        at = np.block([[np.ones((1, 1)), (c @ a)[None, :]], [np.zeros((3, 1)), a]])
        bt = np.concatenate(([c @ b], b))[:, None]
        qt = np.zeros((4, 4))
        qt[0, 0] = gains.q_e
        qt[1:, 1:] = gains.q_x
        p = gains.riccati
        s = gains.r + (bt.T @ p @ bt).item()
        resid = at.T @ p @ at - (at.T @ p @ bt) @ (bt.T @ p @ at) / s + qt - p
        # The Schur-based DARE solver is backward stable: residuals ~1e-13 relative here.
        rel = np.abs(resid).max() / np.abs(p).max()
        assert rel < 1e-8, (dt, rel)
        # P is symmetric positive definite, the closed loop stable.
        assert np.linalg.eigvalsh(p).min() > 0.0
        k = np.concatenate(([gains.gi], gains.gx))
        assert np.abs(np.linalg.eigvals(at - bt @ k[None, :])).max() < 1.0
        np.testing.assert_allclose(k, (bt.T @ p @ at).ravel() / s, rtol=1e-12)


def test_gains_independent_of_reference(kajita: PreviewGains) -> None:
    before = {name: np.array(getattr(kajita, name)) for name in ("gx", "gp", "riccati")}
    t = np.arange(0.0, 4.0, KAJITA_DT)
    r1 = 0.05 * np.sin(2.0 * t)
    r2 = np.where(t > 1.5, 0.1, 0.0)
    one, two = preview_control(r1, kajita), preview_control(r2, kajita)
    both = preview_control(r1 + r2, kajita)
    # Same gains object, unchanged and read-only; a fresh computation gives the same gains.
    fresh = preview_gains(KAJITA_DT, KAJITA_ZC)
    for name, value in before.items():
        np.testing.assert_array_equal(getattr(kajita, name), value)
        np.testing.assert_array_equal(getattr(fresh, name), value)
        assert not getattr(kajita, name).flags.writeable
    assert fresh.gi == kajita.gi
    # One fixed linear map for every reference (both start at 0, from rest at 0):
    # superposition holds up to rounding (values ~0.1 m, gains ~1e5: 1e-10 m is ample).
    np.testing.assert_allclose(both.com, one.com + two.com, rtol=0, atol=1e-10)
    np.testing.assert_allclose(both.zmp, one.zmp + two.zmp, rtol=0, atol=1e-10)


@pytest.mark.parametrize("ref_value", [0.0, 0.3, -1.7])
def test_standing_start_stays(kajita: PreviewGains, ref_value: float) -> None:
    n = 2000
    for ref, x0 in ((np.full(n, ref_value), None),
                    (np.full(n, ref_value), np.array([ref_value, 0.0, 0.0])),
                    (np.tile([ref_value, 0.5 * ref_value], (n, 1)), None)):
        res = preview_control(ref, kajita, x0)
        assert res.com.shape == ref.shape
        # In coordinates centred on p_ref(0) every term of the law is exactly zero; 1e-9 m
        # would still catch a drift of the truncated preview (~1e-3 of the offset per s).
        assert np.abs(res.com - ref).max() < 1e-9
        assert np.abs(res.zmp - ref).max() < 1e-9
        assert np.abs(res.com_vel).max() < 1e-9


def test_offset_start_converges(kajita: PreviewGains) -> None:
    t = np.arange(0.0, 5.0, KAJITA_DT)
    ref = np.full((t.size, 2), [0.2, -0.1])
    x0 = np.array([[0.25, -0.05], [0.0, 0.0], [0.0, 0.0]])  # 5 cm off on both axes
    res = preview_control(ref, kajita, x0)
    err = np.abs(res.com - ref)[t >= 3.0].max()
    # Slowest closed-loop mode |0.983| per 5 ms: a 0.29 s time constant, ten of them by 3 s
    # leave ~1e-5 of the 5 cm; 1 mm is the brief's bound.
    print(f"offset start: max CoM error after 3 s {err * 1e3:.4f} mm")
    assert err < 1e-3
    assert np.abs(res.com[0] - x0[0]).max() == 0.0


def test_step_tracking_and_anticipation(kajita: PreviewGains) -> None:
    t = np.arange(round(6.0 / KAJITA_DT) + 1) * KAJITA_DT
    k_step = round(2.0 / KAJITA_DT)
    ref = np.where(np.arange(t.size) >= k_step, 0.1, 0.0)
    res = preview_control(ref, kajita)
    err = np.abs(res.zmp - ref)
    outside = np.abs(t - 2.0) > kajita.preview_time
    print(f"step: max ZMP error {err.max() * 1e3:.2f} mm overall, "
          f"{err[outside].max() * 1e3:.2e} mm for |t - 2| > {kajita.preview_time:g} s")
    # Brief's bound: 5 mm outside the window (measured ~1e-5 mm).
    assert err[outside].max() < 5e-3
    # Causality: nothing moves before the step enters the preview window ...
    first_seen = k_step - kajita.n_preview
    assert np.all(res.com[: first_seen + 1] == 0.0)
    # ... and the CoM starts moving well before the step (anticipation): at t = 1.9 s it is
    # already a third of the way (3.6 cm measured); 1 cm is a safe margin.
    assert res.com[k_step - round(0.1 / KAJITA_DT)] > 0.01
    assert np.all(np.diff(res.com[first_seen:k_step]) > 0.0)
    # To anticipate, the model ZMP moves first the other way (behind the CoM).
    assert res.zmp[first_seen:k_step].min() < -1e-3
    # And it settles on the new reference (0.5 mm, measured ~1e-7 m).
    assert abs(res.com[-1] - 0.1) < 5e-4


def test_zmp_is_the_cart_table_zmp(kajita: PreviewGains) -> None:
    t = np.arange(0.0, 5.0, KAJITA_DT)
    ref = np.stack([0.1 * np.floor(t / 0.8), 0.08 * np.sign(np.sin(np.pi * t / 0.8))], axis=1)
    x0 = np.array([[0.01, -0.02], [0.05, 0.0], [0.0, 0.3]])
    res = preview_control(ref, kajita, x0)
    recomputed = res.com - (KAJITA_ZC / 9.81) * res.com_acc
    # Same formula on the returned arrays: only rounding (values ~0.1 m).
    assert np.abs(res.zmp - recomputed).max() < 1e-12
    # The returned trajectory follows the exact discrete dynamics with the returned jerk.
    x = np.stack([res.com, res.com_vel, res.com_acc], axis=1)  # (N, 3, 2)
    predicted = np.einsum("ij,kjm->kim", kajita.a, x[:-1]) + kajita.b[None, :, None] * \
        res.com_jerk[:-1, None, :]
    # States ~1 m/s^2 at most, A entries <= 1: a few ulps; 1e-12 is ample.
    assert np.abs(predicted - x[1:]).max() < 1e-12


@pytest.mark.parametrize("dt", [0.01, 0.001])
def test_seed002_walk(dt: float) -> None:
    problem = load_problem(ROOT / "problems" / "seed002_biped14_walk.toml",
                           {"discretisation.dt": dt})
    schedule = build_schedule(problem)
    ref = support_centre(schedule)
    assert ref.shape == (round(16.0 / dt) + 1, 2)
    start = time.perf_counter()
    gains = preview_gains(schedule.h, problem.robot.com_height, problem.environment.gravity)
    mid = time.perf_counter()
    # The support-centre reference already moves at t = 0 (the load share ramps across the
    # whole standing double support), so start the CoM over it with its velocity: for a
    # ramp, c = p, c' = p', c'' = 0 is the cart-table's exact solution.
    x0 = np.stack([ref[0], (ref[1] - ref[0]) / schedule.h, np.zeros(2)])
    res = preview_control(ref, gains, x0)
    end = time.perf_counter()
    err = np.abs(res.zmp - ref).max(axis=0)
    print(f"\nseed002 walk, {ref.shape[0]} samples at {schedule.h * 1e3:g} ms: gains "
          f"{(mid - start) * 1e3:.1f} ms, run {(end - mid) * 1e3:.1f} ms, max ZMP error "
          f"x {err[0] * 1e3:.2f} mm, y {err[1] * 1e3:.2f} mm")
    # Brief's bound: 2 cm everywhere (measured ~1 mm, the corners of the double-support
    # ramps, which no smooth CoM can follow exactly).
    assert err.max() < 0.02, f"max ZMP error {err.max() * 1e3:.2f} mm (x, y = {err * 1e3} mm)"

    # From rest the CoM must first catch up with the moving reference: a short transient,
    # after which the tracking is as good.
    rest = preview_control(ref, gains)
    rest_err = np.abs(rest.zmp - ref).max(axis=1)
    late = schedule.t > 0.5
    print(f"from rest: max ZMP error {rest_err.max() * 1e3:.1f} mm (first 0.5 s), "
          f"{rest_err[late].max() * 1e3:.2f} mm after")
    assert rest_err[late].max() < 0.02, f"{rest_err[late].max() * 1e3:.2f} mm after 0.5 s"


def test_bad_input(kajita: PreviewGains) -> None:
    with pytest.raises(ValueError, match="dt"):
        preview_gains(0.0, 0.8)
    with pytest.raises(ValueError, match="preview_time"):
        preview_gains(0.01, 0.8, preview_time=0.001)
    with pytest.raises(ValueError, match="q_x"):
        preview_gains(0.01, 0.8, q_x=-1.0)
    with pytest.raises(ValueError, match="zmp_ref"):
        preview_control(np.zeros((3, 2, 2)), kajita)
    with pytest.raises(ValueError, match="zmp_ref"):
        preview_control([0.0, np.nan], kajita)
    with pytest.raises(ValueError, match="x0"):
        preview_control(np.zeros((10, 2)), kajita, np.zeros(3))
