"""benchmarks/patterns.py runs in smoke mode and reports every method with its ratio."""

from pathlib import Path

from conftest import run_benchmark_smoke


def test_patterns_benchmark_smoke(tmp_path: Path) -> None:
    out = tmp_path / "patterns.json"
    stdout, data = run_benchmark_smoke("patterns.py", out)
    assert data["smoke"] is True
    rows = {r["method"]: r for r in data["rows"]}
    assert set(rows) == {"fft_setup", "fft_iteration", "fft_total", "preview_gains",
                         "preview_run", "preview_total", "nlp", "nlp_ipopt"}
    # The banded backend (nlp) and Ipopt solve one NLP.
    assert rows["nlp_ipopt"]["status"] == "solved"
    assert abs(rows["nlp"]["zmp_margin_m"] - rows["nlp_ipopt"]["zmp_margin_m"]) < 1e-5
    assert rows["fft_iteration"]["converged"] and rows["fft_iteration"]["iterations"] >= 2
    assert rows["fft_iteration"]["max_zmp_error_m"] <= 1e-4
    assert rows["nlp"]["status"] == "solved"
    assert all(r["time_s"] > 0.0 for r in rows.values())
    # The ratios are the times over the NLP's, which has ratio 1 to itself.
    nlp = rows["nlp"]["time_s"]
    for r in rows.values():
        assert abs(r["ratio_to_nlp_50ms"] - r["time_s"] / nlp) < 1e-12
    assert rows["fft_total"]["time_s"] == rows["fft_setup"]["time_s"] + \
        rows["fft_iteration"]["time_s"]
    assert "| method |" in stdout and "fft_iteration" in stdout
