"""The benchmark scripts run in smoke mode (coarse grids, seconds) as part of the suite."""

from typing import Any


def test_nlp_scaling_smoke(nlp_scaling_smoke: tuple[str, Any]) -> None:
    stdout, data = nlp_scaling_smoke
    # the rows of the plain smoke run (the fixture's run adds fatrop, free-height and
    # compiled rows on its first grid: tests/test_benchmarks_scaling.py reads those)
    rows = [r for r in data["rows"] if r["variant"] == "prescribed height" and not r["jit"]]
    assert all(r["status"] == "Solve_Succeeded" for r in data["rows"])
    ipopt = [r for r in rows if r["solver"] == "ipopt"]
    assert {r["assembled_derivatives"] for r in ipopt} == {True, False}
    # Both derivative paths solve the same NLP: same iteration counts on the same grid.
    for dt in {r["dt_s"] for r in ipopt}:
        its = {r["iterations"] for r in ipopt if r["dt_s"] == dt}
        assert len(its) == 1, f"dt={dt}: iterations differ between derivative paths: {its}"
    # The banded backend solves the same NLP: the same optimum, on every grid.
    for dt in {r["dt_s"] for r in rows}:
        values = [r["objective"] for r in rows if r["dt_s"] == dt]
        assert max(values) - min(values) <= 1e-5 * max(values), (dt, values)
        assert any(r["solver"] == "banded" for r in rows if r["dt_s"] == dt)
    assert "nodes" in stdout
