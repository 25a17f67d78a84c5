"""benchmarks/free_steps.py in smoke mode (2 sweep points, 3 variants, seed 002 at 100 ms)."""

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
    # free timing too: both solved, every period within its bounds, and the fast point's
    # target reached by quicker steps where the free footholds alone fall short of it
    assert short["timed"]["status"] == "solved" and long_["timed"]["status"] == "solved"
    assert abs(short["timed"]["speed_m_s"] - 0.25) < 2e-3
    assert abs(long_["timed"]["speed_m_s"] - 0.6) < abs(long_["free"]["speed_m_s"] - 0.6)
    for row in rows:
        assert all(0.6 - 1e-8 <= p <= 1.5 + 1e-8 for p in row["timed"]["step_periods_s"])
    assert min(long_["timed"]["step_periods_s"]) < 1.0
    summary = data["sweep"]["summary"]
    assert summary["points"] == 2
    assert summary["free_feasible_where_fixed_is_not"] == 0.5
    assert summary["fixed_feasible"] == 0.5 and summary["free_feasible"] == 1.0
    assert summary["timed_feasible"] == 1.0
    for kind in ("fixed", "free", "timed"):
        assert all(r[kind]["time_s"] > 0.0 for r in rows)
    seed = data["seed002"]
    assert set(seed["status"].values()) == {"solved"}
    assert seed["ratio_free_to_fixed_ipopt"] > 0.0
    # free footholds within 5 cm of the nominal steps cannot do worse than the fixed ones
    assert seed["objective"]["free"] <= seed["objective"]["fixed"] * (1 + 1e-5)
    assert "seed 002 at 100 ms" in stdout
