"""benchmarks/verify.py runs in smoke mode (a 50 ms NLP refined to 10 ms) in the suite."""

from pathlib import Path

from conftest import run_benchmark_smoke


def test_verify_benchmark_smoke(tmp_path: Path) -> None:
    out = tmp_path / "verify.json"
    stdout, data = run_benchmark_smoke("verify.py", out)
    row = data["rows"][0]
    # 16 s at 10 ms: 1601 samples, every stage timed and adding up to no more than the total
    assert row["samples"] == 1601 and row["dt_s"] == 0.01
    stages = row["ik_s"] + row["dynamics_s"] + row["checks_s"]
    assert 0.0 < stages <= row["total_s"] * 1.001
    assert row["verdict"] in ("verified", "not verified")
    assert "us/sample" in stdout


def test_verify_benchmark_loop_smoke(tmp_path: Path) -> None:
    out = tmp_path / "loop.json"
    stdout, data = run_benchmark_smoke("verify.py", out, "--loop")
    row = data["rows"][0]
    # the loop on the 50 ms grid: one verification per iteration, each timed
    assert row["samples"] == 321 and row["nlp_dt_s"] == 0.05
    assert len(row["verify_s"]) == row["resolves"] + 1 == len(row["solver_iterations"])
    assert all(t > 0.0 for t in row["verify_s"])
    assert row["verify_total_s"] == sum(row["verify_s"])
    assert "re-solves" in stdout
