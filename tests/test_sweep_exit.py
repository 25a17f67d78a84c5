"""What a finished sweep tells and leaves: exit codes, --help, a clean database, the backend.

Each exit code comes from a real small sweep of the seed 001 walk on a 100 ms grid; 3 (points
lost to faults) is tested with killed processes in ``test_sweep_faults.py``, 130 (Ctrl-C) in
``test_sweep_cli.py``, 2 (bad input) also in ``test_sweep_review.py``.
"""

from __future__ import annotations

import sqlite3
from pathlib import Path

import pytest

from optgait.cli import main
from optgait.sweep import load_results, sweep
from optgait.sweep.codes import ExitCode
from optgait.sweep.store import Identity, Store

ROOT = Path(__file__).resolve().parent.parent
PROBLEM = ROOT / "problems" / "seed001_human_like.toml"
COARSE = {"discretisation.dt": 0.1}


def sweep_args(db: Path, *grid: str, verify: bool = False) -> list[str]:
    args = ["sweep", str(PROBLEM), "--set", "discretisation.dt=0.1", "--db", str(db),
            "--quiet", "--workers", "1", *([] if verify else ["--no-verify"])]
    for spec in grid:
        args += ["--grid", spec]
    return args


def siblings(db: Path) -> list[str]:
    return sorted(p.name for p in db.parent.iterdir() if p.name.startswith(db.name))


def test_help_documents_the_exit_codes_and_the_default_workers(capsys) -> None:
    with pytest.raises(SystemExit) as stop:
        main(["sweep", "--help"])
    assert stop.value.code == 0
    out = capsys.readouterr().out
    assert "default: the number of cores" in out
    codes = out[out.index("exit codes"):]
    for code in ExitCode:
        assert f"\n  {int(code):<4d} " in codes, (code, codes)
    assert "lost to faults" in codes and "verified where verified" in codes


def test_exit_0_all_feasible_1_some_not_and_the_rerun_says_the_same(tmp_path: Path,
                                                                    capsys) -> None:
    good = tmp_path / "good.sqlite"
    assert main(sweep_args(good, "gait.D=0,0.01")) == 0
    assert "sweep done: 2 solved" in capsys.readouterr().err
    # max_iter 2 stops the solver early; takeoff 1.7 s with a 0.4 s landing exceeds the 2 s
    # step. The points' own failures are stored rows, and the code is 1, as solve's.
    bad = tmp_path / "bad.sqlite"
    grid = ("solver.max_iter=2,300", "gait.takeoff=0.5,1.7")
    assert main(sweep_args(bad, *grid)) == 1
    err = capsys.readouterr().err
    assert "1 solved, 0 infeasible, 3 failed" in err
    assert "3 of the 4 points are infeasible, failed, timed out or not verified" in err
    assert list(load_results(bad)["status"]) == ["failed", "failed", "solved", "failed"]
    assert main(sweep_args(bad, *grid)) == 1  # resumed: nothing run, the same answer
    assert "4 of 4 points were already stored" in capsys.readouterr().err
    assert main(sweep_args(good, "gait.D=0,0.01")) == 0  # resumed, nothing run, still 0
    # The oracle: solve says the same of the solver's failure, and refuses the bad takeoff.
    assert main(["solve", str(PROBLEM), "--set", "discretisation.dt=0.1", "--set",
                 "solver.max_iter=2", "--no-verify", "--no-figures", "--quiet", "--out",
                 str(tmp_path / "solve")]) == 1
    assert main(["solve", str(PROBLEM), "--set", "gait.takeoff=1.7", "--out",
                 str(tmp_path / "solve2")]) == 2


def test_a_finished_sweep_leaves_one_file(tmp_path: Path) -> None:
    db = tmp_path / "sweep.sqlite"
    sweep(PROBLEM, {"gait.D": [0.0, 0.01]}, overrides=COARSE, db=db, workers=1, verify=False)
    assert siblings(db) == ["sweep.sqlite"]  # no sweep.sqlite-wal, no sweep.sqlite-shm
    load_results(db)  # a reader of the closed file creates neither
    assert siblings(db) == ["sweep.sqlite"]
    conn = sqlite3.connect(db)
    assert conn.execute("PRAGMA journal_mode").fetchone()[0] == "delete"
    assert conn.execute("PRAGMA integrity_check").fetchone()[0] == "ok"
    conn.close()
    # A resumed sweep (one row lost, as to a kill) writes in WAL mode, and leaves one file.
    conn = sqlite3.connect(db)
    conn.execute("DELETE FROM points WHERE point = 1")
    conn.commit()
    conn.close()
    frame = sweep(PROBLEM, {"gait.D": [0.0, 0.01]}, overrides=COARSE, db=db, workers=1,
                  verify=False)
    assert list(frame["status"]) == ["solved", "solved"]
    assert siblings(db) == ["sweep.sqlite"]


def test_a_store_open_for_writing_is_in_wal_mode(tmp_path: Path, coarse) -> None:
    from optgait.sweep.api import plan_from

    db = tmp_path / "s.sqlite"
    identity = Identity(coarse("seed001_human_like").to_dict(),
                        plan_from(["gait.D=0,0.01"]).to_dict(), {"verify": False})
    with Store(db, identity) as store:
        store.write({"point": 0, "params": {"gait.D": 0.0}, "status": "failed",
                     "error": "boom"})
        other = sqlite3.connect(f"file:{db}?mode=ro", uri=True)
        assert other.execute("PRAGMA journal_mode").fetchone()[0] == "wal"
        assert other.execute("SELECT count(*) FROM points").fetchone()[0] == 1
        other.close()
    assert siblings(db) == ["s.sqlite"]


def test_rows_record_the_backend_that_solved_each_point(tmp_path: Path) -> None:
    frame = sweep(PROBLEM, {"solver.name": ["ipopt", "banded"]}, overrides=COARSE,
                  db=tmp_path / "s.sqlite", workers=1, verify=False)
    assert list(frame["solver"]) == list(frame["solver.name"]) == ["ipopt", "banded"]
    assert (frame["status"] == "solved").all()
    # Two backends, one problem: the objectives agree (both converged to 1e-8 tolerances).
    assert frame["objective"].iloc[0] == pytest.approx(frame["objective"].iloc[1], rel=1e-5)
    failed = sweep(PROBLEM, {"gait.takeoff": [1.7]}, overrides=COARSE,
                   db=tmp_path / "f.sqlite", workers=1, verify=False)
    assert failed["solver"].isna().all()  # never reached a solver (refused by validation)


def test_faults_stored_as_failed_by_an_earlier_release_are_computed_again(tmp_path: Path,
                                                                          capsys) -> None:
    db = tmp_path / "old.sqlite"
    assert main(sweep_args(db, "gait.D=0,0.01,0.02")) == 0
    capsys.readouterr()
    # What releases before the faults table wrote for points whose scheduler or worker died.
    conn = sqlite3.connect(db)
    conn.execute("UPDATE points SET status = 'failed', objective = NULL, error = 'Dask: "
                 "FutureCancelledError: optgait-point-1-7-1 cancelled for reason: "
                 "scheduler-connection-lost.' WHERE point = 1")
    conn.execute("UPDATE points SET status = 'failed', objective = NULL, error = 'the worker "
                 "process died (exit code -9)' WHERE point = 2")
    conn.commit()
    conn.close()
    before = load_results(db).set_index("point")
    assert main(sweep_args(db, "gait.D=0,0.01,0.02")) == 0
    err = capsys.readouterr().err
    assert "sweep done: 2 solved" in err and "1 of 3 points were already stored" in err
    assert "2 points that an earlier release had stored as failed" in err
    after = load_results(db).set_index("point")
    assert (after["status"] == "solved").all()
    assert after.loc[0, "finished_at"] == before.loc[0, "finished_at"]  # left alone
    faults = sqlite3.connect(db).execute("SELECT point FROM faults ORDER BY point").fetchall()
    assert faults == [(1,), (2,)]
