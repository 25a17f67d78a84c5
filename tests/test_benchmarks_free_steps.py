"""benchmarks/free_steps.py in smoke mode (2 sweep points and seed 002 at 50 ms)."""

from pathlib import Path

from conftest import run_benchmark_smoke


def test_free_steps_benchmark_smoke(tmp_path: Path) -> None:
    out = tmp_path / "free_steps.json"
    stdout, data = run_benchmark_smoke("free_steps.py", out)
    rows = data["sweep"]["rows"]
    assert [(r["step_length_m"], r["step_period_s"]) for r in rows] == [(0.25, 1.0), (0.6, 1.0)]
    short, long_ = rows
    # 0.25 m at 1 s: both walk it; 0.6 m at 1 s is beyond the fixed footholds' reach
    assert short["fixed"]["status"] == "solved" and short["free"]["status"] == "solved"
    assert long_["fixed"]["status"] == "infeasible"
    assert long_["free"]["status"] == "solved"
    assert abs(short["free"]["speed_m_s"] - 0.25) < 2e-3
    # the free point walks slower than asked where the legs cannot go faster
    assert long_["free"]["speed_m_s"] < 0.6
    summary = data["sweep"]["summary"]
    assert summary["points"] == 2
    assert summary["free_feasible_where_fixed_is_not"] == 0.5
    assert summary["fixed_feasible"] == 0.5 and summary["free_feasible"] == 1.0
    for kind in ("fixed", "free"):
        assert all(r[kind]["time_s"] > 0.0 for r in rows)
    seed = data["seed002"]
    assert set(seed["status"].values()) == {"solved"}
    assert seed["ratio_free_to_fixed_ipopt"] > 0.0
    # free footholds within 5 cm of the nominal steps cannot do worse than the fixed ones
    assert seed["objective"]["free"] <= seed["objective"]["fixed"] * (1 + 1e-5)
    assert "seed 002 at 50 ms" in stdout
