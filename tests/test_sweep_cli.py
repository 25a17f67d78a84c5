"""``optgait sweep`` as a real subprocess: SIGKILL and Ctrl-C mid-run, resumption, refusals."""

from __future__ import annotations

import re
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import pytest

from optgait.cli import main
from optgait.pipeline import run
from optgait.problem import load_problem
from optgait.sweep import load_results
from optgait.sweep.api import plan_from

ROOT = Path(__file__).resolve().parent.parent
PROBLEM = ROOT / "problems" / "seed001_human_like.toml"
GRID = ["gait.step_length=0.1:0.4:8", "gait.D=0:0.03:8"]
"""64 points, so that a signal sent once a few rows are stored lands before the sweep ends:
16 points on a 100 ms grid took 0.3 s, and the sweep could end first."""
TOTAL = 64
DT = 0.05
"""The grid [s]: about 1.2 s for the 64 points on two workers."""


def command(db: Path, *extra: str, grid: list[str] = GRID) -> list[str]:
    args = [sys.executable, "-m", "optgait.cli", "sweep", str(PROBLEM), "--set",
            f"discretisation.dt={DT}", "--db", str(db), "--no-verify", "--workers", "2"]
    for spec in grid:
        args += ["--grid", spec]
    return args + list(extra)


def stored(db: Path) -> int:
    try:
        conn = sqlite3.connect(f"file:{db}?mode=ro", uri=True, timeout=5.0)
        try:
            return int(conn.execute("SELECT count(*) FROM points").fetchone()[0])
        finally:
            conn.close()
    except sqlite3.Error:  # not created yet
        return 0


def start_and_wait_for_rows(db: Path, rows: int) -> subprocess.Popen[str]:
    proc = subprocess.Popen(command(db), stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)
    deadline = time.monotonic() + 120
    while stored(db) < rows:
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() < deadline, "no rows appeared"
        time.sleep(0.05)
    return proc


def test_killed_and_interrupted_sweeps_resume_to_the_same_rows(tmp_path: Path) -> None:
    db = tmp_path / "sweep.sqlite"
    # 1. SIGKILL (no chance to clean up) once a few rows are stored.
    proc = start_and_wait_for_rows(db, 3)
    proc.kill()
    proc.communicate(timeout=30)
    after_kill = stored(db)
    assert 3 <= after_kill < TOTAL, "the sweep finished before it could be killed"
    # 2. Ctrl-C the resumed sweep: it stops cleanly, keeps its rows and says how to resume.
    proc = start_and_wait_for_rows(db, after_kill + 2)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert "Traceback" not in err
    assert "sweep interrupted" in err and "run the same command again to resume" in err
    after_interrupt = stored(db)
    assert after_interrupt >= after_kill + 2
    # 3. The same command again computes only the missing points.
    done = subprocess.run(command(db, "--quiet"), capture_output=True, text=True, timeout=300,
                          check=False)
    assert done.returncode == 0, done.stderr
    assert f"{after_interrupt} of {TOTAL} points were already stored" in done.stderr
    counts = re.search(r"sweep done: (\d+) solved, (\d+) infeasible, (\d+) failed, (\d+) "
                       r"timeout", done.stderr)
    assert counts is not None, done.stderr
    assert sum(map(int, counts.groups())) == TOTAL - after_interrupt

    conn = sqlite3.connect(db)
    assert conn.execute("PRAGMA integrity_check").fetchone()[0] == "ok"
    conn.close()
    resumed = load_results(db)
    assert list(resumed["point"]) == list(range(TOTAL))  # none lost, none duplicated
    solved = resumed[resumed["status"] == "solved"]
    assert solved[["objective", "iterations", "solve_s", "zmp_min_margin_m"]].notna().all().all()

    # An uninterrupted sweep has the plan's points, each one solved as here.
    plan = plan_from(GRID)
    assert [dict(zip(("gait.step_length", "gait.D"), pair, strict=True))
            for pair in zip(resumed["gait.step_length"], resumed["gait.D"], strict=True)] \
        == list(plan.points)
    for rec in resumed.itertuples(index=False):
        outcome = run(load_problem(PROBLEM, {"discretisation.dt": DT, "gait.step_length": rec[1],
                                             "gait.D": rec[2]}))
        assert rec.status == outcome.status
        assert rec.objective == pytest.approx(outcome.result.objective, rel=1e-6)


def test_another_problem_or_grid_is_refused_unless_new(tmp_path: Path, capsys) -> None:
    db = tmp_path / "small.sqlite"
    grid = ["gait.D=0,0.01"]

    def sweep_cli(*extra: str, grid: list[str] = grid) -> int:
        return main(command(db, "--quiet", "--workers", "1", *extra, grid=grid)[3:])

    assert sweep_cli() == 0
    capsys.readouterr()
    assert sweep_cli(grid=["gait.D=0,0.02"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "another plan" in err and "--new" in err
    assert sweep_cli("--set", "gait.step_width=0.35") == 2
    assert "another problem (differs in gait.step_width)" in capsys.readouterr().err
    assert len(load_results(db)) == 2  # the refusals touched nothing
    assert sweep_cli("--new", grid=["gait.D=0.02"]) == 0
    frame = load_results(db)
    assert list(frame["gait.D"]) == [0.02] and list(frame["status"]) == ["solved"]


def test_bad_grid_is_one_line_and_runs_nothing(tmp_path: Path, capsys) -> None:
    db = tmp_path / "bad.sqlite"
    assert main(command(db, grid=["gait.D=0:0.05:zero"])[3:]) == 2
    err = capsys.readouterr().err
    assert err.startswith("optgait: error: --grid gait.D=0:0.05:zero: COUNT")
    assert err.count("\n") == 1
    assert not db.exists()
    assert main(command(db, "--random", "0", grid=["gait.D=0:0.05"])[3:]) == 2
    assert "at least 1" in capsys.readouterr().err
