"""``benchmarks/sweep.py --smoke`` runs and reports every comparison it promises."""

from pathlib import Path

from conftest import run_benchmark_smoke


def test_sweep_benchmark_smoke(tmp_path: Path) -> None:
    out = tmp_path / "sweep.json"
    stdout, data = run_benchmark_smoke("sweep.py", out)
    for key in ("local_1", "local_2", "dask_2", "warm_2", "verified_2", "verified_dask_2",
                "ipopt_verified_2", "ipopt_2", "ipopt_dask_2"):
        assert data[key]["points"] == 4 and data[key]["solved"] == 4, key
        assert 0.0 < data[key]["overhead_in_worker"] < 1.0
    # The verified rows ran the whole-body check on every point, on the backend named.
    for key in ("verified_2", "verified_dask_2", "ipopt_verified_2"):
        assert data[key]["verified"] == 4 and data[key]["mean_correction_resolves"] >= 1, key
    assert data["ipopt_verified_2"]["solvers"] == {"ipopt": 4}
    assert data["ipopt_2"]["solvers"] == data["ipopt_dask_2"]["solvers"] == {"ipopt": 4}
    assert set(data["verified_2"]["solvers"]) <= {"banded", "ipopt"}
    # One solver per worker process: the cache is reused across the points of a structure.
    assert data["local_1"]["solver_builds"] == 1
    assert data["local_2"]["solver_builds"] <= 2 and data["dask_2"]["solver_builds"] <= 2
    assert data["same_statuses"] == {"dask_vs_local": True, "warm_vs_cold": True,
                                     "default_vs_ipopt": True}
    assert data["default_over_ipopt_points_per_s"] > 0
    cached = data["cached_vs_rebuilt"]
    assert cached["cached_setup_s"] == 0.0 and cached["rebuilt_setup_s"] > 0.0
    for key in ("speed_up_1_to_2", "dask_over_local", "dask_over_local_unverified",
                "dask_over_local_ipopt"):
        assert data[key] > 0
    for pair in data["dask_vs_local"].values():
        assert pair["rounds"] == 1 and len(pair["dask_over_local_rounds"]) == 1
    assert "speed-up 1 -> 2 workers" in stdout and "Dask / local wall, verified" in stdout
