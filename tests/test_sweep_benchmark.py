"""``benchmarks/sweep.py --smoke`` runs and reports every comparison it promises."""

from pathlib import Path

from conftest import run_benchmark_smoke


def test_sweep_benchmark_smoke(tmp_path: Path) -> None:
    out = tmp_path / "sweep.json"
    stdout, data = run_benchmark_smoke("sweep.py", out)
    for key in ("local_1", "local_2", "dask_2", "warm_2", "verified_2", "ipopt_verified_2"):
        assert data[key]["points"] == 6 and data[key]["solved"] == 6, key
        assert 0.0 < data[key]["overhead_in_worker"] < 1.0
    # One solver per worker process: the cache is reused across the points of a structure.
    assert data["local_1"]["solver_builds"] == 1
    assert data["local_2"]["solver_builds"] <= 2 and data["dask_2"]["solver_builds"] <= 2
    assert data["same_statuses"] == {"dask_vs_local": True, "warm_vs_cold": True,
                                     "default_vs_ipopt": True}
    assert data["default_over_ipopt_points_per_s"] > 0
    cached = data["cached_vs_rebuilt"]
    assert cached["cached_setup_s"] == 0.0 and cached["rebuilt_setup_s"] > 0.0
    for key in ("speed_up_1_to_2", "dask_over_local"):
        assert data[key] > 0
    assert "speed-up 1 -> 2 workers" in stdout
