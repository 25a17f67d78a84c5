"""``solver.name = "auto"``, the default: banded where it applies, Ipopt where it is in doubt."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest
from conftest import PROBLEM_DIR, coarse_problem

from optgait.cli import main
from optgait.nlp.build import build_nlp
from optgait.nlp.solve import solve
from optgait.pipeline import run
from optgait.problem import SolverName

SEED002 = str(PROBLEM_DIR / "seed002_biped14_walk.toml")


def test_auto_is_the_default_and_takes_the_banded_backend() -> None:
    problem = coarse_problem("seed002_biped14_walk")
    assert problem.solver.name is SolverName.AUTO
    outcome = run(problem)
    res = outcome.result
    assert outcome.status == "solved"
    assert (res.solver, res.requested, res.fallback) == ("banded", "auto", None)
    assert [a[0] for a in res.attempts] == ["banded"]
    report = outcome.report()["solver"]
    assert report["name"] == "banded" and report["requested"] == "auto"
    assert report["fallback"] is None
    assert "banded (auto)" in outcome.summary()


def test_a_problem_outside_the_banded_form_goes_to_ipopt_with_the_reason() -> None:
    # A free CoM height: the spline form needs it prescribed.
    problem = coarse_problem("seed002_biped14_walk", {"constraints.com_height.enabled": False})
    outcome = run(problem)
    res = outcome.result
    assert outcome.status == "solved", outcome.message()
    assert res.solver == "ipopt" and res.requested == "auto"
    assert res.fallback is not None and "constraints.com_height.enabled" in res.fallback
    assert [a[0] for a in res.attempts] == ["ipopt"]
    assert "ipopt (auto: the banded backend does not take this problem" in outcome.summary()


def test_a_rejected_banded_success_is_handed_to_ipopt_from_its_iterate() -> None:
    nlp = build_nlp(coarse_problem("seed000_wap2_exo"))
    first = solve(nlp)
    assert first.solver == "banded" and first.success
    again = solve(nlp, accept=lambda res: "the caller doubts it")
    assert again.solver == "ipopt" and again.success
    assert again.fallback == "banded success rejected: the caller doubts it"
    assert [a[0] for a in again.attempts] == ["banded", "ipopt"]
    # Warm-started at the banded optimum, Ipopt stays there.
    assert again.objective == pytest.approx(first.objective, rel=1e-5)
    assert again.solve_s >= first.solve_s


def test_a_banded_failure_is_rescued_by_ipopt(tmp_path: Path) -> None:
    """The case that raised inside the banded backend (LU of a matrix with infs)."""
    out = tmp_path / "long"
    code = main(["solve", str(PROBLEM_DIR / "seed001_human_like_sec4.toml"), "--set",
                 "gait.step_length=0.9", "--set", "discretisation.dt=0.04", "--set",
                 "objective.zmp_tracking=0", "--no-verify", "--no-figures", "--out", str(out),
                 "--quiet"])
    report = json.loads((out / "report.json").read_text())
    solver = report["solver"]
    assert solver["requested"] == "auto"
    assert [a["backend"] for a in solver["attempts"]][-1] == solver["name"]
    if solver["name"] == "ipopt":  # banded did not succeed: the reason is recorded
        assert solver["fallback"].startswith(("banded ended with", "banded reported"))
    assert code == (0 if report["status"] == "solved" else 1)
    with np.load(out / "solution.npz") as data:
        assert all(np.all(np.isfinite(data[k])) for k in data.files
                   if data[k].dtype.kind == "f")


def test_each_iterate_is_checked_once_and_doubted_with_the_families() -> None:
    """``CheckedIterates``: the acceptance test and the caller read one check per iterate;
    a violated family makes the doubt, named with its unit and time."""
    from optgait import check as check_module
    from optgait.check import CheckedIterates
    from optgait.solution import from_result

    problem = coarse_problem("seed001_human_like", {"solver.name": "banded"})
    nlp = build_nlp(problem)
    result = solve(nlp)
    calls = []
    real = check_module.check

    def counting(sol, prob):  # type: ignore[no-untyped-def]
        calls.append(sol)
        return real(sol, prob)

    check_module.check = counting
    try:
        memo = CheckedIterates(problem, lambda res: from_result(nlp, res))
        assert memo.accept(result) is None
        sol, report = memo.of(result)
        assert len(calls) == 1 and report.ok and sol is calls[0]
        # the guess breaks the dynamics: doubted, each family described
        guess = dataclasses.replace(result, w=nlp.w0.copy())
        doubt = memo.accept(guess)
        assert doubt is not None and len(calls) == 2
        for fc in memo.of(guess)[1].violated():
            assert fc.describe() in doubt and f"{fc.violation:.3g} {fc.worst_unit}" in doubt
    finally:
        check_module.check = real
