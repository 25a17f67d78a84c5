"""Seed 001's swing ankle (eqs. 15-19) and ``ankle_trajectory`` for gait problems.

Oracles: eq. 17 and the closed forms of eqs. 18-19 re-typed from the paper; the rigid-body
geometry of a foot rolling about its toe tip or heel (the rolling point must not move);
finite differences of the positions against the analytic velocities; the schedule of
``optgait.schedule.build_schedule`` for footholds and contacts.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from optgait.patterns.ankle import (
    AnkleVariant,
    SwingShape,
    ankle_defects,
    ankle_trajectory,
    phase_times,
    pitch,
    shape_from_params,
    sole_heights,
    swing,
    trajectory_defects,
)
from optgait.patterns.human_like import HumanLikeParams
from optgait.plot.seed001 import ankle_figure
from optgait.problem import GaitProblem, Side, load_problem
from optgait.schedule import build_schedule

ROOT = Path(__file__).resolve().parent.parent
PARAMS = [HumanLikeParams.fig7(), HumanLikeParams.section4()]
IDS = ["fig7", "section4"]
PROBLEMS = ["seed001_human_like.toml", "seed001_human_like_sec4.toml"]
# A non-periodic variant: standing phases, a first step from a parallel stance (stride one
# step length instead of two), the right foot first.
FROM_REST = {"gait.standing_start": 1.0, "gait.standing_end": 0.5,
             "constraints.boundary.kind": "rest_to_rest", "gait.initial_stance": "parallel",
             "gait.first_swing": "right"}
CASES = [(PROBLEMS[0], {}), (PROBLEMS[1], {}), (PROBLEMS[0], FROM_REST)]
H = 1e-6
# Central first differences with step 1e-6 s: truncation H^2 / 6 |x'''| (< 1e-11 for
# |x'''| < 50 m/s^3) plus rounding eps |x| / H (~ 2e-10 for |x| < 1 m); 1e-7 bounds both.
FD_TOL = 1e-7


def _shape(p: HumanLikeParams, variant: AnkleVariant = AnkleVariant.CONSISTENT) -> SwingShape:
    return shape_from_params(p, variant)


def _inside(sh: SwingShape, n: int = 400) -> np.ndarray:
    """Times strictly inside the phases (1e-4 s away from every phase change)."""
    tau = np.linspace(1e-3, sh.period - 1e-3, n)
    bounds = np.array(list(sh.boundaries().values()))
    keep = np.min(np.abs(tau[:, None] - bounds[None, :]), axis=1) > 1e-4
    return tau[keep]


@pytest.mark.parametrize("p", PARAMS, ids=IDS)
def test_eq17_closed_form(p: HumanLikeParams) -> None:
    sh = _shape(p)
    tau = np.linspace(0.0, p.period - 1e-9, 2001)
    phi, _ = pitch(sh, tau)
    t_p, t_d, t_c, period = p.t_p, p.t_d, p.t_c, p.period
    pt, pl = p.phi_take, p.phi_land
    span = period - t_c - t_d
    expected = np.select(
        [tau < t_p, tau < t_d, tau < period - t_c, tau < period - t_p],
        [np.zeros_like(tau),
         3 * pt / (t_d - t_p) ** 2 * (tau - t_p) ** 2
         - 2 * pt / (t_d - t_p) ** 3 * (tau - t_p) ** 3,
         pt - 3 * (pl + pt) / span**2 * (tau - t_d) ** 2
         + 2 * (pl + pt) / span**3 * (tau - t_d) ** 3,
         -pl + 3 * pl / (t_c - t_p) ** 2 * (tau - (period - t_c)) ** 2
         - 2 * pl / (t_c - t_p) ** 3 * (tau - (period - t_c)) ** 3],
        np.zeros_like(tau))
    np.testing.assert_allclose(phi, expected, atol=1e-14)
    at = pitch(sh, np.array([t_p, t_d, period - t_c, period - t_p]))
    np.testing.assert_allclose(at[0], [0.0, pt, -pl, 0.0], atol=1e-15)
    np.testing.assert_allclose(at[1], 0.0, atol=1e-15)  # eq. 15: zero rates at the ends


@pytest.mark.parametrize("variant", list(AnkleVariant), ids=[v.value for v in AnkleVariant])
@pytest.mark.parametrize("p", PARAMS, ids=IDS)
def test_analytic_rates_match_finite_differences(p: HumanLikeParams,
                                                 variant: AnkleVariant) -> None:
    sh = _shape(p, variant)
    tau = _inside(sh)
    here = swing(sh, tau, variant)
    plus, minus = swing(sh, tau + H, variant), swing(sh, tau - H, variant)
    for key, rate in (("x", "vx"), ("z", "vz"), ("phi", "rate")):
        fd = (plus[key] - minus[key]) / (2 * H)
        np.testing.assert_allclose(here[rate], fd, atol=FD_TOL, err_msg=key)


@pytest.mark.parametrize("p", PARAMS, ids=IDS)
def test_consistent_swing_rolls_about_toe_and_heel(p: HumanLikeParams) -> None:
    """Rigid foot: the toe tip is fixed during heel-off, the heel during landing."""
    sh = _shape(p)
    tau = np.linspace(p.t_p, p.t_d - 1e-9, 200)
    path = swing(sh, tau)
    c, s = np.cos(path["phi"]), np.sin(path["phi"])
    # Foot-frame point (l_f, -l_n) after rotating heel-up by phi (clockwise in the x-z view).
    toe_x = path["x"] + p.l_f * c - p.l_n * s
    toe_z = path["z"] - p.l_f * s - p.l_n * c
    np.testing.assert_allclose(toe_x, p.l_f, atol=1e-15)
    np.testing.assert_allclose(toe_z, 0.0, atol=1e-15)
    tau = np.linspace(p.period - p.t_c, p.period - p.t_p - 1e-9, 200)
    path = swing(sh, tau)
    c, s = np.cos(path["phi"]), np.sin(path["phi"])
    heel_x = path["x"] - p.l_b * c - p.l_n * s
    heel_z = path["z"] + p.l_b * s - p.l_n * c
    np.testing.assert_allclose(heel_x, 4 * p.b - p.l_b, atol=1e-15)
    np.testing.assert_allclose(heel_z, 0.0, atol=1e-15)


@pytest.mark.parametrize("p", PARAMS, ids=IDS)
def test_consistent_swing_is_continuous_and_above_the_ground(p: HumanLikeParams) -> None:
    sh = _shape(p)
    eps = 1e-9
    for name, b in sh.boundaries().items():
        lo, hi = swing(sh, np.array([b - eps])), swing(sh, np.array([b]))
        for key in ("x", "z", "phi"):
            assert abs(float(hi[key][0] - lo[key][0])) < 1e-8, (name, key)
        for key in ("vx", "vz", "rate"):
            assert abs(float(hi[key][0] - lo[key][0])) < 1e-6, (name, key)
    # Closed forms at the phase changes (eqs. 18, 19 and the definitions under them).
    x_take = p.l_n * math.sin(p.phi_take) + p.l_f * (1 - math.cos(p.phi_take))
    z_take = p.l_n * math.cos(p.phi_take) + p.l_f * math.sin(p.phi_take)
    x_land = p.l_n * math.sin(p.phi_land) + p.l_b * (1 - math.cos(p.phi_land))
    z_land = p.l_n * math.cos(p.phi_land) + p.l_b * math.sin(p.phi_land)
    t_m = (p.period + p.t_d - p.t_c) / 2
    at = swing(sh, np.array([p.t_d, t_m, p.period - p.t_c, p.period]))
    np.testing.assert_allclose(at["x"], [x_take, 2 * p.b + (x_take - x_land) / 2,
                                         4 * p.b - x_land, 4 * p.b], atol=1e-15)
    np.testing.assert_allclose(at["z"], [z_take, p.h_0, z_land, p.l_n], atol=1e-15)
    tau = np.linspace(0.0, p.period, 20001)
    path = swing(sh, tau)
    toe, heel = sole_heights(sh, path["z"], path["phi"])
    assert min(toe.min(), heel.min()) > -1e-15
    d = ankle_defects(sh)
    assert max(abs(v) for k, v in d.items() if "_jump_" in k) < 1e-6
    assert d["heel_gap_landing_max_m"] < 1e-15 and d["toe_gap_heel_off_max_m"] < 1e-15
    assert d["final_x_m"] == pytest.approx(4 * p.b, abs=1e-15)


@pytest.mark.parametrize("p", PARAMS, ids=IDS)
def test_published_landing_jumps(p: HumanLikeParams) -> None:
    """As printed, the landing pieces of eqs. 18 and 19 do not meet their neighbours."""
    sh = _shape(p, AnkleVariant.PUBLISHED)
    d = ankle_defects(sh, AnkleVariant.PUBLISHED)
    pl = p.phi_land
    # At heel strike phi = -phi_land: eq. 18 gives 2B - x_land - l_n sin pl + l_b (1 - cos pl)
    # against the swing's 2B - x_land; eq. 19 gives l_n + 2 l_b sin pl against z_land.
    assert d["x_jump_at_T_minus_t_c_m"] == pytest.approx(
        -p.l_n * math.sin(pl) + p.l_b * (1 - math.cos(pl)), abs=1e-9)
    assert d["z_jump_at_T_minus_t_c_m"] == pytest.approx(
        p.l_n * (1 - math.cos(pl)) + p.l_b * math.sin(pl), abs=1e-9)
    # At foot-flat phi = 0: 2B - x_land and z_land jump to 2B and l_n.
    x_land = p.l_n * math.sin(pl) + p.l_b * (1 - math.cos(pl))
    z_land = p.l_n * math.cos(pl) + p.l_b * math.sin(pl)
    assert d["x_jump_at_T_minus_t_p_m"] == pytest.approx(x_land, abs=1e-9)
    assert d["z_jump_at_T_minus_t_p_m"] == pytest.approx(p.l_n - z_land, abs=1e-9)
    assert d["final_x_m"] == pytest.approx(2 * p.b, abs=1e-15)  # half the 4 B stride
    assert d["heel_gap_landing_max_m"] > 0.03  # the "landing" foot floats 3 cm up
    # Read from heel strike the pieces meet, but the heel digs into the ground.
    d = ankle_defects(_shape(p, AnkleVariant.FROM_HEEL_STRIKE), AnkleVariant.FROM_HEEL_STRIKE)
    assert max(abs(v) for k, v in d.items() if "_jump_" in k) < 1e-6
    assert d["heel_min_height_m"] < -1e-3


def test_heel_off_time_is_validated() -> None:
    with pytest.raises(ValueError, match="t_p"):
        HumanLikeParams(t_p=0.4)
    with pytest.raises(ValueError, match="heel-off"):
        SwingShape(period=2.0, t_p=0.5, t_d=0.5, t_c=0.4, l_n=0.1, l_f=0.18, l_b=0.115,
                   h_0=0.15, phi_take=0.2, phi_land=0.2, stride=0.4)


# --------------------------------------------------------------------------------------
# ankle_trajectory on the bundled seed 001 problems


@pytest.fixture(params=CASES, ids=["fig7", "section4", "fig7_from_rest"])
def problem(request: pytest.FixtureRequest) -> GaitProblem:
    name, overrides = request.param
    return load_problem(ROOT / "problems" / name, overrides)


def test_trajectory_agrees_with_the_schedule(problem: GaitProblem) -> None:
    sched = build_schedule(problem)
    traj = ankle_trajectory(problem, sched.t)
    foot = problem.foot
    times = phase_times(problem)
    heel_off, foot_flat = np.array(times["heel_off"]), np.array(times["foot_flat"])
    for side in Side:
        pos, ptc = traj.position(side), traj.pitch(side)
        on = sched.contact(side)
        toe_z = pos[:, 2] - foot.toe * np.sin(ptc) - foot.ankle_height * np.cos(ptc)
        heel_z = pos[:, 2] + foot.heel * np.sin(ptc) - foot.ankle_height * np.cos(ptc)
        lowest = np.minimum(toe_z, heel_z)
        # In contact the sole touches the ground; in the air it is clear of it.
        np.testing.assert_allclose(lowest[on], 0.0, atol=1e-15)
        assert np.all(lowest[~on] > 0.0)
        # Flat in contact outside heel-off and landing: the schedule's ankle, pitch 0.
        # Rolling from heel-off to toe-off and from heel strike to foot-flat, both ends
        # included (the schedule's contact includes the lift-off and touchdown nodes).
        rolling = np.zeros(len(sched.t), dtype=bool)
        for a, b in zip(heel_off, times["toe_off"], strict=True):
            rolling |= (sched.t > a) & (sched.t <= b + 1e-12)
        for a, b in zip(times["heel_strike"], foot_flat, strict=True):
            rolling |= (sched.t >= a - 1e-12) & (sched.t < b)
        flat = on & ~rolling
        np.testing.assert_allclose(pos[flat], sched.ankle(side)[flat], atol=1e-15)
        np.testing.assert_allclose(ptc[flat], 0.0, atol=1e-15)
    # Each foot's final position is its last foothold.
    for side in Side:
        last = [fh for fh in sched.footholds if fh.side is side][-1]
        np.testing.assert_allclose(traj.position(side)[-1, :2], last.position, atol=1e-15)


def test_trajectory_phase_values_and_pitch_convention(problem: GaitProblem) -> None:
    foot, gait = problem.foot, problem.gait
    times = phase_times(problem)
    angle = math.radians(15.0)
    toe_off = np.array(times["toe_off"])
    strike = np.array(times["heel_strike"])
    traj = ankle_trajectory(problem, np.concatenate([toe_off, strike, times["mid_swing"]]))
    k = len(toe_off)
    # One foot swings at a time: the swinging one is pitched, the other flat.
    swinging = np.maximum(np.abs(traj.pitch_left), np.abs(traj.pitch_right))
    signed = np.where(np.abs(traj.pitch_left) >= np.abs(traj.pitch_right), traj.pitch_left,
                      traj.pitch_right)
    np.testing.assert_allclose(signed[:k], angle, atol=1e-14)  # toe-off: toes down
    np.testing.assert_allclose(signed[k:2 * k], -angle, atol=1e-14)  # heel strike: toes up
    z = np.maximum(traj.position_left[:, 2], traj.position_right[:, 2])
    z_take = foot.ankle_height * math.cos(angle) + foot.toe * math.sin(angle)
    z_land = foot.ankle_height * math.cos(angle) + foot.heel * math.sin(angle)
    np.testing.assert_allclose(z[:k], z_take, atol=1e-14)
    np.testing.assert_allclose(z[k:2 * k], z_land, atol=1e-14)
    np.testing.assert_allclose(z[2 * k:], foot.ankle_height + gait.swing_height, atol=1e-14)
    assert np.all(swinging[2 * k:] < angle)
    # R_y(pitch), right-handed about +y (scipy's rotation as the oracle): at toe-off the
    # foot's x axis points down, at heel strike up.
    for side in Side:
        rot = traj.rotation(side)
        p = traj.pitch(side)
        oracle = Rotation.from_euler("y", p[:, None]).as_matrix()
        np.testing.assert_allclose(rot, oracle, atol=1e-15)
        assert np.all(rot[:k, 2, 0] <= 0.0) and np.all(rot[k:2 * k, 2, 0] >= 0.0)
        # The toe tip through the rotation matrix equals the closed form used above.
        toe = traj.position(side) + rot @ np.array([foot.toe, 0.0, -foot.ankle_height])
        np.testing.assert_allclose(
            toe[:, 2], traj.position(side)[:, 2] - foot.toe * np.sin(p)
            - foot.ankle_height * np.cos(p), atol=1e-15)


def test_trajectory_velocities_match_finite_differences(problem: GaitProblem) -> None:
    changes = np.array(sorted(v for vals in phase_times(problem).values() for v in vals))
    t = np.linspace(0.01, float(build_schedule(problem).t[-1]) - 0.01, 1500)
    t = t[np.min(np.abs(t[:, None] - changes[None, :]), axis=1) > 1e-4]
    here = ankle_trajectory(problem, t)
    plus, minus = ankle_trajectory(problem, t + H), ankle_trajectory(problem, t - H)
    for side in Side:
        fd = (plus.position(side) - minus.position(side)) / (2 * H)
        np.testing.assert_allclose(here.velocity(side), fd, atol=FD_TOL)
        fd = (plus.pitch(side) - minus.pitch(side)) / (2 * H)
        np.testing.assert_allclose(here.pitch_rate(side), fd, atol=FD_TOL)


def test_trajectory_defects_are_at_rounding_level(problem: GaitProblem) -> None:
    d = trajectory_defects(problem)
    assert d["pos_jump_max_m"] < 1e-10
    assert d["vel_jump_max_m_per_s"] < 1e-6  # one-sided cubic limits, dt = 1e-4 s
    assert d["pitch_jump_max_rad"] < 1e-10
    assert d["pitch_rate_jump_max_rad_per_s"] < 1e-6
    assert min(d["toe_min_height_m"], d["heel_min_height_m"]) > -1e-12
    assert d["contact_gap_max_m"] < 1e-12
    assert d["velocity_fd_error_max_m_per_s"] < 1e-6


def test_trajectory_refuses_other_references() -> None:
    problem = load_problem(ROOT / "problems" / PROBLEMS[0],
                           {"objective.zmp_reference": "support_centre"})
    with pytest.raises(ValueError, match=r"objective\.zmp_reference"):
        ankle_trajectory(problem, np.array([0.0]))
    problem = load_problem(ROOT / "problems" / PROBLEMS[0])
    with pytest.raises(ValueError, match="heel-off"):
        ankle_trajectory(problem, np.array([0.0]), heel_off=0.45)


def test_ankle_figure_draws_the_paths() -> None:
    p = HumanLikeParams.section4()
    tau = np.linspace(0.0, p.period, 401)
    paths = {v.value: swing(_shape(p, v), tau, v) for v in AnkleVariant}
    fig = ankle_figure(tau, paths, p.l_n, p.l_f, p.l_b, _shape(p).boundaries(), snapshots=9)
    axes = fig.get_axes()
    assert len(axes) == 4
    assert len(axes[0].get_lines()) == 9 + 2  # outlines, ankle path, ground
    np.testing.assert_allclose(axes[1].get_lines()[0].get_ydata(),
                               np.degrees(paths["published"]["phi"]))
    np.testing.assert_array_equal(axes[3].get_lines()[2].get_ydata(), paths["consistent"]["z"])
    fig.canvas.draw()  # type: ignore[no-untyped-call]
