"""The banded backend's cold start moved into the rows' reach (optgait.nlp.start_projection)."""

from pathlib import Path
from typing import Any

import casadi as ca
import numpy as np
import pytest

from optgait.nlp import banded, bspline, start_projection
from optgait.nlp.build import build_nlp
from optgait.nlp.solve import SolverCache
from optgait.problem import load_problem

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(autouse=True)
def _cache(tmp_path_factory: pytest.TempPathFactory, monkeypatch: pytest.MonkeyPatch) -> None:
    """Compiled node functions go to a session directory, not the user's cache."""
    monkeypatch.setenv("OPTGAIT_CACHE_DIR", str(tmp_path_factory.getbasetemp() / "cache"))


def _start(name: str, dt: float) -> tuple[Any, Any, Any, float]:
    """The NLP, its spline form's numbers (closed-form guess) and the grid step [s]."""
    problem = load_problem(ROOT / "problems" / f"{name}.toml",
                           {"discretisation.dt": dt, "solver.name": "banded"})
    nlp = build_nlp(problem)
    form = banded._form(nlp)
    return nlp, form, banded._instance(nlp, form, nlp.w0), float(
        nlp.layout.global_param(nlp.p_value, "h"))


def _family_violations(nlp: Any, form: Any, inst: Any, y: np.ndarray) -> dict[str, float]:
    """Largest violation per family of the Ipopt path's rows at the spline ``y`` [row units].

    An evaluation independent of the node functions the projection reads: the NLP's own
    CasADi rows at the stage matrix of the spline.
    """
    w = nlp.layout.pack(banded._stage_matrix(nlp, form, y, inst.heights))
    g = np.asarray(ca.Function("g", [nlp.w, nlp.p], [nlp.g])(w, nlp.p_value)).ravel()
    excess = np.maximum(nlp.lbg - g, g - nlp.ubg)
    out: dict[str, float] = {}
    for block in nlp.blocks:
        # (the ends' rows are eliminated; the implied families hold by construction)
        if block.row_offset is not None and block.name not in ("boundary", *banded.IMPLIED):
            out[block.name] = max(out.get(block.name, 0.0),
                                  float(np.max(excess[block.rows()], initial=0.0)))
    return out


def test_the_seed002_guess_is_moved_into_the_legs_reach() -> None:
    """The LIP guess leaves the legs' rows ~0.1 out of reach; the projected start is inside.

    Measured: stability circle 0.094 -> 0.006, swing reach 0.097 -> 0.0001 (m, rad); the ZMP
    rows, which the guess meets, are left 0.025 m out by the shift's acceleration.
    """
    nlp, form, inst, h = _start("seed002_biped14_walk", 0.04)
    before = _family_violations(nlp, form, inst, inst.y0)
    y = start_projection.project(inst.problem, inst.y0, h)
    after = _family_violations(nlp, form, inst, y)
    assert before["stability_circle"] > 0.05 and before["swing_reach"] > 0.05
    assert after["stability_circle"] < 0.2 * before["stability_circle"]
    assert after["swing_reach"] < 0.2 * before["swing_reach"]
    assert max(after.values()) < max(before.values())  # the pass's acceptance test
    assert np.all(np.isfinite(y)) and y is not inst.y0


def test_a_guess_that_violates_no_row_is_left_as_it_is() -> None:
    """Seed 000's guess meets every row (14 mm inside at least): nothing to move."""
    nlp, form, inst, h = _start("seed000_wap2_exo", 0.05)
    assert max(_family_violations(nlp, form, inst, inst.y0).values()) == 0.0
    y = start_projection.project(inst.problem, inst.y0, h)
    np.testing.assert_array_equal(y, inst.y0)


def test_the_shift_derivatives_are_the_rows_finite_differences() -> None:
    """d c / d(uniform shift) from the row Jacobian against central differences of values."""
    _, _, inst, _ = _start("seed002_biped14_walk", 0.05)
    problem, y = inst.problem, inst.y0
    gx, gy = start_projection._shift_gradients(problem, y)
    eps = 1e-6  # [m]; the rows' third derivatives are O(1/m^2): errors ~1e-12
    active = problem.sign != 0.0
    for axis, grad in ((0, gx), (1, gy)):
        step = np.zeros_like(y)
        step[axis::problem.structure.nb] = eps
        plus, _ = start_projection._rows(problem, y + step)
        minus, _ = start_projection._rows(problem, y - step)
        np.testing.assert_allclose(grad[active], ((plus - minus) / (2 * eps))[active],
                                   rtol=1e-5, atol=1e-6)


def test_the_solve_reaches_the_same_optimum_in_fewer_iterations(
        monkeypatch: pytest.MonkeyPatch) -> None:
    """Only the start moves: the optimum is the unprojected solve's (measured 2e-8 relative).

    On this walk the projection saves iterations (17 -> 15 at 50 ms, 28 -> 15 at 10 ms).
    """
    problem = load_problem(ROOT / "problems" / "seed002_biped14_walk.toml",
                           {"discretisation.dt": 0.05, "solver.name": "banded"})
    projected = banded.solve(build_nlp(problem), SolverCache())
    monkeypatch.setattr(start_projection, "project", lambda problem, y0, h, settings=None: y0)
    plain = banded.solve(build_nlp(problem), SolverCache())
    assert projected.success and plain.success
    assert projected.objective == pytest.approx(plain.objective, rel=1e-6)
    assert projected.iterations < plain.iterations


@pytest.mark.parametrize(("field", "value"), [("margin", -0.01), ("smoothing", -1.0),
                                              ("passes", -1), ("sweeps", 0)])
def test_bad_settings_are_refused_by_name(field: str, value: float) -> None:
    with pytest.raises(ValueError, match=field):
        start_projection.Projection(**{field: value})


def test_a_linear_shift_moves_the_positions_and_leaves_the_accelerations() -> None:
    """The control points' shifts of a shift linear in time (the ends extended, not repeated)
    move every node's position by it and no node's acceleration (``bspline.node_states``)."""
    rng = np.random.default_rng(3)
    n, h = 40, 0.01
    points = rng.normal(size=(n + 3, 2))
    t = np.arange(n)[:, None] * h
    shift = 0.02 + 0.5 * t * np.array([1.0, -2.0])  # [m]
    moved = points + start_projection._control_point_shifts(shift)
    c0, _, a0, _ = bspline.node_states(points, h)
    c1, _, a1, _ = bspline.node_states(moved, h)
    np.testing.assert_allclose(c1 - c0, shift, atol=1e-12)
    np.testing.assert_allclose(a1, a0, atol=1e-9)  # (differences of order 1 over h^2)


def test_compiled_and_interpreted_functions_agree_from_the_projected_start() -> None:
    """The projected start is the same bit for bit with CasADi's virtual machine and the
    compiled library; the solves from it, whose factorisations round differently (LAPACK's
    banded Cholesky, the compiled LDL^T), end 2.6e-8 m apart in the CoM with objectives
    equal to 2e-13 (from the unprojected guess: 2.6e-10 m, test_banded): the optimum is flat
    along the direction they part in, to the solver's tolerance."""
    path = ROOT / "problems" / "seed002_biped14_walk.toml"
    base = {"discretisation.dt": 0.05, "solver.name": "banded",
            "constraints.swing_reach.enabled": False}
    starts, results = [], []
    for compile_ in (True, False):
        nlp = build_nlp(load_problem(path, {**base, "solver.compile": compile_}))
        form = banded._form(nlp)
        inst = banded._instance(nlp, form, nlp.w0)
        h = float(nlp.layout.global_param(nlp.p_value, "h"))
        starts.append(start_projection.project(inst.problem, inst.y0, h))
        results.append(banded.solve(nlp, SolverCache()))
    np.testing.assert_array_equal(starts[0], starts[1])
    fast, slow = results
    assert fast.success and slow.success
    assert fast.objective == pytest.approx(slow.objective, rel=1e-12)
    com = nlp.layout.stage["com"]
    np.testing.assert_allclose(nlp.layout.stage_matrix(fast.w)[com],
                               nlp.layout.stage_matrix(slow.w)[com], atol=1e-7)


def test_a_failing_projection_leaves_the_guess(monkeypatch: pytest.MonkeyPatch) -> None:
    """The projection only improves the start: if it raises, the solve runs from the guess."""
    problem = load_problem(ROOT / "problems" / "seed002_biped14_walk.toml",
                           {"discretisation.dt": 0.05, "solver.name": "banded"})
    monkeypatch.setattr(start_projection, "project", lambda problem, y0, h, settings=None: y0)
    plain = banded.solve(build_nlp(problem), SolverCache())

    def broken(*args: Any, **kwargs: Any) -> np.ndarray:
        raise FloatingPointError("a broken projection")

    monkeypatch.setattr(start_projection, "project", broken)
    result = banded.solve(build_nlp(problem), SolverCache())
    assert result.success and result.iterations == plain.iterations
    np.testing.assert_array_equal(result.w, plain.w)


@pytest.mark.parametrize(("name", "dt", "overrides"), [
    ("seed002_biped14_walk", 0.01, {}),
    ("seed002_biped14_walk", 0.02, {"gait.standing_end": 0.5}),
    ("seed000_wap2_exo", 0.01, {}),
])
def test_the_start_the_solver_takes_is_no_worse_than_the_guess(
        name: str, dt: float, overrides: dict[str, object]) -> None:
    """Judged where the solver starts: the rest-to-rest rows reset the end control points.

    The closed-form guess does not meet them (``|A y - b|`` 0.06 on seed 002), so a move
    kept by the rows at the moved control points alone could start the solver worse off.
    """
    from optgait.nlp.interior_point import start_points

    problem = load_problem(ROOT / "problems" / f"{name}.toml",
                           {"discretisation.dt": dt, "solver.name": "banded", **overrides})
    nlp = build_nlp(problem)
    form = banded._form(nlp)
    inst = banded._instance(nlp, form, nlp.w0)
    h = float(nlp.layout.global_param(nlp.p_value, "h"))
    y = start_projection.project(inst.problem, inst.y0, h)
    start_point = start_points(inst.problem)

    def worst(point: np.ndarray) -> float:
        _, r = inst.problem.evaluator.values(inst.problem.structure.gather(start_point(point)))
        c = inst.problem.sign * (r - inst.problem.bound)
        return float(np.max(-c[inst.problem.sign != 0.0], initial=0.0))

    assert worst(y) <= worst(inst.y0)
    eq = inst.problem.eq_matrix
    assert np.max(np.abs(eq @ start_point(y) - inst.problem.eq_rhs),
                  initial=0.0) < 1e-9


@pytest.mark.parametrize(("n", "width"), [(1601, 50), (401, 13), (5, 4), (3, 7), (100, 1)])
def test_the_box_filter_is_scipys_nearest_mode(n: int, width: int) -> None:
    """Oracle: SciPy's ``uniform_filter1d`` (which the projection no longer imports)."""
    from scipy.ndimage import uniform_filter1d

    d = np.random.default_rng(n).standard_normal((n, 2))
    np.testing.assert_allclose(start_projection._box(d, width),
                               uniform_filter1d(d, width, axis=0, mode="nearest"),
                               rtol=0, atol=1e-14)
