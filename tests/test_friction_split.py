"""The friction-aware double-support split against a brute-force search over splits.

A split of the total wrench (F, N) between two flat feet is, once each foot's wrench is
written as its force at its centre of pressure c_i on the ground plus a yaw moment, the
normal share alpha = f_z,L / F_z, the left tangential force f_t,L (the right one is the
rest) and the two centres of pressure, which must satisfy
alpha c_L + (1 - alpha) c_R = ZMP (the horizontal moment balance; the tangential forces act
in the ground plane and drop out). So a normal share is possible exactly when the ZMP lies
in alpha sole_L + (1 - alpha) sole_R (a Minkowski combination: the hull of the sums of
vertices, by Andrew's monotone chain here), and
the worst friction usage of a split is max(|f_t,L| / (mu alpha F_z),
|F_t - f_t,L| / (mu (1 - alpha) F_z)). The oracle evaluates that on a grid of normal shares
and left tangential forces and keeps the best possible split; it shares no code with the
QP of :mod:`optgait.wholebody.dynamics`.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from test_ik import simple_biped

from optgait.wholebody.dynamics import ContactSettings, shift_wrench, split_double_support

MU = 0.3
ANKLE_L = np.array([0.05, 0.09, 0.06])
ANKLE_R = np.array([-0.10, -0.09, 0.06])


def _inside_hull(points: np.ndarray, p: np.ndarray, tol: float = 0.0) -> bool:
    """``p`` inside the convex hull of ``points``, or within ``tol`` of it [m] (Andrew's
    monotone chain, then the edges)."""
    pts = sorted(map(tuple, points))

    def chain(seq: list[tuple[float, ...]]) -> list[tuple[float, ...]]:
        out: list[tuple[float, ...]] = []
        for q in seq:
            while len(out) >= 2 and ((out[-1][0] - out[-2][0]) * (q[1] - out[-2][1])
                                     - (out[-1][1] - out[-2][1]) * (q[0] - out[-2][0])) <= 0:
                out.pop()
            out.append(q)
        return out[:-1]

    hull = np.array(chain(pts) + chain(pts[::-1]))  # counter-clockwise
    edges = np.roll(hull, -1, axis=0) - hull
    rel = p - hull
    cross = edges[:, 0] * rel[:, 1] - edges[:, 1] * rel[:, 0]
    return bool(np.all(cross >= -tol * np.linalg.norm(edges, axis=1)))


def _brute_force(total: np.ndarray, sole_l: np.ndarray, sole_r: np.ndarray,
                 mu: float) -> tuple[float, float]:
    """Least worst friction usage over a grid of splits, and the tangential grid step [N]."""
    force, moment = total[:3], total[3:]
    zmp = np.array([-moment[1], moment[0]]) / force[2]
    corners_l = ANKLE_L[:2] + sole_l[:, :2]
    corners_r = ANKLE_R[:2] + sole_r[:, :2]
    ft = force[:2]
    span = 2.0 * float(np.abs(ft).max()) + 1.0
    grid = np.linspace(-span, span, 101)
    step = float(grid[1] - grid[0])
    fx, fy = np.meshgrid(grid, grid)
    best = math.inf
    for alpha in np.linspace(0.01, 0.99, 99):
        sums = (alpha * corners_l[:, None, :] + (1.0 - alpha) * corners_r[None, :, :])
        if not _inside_hull(sums.reshape(-1, 2), zmp):
            continue  # no centres of pressure in the soles balance this normal share
        left = np.hypot(fx, fy) / (mu * alpha * force[2])
        right = np.hypot(ft[0] - fx, ft[1] - fy) / (mu * (1.0 - alpha) * force[2])
        best = min(best, float(np.maximum(left, right).min()))
    return best, step


def _usage(w: np.ndarray, mu: float) -> float:
    return float(np.hypot(w[0], w[1]) / (mu * w[2]))


def _totals() -> np.ndarray:
    """Weights of 300 N with ZMPs across the double support and tangential forces of
    0.5 to 0.9 mu F_z (the walks' accelerations at a low mu)."""
    rng = np.random.default_rng(3)
    out = []
    for zmp, usage in (((0.07, 0.06), 0.9), ((-0.08, -0.07), 0.8), ((0.0, 0.0), 0.7),
                       ((0.09, 0.1), 0.5), ((-0.12, -0.1), 0.85)):
        fz = 300.0
        angle = rng.uniform(0.0, 2.0 * math.pi)
        f = np.array([usage * MU * fz * math.cos(angle), usage * MU * fz * math.sin(angle),
                      fz])
        point = np.array([*zmp, 0.0])
        m = np.cross(point, f) + np.array([0.0, 0.0, rng.normal(0.0, 2.0)])
        out.append(np.concatenate([f, m]))
    return np.array(out)


def test_worst_usage_is_the_brute_force_optimum() -> None:
    wb = simple_biped()
    totals = _totals()
    n = len(totals)
    left, right, ok = split_double_support(
        totals, np.tile(ANKLE_L, (n, 1)), np.tile(ANKLE_R, (n, 1)), wb.sole_left,
        wb.sole_right, ContactSettings(mu=MU))
    back = shift_wrench(left, -np.tile(ANKLE_L, (n, 1))) + shift_wrench(
        right, -np.tile(ANKLE_R, (n, 1)))
    np.testing.assert_allclose(back, totals, atol=1e-6)
    for k in range(n):
        best, step = _brute_force(totals[k], wb.sole_left, wb.sole_right, MU)
        assert ok[k]
        for w, ankle, sole in ((left[k], ANKLE_L, wb.sole_left), (right[k], ANKLE_R,
                                                                  wb.sole_right)):
            # its centre of pressure on the ground inside its sole
            h = ankle[2]
            cop = ankle[:2] + np.array([-(w[4] + h * w[0]), w[3] - h * w[1]]) / w[2]
            # (the QP's tolerance, 1e-8 N, on a 300 N foot: 1e-9 m at the sole's edge)
            assert _inside_hull(ankle[:2] + sole[:, :2], cop, tol=1e-9)
        got = max(_usage(left[k], MU), _usage(right[k], MU))
        # the grid's best is above the optimum by at most one tangential step over the
        # lighter foot's mu f_z (>= 1 % of the weight), and never below it
        tol = step / (MU * 0.01 * totals[k, 2]) + 1e-9
        assert got <= best + 1e-6, k
        assert got >= best - tol, k
        # and it is the least possible, the total's usage
        assert got == pytest.approx(np.hypot(*totals[k, :2]) / (MU * totals[k, 2]), abs=1e-6)


def test_a_split_the_old_pyramid_refused_is_found() -> None:
    """ZMP near the left sole: the right foot carries little; splitting the tangential force
    evenly (the least-force criterion) would overload it, the pyramid mu / sqrt(2) had no
    room for 0.9 mu, the cone does."""
    wb = simple_biped()
    f = np.array([0.9 * MU * 300.0, 0.0, 300.0])
    point = np.array([ANKLE_L[0] + 0.02, ANKLE_L[1] - 0.03, 0.0])
    total = np.concatenate([f, np.cross(point, f)])[None, :]
    best, step = _brute_force(total[0], wb.sole_left, wb.sole_right, MU)
    # beyond the old pyramid, inside the cone (to the grid's resolution)
    assert 1.0 / math.sqrt(2.0) < best <= 0.9 + step / (MU * 0.01 * 300.0)
    left, right, ok = split_double_support(total, ANKLE_L[None], ANKLE_R[None],
                                           wb.sole_left, wb.sole_right, ContactSettings(mu=MU))
    assert ok[0]
    assert max(_usage(left[0], MU), _usage(right[0], MU)) == pytest.approx(0.9, abs=1e-6)


def test_beyond_the_cone_the_usage_is_the_least_possible() -> None:
    """The total itself outside the cone: no split is inside both (brute force), and the
    split's usage is the least any split has, so the verdict's friction figure names it."""
    wb = simple_biped()
    f = np.array([1.05 * MU * 300.0, 0.0, 300.0])
    total = np.concatenate([f, np.zeros(3)])[None, :]
    best, step = _brute_force(total[0], wb.sole_left, wb.sole_right, MU)
    assert best > 1.0
    left, right, ok = split_double_support(total, ANKLE_L[None], ANKLE_R[None],
                                           wb.sole_left, wb.sole_right, ContactSettings(mu=MU))
    assert ok[0]  # the soles take it; friction is what fails
    got = max(_usage(left[0], MU), _usage(right[0], MU))
    assert got == pytest.approx(1.05, abs=1e-9)
    assert best - step / (MU * 0.01 * 300.0) <= got <= best + 1e-9


def test_a_zmp_outside_both_soles_has_no_split() -> None:
    wb = simple_biped()
    f = np.array([0.0, 0.0, 300.0])
    total = np.concatenate([f, np.cross(np.array([0.5, 0.0, 0.0]), f)])[None, :]
    assert _brute_force(total[0], wb.sole_left, wb.sole_right, MU)[0] == math.inf
    _, _, ok = split_double_support(total, ANKLE_L[None], ANKLE_R[None], wb.sole_left,
                                    wb.sole_right, ContactSettings(mu=MU))
    assert not ok[0]


def test_runs_on_the_same_footholds_match_the_sample_by_sample_split() -> None:
    """A run of double-support samples on the same footholds is split by the batched
    active-set iteration (``dynamics.ACTIVE_SET_MIN_SAMPLES``), a lone sample by proxsuite:
    the same QP, so the same split (proxsuite's 1e-8 N tolerance, 1e-6 N here), and the
    brute force's least usage; a sample with no split inside the soles in the middle of
    the run is refused as a lone one is."""
    from optgait.wholebody.dynamics import ACTIVE_SET_MIN_SAMPLES

    wb = simple_biped()
    settings = ContactSettings(mu=MU)
    totals = np.tile(_totals(), (2, 1))
    outside = np.array([0.0, 0.0, 300.0])
    totals[4] = np.concatenate([outside, np.cross(np.array([0.5, 0.0, 0.0]), outside)])
    n = len(totals)
    assert n >= ACTIVE_SET_MIN_SAMPLES
    left, right, ok = split_double_support(totals, np.tile(ANKLE_L, (n, 1)),
                                           np.tile(ANKLE_R, (n, 1)), wb.sole_left,
                                           wb.sole_right, settings)
    assert not ok[4] and ok[np.arange(n) != 4].all()
    for k in range(n):
        one_l, one_r, one_ok = split_double_support(totals[k:k + 1], ANKLE_L[None],
                                                    ANKLE_R[None], wb.sole_left,
                                                    wb.sole_right, settings)
        assert one_ok[0] == ok[k]
        if ok[k]:
            np.testing.assert_allclose(left[k], one_l[0], atol=1e-6)
            np.testing.assert_allclose(right[k], one_r[0], atol=1e-6)
            best, step = _brute_force(totals[k], wb.sole_left, wb.sole_right, MU)
            got = max(_usage(left[k], MU), _usage(right[k], MU))
            assert best - step / (MU * 0.01 * totals[k, 2]) - 1e-9 <= got <= best + 1e-6
