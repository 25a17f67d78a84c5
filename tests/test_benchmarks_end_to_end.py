"""benchmarks/end_to_end.py runs in smoke mode (the seed 002 walk at 50 ms) in the suite."""

from pathlib import Path

from conftest import run_benchmark_smoke


def test_end_to_end_benchmark_smoke(tmp_path: Path) -> None:
    out = tmp_path / "end_to_end.json"
    stdout, data = run_benchmark_smoke("end_to_end.py", out)
    rows = {r["path"]: r for r in data["rows"]}
    assert set(rows) == {"default (auto)", "ipopt"}
    # The default path is the banded backend; both verify the same walk.
    assert rows["default (auto)"]["backend"] == "banded"
    assert rows["ipopt"]["backend"] == "ipopt"
    for row in rows.values():
        assert row["status"] == "solved" and row["verified"] is True
        m = row["median"]
        stages = (m["startup_s"] + m["build_s"] + m["solve_s"] + m["verify_s"]
                  + m["resolve_s"] + m["write_s"])
        assert 0.0 < stages and m["write_s"] > 0.0 and m["verify_s"] > 0.0
        assert m["other_s"] == m["wall_s"] - stages
        # the correction loop's iterations: one verification each, one re-solve after each
        (run,) = row["runs"]
        assert run["resolves"] >= 1 and run["resolve_s"] > 0.0
        # the command's own CPU time, and with the processes it started
        assert 0.0 < m["cpu_main_s"] <= m["cpu_all_s"]
    assert "x ipopt" in stdout
