"""benchmarks/scaling.py in smoke mode: rows, fitted exponents and the figure."""

from pathlib import Path
from typing import Any

import numpy as np
import pytest
from conftest import run_benchmark_smoke, shared_benchmark_smoke

from optgait.problem import load_problem, total_duration

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="session")
def smoke(tmp_path_factory: pytest.TempPathFactory) -> tuple[str, dict, Path]:
    return shared_benchmark_smoke(tmp_path_factory, "scaling.py")


def test_rows_cover_both_sweeps_and_solve(smoke: tuple[str, dict, Path]) -> None:
    _, data, _ = smoke
    rows = data["rows"]
    assert {r["sweep"] for r in rows} == {"steps", "grid"}
    assert all(r["all_solved"] for r in rows), [r["status"] for r in rows]
    # The node count is the motion's duration over the grid, plus one: recomputed from the
    # problem file, not read from the NLP.
    for r in rows:
        problem = load_problem(ROOT / "problems" / "seed002_biped14_walk.toml",
                               {"gait.n_steps": r["n_steps"], "discretisation.dt": r["dt_s"]})
        assert r["nodes"] == round(total_duration(problem) / r["dt_s"]) + 1
        assert r["repeats"] == 1  # smoke: the median of one run is the run
        assert r["total_s"] == pytest.approx(r["build_s"] + r["setup_s"] + r["solve_s"])
        assert r["per_iteration_s"] == pytest.approx(r["solve_s"] / r["iterations"])
    # By default the banded backend and Ipopt both run every point.
    assert {r["solver"] for r in rows} == {"banded", "ipopt"}
    for solver in ("banded", "ipopt"):
        steps = [r for r in rows if r["sweep"] == "steps" and r["solver"] == solver]
        assert sorted(r["n_steps"] for r in steps) == [2, 3, 4]
        assert len({r["dt_s"] for r in steps}) == 1


def test_exponents_are_the_least_squares_slopes(smoke: tuple[str, dict, Path]) -> None:
    _, data, _ = smoke
    rows = data["rows"]
    assert data["fits"]
    for fit in data["fits"]:
        sel = [r for r in rows if r["sweep"] == fit["sweep"] and r["solver"] == fit["solver"]]
        x = np.log([r["nodes"] for r in sel])
        y = np.log([r[fit["quantity"]] for r in sel])
        # Independent oracle: the normal equations of the straight line through the logs.
        design = np.column_stack([x, np.ones_like(x)])
        slope, intercept = np.linalg.lstsq(design, y, rcond=None)[0]
        assert fit["alpha"] == pytest.approx(slope, abs=1e-9)
        assert fit["C_s"] == pytest.approx(np.exp(intercept), rel=1e-9)
        assert fit["points"] == len(sel)


def test_figure_and_printout(smoke: tuple[str, dict, Path]) -> None:
    stdout, data, out = smoke
    figure = out.with_name(data["figure"])
    assert figure.suffix == ".png" and figure.stat().st_size > 10_000
    assert "exponent" in stdout and "nodes" in stdout


def test_fit_needs_two_points(monkeypatch: pytest.MonkeyPatch) -> None:
    import importlib.util

    monkeypatch.syspath_prepend(str(ROOT / "benchmarks"))  # for its ``_common``

    spec = importlib.util.spec_from_file_location("scaling", ROOT / "benchmarks" / "scaling.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    with pytest.raises(ValueError, match="at least two"):
        module.fit_exponent([100], [1.0])
    exact = module.fit_exponent([10, 100, 1000], [2.0 * n**1.5 for n in (10, 100, 1000)])
    assert exact["alpha"] == pytest.approx(1.5) and exact["C_s"] == pytest.approx(2.0)


def test_fatrop_rows_on_the_free_height_variant(tmp_path: Path) -> None:
    _, data = run_benchmark_smoke("scaling.py", tmp_path / "scaling.json",
                                  "--solvers", "ipopt", "fatrop")
    rows = data["rows"]
    fatrop = [r for r in rows if r["solver"] == "fatrop"]
    assert fatrop and all(r["variant"] == "free height" and r["all_solved"] for r in fatrop)
    # Ipopt solves the same variant on the same grids, for comparison.
    same = {(r["sweep"], r["nodes"]) for r in rows
            if r["solver"] == "ipopt" and r["variant"] == "free height"}
    assert {(r["sweep"], r["nodes"]) for r in fatrop} == same
    assert {(f["solver"], f["variant"]) for f in data["fits"]} == {
        ("fatrop", "free height"), ("ipopt", "free height"), ("ipopt", "prescribed height")}


def test_nlp_scaling_fatrop_and_jit_rows(nlp_scaling_smoke: tuple[str, Any]) -> None:
    _, data = nlp_scaling_smoke  # --fatrop-max-nodes 200 --jit-max-nodes 200
    rows = data["rows"]
    fatrop = [r for r in rows if r["solver"] == "fatrop"]
    # Smoke grids are 161 and 321 nodes: fatrop (and its Ipopt companion) on the first only.
    assert [r["nodes"] for r in fatrop] == [161]
    assert fatrop[0]["status"] == "Solve_Succeeded"
    assert fatrop[0]["variant"] == "free height"
    companion = [r for r in rows if r["solver"] == "ipopt" and r["variant"] == "free height"]
    assert [r["nodes"] for r in companion] == [161]
    assert companion[0]["status"] == "Solve_Succeeded"
    # The compiled functions are the same functions: same iterations as the plain row.
    jit = [r for r in rows if r["jit"]]
    assert [r["nodes"] for r in jit] == [161]
    plain = next(r for r in rows if r["nodes"] == 161 and r["solver"] == "ipopt"
                 and r["assembled_derivatives"] and not r["jit"]
                 and r["variant"] == "prescribed height")
    assert jit[0]["iterations"] == plain["iterations"]
    saved = plain["solve_s"] - jit[0]["solve_s"]
    if saved > 0:
        assert jit[0]["jit_break_even_solves"] == pytest.approx(
            (jit[0]["setup_s"] - plain["setup_s"]) / saved)
    else:
        assert jit[0]["jit_break_even_solves"] is None
