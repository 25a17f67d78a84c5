"""End-to-end solves of the bundled problems on a coarse grid, checked independently.

Every assertion on a solution here is recomputed in this file from the saved arrays and the
problem's own numbers (timing, foot, links, margins); nothing comes from ``optgait.check``
or the NLP. Shared solves live in ``conftest.py`` (each bundled problem is solved once).
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from conftest import BUNDLED, PROBLEM_DIR, Solved
from scipy.spatial import ConvexHull

import optgait
from optgait.cli import main
from optgait.nlp.build import guess_from_solution
from optgait.nlp.solve import SolverCache
from optgait.pipeline import run
from optgait.problem import BoundaryKind, GaitProblem, InitialStance, load_problem

Arrays = dict[str, np.ndarray]
Coarse = Callable[..., GaitProblem]

SEED001 = str(PROBLEM_DIR / "seed001_human_like.toml")
SEED002 = str(PROBLEM_DIR / "seed002_biped14_walk.toml")
DT = "discretisation.dt=0.05"
FAMILIES = {"integrator", "dynamics", "zmp", "stability_circle", "swing_reach", "friction",
            "com_height", "boundary"}
ONE_SHOT = ("--set", "wholebody.correction_iterations=0")
"""The point-mass plan as the NLP made it (verified once, not corrected), for the checks
of the NLP's own constraints."""

TOL_M = 1e-6
"""Geometric tolerance [m]: an order below the library's own acceptance (1e-5) and far above
Ipopt's constraint tolerance (1e-7) times the O(1) scale of positions."""
EPS_T = 1e-9
"""Time comparisons on the grid [s]."""


# --------------------------------------------------------------------------------------
# Independent re-derivation of the schedule from the problem's numbers


def _other(side: str) -> str:
    return "right" if side == "left" else "left"


def footholds(problem: GaitProblem) -> list[tuple[str, float, float, float, float]]:
    """(side, x, y, t_on, t_off) of every foothold, from the gait description.

    Step k starts at standing_start + k T; its swing foot lifts ``takeoff`` later and lands
    ``landing`` before the step ends, one step length ahead of the other foot.
    """
    g = problem.gait
    duration = g.standing_start + g.n_steps * g.step_period + g.standing_end
    swing = g.first_swing.value
    y = {"left": 0.5 * g.step_width, "right": -0.5 * g.step_width}
    staggered = g.initial_stance is InitialStance.STAGGERED
    x = {_other(swing): 0.0, swing: -g.step_length if staggered else 0.0}
    t_on = {"left": 0.0, "right": 0.0}
    holds = []
    for k in range(g.n_steps):
        start = g.standing_start + k * g.step_period
        holds.append((swing, x[swing], y[swing], t_on[swing], start + g.takeoff))
        x[swing] = x[_other(swing)] + g.step_length
        t_on[swing] = start + g.step_period - g.landing
        swing = _other(swing)
    holds += [(side, x[side], y[side], t_on[side], duration) for side in ("left", "right")]
    return holds


def soles(problem: GaitProblem) -> dict[str, np.ndarray]:
    """Sole corners relative to the ankle; the outer edge is +y on the left foot.

    An explicit ``foot.vertices`` is the left sole as written and its mirror image (y -> -y).
    """
    f = problem.foot
    if f.vertices is not None:
        left = np.array(f.vertices, dtype=float)
        return {"left": left, "right": left * [1.0, -1.0]}
    return {"left": np.array([[-f.heel, -f.inner], [f.toe, -f.inner], [f.toe, f.outer],
                              [-f.heel, f.outer]]),
            "right": np.array([[-f.heel, -f.outer], [f.toe, -f.outer], [f.toe, f.inner],
                               [-f.heel, f.inner]])}


def reach(problem: GaitProblem) -> tuple[float, float]:
    """[r_min, r_max]: hip-to-ankle distance sqrt(l1^2 + l2^2 + 2 l1 l2 cos(knee))."""
    r = problem.robot
    l1, l2 = r.thigh_length, r.shank_length

    def dist(knee_deg: float) -> float:
        return math.sqrt(l1**2 + l2**2 + 2 * l1 * l2 * math.cos(math.radians(knee_deg)))

    return dist(r.knee_flexion_max), dist(r.knee_flexion_min)


def load(path: Path) -> Arrays:
    with np.load(path, allow_pickle=False) as data:
        return {name: data[name] for name in data.files}


def footprint_xs(arr: Arrays) -> np.ndarray:
    """Sorted x of every distinct foothold of both feet in the saved ankle arrays."""
    xs = []
    for side in ("left", "right"):
        on = arr[f"contact_{side}"]
        xs += sorted({round(float(x), 9) for x in arr[f"ankle_{side}"][on, 0]})
    return np.sort(np.array(xs))


# --------------------------------------------------------------------------------------
# The independent check


def assert_schedule(arr: Arrays, problem: GaitProblem) -> None:
    """Contacts, touchdowns, stance ankles and soles equal the ones the gait describes."""
    t = arr["t"]
    holds = footholds(problem)
    for side in ("left", "right"):
        contact = np.zeros(len(t), dtype=bool)
        touchdown = np.zeros(len(t), dtype=bool)
        xy = np.full((len(t), 2), np.nan)
        for s, x, y, t_on, t_off in holds:
            if s != side:
                continue
            on = (t >= t_on - EPS_T) & (t <= t_off + EPS_T)
            contact |= on
            xy[on] = (x, y)
            if t_on > EPS_T:
                touchdown[np.argmax(t >= t_on - EPS_T)] = True
        np.testing.assert_array_equal(arr[f"contact_{side}"], contact, err_msg=side)
        np.testing.assert_array_equal(arr[f"touchdown_{side}"], touchdown, err_msg=side)
        np.testing.assert_allclose(arr[f"ankle_{side}"][contact, :2], xy[contact], atol=1e-12)
        np.testing.assert_allclose(arr[f"ankle_{side}"][contact, 2], problem.foot.ankle_height,
                                   atol=1e-12)
        expected = soles(problem)[side]
        assert {tuple(v) for v in np.round(arr[f"sole_{side}"], 12)} == \
            {tuple(v) for v in np.round(expected, 12)}, side
    assert np.all(arr["contact_left"] | arr["contact_right"]), "a node without support"


def recomputed_zmp(arr: Arrays, gravity: float) -> np.ndarray:
    """p = c_xy - c_z c_xy'' / (g + c_z'')."""
    c, a = arr["com"], arr["com_acc"]
    return c[:, :2] - c[:, 2:3] * a[:, :2] / (gravity + a[:, 2:3])


def support_distance(arr: Arrays, problem: GaitProblem, p: np.ndarray) -> np.ndarray:
    """Signed distance of p[k] inside the convex hull of the soles in contact at node k."""
    sole = soles(problem)
    hulls: dict[tuple[float, ...], np.ndarray] = {}
    out = np.empty(len(p))
    for k in range(len(p)):
        corners = [arr[f"ankle_{side}"][k, :2] + sole[side] for side in ("left", "right")
                   if arr[f"contact_{side}"][k]]
        pts = np.vstack(corners)
        key = tuple(np.round(pts.ravel(), 12))
        if key not in hulls:
            eq = ConvexHull(pts).equations
            np.testing.assert_allclose(np.linalg.norm(eq[:, :2], axis=1), 1.0)
            hulls[key] = eq
        eq = hulls[key]
        out[k] = np.min(-(eq[:, :2] @ p[k] + eq[:, 2]))  # Qhull: n.x + d <= 0 inside
    return out


def assert_independent(arr: Arrays, problem: GaitProblem, D: float | None = None) -> None:
    """Every constraint of ``problem`` on the saved arrays, recomputed here."""
    robot, cons, gait = problem.robot, problem.constraints, problem.gait
    g = problem.environment.gravity
    t, com, vel, acc = arr["t"], arr["com"], arr["com_vel"], arr["com_acc"]
    n = len(t)
    h = float(t[1] - t[0])
    np.testing.assert_allclose(np.diff(t), h, rtol=0, atol=1e-12)
    assert float(arr["gravity"]) == g and float(arr["mass"]) == robot.mass
    assert_schedule(arr, problem)

    # ZMP: recomputed from the CoM, equal to the saved one, inside the shrunk polygon
    p = recomputed_zmp(arr, g)
    np.testing.assert_allclose(arr["zmp"], p, rtol=0, atol=TOL_M)
    inside = support_distance(arr, problem, p)
    worst = int(np.argmin(inside))
    assert inside[worst] >= cons.zmp.margin - TOL_M, \
        f"ZMP {inside[worst]:.3g} m inside the polygon at t = {t[worst]:.2f} s, " \
        f"margin {cons.zmp.margin} m"

    # friction: resultant force m (c'' + g e_z), tolerance 1e-6 of the weight
    force = robot.mass * (acc + np.array([0.0, 0.0, g]))
    weight = robot.mass * g
    mu = cons.friction.mu - cons.friction.margin
    f_t = np.linalg.norm(force[:, :2], axis=1)
    assert np.all(f_t <= mu * force[:, 2] + 1e-6 * weight), np.max(f_t / force[:, 2])
    assert np.all(force[:, 2] >= cons.friction.min_normal_force - 1e-6 * weight)

    # stability circle: hips from the CoM and the robot, distances to the stance ankles
    r_min, r_max = reach(problem)
    np.testing.assert_allclose(arr["annulus"], [r_min, r_max], rtol=1e-12)
    margin = cons.stability_circle.margin
    for side, sign in (("left", 1.0), ("right", -1.0)):
        hip = com + np.array([0.0, sign * 0.5 * robot.hip_width, -robot.hip_offset])
        np.testing.assert_allclose(arr[f"hip_{side}"], hip, rtol=0, atol=1e-12)
        contact = arr[f"contact_{side}"]
        touchdown = arr[f"touchdown_{side}"]
        assert touchdown.sum() >= 1 and np.all(contact[touchdown])
        assert not np.any(contact[np.flatnonzero(touchdown) - 1]), "lands while on the ground"
        d = np.linalg.norm(hip - arr[f"ankle_{side}"], axis=1)
        for nodes, what in ((contact, "stance"), (touchdown, "touchdown")):
            assert np.all(d[nodes] >= r_min + margin - TOL_M), (side, what, d[nodes].min())
            assert np.all(d[nodes] <= r_max - margin + TOL_M), (side, what, d[nodes].max())

    # vertical sinusoid within steps, standing height outside
    amplitude = gait.D if D is None else D
    tau = t - gait.standing_start
    walking = (tau >= -EPS_T) & (tau <= gait.n_steps * gait.step_period + EPS_T)
    target = robot.com_height + np.where(
        walking, amplitude * (1.0 - np.cos(2 * np.pi * tau / gait.step_period)), 0.0)
    np.testing.assert_allclose(com[:, 2], target, rtol=0, atol=TOL_M)
    np.testing.assert_allclose(float(arr["D"]), amplitude, rtol=0, atol=1e-12)

    # boundary conditions
    if cons.boundary.kind is BoundaryKind.REST_TO_REST:
        for q in (vel, acc):
            np.testing.assert_allclose(q[[0, -1], :2], 0.0, atol=1e-8)
    else:
        mirror = np.array([1.0, -1.0 if gait.n_steps % 2 else 1.0, 1.0])
        shift = np.array([gait.n_steps * gait.step_length, 0.0, 0.0])
        np.testing.assert_allclose(com[-1], mirror * com[0] + shift, rtol=0, atol=TOL_M)
        np.testing.assert_allclose(vel[-1], mirror * vel[0], rtol=0, atol=TOL_M)
        np.testing.assert_allclose(acc[-1], mirror * acc[0], rtol=0, atol=TOL_M)

    assert_differences(com, vel, acc, h)
    assert n == round(t[-1] / problem.discretisation.dt) + 1


def assert_differences(com: np.ndarray, vel: np.ndarray, acc: np.ndarray, h: float) -> None:
    """com_vel and com_acc against central differences of com.

    The integrator holds the jerk j constant over each interval, so c is a C2 piecewise
    cubic. Expanding it about t_k on both sides gives exactly

        (c[k+1] - c[k-1]) / 2h           = v[k] + h^2/12 (j[k-1] + j[k])
        (c[k+1] - 2 c[k] + c[k-1]) / h^2 = a[k] + h^2/6 (a[k+1] - 2 a[k] + a[k-1]) / h^2

    so the velocity error is at most h^2/6 max|c'''| and the acceleration error h^2/6 times
    the largest second difference quotient of a: both O(h^2). max|c'''| is bounded from com
    alone: the third difference is c[k+3] - 3 c[k+2] + 3 c[k+1] - c[k]
    = h^3 (j[k] + 4 j[k+1] + j[k+2]) / 6 (masses of the quadratic B-spline), which is at
    least h^3 max|j| / 3 at the largest |j| (if it is not an end interval; on these
    grids the bound has a margin of 3 to 4 anyway). 1e-9 covers rounding (~1e-13 here).
    The two identities themselves are then checked to rounding, which catches an error much
    smaller than the O(h^2) bounds.
    """
    d_vel = (com[2:] - com[:-2]) / (2 * h)
    d_acc = (com[2:] - 2 * com[1:-1] + com[:-2]) / h**2
    jerk_bound = 3.0 * np.max(np.abs(np.diff(com, 3, axis=0))) / h**3
    tol_vel = h**2 / 6 * jerk_bound + 1e-9
    snap_like = np.max(np.abs(np.diff(acc, 2, axis=0))) / h**2
    tol_acc = h**2 / 6 * snap_like + 1e-9
    assert np.max(np.abs(d_vel - vel[1:-1])) <= tol_vel
    assert np.max(np.abs(d_acc - acc[1:-1])) <= tol_acc
    np.testing.assert_allclose(d_vel, vel[1:-1] + h * (acc[2:] - acc[:-2]) / 12, rtol=0,
                               atol=1e-9)
    np.testing.assert_allclose(d_acc, (acc[:-2] + 4 * acc[1:-1] + acc[2:]) / 6, rtol=0,
                               atol=1e-8)


def max_diff(a: Arrays, b: Arrays, names: tuple[str, ...] = ("com", "com_vel", "com_acc",
                                                             "zmp")) -> float:
    return max(float(np.max(np.abs(a[k] - b[k]))) for k in names)


def arrays(outcome: Any) -> Arrays:
    s = outcome.solution
    return {"com": s.com, "com_vel": s.com_vel, "com_acc": s.com_acc, "zmp": s.zmp}


# --------------------------------------------------------------------------------------
# 1. bundled problems


@pytest.mark.parametrize("name", BUNDLED)
def test_bundled_problem_solves_and_passes_independent_check(
        bundled: dict[str, Solved], name: str) -> None:
    solved = bundled[name]
    assert solved.outcome.status == "solved", solved.outcome.message()
    assert_independent(load(solved.npz), solved.problem)


def test_independent_check_detects_a_bad_solution(bundled: dict[str, Solved]) -> None:
    """The check above is not vacuous: a ZMP moved 5 mm is caught."""
    solved = bundled["seed002_biped14_walk"]
    arr = load(solved.npz)
    arr["zmp"] = arr["zmp"] + 0.005
    with pytest.raises(AssertionError):
        assert_independent(arr, solved.problem)


def test_odd_step_count_periodic_walk_is_mirrored(coarse: Coarse, tmp_path: Path) -> None:
    """The bundled periodic walks have 4 steps; 3 steps exercise the left-right mirror."""
    problem = coarse("seed001_human_like", {"gait.n_steps": 3})
    outcome = run(problem)
    assert outcome.status == "solved", outcome.message()
    outcome.solution.save(tmp_path / "solution.npz")
    arr = load(tmp_path / "solution.npz")
    assert_independent(arr, problem)
    assert abs(arr["com"][0, 1]) > 1e-3  # the mirror is not trivially satisfied


# --------------------------------------------------------------------------------------
# 2. determinism


@pytest.mark.parametrize("name", BUNDLED)
def test_same_problem_twice_is_bit_identical(bundled: dict[str, Solved], coarse: Coarse,
                                             name: str) -> None:
    first = bundled[name].outcome
    again = run(coarse(name))
    assert again.result.iterations == first.result.iterations
    assert again.solution.com.tobytes() == first.solution.com.tobytes()
    assert again.solution.zmp.tobytes() == first.solution.zmp.tobytes()


# --------------------------------------------------------------------------------------
# 3. report


def test_report_content_and_json(bundled: dict[str, Solved]) -> None:
    outcome = bundled["seed001_human_like"].outcome
    report = outcome.report()
    assert report["status"] == "solved"
    assert report["solver"]["name"] == "banded"  # the default, auto, takes it
    assert report["solver"]["requested"] == "auto" and report["solver"]["fallback"] is None
    assert report["solver"]["iterations"] == outcome.result.iterations
    assert isinstance(report["solver"]["iterations"], int) and report["solver"]["iterations"] > 0
    assert report["solver"]["return_status"] == outcome.result.return_status
    for key in ("build_s", "solve_s"):
        value = report["timing"][key]
        assert isinstance(value, float) and math.isfinite(value) and value >= 0.0
    assert isinstance(report["objective"], float) and math.isfinite(report["objective"])
    assert set(report["violations"]) == FAMILIES
    assert set(outcome.nlp.rows.families) == FAMILIES
    for name, entry in report["violations"].items():
        value = entry["violation"]
        assert isinstance(value, float) and not isinstance(value, bool), name
        assert math.isfinite(value) and value >= 0.0, name
    assert report["problem"] == outcome.problem.to_dict()
    assert report["problem"]["discretisation"]["dt"] == 0.05
    assert report["version"] == optgait.__version__
    text = json.dumps(report, allow_nan=False)
    assert json.loads(text)["status"] == "solved"


# --------------------------------------------------------------------------------------
# 4. infeasible input

INFEASIBLE = {"constraints.friction.min_normal_force": 600.0}
"""600 N exceeds the weight (48.112 kg x 9.81 = 472 N), so c_z'' >= 2.66 m/s^2 at every node.
The acceleration is linear within an interval, so c_z is strictly convex on every interval,
while the com_height family prescribes c_z = 0.35 m at every node (D = 0): a strictly convex
cubic cannot take the same value at both ends of an interval. Truly infeasible on any grid,
and Ipopt finds it out in ~60 iterations (mu = 0.005, also infeasible, runs into the
iteration limit after 30 s)."""
INFEASIBLE_DT = 0.1
"""The infeasible walk's grid [s]: Ipopt confirms it in about a second here, 4-5 s at 50 ms."""


def test_infeasible_problem_is_not_solved(coarse: Coarse) -> None:
    outcome = run(coarse("seed002_biped14_walk",
                         {**INFEASIBLE, "discretisation.dt": INFEASIBLE_DT}))
    assert outcome.status in {"infeasible", "failed"}, outcome.message()
    names = [fc.name for fc in outcome.check.violated()]
    assert names and set(names) <= FAMILIES
    assert outcome.report()["violated"]


def test_cli_infeasible_exit_1_and_report(tmp_path: Path) -> None:
    out = tmp_path / "x"
    code = main(["solve", SEED002, "--set", f"discretisation.dt={INFEASIBLE_DT}", "--set",
                 "constraints.friction.min_normal_force=600", "--out", str(out),
                 "--no-figures"])
    assert code == 1
    report = json.loads((out / "report.json").read_text(encoding="utf-8"))
    assert report["status"] != "solved"
    assert isinstance(report["violated"], list) and report["violated"]
    assert all(isinstance(v, str) and v for v in report["violated"])
    assert not (out / "figures").exists()


# --------------------------------------------------------------------------------------
# 5. CLI happy path

REQUIRED_SHAPES = {"t": ("N",), "com": ("N", 3), "com_vel": ("N", 3), "com_acc": ("N", 3),
                   "zmp": ("N", 2), "ankle_left": ("N", 3), "ankle_right": ("N", 3),
                   "contact_left": ("N",), "contact_right": ("N",), "hip_left": ("N", 3),
                   "hip_right": ("N", 3), "sole_left": ("M", 2), "sole_right": ("M", 2),
                   "annulus": (2,), "mass": (), "gravity": (), "mu": ()}


def snapshot(directory: Path) -> dict[str, tuple[bytes, int]]:
    return {str(p.relative_to(directory)): (p.read_bytes(), p.stat().st_mtime_ns)
            for p in sorted(directory.rglob("*")) if p.is_file()}


def test_cli_solve_writes_results_and_respects_force(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "run"
    argv = ["solve", SEED001, "--set", DT, "--out", str(out)]
    assert main(argv) == 0

    arr = load(out / "solution.npz")
    n, m = len(arr["t"]), len(arr["sole_left"])
    assert n == 161 and m >= 3
    for name, shape in REQUIRED_SHAPES.items():
        expected = tuple(n if d == "N" else m if d == "M" else d for d in shape)
        assert arr[name].shape == expected, name
    for name in ("contact_left", "contact_right"):
        assert arr[name].dtype == np.bool_
    assert float(arr["gravity"]) > 0.0
    assert float(arr["mass"]) == 26.0 and float(arr["mu"]) == 0.7

    report = json.loads((out / "report.json").read_text(encoding="utf-8"))
    assert report["status"] == "solved"
    pngs = sorted((out / "figures").glob("*.png"))
    assert len(pngs) == 3
    for png in pngs:
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"

    before = snapshot(out)
    capsys.readouterr()
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "already exists" in err and len(err.splitlines()) == 1
    assert snapshot(out) == before

    (out / "stale.txt").write_text("from an earlier run\n", encoding="utf-8")
    inode = out.stat().st_ino
    assert main([*argv, "--force"]) == 0
    assert out.stat().st_ino != inode
    assert not (out / "stale.txt").exists()
    after = snapshot(out)
    assert set(after) == set(before)
    assert all(after[k][1] >= before[k][1] for k in after)
    assert max_diff(load(out / "solution.npz"), arr) == 0.0


# --------------------------------------------------------------------------------------
# 6. overrides reach the solution


def test_cli_step_length_override(bundled: dict[str, Solved], coarse: Coarse,
                                  tmp_path: Path) -> None:
    out = tmp_path / "long"
    code = main(["solve", SEED001, "--set", DT, "--set", "gait.step_length=0.25", *ONE_SHOT,
                 "--out", str(out), "--no-figures", "--quiet"])
    assert code == 0
    arr = load(out / "solution.npz")
    base = footprint_xs(load(bundled["seed001_human_like"].npz))
    np.testing.assert_allclose(np.diff(base), 0.2, atol=1e-9)
    xs = footprint_xs(arr)
    assert len(xs) == len(base) == 6
    np.testing.assert_allclose(np.diff(xs), 0.25, atol=1e-9)
    assert_independent(arr, coarse("seed001_human_like", {"gait.step_length": 0.25}))
    np.testing.assert_allclose(arr["com"][-1, 0] - arr["com"][0, 0], 4 * 0.25, atol=TOL_M)


def test_cli_amplitude_override(bundled: dict[str, Solved], coarse: Coarse,
                                tmp_path: Path) -> None:
    out = tmp_path / "flat"
    code = main(["solve", SEED001, "--set", DT, "--set", "gait.D=0.01", *ONE_SHOT, "--out",
                 str(out), "--no-figures", "--quiet"])
    assert code == 0
    arr = load(out / "solution.npz")
    base = load(bundled["seed001_human_like"].npz)
    c_z0 = load_problem(SEED001).robot.com_height
    # the grid holds tau = T/2, where 1 - cos peaks at 2
    np.testing.assert_allclose(base["com"][:, 2].max() - c_z0, 2 * 0.025, atol=TOL_M)
    np.testing.assert_allclose(arr["com"][:, 2].max() - c_z0, 2 * 0.01, atol=TOL_M)
    np.testing.assert_allclose(arr["com"][:, 2].min(), c_z0, atol=TOL_M)
    assert float(arr["D"]) == 0.01
    assert_independent(arr, coarse("seed001_human_like", {"gait.D": 0.01}))


# --------------------------------------------------------------------------------------
# 7. warm start


def assert_same_solution(a: Arrays, b: Arrays) -> None:
    """Two solves of one problem from different starting points agree.

    Positions (CoM, ZMP) to 1e-6 m. The derivatives are looser: with Ipopt's tol = 1e-7 and
    the jerk weight 1e-6 the objective is flat along the acceleration, and two converged
    solves of seed 001 differ by ~6e-6 m/s^2 there (~1e-7 m/s in velocity); that moves the
    CoM by only h^2 * 6e-6 ~ 1e-8 m.
    """
    assert max_diff(a, b, ("com", "zmp")) <= TOL_M
    assert max_diff(a, b, ("com_vel",)) <= 1e-5
    assert max_diff(a, b, ("com_acc",)) <= 1e-4


def test_warm_start_from_previous_solution(bundled: dict[str, Solved]) -> None:
    # At tol 1e-9: the default 1e-7 lets two converged banded solves differ by ~1e-6 m.
    problem = bundled["seed001_human_like"].problem.replace({"solver.tol": 1e-9})
    cold = run(problem)
    guess = guess_from_solution(problem, cold.solution)
    np.testing.assert_array_equal(guess, cold.result.w)  # same grid: no resampling
    warm = run(problem, warm=guess)
    assert warm.status == "solved", warm.message()
    assert_same_solution(arrays(warm), arrays(cold))
    assert warm.result.objective == pytest.approx(cold.result.objective, rel=1e-6)
    assert warm.result.iterations <= cold.result.iterations


def test_cli_warm_start(tmp_path: Path) -> None:
    base = ["solve", SEED001, "--set", DT, "--no-figures", "--quiet"]
    assert main([*base, "--out", str(tmp_path / "cold")]) == 0
    assert main([*base, "--out", str(tmp_path / "warm"), "--warm-start",
                 str(tmp_path / "cold")]) == 0
    cold, warm = (load(tmp_path / d / "solution.npz") for d in ("cold", "warm"))
    assert_same_solution(warm, cold)
    iters = [json.loads((tmp_path / d / "report.json").read_text(encoding="utf-8"))
             ["solver"]["iterations"] for d in ("cold", "warm")]
    assert iters[1] <= iters[0]


# --------------------------------------------------------------------------------------
# 8. solver reuse


def test_solver_cache_reuses_the_solver(coarse: Coarse) -> None:
    cache = SolverCache()
    first = run(coarse("seed001_human_like", {"gait.step_length": 0.2}), cache)
    second = run(coarse("seed001_human_like", {"gait.step_length": 0.22}), cache)
    fresh = run(coarse("seed001_human_like", {"gait.step_length": 0.22}))
    assert first.result.setup_s > 0.0 and fresh.result.setup_s > 0.0
    assert second.result.setup_s == 0.0
    assert second.nlp.structure_key() == first.nlp.structure_key()
    assert second.status == fresh.status == "solved"
    assert max_diff(arrays(second), arrays(fresh)) <= TOL_M
    np.testing.assert_allclose(second.solution.com[-1, 0] - second.solution.com[0, 0],
                               4 * 0.22, atol=TOL_M)


def test_solver_cache_does_not_reuse_across_boundary_kinds(coarse: Coarse) -> None:
    cache = SolverCache()
    run(coarse("seed001_human_like"), cache)
    rest = {"constraints.boundary.kind": "rest_to_rest"}
    cached = run(coarse("seed001_human_like", rest), cache)
    fresh = run(coarse("seed001_human_like", rest))
    assert fresh.status == "solved", fresh.message()
    assert cached.status == "solved", cached.message()
    assert max_diff(arrays(cached), arrays(fresh)) <= TOL_M


# --------------------------------------------------------------------------------------
# 9. D as a decision variable


def test_free_amplitude(coarse: Coarse, tmp_path: Path) -> None:
    overrides = {"constraints.com_height.D_free": True, "constraints.com_height.D_min": 0.0,
                 "constraints.com_height.D_max": 0.04}
    problem = coarse("seed001_human_like", overrides)
    outcome = run(problem)
    assert outcome.status == "solved", outcome.message()
    D = outcome.solution.D
    assert 0.0 - 1e-9 <= D <= 0.04 + 1e-9
    outcome.solution.save(tmp_path / "solution.npz")
    assert_independent(load(tmp_path / "solution.npz"), problem, D=D)


def test_a_trajectory_from_another_planner_is_judged_like_the_nlp(
        bundled: dict[str, Solved]) -> None:
    """The NLP's own CoM, handed back as another planner's, gives back its ZMP and check."""
    from optgait.check import check
    from optgait.solution import Solution, from_trajectory

    solved = bundled["seed002_biped14_walk"]
    sol = Solution.load(solved.npz)
    problem = solved.problem
    again = from_trajectory(problem, sol.com, sol.com_vel, sol.com_acc, sol.com_jerk)
    np.testing.assert_allclose(again.zmp, sol.zmp, atol=1e-7)  # the NLP's dynamics rows hold
    np.testing.assert_array_equal(again.contact_left, sol.contact_left)
    np.testing.assert_allclose(again.height_shape, sol.height_shape, atol=1e-15)
    assert check(again, problem).ok
    with pytest.raises(ValueError, match="com_vel must have shape"):
        from_trajectory(problem, sol.com, sol.com_vel[:-1], sol.com_acc)
