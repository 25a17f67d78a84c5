"""The fatrop backend: the same optimum as Ipopt, its stage form, and what it refuses."""

from pathlib import Path
from typing import Any

import casadi as ca
import numpy as np
import pytest

from optgait.errors import ProblemError, SolveError
from optgait.nlp.build import build_nlp
from optgait.nlp.fatrop import N_STATES, stage_form
from optgait.nlp.solve import SolverCache, SolverResult, solve
from optgait.pipeline import run
from optgait.problem import GaitProblem, load_problem

ROOT = Path(__file__).resolve().parent.parent
WALK = ROOT / "problems" / "seed002_biped14_walk.toml"
# The seed 002 walk without the prescribed CoM height (fatrop's supported subset), 2 steps
# on a 250 ms grid: 41 nodes. tol 1e-10 because the objective is small (1e-4) and flat: at
# Ipopt's default 1e-7 both solvers stop about 1 % of the objective short of the optimum.
SMALL = {"gait.n_steps": 2, "discretisation.dt": 0.25, "constraints.com_height.enabled": False,
         "solver.tol": 1e-10}


def walk(**overrides: Any) -> GaitProblem:
    return load_problem(WALK, {**SMALL, **overrides})


@pytest.fixture(scope="module")
def both() -> tuple[Any, SolverResult, SolverResult]:
    nlp_i = build_nlp(walk())
    nlp_f = build_nlp(walk(**{"solver.name": "fatrop"}))
    return nlp_i, solve(nlp_i), solve(nlp_f)


def test_same_optimum_as_ipopt(both: tuple[Any, SolverResult, SolverResult]) -> None:
    nlp, ipopt, fatrop = both
    assert ipopt.success and fatrop.success, (ipopt.return_status, fatrop.return_status)
    assert fatrop.solver == "fatrop" and fatrop.iterations > 0
    assert fatrop.objective == pytest.approx(ipopt.objective, rel=1e-6)
    # Decision vectors in the same layout agree to 1e-6 (m, m/s, m/s^2, m/s^3).
    np.testing.assert_allclose(fatrop.w, ipopt.w, atol=1e-6)
    # Multipliers mapped back to the Ipopt path's (scaled) rows agree with Ipopt's own.
    scale = np.max(np.abs(ipopt.lam_g))
    np.testing.assert_allclose(fatrop.lam_g, ipopt.lam_g, atol=1e-6 * scale)
    assert fatrop.lam_g.shape == (len(nlp.lbg),)


def test_stage_form_is_stagewise_with_identity_gaps() -> None:
    nlp = build_nlp(walk(**{"solver.name": "fatrop"}))
    form = stage_form(nlp)
    layout = nlp.layout
    n, ns = layout.n, layout.stage.size
    rng = np.random.default_rng(3)
    w = nlp.w0 + 0.01 * rng.standard_normal(layout.nw)
    jac_fun = ca.Function("j", [nlp.w, nlp.p], [ca.jacobian(form.g, nlp.w)])
    jac = np.asarray(ca.densify(jac_fun(w, nlp.p_value)))
    row = 0
    for k in range(n):
        if k < n - 1:
            gap = jac[row:row + N_STATES]
            # x_{k+1} - F(x_k, u_k): exactly the identity on the next stage's states ...
            np.testing.assert_array_equal(gap[:, (k + 1) * ns:(k + 1) * ns + N_STATES],
                                          np.eye(N_STATES))
            # ... and nothing outside stages k and k+1's states.
            outside = np.ones(jac.shape[1], bool)
            outside[k * ns:(k + 1) * ns + N_STATES] = False
            assert not np.any(gap[:, outside])
            row += N_STATES
        path = jac[row:row + form.ng[k]]
        outside = np.ones(jac.shape[1], bool)
        outside[k * ns:(k + 1) * ns] = False
        assert not np.any(path[:, outside]), f"a path row of stage {k} leaves its stage"
        row += form.ng[k]
    assert row == jac.shape[0] == len(nlp.lbg)


def test_gap_rows_are_the_unscaled_flow() -> None:
    """fatrop's gaps recomputed in NumPy from the states; Ipopt's rows are them scaled."""
    nlp = build_nlp(walk(**{"solver.name": "fatrop"}))
    form = stage_form(nlp)
    layout = nlp.layout
    rng = np.random.default_rng(4)
    w = nlp.w0 + 0.01 * rng.standard_normal(layout.nw)
    g_f = np.asarray(ca.Function("g", [nlp.w, nlp.p], [form.g])(w, nlp.p_value)).ravel()
    g_o = np.asarray(ca.Function("g", [nlp.w, nlp.p], [nlp.g])(w, nlp.p_value)).ravel()
    x = layout.stage_matrix(w)
    h = float(layout.global_param(nlp.p_value, "h"))
    c, v, a, j = x[0:3, :-1], x[3:6, :-1], x[6:9, :-1], x[11:14, :-1]
    # Constant jerk over h, written out: the exact triple-integrator flow.
    c1 = c + h * v + h**2 / 2 * a + h**3 / 6 * j
    v1 = v + h * a + h**2 / 2 * j
    a1 = a + h * j
    expected = (x[:9, 1:] - np.vstack([c1, v1, a1])).T.ravel()
    np.testing.assert_allclose(g_f[form.gap_pos], expected, atol=1e-12)
    # Ipopt's rows: (c' - Phi_c)/h, v' - Phi_v, h (a' - Phi_a); the multiplier scale is the
    # inverse of the row scale.
    np.testing.assert_allclose(g_o[form.gap_rows] * form.gap_scale, g_f[form.gap_pos],
                               atol=1e-12)
    np.testing.assert_array_equal(g_f[form.path_pos], g_o[form.path_rows])
    assert sorted([*form.gap_rows, *form.path_rows]) == list(range(len(g_o)))


def test_pipeline_checks_a_fatrop_solution() -> None:
    outcome = run(walk(**{"solver.name": "fatrop"}))
    assert outcome.status == "solved", outcome.message()
    assert outcome.report()["solver"]["name"] == "fatrop"


def test_cache_reuses_the_solver_for_new_values() -> None:
    cache = SolverCache()
    first = solve(build_nlp(walk(**{"solver.name": "fatrop"})), cache)
    nlp = build_nlp(walk(**{"solver.name": "fatrop", "constraints.friction.mu": 0.5}))
    second = solve(nlp, cache)
    assert first.setup_s > 0.0 and second.setup_s == 0.0
    reference = solve(build_nlp(walk(**{"constraints.friction.mu": 0.5})))
    assert second.success
    assert second.objective == pytest.approx(reference.objective, rel=1e-6)


def test_refuses_the_prescribed_height() -> None:
    with pytest.raises(ProblemError, match=r"constraints\.com_height\.enabled.*fatrop"):
        load_problem(WALK, {"solver.name": "fatrop"})


def test_refuses_a_periodic_boundary() -> None:
    with pytest.raises(ProblemError, match=r"constraints\.boundary\.kind.*periodic"):
        load_problem(ROOT / "problems" / "seed001_human_like.toml",
                     {"solver.name": "fatrop", "constraints.com_height.enabled": False})


def test_stage_form_refuses_an_unsupported_nlp() -> None:
    # Built for Ipopt (validation passed), then handed to the fatrop path directly.
    nlp = build_nlp(load_problem(WALK, {"gait.n_steps": 2, "discretisation.dt": 0.25}))
    with pytest.raises(SolveError, match="com_height"):
        stage_form(nlp)


def test_unknown_solver_name_lists_both() -> None:
    with pytest.raises(ProblemError, match=r"ipopt.*fatrop"):
        load_problem(WALK, {"solver.name": "snopt"})


def test_jit_ipopt_solves_identically(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """The compiled NLP functions are the same functions: same iterates, same optimum."""
    monkeypatch.chdir(tmp_path)  # CasADi compiles in the working directory
    nlp = build_nlp(load_problem(WALK, {"gait.n_steps": 2, "discretisation.dt": 0.25}))
    plain = solve(nlp, SolverCache())
    compiled = solve(nlp, SolverCache(jit=True))
    assert plain.success and compiled.success
    assert compiled.iterations == plain.iterations
    np.testing.assert_allclose(compiled.w, plain.w, atol=1e-10)
    assert list(tmp_path.iterdir()) == []  # sources and library removed after loading
