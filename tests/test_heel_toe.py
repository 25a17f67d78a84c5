"""Rolling feet (``gait.heel_toe``): the schedule, the check and the whole-body model.

Oracles: a rolling foot is a rigid body pivoting about its toe (or heel) edge, so its ankle
is the flat ankle rotated about that edge by the pitch (computed here with a 2-D rotation
matrix, not with the seed 001 equations the schedule uses); its support is the edge on the
foothold (here: the sole corners the rotation puts lowest); the double-support polygon is
the hull of that edge and the other sole (Andrew's monotone chain of the test module
``test_friction_split``); a split of a wrench puts the rolling foot's centre of pressure on
its edge, which the sole-point forces then reproduce.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
from test_friction_split import _inside_hull

from optgait import check as check_mod
from optgait import geometry
from optgait.errors import ProblemError
from optgait.pipeline import Outcome, run, write_outcome
from optgait.problem import GaitProblem, Side, load_problem, sole_polygon
from optgait.schedule import build_schedule, swing_path
from optgait.solution import Solution
from optgait.wholebody.dynamics import (
    ContactSettings,
    rolling_normal_forces,
    split_double_support,
)

ROOT = Path(__file__).resolve().parent.parent
SEC4 = ROOT / "problems" / "seed001_human_like_sec4.toml"
ROLL = {"gait.heel_toe.enabled": True}


def _problem(**overrides: object) -> GaitProblem:
    return load_problem(SEC4, {**ROLL, "discretisation.dt": 0.02, **overrides})


@pytest.fixture(scope="module")
def rolling() -> Outcome:
    """The section IV walk with rolling feet at 50 ms: planned, corrected and verified."""
    return run(load_problem(SEC4, {**ROLL, "discretisation.dt": 0.05}), verify=True)


# --------------------------------------------------------------------------------------
# the schedule


def _rigid_ankle(foothold: np.ndarray, pitch: float, l_n: float, toe: float,
                 heel: float) -> np.ndarray:
    """The ankle of a foot pivoting about its toe (pitch > 0) or heel edge: a rotation."""
    pivot_x = foothold[0] + (toe if pitch > 0.0 else -heel)
    rel = np.array([foothold[0] - pivot_x, l_n])  # flat ankle relative to the pivot (x, z)
    c, s = math.cos(pitch), math.sin(pitch)  # R_y(pitch) acting on (x, z)
    x = c * rel[0] + s * rel[1]
    z = -s * rel[0] + c * rel[1]
    return np.array([pivot_x + x, foothold[1], z])


def test_rolling_ankles_are_rigid_rotations_about_the_edges() -> None:
    problem = _problem()
    sched = build_schedule(problem)
    foot = problem.foot
    checked = {1: 0, -1: 0}
    for side in Side:
        on = sched.contact(side)
        for fh in (fh for fh in sched.footholds if fh.side is side):
            nodes = np.flatnonzero(on & (sched.t >= fh.t_on - 1e-9) & (sched.t <= fh.t_off + 1e-9))
            for k in nodes:
                pitch = float(sched.pitch(side)[k])
                if pitch == 0.0:
                    expected = np.array([*fh.position, foot.ankle_height])
                else:
                    expected = _rigid_ankle(np.array(fh.position), pitch, foot.ankle_height,
                                            foot.toe, foot.heel)
                    checked[int(np.sign(pitch))] += 1
                np.testing.assert_allclose(sched.ankle(side)[k], expected, atol=1e-12)
    # every touchdown on the heel edge at the landing angle, every lift-off on the toe edge
    assert checked[1] > 10 and checked[-1] > 10
    for side in Side:
        down = np.flatnonzero(sched.touchdown_left if side is Side.LEFT
                              else sched.touchdown_right)
        np.testing.assert_allclose(sched.pitch(side)[down], -math.radians(15.0), atol=1e-12)
    lift = [fh.t_off for fh in sched.footholds if fh.t_off < sched.t[-1] - 1e-9]
    for t_off in lift:
        k = int(np.argmin(np.abs(sched.t - t_off)))
        pitches = [sched.pitch(s)[k] for s in Side if sched.contact(s)[k]]
        assert max(pitches) == pytest.approx(math.radians(15.0), abs=1e-12)


def test_rolling_support_polygon_is_the_hull_of_the_edge_and_the_other_sole() -> None:
    problem = _problem()
    sched = build_schedule(problem)
    soles = {side: np.array(sole_polygon(problem.foot, side)) for side in Side}
    rng = np.random.default_rng(3)
    rolling_nodes = np.flatnonzero(sched.contact_left & sched.contact_right
                                   & ((sched.pitch_left != 0) | (sched.pitch_right != 0)))
    assert len(rolling_nodes) > 20
    for k in rolling_nodes[::3]:
        corners = []
        for side in Side:
            hold = next(fh for fh in sched.footholds if fh.side is side
                        and fh.t_on - 1e-9 <= sched.t[k] <= fh.t_off + 1e-9)
            sole = soles[side]
            pitch = sched.pitch(side)[k]
            if pitch > 0:
                sole = sole[sole[:, 0] == sole[:, 0].max()]
            elif pitch < 0:
                sole = sole[sole[:, 0] == sole[:, 0].min()]
            corners.append(np.asarray(hold.position) + sole)
        corners_all = np.vstack(corners)
        lo, hi = corners_all.min(axis=0) - 0.05, corners_all.max(axis=0) + 0.05
        a, b = sched.polygon_a[k], sched.polygon_b[k]
        for p in rng.uniform(lo, hi, size=(40, 2)):
            inside_nlp = float(np.min(b - a @ p))
            if abs(inside_nlp) < 1e-9:
                continue
            assert (inside_nlp > 0) == _inside_hull(corners_all, p), (k, p)


def test_flat_feet_stay_the_default() -> None:
    problem = load_problem(SEC4, {"discretisation.dt": 0.05})
    sched = build_schedule(problem)
    assert not problem.gait.heel_toe.enabled
    assert not sched.pitch_left.any() and not sched.pitch_right.any()
    holds = [fh for fh in sched.footholds if fh.side is Side.LEFT]
    before, after = holds[0], holds[1]
    swing = (sched.t > before.t_off + 1e-9) & (sched.t < after.t_on - 1e-9)
    np.testing.assert_array_equal(
        sched.ankle_left[swing], swing_path(sched.t[swing], before, after,
                                            problem.foot.ankle_height,
                                            problem.gait.swing_height))
    on = sched.contact_left
    np.testing.assert_array_equal(sched.ankle_left[on, 2], problem.foot.ankle_height)


def test_bad_heel_toe_settings_name_the_field() -> None:
    with pytest.raises(ProblemError, match=r"gait\.landing.*heel_toe"):
        _problem(**{"gait.landing": 0.0})
    with pytest.raises(ProblemError, match=r"gait\.swing_height.*dip"):
        _problem(**{"gait.swing_height": 0.02})
    with pytest.raises(ProblemError, match=r"gait\.heel_toe\.toe_off_angle"):
        _problem(**{"gait.heel_toe.toe_off_angle": 75.0})
    with pytest.raises(ProblemError, match=r"gait\.heel_toe\.heel_off_fraction"):
        _problem(**{"gait.heel_toe.heel_off_fraction": 1.0})
    # a roll of 4 ms on a 10 ms grid: the pitch would jump between two nodes
    with pytest.raises(ProblemError, match=r"heel_off_fraction.*two grid intervals.*<= 0\.95"):
        _problem(**{"gait.heel_toe.heel_off_fraction": 0.99, "discretisation.dt": 0.01})


# --------------------------------------------------------------------------------------
# the independent check


def test_check_finds_the_rolling_polygon_from_the_ankle_poses(rolling: Outcome) -> None:
    sol, problem = rolling.solution, rolling.problem
    assert sol.rolling and rolling.check.ok
    # the check's polygon (from ankle and pitch) against the schedule's (from the footholds)
    sched = build_schedule(problem)
    feet = sol.foot_points()
    rng = np.random.default_rng(5)
    for first, end, vertices in geometry.support_runs([sol.contact_left, sol.contact_right],
                                                      feet):
        a, b = geometry.halfplanes(vertices)
        pts = rng.uniform(vertices.min(axis=0) - 0.03, vertices.max(axis=0) + 0.03, (30, 2))
        for k in (first, end - 1):
            ours = geometry.distance_inside(pts, a, b)
            nlp = np.min(sched.polygon_b[k][None] - pts @ sched.polygon_a[k].T, axis=1)
            np.testing.assert_allclose(ours, nlp, atol=1e-9)


def test_check_catches_a_rolling_foot_off_the_ground(rolling: Outcome) -> None:
    sol = rolling.solution
    k = int(np.flatnonzero(sol.contact_left & (sol.pitch_left > 0))[0])
    lifted = sol.ankle_left.copy()
    lifted[k, 2] += 0.002
    report = check_mod.check(dataclasses.replace(sol, ankle_left=lifted), rolling.problem)
    assert not report.ok
    assert report.ground_contact is not None and not report.ground_contact.ok
    assert report.ground_contact.violation == pytest.approx(0.002, abs=1e-9)
    assert "ground_contact" in (report.doubt() or "")


def test_an_old_flat_solution_file_still_loads_and_checks(rolling: Outcome,
                                                          tmp_path: Path) -> None:
    flat_problem = load_problem(SEC4, {"discretisation.dt": 0.05})
    flat = run(flat_problem).solution
    arrays = {f.name: np.asarray(getattr(flat, f.name)) for f in dataclasses.fields(flat)
              if f.name not in ("pitch_left", "pitch_right", "ankle_height")}
    np.savez(tmp_path / "old.npz", **arrays)  # type: ignore[arg-type]
    old = Solution.load(tmp_path / "old.npz")
    assert not old.pitch_left.any() and math.isnan(old.ankle_height)
    report = check_mod.check(old, flat_problem)
    assert report.ok and report.ground_contact is not None
    assert not report.ground_contact.enabled


# --------------------------------------------------------------------------------------
# the whole-body model


def test_rolling_walk_solves_and_verifies(rolling: Outcome, tmp_path: Path) -> None:
    assert rolling.status == "solved"
    ver = rolling.verification
    assert ver is not None and ver.verdict == "verified", ver.reasons
    assert any("rolling feet" in note for note in ver.notes)
    # the IK stood the feet as planned: pitch tracked, ankles where the roll put them
    assert float(np.max(ver.ik.task_residual)) < 1e-8
    # the whole-body ZMP inside the rolling polygons by the margin, less 1 mm
    assert ver.checks["zmp_margin_min_m"] >= rolling.problem.constraints.zmp.margin - 1e-3
    out = tmp_path / "out"
    write_outcome(rolling, out)
    saved = Solution.load(out / "solution.npz")
    np.testing.assert_array_equal(saved.pitch_left, rolling.solution.pitch_left)
    with np.load(out / "wholebody.npz") as data:
        np.testing.assert_array_equal(data["pitch_left_planned"], rolling.solution.pitch_left)


def test_figures_draw_the_rolling_edges(rolling: Outcome) -> None:
    from optgait.plot.gait import footprints_figure

    fig = footprints_figure(rolling.solution)
    gids = {artist.get_gid() for ax in fig.axes for artist in ax.get_lines()}
    assert {"roll-left", "roll-right"} <= gids


def test_split_holds_the_rolling_foot_on_its_edge(rolling: Outcome) -> None:
    ver = rolling.verification
    assert ver is not None
    sol = rolling.solution
    wb = ver.model
    both = np.flatnonzero(sol.contact_left & sol.contact_right)
    total = ver.contact.total[both]
    left, right, ok = split_double_support(
        total, sol.ankle_left[both], sol.ankle_right[both], wb.sole_left, wb.sole_right,
        ContactSettings(mu=sol.mu), sol.pitch_left[both], sol.pitch_right[both])
    assert ok.all()
    np.testing.assert_allclose(left[:, :3] + right[:, :3], total[:, :3], atol=1e-6)
    for wrench, ankle, pitch, sole in (
            (left, sol.ankle_left[both], sol.pitch_left[both], wb.sole_left),
            (right, sol.ankle_right[both], sol.pitch_right[both], wb.sole_right)):
        f, n = wrench[:, :3], wrench[:, 3:]
        cop_x = ankle[:, 0] - (n[:, 1] + ankle[:, 2] * f[:, 0]) / f[:, 2]
        pts = geometry.sole_points(ankle, pitch, sole[:, :2], float(-np.mean(sole[:, 2])))
        rolling_k = np.flatnonzero((pitch != 0.0) & (f[:, 2] > 1.0))
        assert len(rolling_k) > 3
        for k in rolling_k:
            edge_x = pts[k][geometry.ground_contact(pts[k][None])[0], 0]
            assert cop_x[k] == pytest.approx(float(edge_x.mean()), abs=1e-6)
        # the sole-point forces of a rolling foot carry its wrench from its edge only
        forces = rolling_normal_forces(sole, pitch[rolling_k], wrench[rolling_k])
        np.testing.assert_allclose(forces.sum(axis=1), wrench[rolling_k, 2], rtol=1e-9)
        assert (np.count_nonzero(forces, axis=1) <= 2).all()
        assert forces.min() >= 0.0


def test_study_compares_flat_and_rolling(coarse: Callable[..., GaitProblem]) -> None:
    from optgait.studies import heel_toe

    problem = coarse("seed001_human_like_sec4")
    results = heel_toe.compare(problem, [0.3])
    assert [r.feet for r in results] == ["flat", "rolling"]
    assert all(r.walks for r in results)
    assert heel_toe.longest_walked(results, "rolling") == 0.3
    assert "| 0.30 | verified | verified |" in heel_toe.table(results)
    # the torques by the model's own velocity names, free flyer included: an independent
    # reading of the columns the study takes
    from optgait.wholebody.verify import joint_velocity_names

    for r in results:
        outcome = run(problem.replace({"gait.step_length": 0.3,
                                       "gait.heel_toe.enabled": r.feet == "rolling"}),
                      verify=True)
        ver = outcome.verification
        assert ver is not None
        names = joint_velocity_names(ver.model.model)
        ankle = ver.tau[:, [names.index("left_ankle_pitch"), names.index("right_ankle_pitch")]]
        assert np.abs(ankle[:, 0]).max() > 10.0 and np.abs(ankle[:, 1]).max() > 10.0
        assert r.ankle_pitch_peak_Nm == pytest.approx(float(np.abs(ankle).max()), rel=1e-9)
        assert r.ankle_pitch_rms_Nm == pytest.approx(float(np.sqrt(np.mean(ankle**2))),
                                                     rel=1e-9)
