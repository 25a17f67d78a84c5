"""The banded backend: the spline form solves the same NLP as Ipopt, to the same optimum."""

from pathlib import Path
from typing import Any

import casadi as ca
import numpy as np
import pytest
from scipy.interpolate import CubicSpline

from optgait.errors import ProblemError
from optgait.nlp import banded, compiled, start_projection
from optgait.nlp.build import build_nlp
from optgait.nlp.solve import SolverCache, SolverResult, solve
from optgait.pipeline import run
from optgait.problem import load_problem

ROOT = Path(__file__).resolve().parent.parent
TIGHT = {"solver.tol": 1e-10}
"""At Ipopt's default 1e-7 the two solvers stop up to 1e-5 (relative) apart in the objective,
in either direction; at 1e-10 both are at the optimum."""


@pytest.fixture(autouse=True)
def _cache(tmp_path_factory: pytest.TempPathFactory, monkeypatch: pytest.MonkeyPatch) -> None:
    """Compiled node functions go to a session directory, not the user's cache."""
    monkeypatch.setenv("OPTGAIT_CACHE_DIR", str(tmp_path_factory.getbasetemp() / "cache"))


def pair(name: str, **overrides: Any) -> tuple[Any, SolverResult, SolverResult]:
    """The problem solved by Ipopt and by the banded backend."""
    path = ROOT / "problems" / f"{name}.toml"
    nlp_i = build_nlp(load_problem(path, {**TIGHT, **overrides, "solver.name": "ipopt"}))
    nlp_b = build_nlp(load_problem(path, {**TIGHT, **overrides, "solver.name": "banded"}))
    return nlp_i, solve(nlp_i), solve(nlp_b)


NO_SWING = {"constraints.swing_reach.enabled": False}
"""The swing-reach family off, for tests of the backend's mechanics that predate it: its rows
(active on the seed 002 walk) put the seed 002 margin-reward walk's CoM 1.2e-6 m from
Ipopt's and the compiled and interpreted jerks 1e-7 apart, and on seed 000 at 20 ms (the
coarse grid of the 2.5 ms tests) the interior point cycles between two iterates with
objectives 0.4 % apart until max_iter (its rows 32 mm inside their bounds; Ipopt solves it
in 12 iterations)."""


def nlp_rows(nlp: Any, w: np.ndarray) -> np.ndarray:
    """The Ipopt path's constraint rows at ``w``: an independent evaluation of the result."""
    return np.asarray(ca.Function("g", [nlp.w, nlp.p], [nlp.g])(w, nlp.p_value)).ravel()


@pytest.mark.parametrize(("name", "dt", "extra", "rel"), [
    ("seed002_biped14_walk", 0.04, {}, 1e-6),
    ("seed000_wap2_exo", 0.04, {}, 1e-6),
    ("seed001_human_like", 0.02, {}, 1e-6),
    # Rest-to-rest with D > 0 (no standing phase): both forms prescribe the clamped spline
    # through the heights, and so the same vertical motion.
    ("seed001_human_like", 0.02, {"constraints.boundary.kind": "rest_to_rest"}, 1e-6),
    # The ZMP margin reward adds a slack per node (a third variable per control point), on a
    # periodic walk and on a rest-to-rest one (whose end rows are eliminated). On the second
    # the banded solve stops 8e-8 above Ipopt's objective, which nets the reward against the
    # tracking (0.0116: 7e-6 relative), with the CoM 2e-7 m apart; so did the code before the
    # elimination (the decrement's blind spot for nearly active rows, interior_point.solve).
    ("seed001_human_like", 0.02, {"objective.zmp_margin": 0.5}, 1e-6),
    ("seed002_biped14_walk", 0.04, {"objective.zmp_margin": 0.5, **NO_SWING}, 1e-5),
])
def test_same_optimum_as_ipopt(name: str, dt: float, extra: dict[str, Any], rel: float) -> None:
    """Rest-to-rest and periodic walks, with and without vertical motion (D > 0)."""
    nlp, ipopt, banded = pair(name, **{"discretisation.dt": dt, **extra})
    assert ipopt.success and banded.success, (ipopt.return_status, banded.return_status)
    assert banded.solver == "banded" and banded.iterations > 0
    assert banded.objective == pytest.approx(ipopt.objective, rel=rel, abs=1e-12)
    layout = nlp.layout
    a, b = layout.stage_matrix(banded.w), layout.stage_matrix(ipopt.w)
    for name_, atol in (("com", 1e-6), ("com_vel", 1e-5), ("zmp", 1e-5)):
        rows = layout.stage[name_]
        np.testing.assert_allclose(a[rows], b[rows], atol=atol, err_msg=name_)
    # Every row of Ipopt's NLP holds at the banded solution, the gaps, the ZMP relation and
    # the prescribed heights (which the spline form never evaluates) included.
    g = nlp_rows(nlp, banded.w)
    assert np.all(g >= nlp.lbg - 1e-8) and np.all(g <= nlp.ubg + 1e-8)
    assert banded.lam_g.shape == ipopt.lam_g.shape


@pytest.mark.parametrize(("name", "extra"), [
    ("seed000_wap2_exo", {"objective.ankle_torque": 1e-4, "gait.D": 0.01}),  # 1 s standing
    ("seed001_human_like", {"objective.ankle_torque": 1e-4,  # walks from its first node
                            "constraints.boundary.kind": "rest_to_rest"}),
])
def test_rest_to_rest_walks_are_at_rest_vertically_in_both_forms(
        name: str, extra: dict[str, Any]) -> None:
    """The ankle-torque term gains from vertical motion at the ends, which Ipopt once used
    (-1.36 m/s^2 at t = 0 of a walk at rest, 1e-3 to 2.5e-3 below the banded objective):
    now both forms keep the vertical velocity zero at both ends and reach one optimum. The
    end acceleration is the clamped height spline's: zero after a standing phase (its end
    modes decay by 0.27 per interval), scipy's clamped spline's where the walk starts at once.
    """
    nlp, ipopt, mine = pair(name, **{"discretisation.dt": 0.05, **extra})
    assert ipopt.success and mine.success, (ipopt.return_status, mine.return_status)
    # both tight (tol 1e-9) on one problem: rounding apart (measured 8e-14 and 4e-15)
    assert mine.objective == pytest.approx(ipopt.objective, rel=1e-9)
    layout = nlp.layout
    t = np.arange(layout.n) * nlp.problem.discretisation.dt
    heights = layout.stage_matrix(ipopt.w)[layout.stage["com"]][2]
    spline = CubicSpline(t, heights, bc_type="clamped")
    for result in (ipopt, mine):
        stage = layout.stage_matrix(result.w)
        vz, az = stage[layout.stage["com_vel"]][2], stage[layout.stage["com_acc"]][2]
        np.testing.assert_allclose(vz[[0, -1]], 0.0, atol=1e-12)
        np.testing.assert_allclose(az, spline(t, 2), atol=1e-8)
        if nlp.problem.gait.standing_start > 0:
            np.testing.assert_allclose(az[[0, -1]], 0.0, atol=1e-9)


def test_augmented_and_folded_factorisations_agree(monkeypatch: pytest.MonkeyPatch) -> None:
    """The jerk rows factorised apart (banded LU, the fine-grid path, forced here) and folded
    into the Newton matrix (banded Cholesky) reach the same optimum as Ipopt."""
    from optgait.nlp import banded

    nlp, ipopt, folded = pair("seed002_biped14_walk", **{"discretisation.dt": 0.04, **NO_SWING})
    monkeypatch.setattr(banded, "AUGMENT_RATIO", 0.0)
    augmented = solve(build_nlp(load_problem(
        ROOT / "problems" / "seed002_biped14_walk.toml",
        {**TIGHT, **NO_SWING, "discretisation.dt": 0.04, "solver.name": "banded"})))
    assert augmented.success, augmented.return_status
    assert augmented.objective == pytest.approx(folded.objective, rel=1e-8)
    assert augmented.objective == pytest.approx(ipopt.objective, rel=1e-6)
    layout = nlp.layout
    a, b = layout.stage_matrix(augmented.w), layout.stage_matrix(folded.w)
    for name in ("com", "zmp"):
        np.testing.assert_allclose(a[layout.stage[name]], b[layout.stage[name]], atol=1e-7)


def test_multipliers_have_casadis_signs() -> None:
    """Active upper rows (ZMP edges) carry lam_g > 0 and lower rows (reach) lam_g < 0, as
    Ipopt's do, with the same values where Ipopt's are large."""
    _, ipopt, banded = pair("seed002_biped14_walk", **{"discretisation.dt": 0.04})
    big = np.abs(ipopt.lam_g) > 1e-2 * np.max(np.abs(ipopt.lam_g))
    big &= banded.lam_g != 0.0  # rows the spline form holds by construction carry none
    assert big.sum() > 10
    np.testing.assert_allclose(banded.lam_g[big], ipopt.lam_g[big], rtol=1e-3)


def test_interpreted_functions_give_the_compiled_result(tmp_path: Path,
                                                        monkeypatch: pytest.MonkeyPatch) -> None:
    """``solver.compile = false`` (CasADi's virtual machine, LAPACK's banded Cholesky) and
    the compiled library (with the compiled LDL^T) agree, and the library is built once: a
    second solver loads it from the cache. The two factorisations round differently: at
    50 ms the CoM agrees to 2e-10 m and the jerk, a third difference over h^3, to 1.3e-8,
    from the closed-form guess as it is (from the projected one, the default, the path ends
    where the optimum is flat and they agree to 3e-8 m: test_start_projection)."""
    monkeypatch.setenv("OPTGAIT_CACHE_DIR", str(tmp_path))
    monkeypatch.setattr(start_projection, "project", lambda problem, y0, h, settings=None: y0)
    monkeypatch.setattr(banded, "_forms", type(banded._forms)())  # none kept in the process
    path = ROOT / "problems" / "seed002_biped14_walk.toml"
    base = {"discretisation.dt": 0.05, "solver.name": "banded", **NO_SWING}
    nlp = build_nlp(load_problem(path, base))
    fast = solve(nlp)
    libraries = list((tmp_path / "compiled").glob("optgait_banded_*.so"))
    assert len(libraries) == 1
    built = libraries[0].stat().st_mtime_ns
    banded._forms.clear()
    again = solve(build_nlp(load_problem(path, base)), SolverCache())
    assert libraries[0].stat().st_mtime_ns == built
    slow = solve(build_nlp(load_problem(path, {**base, "solver.compile": False})))
    assert fast.success and slow.success
    assert fast.objective == pytest.approx(slow.objective, rel=1e-12)
    com = nlp.layout.stage["com"]
    np.testing.assert_allclose(nlp.layout.stage_matrix(fast.w)[com],
                               nlp.layout.stage_matrix(slow.w)[com], atol=1e-9)
    np.testing.assert_allclose(fast.w, slow.w, atol=1e-7)
    np.testing.assert_allclose(again.w, fast.w, atol=0.0)


def test_node_loops_evaluate_as_casadi_does(tmp_path: Path,
                                            monkeypatch: pytest.MonkeyPatch) -> None:
    """The library's C loop over the nodes (the banded evaluator's compiled path) gives
    CasADi's own map of the same function, a 1-D input standing for every node; arrays of
    the wrong shape are refused before any C code runs."""
    monkeypatch.setenv("OPTGAIT_CACHE_DIR", str(tmp_path))
    if compiled.compiler() is None:
        pytest.skip("no C compiler")
    x, p = ca.SX.sym("x", 3), ca.SX.sym("p", 2)
    fun = ca.Function("optgait_test_loop", [x, p],
                      [ca.sin(x) * p[0], ca.vertcat(ca.dot(x, x) + p[1], x[0] * x[2])])
    _, library = compiled.compile_library([fun], "optgait_test")
    assert library is not None
    loops = compiled.library_loops(library, [fun])
    assert loops is not None
    rng = np.random.default_rng(3)
    n = 37
    xs, ps = rng.standard_normal((n, 3)), rng.standard_normal(2)
    outs = [np.full((n + 2, 3), np.nan), np.full((n, 2), np.nan)]
    loops[0].bind([xs, ps], outs, n)()
    expected = fun.map(n)(xs.T, np.tile(ps, (n, 1)).T)
    # the same generated expressions, compiled in both: equal to rounding of libm's sin
    np.testing.assert_allclose(outs[0][:n], np.asarray(expected[0]).T, rtol=1e-14, atol=0.0)
    np.testing.assert_allclose(outs[1], np.asarray(expected[1]).T, rtol=1e-14, atol=0.0)
    assert np.isnan(outs[0][n:]).all()  # rows past n untouched
    with pytest.raises(ValueError, match="input 0"):
        loops[0].bind([xs[:, :2].copy(), ps], outs, n)
    with pytest.raises(ValueError, match="output 1"):
        loops[0].bind([xs, ps], [outs[0], np.zeros((n - 1, 2))], n)


def test_without_a_compiler_the_functions_stay_interpreted(monkeypatch: pytest.MonkeyPatch
                                                           ) -> None:
    monkeypatch.setenv("CC", "no-such-compiler-optgait")
    x = ca.SX.sym("x")
    fun = ca.Function("optgait_test_square", [x], [x**2])
    out, library = compiled.compile_library([fun], "optgait_test")
    assert library is None and out == [fun]


def test_a_failing_compiler_leaves_the_functions_interpreted(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """A compiler that fails (here ``false``) warns and falls back; nothing half-written."""
    monkeypatch.setenv("CC", "false")
    monkeypatch.setenv("OPTGAIT_CACHE_DIR", str(tmp_path))
    x = ca.SX.sym("x")
    fun = ca.Function("optgait_test_cube", [x], [x**3])
    with pytest.warns(UserWarning, match="interpreted"):
        out, library = compiled.compile_library([fun], "optgait_test")
    assert library is None and out == [fun]
    assert not list(tmp_path.rglob("*.so"))


def test_a_fine_grid_starts_from_the_coarse_solution() -> None:
    """Eight times finer than ``solver.coarse_dt``, the solve starts from the coarse grid's
    solution, refined exactly, and reaches the optimum of the start from the closed-form
    guess; a given initial guess skips the coarse solve."""
    path = ROOT / "problems" / "seed000_wap2_exo.toml"
    base = {**TIGHT, "discretisation.dt": 0.0025, "solver.name": "banded", **NO_SWING}
    nlp = build_nlp(load_problem(path, base))
    assert (nlp.layout.n - 1) % 8 == 0
    warm = solve(nlp)
    cold = solve(build_nlp(load_problem(path, {**base, "solver.coarse_dt": 0.0})))
    assert warm.success and cold.success, (warm.return_status, cold.return_status)
    assert warm.coarse_iterations > 0 and cold.coarse_iterations == 0
    assert warm.objective == pytest.approx(cold.objective, rel=1e-7)
    com = nlp.layout.stage["com"]
    np.testing.assert_allclose(nlp.layout.stage_matrix(warm.w)[com],
                               nlp.layout.stage_matrix(cold.w)[com], atol=1e-6)
    assert solve(nlp, w0=cold.w).coarse_iterations == 0
    assert solve(build_nlp(load_problem(path, base), warm=cold.w)).coarse_iterations == 0
    outcome = run(load_problem(path, base))
    assert "coarse" in outcome.message()


def test_the_fine_solve_starts_its_barrier_path_near_the_coarse_optimum(
        monkeypatch: pytest.MonkeyPatch) -> None:
    """From the coarse solution the slacks start at least 3e-3 and mu at 1e-3
    (``banded.WARM_START``) instead of the cold start's 0.1 and 1e-2: the same optimum in
    fewer fine iterations (seed 000 at 2.5 ms and tol 1e-10: 4 against 9, 2026-12-13)."""
    path = ROOT / "problems" / "seed000_wap2_exo.toml"
    base = {**TIGHT, "discretisation.dt": 0.0025, "solver.name": "banded", **NO_SWING}
    near = solve(build_nlp(load_problem(path, base)))
    monkeypatch.setattr(banded, "WARM_START", {})
    far = solve(build_nlp(load_problem(path, base)))
    assert near.success and far.success
    assert near.coarse_iterations == far.coarse_iterations > 0
    assert near.iterations < far.iterations
    assert near.objective == pytest.approx(far.objective, rel=1e-7)


def test_small_chunks_give_the_same_solution(monkeypatch: pytest.MonkeyPatch) -> None:
    """The node functions called in 58 chunks of 7 nodes (401 nodes, 5 of them padding)
    instead of 2 of 201: the same solution to the last bit."""
    from optgait.nlp import banded

    problem = load_problem(ROOT / "problems" / "seed002_biped14_walk.toml",
                           {"discretisation.dt": 0.04, "solver.name": "banded"})
    whole = solve(build_nlp(problem))
    monkeypatch.setattr(banded, "CHUNK", 7)
    chunked = solve(build_nlp(problem))
    assert whole.success and chunked.success
    assert chunked.iterations == whole.iterations
    np.testing.assert_array_equal(chunked.w, whole.w)


def test_pipeline_verifies_the_banded_walk() -> None:
    """``optgait solve`` with solver.name = "banded": checked and verified whole-body."""
    problem = load_problem(ROOT / "problems" / "seed002_biped14_walk.toml",
                           {"solver.name": "banded", "discretisation.dt": 0.02})
    outcome = run(problem, verify=True)
    assert outcome.result.solver == "banded"
    assert outcome.status == "solved", outcome.message()
    assert outcome.verification is not None and outcome.verification.ok


@pytest.mark.parametrize(("name", "overrides", "field"), [
    ("seed002_biped14_walk", {"constraints.com_height.enabled": False},
     "constraints.com_height.enabled"),
    ("seed001_human_like", {"constraints.com_height.D_free": True},
     "constraints.com_height.D_free"),
    ("seed002_biped14_walk", {"constraints.dynamics.enabled": False},
     "constraints.dynamics.enabled"),
])
def test_refuses_what_the_spline_form_cannot_take(name: str, overrides: dict[str, Any],
                                                  field: str) -> None:
    with pytest.raises(ProblemError, match=field.replace(".", r"\.")):
        load_problem(ROOT / "problems" / f"{name}.toml", {"solver.name": "banded", **overrides})


def test_a_sweep_with_the_banded_backend_matches_ipopt(tmp_path: Path) -> None:
    """Sweep points solved by the banded backend: the same objectives as Ipopt's points."""
    from optgait.sweep.api import sweep

    path = ROOT / "problems" / "seed002_biped14_walk.toml"
    grid = {"gait.step_length": [0.10, 0.14]}
    base = {"discretisation.dt": 0.05, "solver.tol": 1e-10}
    rows = {}
    for solver in ("banded", "ipopt"):
        rows[solver] = sweep(path, grid, overrides={**base, "solver.name": solver},
                             db=tmp_path / f"{solver}.db", workers=1, verify=False)
    assert list(rows["banded"]["status"]) == ["solved", "solved"]
    np.testing.assert_allclose(rows["banded"]["objective"], rows["ipopt"]["objective"],
                               rtol=1e-6)


def _shifted(name: str) -> tuple[Any, Any, SolverResult, SolverCache]:
    """A coarse bundled walk solved, and its NLP with ZMP corrections as the loop makes.

    The corrections (``correct.corrected_nlp``: polygons and reference shifted by up to
    1 cm, smooth in time) change parameters only, as the correction loop's re-solves do.
    """
    from optgait.correct import corrected_nlp

    nlp = build_nlp(load_problem(ROOT / "problems" / f"{name}.toml",
                                 {"discretisation.dt": 0.05, "solver.name": "banded"}))
    cache = SolverCache()
    first = banded.solve(nlp, cache)
    t = np.arange(nlp.layout.n) * float(nlp.layout.global_param(nlp.p_value, "h"))
    correction = np.zeros((nlp.layout.n, 8))
    correction[:, 0] = 0.01 * np.sin(2.0 * np.pi * t)
    correction[:, 1] = 0.005 * np.cos(np.pi * t)
    return nlp, corrected_nlp(nlp, correction), first, cache


@pytest.mark.parametrize("name", ["seed001_human_like", "seed000_wap2_exo"])
def test_a_re_solve_from_the_last_slacks_and_multipliers_reaches_the_optimum_sooner(
        name: str) -> None:
    """The correction loop's re-solve started from the last solve's slacks and multipliers
    (``interior_point.WarmStart``) against today's start from its primal point alone: the
    optimum of the changed problem (Ipopt's at tol 1e-12, an independent solver; at 1e-10
    it stopped 8e-7 above it on seed 001), in fewer iterations (seed 001: 3 against 6,
    seed 000: 2 against 4 when written)."""
    import dataclasses

    from optgait.problem import SolverName

    _, shifted, first, cache = _shifted(name)
    assert first.success and first.warm is not None
    primal = banded.solve(shifted, cache, w0=first.w)
    dual = banded.solve(shifted, cache, w0=first.w, warm=first.warm)
    assert primal.success and dual.success
    assert primal.dual_warm_start is None and dual.dual_warm_start == "kept"
    assert dual.iterations < primal.iterations
    problem = shifted.problem
    trusted = solve(dataclasses.replace(shifted, problem=dataclasses.replace(
        problem, solver=dataclasses.replace(problem.solver, name=SolverName.IPOPT,
                                            tol=1e-12))), SolverCache(), w0=first.w)
    assert trusted.success
    # Both starts reach Ipopt's optimum to the banded solver's tolerance (the primal start
    # 8e-7 relative on seed 001's objective of 3e-4, tol 1e-7 being absolute below 1); the
    # dual start stops at a tenth of it (banded.DUAL_WARM_TOL), no further from the
    # optimum than the primal start (2e-8 on seed 001).
    gap_dual = abs(dual.objective - trusted.objective) / trusted.objective
    gap_primal = abs(primal.objective - trusted.objective) / trusted.objective
    assert gap_dual <= 1e-7 and gap_primal <= 1e-5
    assert gap_dual <= gap_primal + 1e-9
    com = shifted.layout.stage["com"]
    np.testing.assert_allclose(shifted.layout.stage_matrix(dual.w)[com],
                               shifted.layout.stage_matrix(trusted.w)[com], atol=1e-5)


def test_a_dual_warm_start_that_fails_falls_back_to_the_primal_start(
        monkeypatch: pytest.MonkeyPatch) -> None:
    """A warm start that has not converged within ``DUAL_WARM_MAX_ITER`` iterations is
    dropped within the same call: the result is the primal start's to the bit, its
    iterations counted too; a warm start of other rows (another grid's) is not taken."""
    _, shifted, first, cache = _shifted("seed001_human_like")
    primal = banded.solve(shifted, cache, w0=first.w)
    monkeypatch.setattr(banded, "DUAL_WARM_MAX_ITER", 1)
    dropped = banded.solve(shifted, cache, w0=first.w, warm=first.warm)
    assert dropped.success
    assert dropped.dual_warm_start == "dropped after 1 iterations (Maximum_Iterations_Exceeded)"
    np.testing.assert_array_equal(dropped.w, primal.w)
    assert dropped.iterations == primal.iterations + 1
    monkeypatch.undo()
    other = banded.solve(build_nlp(load_problem(
        ROOT / "problems" / "seed001_human_like.toml",
        {"discretisation.dt": 0.04, "solver.name": "banded"})), SolverCache())
    assert other.warm is not None
    foreign = banded.solve(shifted, cache, w0=first.w, warm=other.warm)
    assert foreign.dual_warm_start == "not of these rows"
    np.testing.assert_array_equal(foreign.w, primal.w)
    assert foreign.iterations == primal.iterations


def test_the_augmented_form_keeps_the_primal_start(monkeypatch: pytest.MonkeyPatch) -> None:
    """On the fine grids' augmented form (here forced on the coarse grid by
    ``AUGMENT_RATIO = 0``) a re-solve ignores the last slacks and multipliers
    (``DUAL_WARM_FOLDED_ONLY``: at 1 ms they led the seed 002 walk to other local optima):
    the primal start's result to the bit."""
    monkeypatch.setattr(banded, "AUGMENT_RATIO", 0.0)
    _, shifted, first, cache = _shifted("seed001_human_like")
    assert first.success and first.warm is not None
    primal = banded.solve(shifted, cache, w0=first.w)
    kept = banded.solve(shifted, cache, w0=first.w, warm=first.warm)
    assert kept.dual_warm_start == "not on the augmented form (a fine grid)"
    np.testing.assert_array_equal(kept.w, primal.w)
    assert kept.iterations == primal.iterations


@pytest.mark.parametrize("name", ["seed002_biped14_walk", "seed000_wap2_exo"])
def test_rows_that_read_no_variable_are_found_as_with_random_points(
        name: str, monkeypatch: pytest.MonkeyPatch) -> None:
    """The form drops the rows whose value stays put at a second point (the support
    polygons' padding edges 0 p <= 1), reached by SplitMix64 numbers: the same rows as
    with NumPy's generator. A regular sequence (a Weyl sequence, whose second differences
    vanish) dropped rows of the seed 002 walk that read the spline."""
    problem = load_problem(ROOT / "problems" / f"{name}.toml",
                           {"discretisation.dt": 0.01, "solver.name": "banded"})
    nlp = build_nlp(problem)
    form = banded._form(nlp)
    ours = banded._instance(nlp, form, nlp.w0).problem.sign
    rng = np.random.default_rng(0)
    monkeypatch.setattr(banded, "_spread", lambda n, start=0: rng.uniform(0.0, 1.0, n))
    assert np.array_equal(ours, banded._instance(nlp, form, nlp.w0).problem.sign)
    weyl = np.modf((np.arange(len(ours.ravel()) * 10) + 1) * 0.6180339887498949)[0]
    monkeypatch.setattr(banded, "_spread", lambda n, start=0: weyl[:n])
    if name == "seed002_biped14_walk":  # the oracle can tell: the Weyl sequence fails it
        assert not np.array_equal(ours, banded._instance(nlp, form, nlp.w0).problem.sign)
    assert (ours == 0.0).any()
