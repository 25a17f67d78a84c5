"""Seed 002's FFT-planned motion through the whole-body model (Figs. 10, 11), and the torque
peaks that compare it with the NLP's walk.

Oracles: the FFT walk's own knees (the planar two-link IK of ``optgait.leg``), the plan's
balance-weight positions, the Newton-Euler statics of the stance foot, brute-force peaks.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from optgait.patterns.fft_trunk import FftTrunkResult, plan_trunk, seed002_walk
from optgait.problem import load_problem
from optgait.wholebody.models import model_for
from optgait.wholebody.planned_motion import (
    PlannedDynamics,
    PlannedMotionError,
    planned_dynamics,
    tilt_from_vertical,
)
from optgait.wholebody.torque_summary import (
    TorquePeaks,
    TorqueSummaryError,
    single_supports,
    sole_force_peaks,
    stance_levers,
    torque_peaks,
)

ROOT = Path(__file__).resolve().parent.parent
PROBLEM = ROOT / "problems" / "seed002_biped14_walk.toml"
DT = 0.02  # [s] a coarse grid: 800 samples, the legs' IK and the dynamics in a fraction of a s
G = 9.81
MU = 0.7


@pytest.fixture(scope="module")
def plan() -> FftTrunkResult:
    problem = load_problem(PROBLEM, {"discretisation.dt": DT})
    walk = seed002_walk(problem, dt=DT)
    return plan_trunk(walk, n_harmonics=len(walk.t) // 2, gravity=G)


@pytest.fixture(scope="module")
def dyn(plan: FftTrunkResult) -> PlannedDynamics:
    wb = model_for(load_problem(PROBLEM, {"discretisation.dt": DT}))
    return planned_dynamics(plan, wb, MU, G, allow_beyond_limits=True)


def test_the_model_follows_the_plan(plan: FftTrunkResult, dyn: PlannedDynamics) -> None:
    """Body 1, both ankle frames (position and pitch), the knees and the balance weight."""
    walk = plan.walk
    model = dyn.model.model
    data = model.createData()
    roll = model.getJointId("balance_roll")
    knees = [model.getJointId(f"{s}_knee") for s in ("left", "right")]
    ankles = [model.getFrameId(dyn.model.left_ankle), model.getFrameId(dyn.model.right_ankle)]
    for k in range(len(walk.t)):
        pin.framesForwardKinematics(model, data, dyn.q[k])
        np.testing.assert_allclose(dyn.q[k, :3], walk.body1[k], atol=1e-15)
        for side, fid, knee in zip(("left", "right"), ankles, knees, strict=True):
            place = data.oMf[fid]
            np.testing.assert_allclose(place.translation, getattr(walk, f"ankle_{side}")[k],
                                       atol=1e-10)
            pitch = getattr(walk, f"pitch_{side}")[k]
            expected = np.array([[math.cos(pitch), 0.0, math.sin(pitch)], [0.0, 1.0, 0.0],
                                 [-math.sin(pitch), 0.0, math.cos(pitch)]])
            np.testing.assert_allclose(place.rotation, expected, atol=1e-10)
            # the planar two-link IK of the planner puts the knee at the same place
            np.testing.assert_allclose(data.oMi[knee].translation,
                                       getattr(walk, f"knee_{side}")[k], atol=1e-9)
        weight = data.oMi[roll].act(model.inertias[roll].lever)
        np.testing.assert_allclose(weight[:2] - walk.body1[k, :2], plan.balance[k], atol=1e-12)
        # the closed-form height of the two-joint pendulum against forward kinematics
        assert weight[2] - walk.body1[k, 2] - plan.balance_height[k] == pytest.approx(
            dyn.balance_height_error[k], abs=1e-12)
    assert dyn.leg_residual.max() <= 1e-11


def test_balance_joints_stay_in_the_model_range_the_ankles_do_not(
        plan: FftTrunkResult, dyn: PlannedDynamics) -> None:
    """The 64 deg tilt is the planner's spherical reading, not a joint angle (the decision)."""
    assert math.degrees(tilt_from_vertical(plan).max()) == pytest.approx(63.85, abs=0.05)
    for joint in ("balance_pitch", "balance_roll"):
        lo, hi = dyn.joint_range(joint)
        assert -math.radians(45.0) < lo and hi < math.radians(45.0)
    assert math.degrees(dyn.joint_range("balance_pitch")[1]) == pytest.approx(43.1, abs=0.05)
    assert set(dyn.limit_excess) == {"left_ankle_pitch", "right_ankle_pitch"}
    # the largest ankle pitch is what the excess says, beyond the model's 45 deg
    hi = max(dyn.joint_range("left_ankle_pitch")[1], dyn.joint_range("right_ankle_pitch")[1])
    assert hi - math.radians(45.0) == pytest.approx(dyn.limit_excess["left_ankle_pitch"],
                                                    abs=1e-12)
    wb = dyn.model
    with pytest.raises(PlannedMotionError, match=r"ankle_pitch by 6\.4 deg"):
        planned_dynamics(plan, wb, MU, G)


def test_a_model_without_the_balance_joints_is_refused(plan: FftTrunkResult) -> None:
    wb = model_for(load_problem(ROOT / "problems" / "seed001_human_like.toml"))
    with pytest.raises(PlannedMotionError, match="balance_pitch"):
        planned_dynamics(plan, wb, MU, G, allow_beyond_limits=True)


def test_bad_input_is_refused(plan: FftTrunkResult, dyn: PlannedDynamics) -> None:
    for mu in (0.0, math.nan, -0.7, math.inf):
        with pytest.raises(ValueError, match="mu must be finite and > 0"):
            planned_dynamics(plan, dyn.model, mu, G, allow_beyond_limits=True)
    for gravity in (0.0, math.nan, -9.81, math.inf):
        with pytest.raises(ValueError, match="gravity must be finite and > 0"):
            planned_dynamics(plan, dyn.model, MU, gravity, allow_beyond_limits=True)
    # a plan whose hips are not the model's: 6 cm below body 1 instead of 5 cm
    problem = load_problem(PROBLEM, {"discretisation.dt": 0.05})
    walk = seed002_walk(problem, dt=0.05, layout=dataclasses.replace(plan.walk.layout,
                                                                     hip_drop=0.06))
    other = plan_trunk(walk, n_harmonics=len(walk.t) // 2, gravity=G)
    with pytest.raises(PlannedMotionError, match="hip_drop"):
        planned_dynamics(other, dyn.model, MU, G, allow_beyond_limits=True)
    data = dict(dyn.arrays())
    data["joint_names"] = np.array([str(n).replace("left_knee", "left_knee_x")
                                    for n in data["joint_names"]])
    with pytest.raises(ValueError, match="left_knee"):
        torque_peaks(data)


def test_a_balance_weight_out_of_reach_is_refused(plan: FftTrunkResult,
                                                  dyn: PlannedDynamics) -> None:
    """Sideways beyond the pendulum's radius, or forwards beyond its arm: a named error with
    the position and the sample, not a clipped angle (r read from the model)."""
    model = dyn.model.model
    radius = float(model.inertias[model.getJointId("balance_roll")].lever[2])
    k = 123
    for y in (radius + 1e-6, -radius - 1e-3):
        balance = plan.balance.copy()
        balance[k, 1] = y
        beyond = dataclasses.replace(plan, balance=balance)
        with pytest.raises(PlannedMotionError, match=rf"y_T = {y:.3f} m at sample {k} "
                                                     rf"\(\|y_T\| <= r = {radius:.3f} m\)"):
            planned_dynamics(beyond, dyn.model, MU, G, allow_beyond_limits=True)
    # at |y_T| = r exactly the weight is level sideways (roll 90 deg): reachable, refused
    # only for the model's +-45 deg roll range
    balance = plan.balance.copy()
    balance[k] = (0.0, radius)
    level = dataclasses.replace(plan, balance=balance)
    with pytest.raises(PlannedMotionError, match=r"balance_roll by 45\.0 deg"):
        planned_dynamics(level, dyn.model, MU, G)
    # forwards: the arm at roll 0 is the roll joint's offset plus r
    roll_at = float(model.jointPlacements[model.getJointId("balance_roll")].translation[2])
    balance = plan.balance.copy()
    balance[k] = (roll_at + radius + 1e-3, 0.0)
    with pytest.raises(PlannedMotionError, match=rf"x_T = {roll_at + radius + 1e-3:.3f} m "
                                                 rf"at sample {k}"):
        planned_dynamics(dataclasses.replace(plan, balance=balance), dyn.model, MU, G,
                         allow_beyond_limits=True)


def test_feet_carry_the_total_wrench_and_the_base_is_unactuated(
        plan: FftTrunkResult, dyn: PlannedDynamics) -> None:
    model = dyn.model.model
    data = model.createData()
    weight = dyn.model.mass * G
    assert np.abs(dyn.tau[:, :6]).max() <= 1e-9 * weight
    summed = np.zeros_like(dyn.wrench_total)
    for k in range(len(dyn.t)):
        pin.framesForwardKinematics(model, data, dyn.q[k])
        for wrench, frame in ((dyn.wrench_left, dyn.model.left_ankle),
                              (dyn.wrench_right, dyn.model.right_ankle)):
            ankle = data.oMf[model.getFrameId(frame)].translation
            summed[k, :3] += wrench[k, :3]
            summed[k, 3:] += wrench[k, 3:] + np.cross(ankle, wrench[k, :3])
    np.testing.assert_allclose(summed, dyn.wrench_total, atol=1e-9 * weight)
    # a swinging foot carries nothing; the normal force is the weight on average
    swing = plan.walk.mode == 2
    for side in ("left", "right"):
        off = ~np.asarray(getattr(plan.walk, f"contact_{side}"))
        assert np.abs(getattr(dyn, f"wrench_{side}")[off]).max() <= 1e-9 * weight
    assert dyn.wrench_total[swing, 2].mean() == pytest.approx(weight, rel=0.01)


def test_stance_ankle_torque_is_the_stance_foot_statics(plan: FftTrunkResult,
                                                        dyn: PlannedDynamics) -> None:
    """Mode 2: the stance foot rests, so the ankle pitch torque balances the ground's moment
    and the foot's weight about the joint (Newton-Euler of the foot alone, NumPy).

    tau = axis . [(c - o) x (m_f g e_z) - n_o], with n_o the ground's moment about the joint
    origin o and c the foot's centre of mass. Tolerance: the foot's finite-difference
    acceleration, O(dt^2) of a leg that moves over it, 1e-6 N m at 20 ms.
    """
    walk = plan.walk
    model = dyn.model.model
    data = model.createData()
    worst = 0.0
    samples = np.flatnonzero(walk.mode == 2)
    for k in samples[::7]:
        side = "left" if walk.swing_side[k].value == "right" else "right"
        j = model.getJointId(f"{side}_ankle_pitch")
        foot = model.getJointId(f"{side}_ankle_roll")
        pin.computeJointJacobians(model, data, dyn.q[k])
        pin.framesForwardKinematics(model, data, dyn.q[k])
        origin = data.oMi[j].translation
        axis = pin.getJointJacobian(model, data, j, pin.LOCAL_WORLD_ALIGNED)[3:, model.joints[j]
                                                                           .idx_v]
        com = data.oMi[foot].act(model.inertias[foot].lever)
        mass = model.inertias[foot].mass + model.inertias[j].mass
        ankle = data.oMf[model.getFrameId(getattr(dyn.model, f"{side}_ankle"))].translation
        wrench = getattr(dyn, f"wrench_{side}")[k]
        moment_o = wrench[3:] + np.cross(ankle - origin, wrench[:3])
        expected = axis @ (np.cross(com - origin, np.array([0.0, 0.0, mass * G])) - moment_o)
        tau = dyn.tau[k, model.joints[j].idx_v]
        worst = max(worst, abs(tau - expected))
    assert worst <= 1e-6, worst


def test_normal_forces_rebuild_the_feet_wrenches(plan: FftTrunkResult,
                                                 dyn: PlannedDynamics) -> None:
    """Sum of A, B, C = F_z of the foot; the kicking foot's A and the landing foot's B, C carry
    nothing (the planner's contact modes of Table 2)."""
    walk = plan.walk
    for side in ("left", "right"):
        chk = getattr(dyn, f"sole_{side}")
        wrench = getattr(dyn, f"wrench_{side}")
        on = chk.in_contact
        np.testing.assert_allclose(chk.normal_forces[on].sum(axis=1), wrench[on, 2],
                                   atol=1e-9 * dyn.model.mass * G)
        mine = np.array([s is not None and s.value == side for s in walk.swing_side])
        kick, land = mine & (walk.mode == 1), mine & (walk.mode == 3)
        assert np.abs(chk.normal_forces[kick & on, 0]).max() <= 1e-6
        assert np.abs(chk.normal_forces[land & on, 1:]).max() <= 1e-6


# --------------------------------------------------------------------------------------
# Peaks


def test_single_supports_of_a_hand_made_pattern() -> None:
    left = np.array([1, 1, 1, 0, 0, 1, 1, 1, 1, 1], dtype=bool)
    right = np.array([1, 0, 0, 1, 1, 1, 0, 0, 1, 1], dtype=bool)
    assert single_supports(left, right) == [(1, 2, "left"), (3, 4, "right"), (6, 7, "left")]


def test_torque_peaks_against_brute_force(dyn: PlannedDynamics) -> None:
    data = dyn.arrays()
    peaks = torque_peaks(data)
    names = [str(n) for n in data["joint_names"]]
    tau = data["tau"][:, 6:]
    for side in ("left", "right"):
        best = 0.0
        for k in range(len(tau)):  # the hip: norm of yaw, roll, pitch, sample by sample
            value = math.sqrt(sum(tau[k, names.index(f"{side}_{p}")] ** 2
                                  for p in ("hip_yaw", "hip_roll", "hip_pitch")))
            best = max(best, value)
        assert peaks.joint[side, "hip"] == pytest.approx(best, rel=1e-12)
        knee = max(abs(x) for x in tau[:, names.index(f"{side}_knee")])
        assert peaks.joint[side, "knee"] == pytest.approx(knee, rel=1e-12)
        assert peaks.dof[f"{side}_knee"] == pytest.approx(knee, rel=1e-12)
    ranked = peaks.ranking()
    assert [v for _, v in ranked] == sorted((v for _, v in ranked), reverse=True)
    left, right = peaks.joint["left", "hip"], peaks.joint["right", "hip"]
    assert peaks.asymmetry("hip") == pytest.approx((left - right) / max(left, right))
    # four single supports, alternating sides, starting with the right (left swings first)
    assert [side for _, _, side, _ in peaks.stance] == ["right", "left", "right", "left"]
    forces = sole_force_peaks(data)
    on = data["contact_left"]
    assert forces["left", "B"][1] == pytest.approx(data["sole_forces_left"][on, 1].max())


def test_one_sided_joints_and_missing_contact(dyn: PlannedDynamics) -> None:
    """A joint on one side only is ranked by that side; a foot never in contact, an unknown
    joint or a leg without the joint is a named error, not a numpy or key error."""
    peaks = TorquePeaks(dof={"left_knee": 3.0, "right_knee": 5.0, "left_toe": 7.0,
                             "right_hip_pitch": 1.0, "balance_pitch": 9.0},
                        joint={}, joint_time={},
                        stance=((0.0, 1.0, "left", {"knee": 3.0, "toe": 7.0}),
                                (1.0, 2.0, "right", {"knee": 5.0})))
    assert peaks.dof_ranking() == [("toe", 7.0), ("knee", 5.0), ("hip_pitch", 1.0)]
    assert peaks.step_spread("knee") == 2.0
    with pytest.raises(TorqueSummaryError, match="the right leg has no joint 'toe'"):
        peaks.step_spread("toe")
    with pytest.raises(TorqueSummaryError, match="no paper joint 'toe'"):
        peaks.asymmetry("toe")
    data = dict(dyn.arrays())
    lo, hi = sole_force_peaks(data)["right", "A"]
    assert math.isfinite(lo) and math.isfinite(hi) and lo <= hi
    data["contact_right"] = np.zeros_like(data["contact_right"])
    with pytest.raises(TorqueSummaryError, match="the right foot is never in contact"):
        sole_force_peaks(data)
    assert issubclass(TorqueSummaryError, ValueError)  # what callers catch already


def test_stance_levers_explain_the_ankle_torque(dyn: PlannedDynamics) -> None:
    """In single support |tau_ankle_pitch| is F_z times its lever, up to the foot's weight
    moment (2.014 kg x 9.81 x 2.25 cm = 0.44 N m) and the tangential force's (|F_x| x 0.0885
    m, below 0.9 N m here): 1.5 N m."""
    levers = stance_levers(dyn.model, dyn.arrays())
    ankle = levers["ankle_pitch"]
    assert abs(ankle.torque - ankle.estimate) <= 1.5
    # the planner puts the single-support ZMP 7 cm ahead of the ankle
    assert ankle.arm == pytest.approx(0.07, abs=2e-3)
    assert ankle.force == pytest.approx(dyn.model.mass * G, rel=0.02)
