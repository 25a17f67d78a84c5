"""The banded interior point as a default must be safe: globalised, honest about infeasible
problems, never NaN, never a traceback. Real solves of the bundled problems, against Ipopt."""

from __future__ import annotations

import math
import warnings
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from variants import INFEASIBLE_DT, INFEASIBLE_VARIANTS, cause

from optgait.nlp import banded
from optgait.nlp import interior_point as ip
from optgait.nlp.build import build_nlp
from optgait.nlp.solve import SolverResult, solve
from optgait.pipeline import Outcome, run
from optgait.problem import load_problem

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(autouse=True)
def _cache(tmp_path_factory: pytest.TempPathFactory, monkeypatch: pytest.MonkeyPatch) -> None:
    """Compiled libraries go to a session directory, not the user's cache."""
    monkeypatch.setenv("OPTGAIT_CACHE_DIR", str(tmp_path_factory.getbasetemp() / "cache"))


def _problem(name: str, backend: str, **overrides: Any) -> Any:
    return load_problem(ROOT / "problems" / f"{name}.toml",
                        {**overrides, "solver.name": backend})


def _finite_outcome(outcome: Outcome) -> None:
    """No NaN or inf in the solution arrays or the report's numbers."""
    for key, value in vars(outcome.solution).items():
        if isinstance(value, np.ndarray) and value.dtype.kind == "f":
            assert np.all(np.isfinite(value)), key
    assert math.isfinite(outcome.result.objective)
    assert np.all(np.isfinite(outcome.result.w)) and np.all(np.isfinite(outcome.result.lam_g))


def test_seed000_takes_about_ipopts_iterations() -> None:
    """On seed 000 at 10 ms the full fraction-to-the-boundary step 2-cycled (49 iterations,
    Ipopt 12); the filter line search takes 13 (bound with margin: 16), to the same optimum
    as before (the cycle ended there too, 8.4452022e-05)."""
    result = solve(build_nlp(_problem("seed000_wap2_exo", "banded")))
    assert result.success, result.return_status
    assert result.iterations <= 16
    assert result.objective == pytest.approx(8.4452022e-05, rel=1e-6)


def test_without_the_line_search_seed000_cycles() -> None:
    """The same interior point taking the full fraction-to-the-boundary step (the method
    before) 2-cycles from iteration 12 and needs 49 iterations: the filter is what removes
    the cycle."""
    nlp = build_nlp(_problem("seed000_wap2_exo", "banded"))
    form = banded._form(nlp)
    inst = banded._instance(nlp, form, nlp.w0)
    full = ip.solve(inst.problem, inst.y0, ip.Options(line_search=False))
    filtered = ip.solve(inst.problem, inst.y0, ip.Options())
    assert full.status == filtered.status == ip.SUCCEEDED
    assert filtered.iterations <= 16 and filtered.iterations <= full.iterations
    assert filtered.objective == pytest.approx(full.objective, rel=1e-6)


IMPLIED = set(banded.IMPLIED) | {"boundary"}
"""Families the spline form holds by construction (and the boundary rows, which it holds
where they read the prescribed heights): Ipopt's least infeasible point may violate them,
the banded backend's cannot."""



@pytest.mark.parametrize(("name", "overrides"), INFEASIBLE_VARIANTS)
def test_infeasible_variants_are_reported_infeasible_by_both(
        name: str, overrides: dict[str, Any]) -> None:
    """Both backends say infeasible; the banded one returns finite arrays without a warning,
    names the family the override made infeasible, and every family Ipopt's iterate
    violates that the spline form can violate at all."""
    grid: dict[str, Any] = {"discretisation.dt": INFEASIBLE_DT, **overrides}
    ipopt = run(_problem(name, "ipopt", **grid))
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # an overflow warning fails the test
        mine = run(_problem(name, "banded", **grid))
    assert ipopt.result.infeasible, ipopt.result.return_status
    assert mine.result.infeasible and mine.status == "infeasible", mine.result.return_status
    assert mine.result.return_status == ip.INFEASIBLE
    _finite_outcome(mine)
    ours = {fc.name for fc in mine.check.violated()}
    theirs = {fc.name for fc in ipopt.check.violated()}
    assert cause(overrides) in ours, (cause(overrides), ours)
    assert theirs - IMPLIED <= ours, (theirs, ours)


def test_a_problem_that_raised_fails_with_a_reason_and_finite_arrays() -> None:
    """It raised ``ValueError: array must not contain infs or NaNs`` from ``lu_factor``; now a
    failed (or infeasible) status with a one-line reason, finite arrays, no warning."""
    problem = _problem("seed001_human_like_sec4", "banded", **{
        "gait.step_length": 0.9, "discretisation.dt": 0.04, "objective.zmp_tracking": 0})
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        outcome = run(problem)
    assert outcome.status in {"failed", "infeasible"}
    status = outcome.result.return_status
    assert status and "\n" not in status and status != ip.SUCCEEDED
    _finite_outcome(outcome)


AGREEMENT = [
    ("seed000_wap2_exo", {"gait.step_length": 0.25}),
    ("seed001_human_like", {"objective.jerk": 1e-5}),
    ("seed001_human_like_sec4", {"constraints.zmp.margin": 0.015}),
    ("seed002_biped14_walk", {"constraints.friction.mu": 0.5}),
]


@pytest.mark.parametrize(("name", "overrides"), AGREEMENT)
def test_feasible_variants_reach_ipopts_objective(name: str, overrides: dict[str, Any]) -> None:
    """Perturbed bundled problems at tol 1e-9: both succeed, objectives equal to 1e-5
    (relative). Measured: seed 000 -1e-11 (the two forms prescribe one vertical motion),
    the others within 2.5e-6."""
    grid = {"discretisation.dt": 0.05, "solver.tol": 1e-9, **overrides}
    ipopt = solve(build_nlp(_problem(name, "ipopt", **grid)))
    mine = solve(build_nlp(_problem(name, "banded", **grid)))
    assert ipopt.success and mine.success, (ipopt.return_status, mine.return_status)
    assert mine.objective == pytest.approx(ipopt.objective, rel=1e-5)


# -- the method on small problems of its form, with known answers -----------------------------

N = 10


class _Interval:
    """Per node ``f = w/2 (y_k - t)^2`` over the window's first variable, rows
    ``y_k >= lo`` and ``y_k <= hi`` (the second as ``-y_k >= -hi``)."""

    def __init__(self, lo: float, hi: float, t: float = 0.3, w: float = 1.0,
                 poison: float | None = None, raise_at: float | None = None) -> None:
        self.lo, self.hi, self.t, self.w = lo, hi, t, w
        self.poison, self.raise_at = poison, raise_at

    def values(self, windows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        y = windows[:, 0]
        f = 0.5 * self.w * (y - self.t) ** 2
        r = np.column_stack([y, y])
        if self.poison is not None:  # non-finite beyond a value, as an overflowing model
            f = np.where(np.abs(y) > self.poison, np.nan, f)
        if self.raise_at is not None and np.any(np.abs(y) > self.raise_at):
            raise np.linalg.LinAlgError("a model that raises")
        return f, r

    def derivatives(self, windows: np.ndarray, lam: np.ndarray,
                    sigma: np.ndarray) -> ip.Evaluation:
        f, r = self.values(windows)
        n, width = windows.shape
        jac = np.zeros((n, 2, width))
        jac[:, :, 0] = 1.0
        grad = np.zeros((n, width))
        grad[:, 0] = self.w * (windows[:, 0] - self.t) - lam[:, 0] - lam[:, 1]
        hess = np.zeros((n, width, width))
        hess[:, 0, 0] = self.w + sigma[:, 0] + sigma[:, 1]
        rows, cols = np.triu_indices(width)
        newton = hess[:, rows, cols] + 1e-3 * (rows == cols)  # the other variables: tiny cost
        return ip.Evaluation(f=f, r=r, jac=jac, grad_lagrangian=grad, newton=newton)


def _interval_problem(model: _Interval) -> ip.WindowProblem:
    st = ip.WindowStructure(N, 1)
    sign = np.column_stack([np.ones(N), -np.ones(N)])
    bound = np.column_stack([np.full(N, model.lo), np.full(N, model.hi)])
    return ip.WindowProblem(st, sign, bound, model, np.zeros((0, st.n_vars)), np.zeros(0))


def test_an_empty_interval_is_infeasible_at_its_least_squares_point() -> None:
    """``1 <= y_k <= 0`` has no solution; the least violation ``|min(c, 0)|^2`` is at
    y_k = 1/2 (violation 1/2 on both rows), which the method returns, whatever the cost."""
    result = ip.solve(_interval_problem(_Interval(lo=1.0, hi=0.0, t=3.0)),
                      np.full(N + 3, 2.0))
    assert result.status == ip.INFEASIBLE and result.infeasible
    y = result.y[:N]
    np.testing.assert_allclose(y, 0.5, atol=1e-3)
    assert result.violation == pytest.approx(0.5, abs=1e-3)
    assert np.all(np.isfinite(result.lam)) and math.isfinite(result.objective)


def test_a_feasible_interval_is_solved_to_its_projection() -> None:
    """``0 <= y_k <= 1`` with the target 3 outside: the solution is y_k = 1."""
    result = ip.solve(_interval_problem(_Interval(lo=0.0, hi=1.0, t=3.0)),
                      np.full(N + 3, -2.0), ip.Options(tol=1e-10))
    assert result.status == ip.SUCCEEDED
    np.testing.assert_allclose(result.y[:N], 1.0, atol=1e-7)


def test_non_finite_values_and_exceptions_become_statuses() -> None:
    """A cost that turns NaN, or a model that raises, on the way: a status with a reason
    and a finite iterate, no exception and no warning."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        raising = ip.solve(_interval_problem(_Interval(lo=0.0, hi=100.0, t=30.0, raise_at=2.0)),
                           np.full(N + 3, 1.9))
        poisoned = ip.solve(_interval_problem(_Interval(lo=-1e9, hi=1e9, t=0.0, poison=5.0)),
                            np.full(N + 3, 6.0))
    assert raising.status.startswith("Error_In_Step_Computation: LinAlgError: a model that")
    assert np.all(np.isfinite(raising.y))
    assert poisoned.status.startswith("Invalid_Number_Detected")
    assert np.all(np.isfinite(poisoned.y)) and math.isfinite(poisoned.objective)


def test_options_are_checked() -> None:
    """A constant outside its range is refused by name."""
    with pytest.raises(ValueError, match="backtrack"):
        ip.Options(backtrack=1.5)


def test_banded_result_carries_the_infeasible_flag() -> None:
    """``SolverResult.infeasible`` follows the interior point's verdict (the ``auto``
    backend reads it to confirm with Ipopt)."""
    result = solve(build_nlp(_problem("seed000_wap2_exo", "banded", **{
        "discretisation.dt": 0.05, "constraints.friction.min_normal_force": 1500})))
    assert isinstance(result, SolverResult)
    assert result.infeasible and not result.success
    assert result.return_status == ip.INFEASIBLE
