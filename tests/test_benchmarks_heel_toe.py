"""benchmarks/heel_toe.py runs in smoke mode (0.3 and 0.5 m steps at 50 ms) in the suite."""

from pathlib import Path

from conftest import run_benchmark_smoke


def test_heel_toe_benchmark_smoke(tmp_path: Path) -> None:
    out = tmp_path / "heel_toe.json"
    stdout, data = run_benchmark_smoke("heel_toe.py", out)
    assert data["dt_s"] == 0.05 and data["step_lengths_m"] == [0.3, 0.5]
    rows = data["rows"]
    assert [(r["step_length"], r["feet"]) for r in rows] == [
        (0.3, "flat"), (0.3, "rolling"), (0.5, "flat"), (0.5, "rolling")]
    for row in rows:
        assert row["status"] in {"solved", "infeasible", "failed"}
        # a verified walk has its torques; one that is not has none, and says why
        assert (row["ankle_pitch_peak_Nm"] is not None) == row["walks"]
        assert row["walks"] or row["reason"]
    walked = {feet: [r["step_length"] for r in rows if r["feet"] == feet and r["walks"]]
              for feet in ("flat", "rolling")}
    for feet, value in data["longest_walked_m"].items():
        assert value is None or value == max(walked[feet])
    assert "longest step that walks" in stdout
    assert out.with_suffix(".md").read_text().startswith("| step [m] |")
