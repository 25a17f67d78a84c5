"""benchmarks/correction.py runs in smoke mode (the seed 002 walk at 50 ms) in the suite."""

from pathlib import Path

from conftest import run_benchmark_smoke


def test_correction_benchmark_smoke(tmp_path: Path) -> None:
    out = tmp_path / "correction.json"
    stdout, data = run_benchmark_smoke("correction.py", out)
    row = data["rows"][0]
    assert row["problem"] == "seed002_biped14_walk" and row["dt_s"] == 0.05
    assert row["resolves"] == len(row["changes_mm"]) - 1 == len(row["solve_s"]) - 1
    assert row["once_s"] > 0.0 and row["loop_s"] > 0.0
    # the loop brings the whole-body ZMP to the plan; the one-shot distance is its start
    assert row["loop_zmp_distance_mm"] <= row["once_zmp_distance_mm"]
    assert row["changes_mm"][0] == row["once_zmp_distance_mm"]
    assert "re-solves" in stdout
    # each re-solve again from the primal and from the dual start: both at the optimum
    # (banded tol 1e-7, absolute on an objective of 0.2), the dual one kept
    replayed = data["resolves"]
    assert [r["resolve"] for r in replayed] == list(range(1, row["resolves"] + 1))
    for r in replayed:
        assert r["dual_warm_start"] == "kept" and r["optimum_status"] == "Solve_Succeeded"
        assert abs(r["primal_gap"]) < 1e-6 and abs(r["dual_gap"]) < 1e-6
        assert r["dual_iterations"] > 0 and r["primal_iterations"] > 0
    assert "dual start" in stdout
