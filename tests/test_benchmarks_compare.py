"""benchmarks/compare_planners.py in smoke mode, and its numbers against recomputations."""

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "benchmarks"))

import compare_planners as cp  # noqa: E402

from optgait.check import check  # noqa: E402
from optgait.problem import load_problem  # noqa: E402
from optgait.schedule import build_schedule  # noqa: E402


@pytest.fixture(scope="module")
def smoke(tmp_path_factory: pytest.TempPathFactory) -> tuple[dict, str, Path]:
    out = tmp_path_factory.mktemp("compare")
    proc = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "compare_planners.py"),
                           "--smoke", "--out", str(out)], capture_output=True, text=True,
                          timeout=600, check=False,
                          env={**os.environ, "PYTHONPATH": str(ROOT)})  # this checkout's
    assert proc.returncode == 0, proc.stderr
    return json.loads((out / "compare_planners.json").read_text()), proc.stdout, out


def test_smoke_rows_and_outputs(smoke: tuple[dict, str, Path]) -> None:
    data, stdout, out = smoke
    assert data["smoke"] is True and data["repeats"] == 1
    for case in data["cases"]:  # smoke mode: one timed run, no warm-up
        for row in case["rows"]:
            assert row["first_s"] is None and row["times_s"] == [row["time_s"]]
    names = [c["name"] for c in data["cases"]]
    assert names == [c.name for c in cp.CASES]
    expected_drake = cp.drake_planner() is not None
    assert data["drake"] is expected_drake
    if not expected_drake:
        assert cp.DRAKE_MISSING in stdout and cp.DRAKE_MISSING in data["notes"]
    for case, spec in zip(data["cases"], cp.CASES, strict=True):
        planners = [r["planner"] for r in case["rows"]]
        want = [p for p in spec.planners if p != "drake" or expected_drake]
        assert planners == want
        assert case["nodes"] == build_schedule(load_problem(
            ROOT / "problems" / spec.problem, case["overrides"])).n
        reference = next(r for r in case["rows"] if r["planner"] == cp.REFERENCE)
        assert reference["status"] == "solved" and reference["violated"] == []
        by_name = {r["planner"]: r for r in case["rows"]}
        if "nlp" in by_name:  # Ipopt and the banded backend solve one NLP: same numbers
            ipopt = by_name["nlp"]
            assert ipopt["status"] == "solved" and ipopt["violated"] == []
            for key in ("zmp_margin_point_mass_m", "stability_margin_m"):
                assert abs(ipopt["metrics"][key] - reference["metrics"][key]) < 1e-4, key
        for r in case["rows"]:
            assert r["time_s"] > 0.0
            assert abs(r["ratio"] - r["time_s"] / reference["time_s"]) < 1e-12
            m = r["metrics"]
            assert m["zmp_outside_point_mass_m"] == max(0.0, -m["zmp_margin_point_mass_m"])
    # The FFT row is seed 002's, converged to its tolerance.
    fft = next(r for r in data["cases"][0]["rows"] if r["planner"] == "fft")
    assert fft["status"] == "planned" and "harmonics" in fft["detail"]
    md = (out / "compare_planners.md").read_text()
    assert md.splitlines()[0].startswith("| case | planner |") and md in stdout + "\n"
    assert len([ln for ln in md.splitlines() if ln.startswith("| ")]) == 2 + sum(
        len(c["rows"]) for c in data["cases"])
    png = (out / "compare_planners.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 10_000


def test_stress_cases_separate_the_planners(smoke: tuple[dict, str, Path]) -> None:
    """Where the constraints bind, the NLP keeps them and the closed-form planners do not."""
    data, _, _ = smoke
    cases = {c["name"]: {r["planner"]: r for r in c["rows"]} for c in data["cases"]}
    high = cases["wap2_high_com"]
    assert high["nlp"]["metrics"]["stability_margin_m"] >= -1e-6
    assert high["banded"]["metrics"]["stability_margin_m"] >= -1e-6
    assert high["preview"]["metrics"]["stability_margin_m"] < -0.01
    assert "stability_circle" in high["preview"]["violated"]
    low = cases["wap2_low_mu"]
    # The cone row is |f_t|^2 - mu^2 f_n^2 <= 0 in units of the weight, held to the solver's
    # 1e-7: at mu = 0.08 that allows a usage of 1 + 1e-7 / (2 mu^2) = 1 + 8e-6.
    assert low["nlp"]["metrics"]["friction_usage_point_mass"] <= 1.0 + 1e-5
    assert low["banded"]["metrics"]["friction_usage_point_mass"] <= 1.0 + 1e-5
    assert low["preview"]["metrics"]["friction_usage_point_mass"] > 1.05
    assert "friction" in low["preview"]["violated"]


def test_preview_row_is_the_cart_table() -> None:
    """The preview CoM's point-mass ZMP is its cart-table ZMP, and it tracks the reference."""
    problem = load_problem(ROOT / "problems" / "seed000_wap2_exo.toml")
    sol, status, _ = cp.plan_preview(problem)
    assert status == "planned"
    assert np.allclose(sol.com[:, 2], problem.robot.com_height)
    # cart-table ZMP recomputed from the arrays: p = c - z c'' / g
    p = sol.com[:, :2] - problem.robot.com_height * sol.com_acc[:, :2] / sol.gravity
    assert np.abs(p - sol.zmp).max() < 1e-12
    _, ref, pad = cp.padded_reference(problem)
    assert np.abs(sol.zmp - ref[pad:len(ref) - pad]).max() < 0.01
    # velocity and acceleration are consistent with the jerk held over each node (exact ZOH)
    assert check(sol, problem).families["integrator"].violation < 1e-9


def test_fft_row_is_the_point_masses_com() -> None:
    problem = load_problem(ROOT / "problems" / "seed002_biped14_walk.toml",
                           {"discretisation.dt": 0.02})
    sol, status, _ = cp.plan_fft(problem)
    from optgait.patterns.fft_trunk import plan_trunk, seed002_walk

    walk = seed002_walk(problem, dt=0.02)
    plan = plan_trunk(walk, n_harmonics=len(walk.t) // 2)
    m = walk.layout.masses()
    com = (m[None, :, None] * plan.positions).sum(axis=1) / m.sum()
    assert status == "planned"
    assert np.abs(sol.com[:-1] - com).max() < 1e-12
    # the last node closes the period: the first one shifted by the walk's advance
    assert np.allclose(sol.com[-1], com[0] + [walk.advance, 0.0, 0.0])
    # central-difference velocity integrates back to the positions (trapezoid, O(h^2))
    pos = com[0, 0] + np.concatenate([[0.0], np.cumsum(0.5 * (sol.com_vel[1:, 0]
                                                               + sol.com_vel[:-1, 0]) * 0.02)])
    assert np.abs(pos - sol.com[:, 0]).max() < 2e-3


def test_bad_case_name_is_refused() -> None:
    assert cp.main(["--smoke", "--cases", "nothing_like_this"]) == 2


def test_report_rewrites_only_the_marked_block(smoke: tuple[dict, str, Path],
                                               tmp_path: Path) -> None:
    import report

    _, _, out = smoke
    readme = tmp_path / "README.md"
    before = "# Benchmarks\n\nprose kept\n\n"
    after = "\n\n## later section\n\nkept too\n"
    readme.write_text(before + "<!-- BEGIN compare_planners -->\nold table\n"
                      "<!-- END compare_planners -->" + after)
    argv = ["--readme", str(readme), "--results", str(out)]
    assert report.main([*argv, "--check"]) == 1
    assert report.main(argv) == 0
    text = readme.read_text()
    assert text.startswith(before) and text.endswith(after) and "old table" not in text
    inner = text[len(before):-len(after)]
    data = json.loads((out / "compare_planners.json").read_text())
    assert cp.markdown(data) in inner
    assert f"measured {data['date']} (smoke mode" in inner and "CPUs" in inner
    assert report.main([*argv, "--check"]) == 0  # idempotent
    # a results directory without the JSON leaves the block alone
    assert report.main(["--readme", str(readme), "--results", str(tmp_path / "none")]) == 0
    assert readme.read_text() == text


def test_readme_has_the_markers_once() -> None:
    text = (ROOT / "benchmarks" / "README.md").read_text()
    assert text.count("<!-- BEGIN compare_planners -->") == 1
    assert text.count("<!-- END compare_planners -->") == 1
    assert text.index("<!-- BEGIN compare_planners -->") < text.index(
        "<!-- END compare_planners -->")


def test_make_bench_runs_every_benchmark_then_the_report() -> None:
    proc = subprocess.run(["make", "-n", "-W", "pyproject.toml", "-o", ".venv/.installed",
                           "bench"], cwd=ROOT, capture_output=True, text=True, check=True)
    lines = [ln for ln in proc.stdout.splitlines() if "benchmarks/" in ln]
    scripts = sorted(p.stem for p in (ROOT / "benchmarks").glob("*.py")
                     if p.stem != "report" and not p.stem.startswith("_"))  # _common: a module
    for name in {*scripts, "scaling"}:
        assert any(f"benchmarks/{name}.py" in ln for ln in lines), name
    guarded = next(ln for ln in lines if "benchmarks/scaling.py" in ln)
    assert "test -f benchmarks/scaling.py" in guarded
    assert lines[-1].endswith("benchmarks/report.py")
    assert not any("--smoke" in ln for ln in lines)


@pytest.mark.skipif(cp.drake_planner() is None, reason="pydrake not installed (bench extra)")
def test_drake_row_tracks_the_reference_with_lipm_dynamics() -> None:
    problem = load_problem(ROOT / "problems" / "seed000_wap2_exo.toml")
    sol, status, detail = cp.plan_drake(problem, cp.drake_planner())
    assert status == "planned" and f"R = {cp.DRAKE_R:g}" in detail
    h = problem.discretisation.dt
    # Drake's velocity and acceleration agree with central differences of its CoM
    vel_fd = (sol.com[2:, :2] - sol.com[:-2, :2]) / (2 * h)
    acc_fd = (sol.com[2:, :2] - 2 * sol.com[1:-1, :2] + sol.com[:-2, :2]) / h**2
    assert np.abs(vel_fd - sol.com_vel[1:-1, :2]).max() < 1e-3
    assert np.abs(acc_fd - sol.com_acc[1:-1, :2]).max() < 0.05
    # its ZMP follows the reference it was given to within a few millimetres
    _, ref, pad = cp.padded_reference(problem)
    assert np.abs(sol.zmp - ref[pad:len(ref) - pad]).max() < 0.005
