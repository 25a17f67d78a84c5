"""benchmarks/figures.py runs in smoke mode (the seed 002 walk at 50 ms, one round)."""

from pathlib import Path

from conftest import run_benchmark_smoke

from optgait.plot import FIGURES
from optgait.plot.wholebody import FIGURES as WHOLEBODY_FIGURES


def test_figures_benchmark_smoke(tmp_path: Path) -> None:
    out = tmp_path / "figures.json"
    stdout, data = run_benchmark_smoke("figures.py", out)
    (row,) = data["rows"]
    assert row["problem"] == "seed002_biped14_walk" and row["samples"] == 321
    names = set(FIGURES) | {f"wholebody/{name}" for name in WHOLEBODY_FIGURES}
    assert set(row["new"]) == names
    assert all(seconds > 0.0 for seconds in row["new"].values())
    # the round's total is the sum of its figures (one round: the medians are the values)
    assert abs(row["new_total_s"] - sum(row["new"].values())) < 1e-9
    assert set(row["blank"]) == names and row["blank_make_cpu_s"] > 0.0  # into blanks
    assert abs(row["blank_total_s"] - sum(row["blank"].values())) < 1e-9
    # into blanks with the figure server's texts kept; what learning them cost
    assert set(row["served"]) == set(row["served_cpu"]) == names
    assert abs(row["served_cpu_total_s"] - sum(row["served_cpu"].values())) < 1e-9
    assert row["learn_cpu_s"] > 0.0 and row["learned_texts"] > 400
    if data["baseline"] is not None:  # a checkout with its git history: the older path too
        assert set(row["old"]) == names and row["old_total_s"] > 0.0
    cold = row["new_cold"]  # a fresh interpreter: import, then every figure once
    assert cold["import_s"] > 0.0 and cold["draw_s"] > 0.0
    assert abs(cold["total_s"] - cold["import_s"] - cold["draw_s"]) < 1e-9
    assert row["workers_s"] > 0.0  # the figure server of optgait solve, warmed up
    assert "figures new" in stdout and "fresh interpreter, new: import" in stdout
    assert "figure server of optgait solve" in stdout
    assert "into blanks with the server's texts" in stdout
