"""Differential test of the backends: Ipopt, the trusted reference, against the banded one.

Random but fixed variants of the bundled problems (coarse grids, so that it stays fast) are
solved by both at a tight tolerance; their optima must agree. The default, ``auto``, must
reach the same verdicts as Ipopt: on infeasible variants, through the real command, exit code
1, ``infeasible`` confirmed by Ipopt, the cause named, and no NaN or inf in what it writes.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from conftest import PROBLEM_DIR
from variants import INFEASIBLE_DT, INFEASIBLE_VARIANTS, cause

from optgait.cli import main
from optgait.nlp import banded
from optgait.nlp.build import build_nlp
from optgait.nlp.solve import solve
from optgait.problem import load_problem

TIGHT: dict[str, Any] = {"solver.tol": 1e-9, "discretisation.dt": 0.05}
NOMINAL = {"seed000_wap2_exo": {"gait.step_length": 0.2, "gait.D": 0.005},
           "seed001_human_like": {"gait.step_length": 0.2, "gait.D": 0.025},
           "seed001_human_like_sec4": {"gait.step_length": 0.3, "gait.D": 0.002},
           "seed002_biped14_walk": {"gait.step_length": 0.14, "gait.D": 0.0}}


def variants(per_problem: int = 5, seed: int = 2026) -> list[tuple[str, dict[str, Any]]]:
    """``per_problem`` perturbations of each bundled problem: steps, height, friction, weights."""
    rng = np.random.default_rng(seed)
    out = []
    for name, nominal in NOMINAL.items():
        for _ in range(per_problem):
            change: dict[str, Any] = {
                "gait.step_length": round(nominal["gait.step_length"] * rng.uniform(0.8, 1.1), 4),
                "gait.D": round(nominal["gait.D"] * rng.uniform(0.5, 1.5), 5),
                "constraints.friction.mu": round(rng.uniform(0.5, 0.9), 3),
                "objective.zmp_tracking": round(rng.uniform(0.5, 2.0), 3),
            }
            if rng.uniform() < 0.5:  # the term where the vertical end states once differed
                change["objective.ankle_torque"] = round(10.0 ** rng.uniform(-5, -3), 8)
            out.append((name, change))
    return out


VARIANTS = variants()


def _solved(name: str, change: dict[str, Any], backend: str) -> Any:
    problem = load_problem(PROBLEM_DIR / f"{name}.toml",
                           {**TIGHT, **change, "solver.name": backend})
    nlp = build_nlp(problem)
    return nlp, solve(nlp)


def test_there_are_twenty_distinct_variants() -> None:
    assert len(VARIANTS) >= 20
    assert len({(n, tuple(sorted(c.items()))) for n, c in VARIANTS}) == len(VARIANTS)


@pytest.mark.parametrize(("name", "change"), VARIANTS,
                         ids=[f"{n}-{i}" for i, (n, _) in enumerate(VARIANTS)])
def test_both_backends_reach_the_same_optimum(name: str, change: dict[str, Any]) -> None:
    nlp, ipopt = _solved(name, change, "ipopt")
    _, banded = _solved(name, change, "banded")
    assert ipopt.success and banded.success, (ipopt.return_status, banded.return_status)
    assert banded.solver == "banded" and ipopt.solver == "ipopt"
    # Both stop within tol of the optimum; 1e-5 relative leaves room for the two stopping
    # tests' different measures of stationarity (Newton decrement against |grad L|).
    assert banded.objective == pytest.approx(ipopt.objective, rel=1e-5, abs=1e-10)
    layout = nlp.layout
    com_b = layout.stage_matrix(banded.w)[layout.stage["com"]]
    com_i = layout.stage_matrix(ipopt.w)[layout.stage["com"]]
    np.testing.assert_allclose(com_b, com_i, atol=1e-4)


def _finite_json(value: Any, where: str = "report") -> None:
    """Every number in a parsed JSON value is finite (NaN and inf are refused at parsing)."""
    if isinstance(value, dict):
        for key, item in value.items():
            _finite_json(item, f"{where}.{key}")
    elif isinstance(value, list):
        for i, item in enumerate(value):
            _finite_json(item, f"{where}[{i}]")
    elif isinstance(value, float):
        assert math.isfinite(value), where


def _refuse(token: str) -> float:
    raise AssertionError(f"report.json holds {token}")


@pytest.mark.parametrize(("name", "overrides"), INFEASIBLE_VARIANTS,
                         ids=[f"{n}-{i}" for i, (n, _) in enumerate(INFEASIBLE_VARIANTS)])
def test_auto_reports_infeasible_variants_through_the_command(
        name: str, overrides: dict[str, Any], tmp_path: Path) -> None:
    """``optgait solve`` with the default solver: exit 1, ``infeasible``, found by the banded
    backend and confirmed by Ipopt, the family the override targets named, all finite."""
    out = tmp_path / "res"
    sets = [arg for key, value in {"discretisation.dt": INFEASIBLE_DT, **overrides}.items()
            for arg in ("--set", f"{key}={value}")]
    code = main(["solve", str(PROBLEM_DIR / f"{name}.toml"), *sets, "--out", str(out),
                 "--no-figures", "--quiet"])
    report = json.loads((out / "report.json").read_text(encoding="utf-8"),
                        parse_constant=_refuse)
    assert code == 1, report["message"]
    assert report["status"] == "infeasible"
    solver = report["solver"]
    assert solver["requested"] == "auto" and solver["name"] == "banded"
    assert [(a["backend"], a["return_status"]) for a in solver["attempts"]] == [
        ("banded", "Infeasible_Problem_Detected"), ("ipopt", "Infeasible_Problem_Detected")]
    assert solver["fallback"] == ("banded reported the problem infeasible; Ipopt was asked to "
                                  "confirm; it did")
    named = {family for family, row in report["violations"].items() if not row["ok"]}
    assert cause(overrides) in named, (cause(overrides), report["violated"])
    assert any(line.startswith(f"{cause(overrides)} violated by ")
               for line in report["violated"]), report["violated"]
    _finite_json(report)
    assert report["objective"] is not None
    with np.load(out / "solution.npz") as data:
        for key in data.files:
            if data[key].dtype.kind in "fc":
                assert np.all(np.isfinite(data[key])), key


IPOPT_OBJECTIVE_2MS = 0.303403204619783
"""Ipopt's (MUMPS) objective on the seed 002 walk at 2 ms, ``solver.tol = 1e-9``: 165
iterations, 503 s on the 2 shared cores (2026-12-21), too slow to recompute in the suite."""


@pytest.mark.slow
def test_seed002_at_2ms_through_the_augmented_factorisation() -> None:
    """The fine-grid path (jerk rows kept apart, banded LDL^T of the augmented matrix)."""
    # the stored objective predates the swing-reach family (active on this walk)
    problem = load_problem(PROBLEM_DIR / "seed002_biped14_walk.toml",
                           {"discretisation.dt": 0.002, "solver.tol": 1e-9,
                            "solver.name": "banded",
                            "constraints.swing_reach.enabled": False})
    nlp = build_nlp(problem)
    inst = banded._instance(nlp, banded._form(nlp), nlp.w0, None)
    assert inst.problem.stiff.shape[0] == 2  # the augmented form, not the folded one
    res = solve(nlp)
    assert res.success, res.return_status
    assert res.coarse_iterations > 0  # started from the 20 ms solution
    assert res.objective == pytest.approx(IPOPT_OBJECTIVE_2MS, rel=1e-6)
