"""The sweep database: WAL mode, one row per point, refusal of another sweep, --new."""

from __future__ import annotations

import math
import sqlite3
from pathlib import Path

import pytest

from optgait.sweep.api import load_results, plan_from
from optgait.sweep.errors import SweepError
from optgait.sweep.store import Identity, Store, read_meta, read_rows


def identity(coarse, overrides=None, grid=("gait.D=0,0.01",), verify=False) -> Identity:
    problem = coarse("seed001_human_like", overrides)
    return Identity(problem.to_dict(), plan_from(list(grid)).to_dict(), {"verify": verify})


def row(point: int, **values) -> dict:
    return {"point": point, "params": {"gait.D": 0.01 * point}, "status": "solved",
            "objective": 1.5, "iterations": 9, **values}


def test_rows_round_trip_in_wal_mode(tmp_path: Path, coarse) -> None:
    db = tmp_path / "a" / "sweep.sqlite"
    with Store(db, identity(coarse)) as store:
        store.write(row(1, zmp_min_margin_m=0.02, verdict="verified"))
        store.write({"point": 0, "params": {"gait.D": 0.0}, "status": "failed",
                     "error": "boom", "objective": math.nan})
        assert store.done() == {0, 1}
        conn = sqlite3.connect(db)  # WAL while the sweep writes ...
        assert conn.execute("PRAGMA journal_mode").fetchone()[0] == "wal"
        conn.close()
    conn = sqlite3.connect(db)  # ... and one plain file once closed
    assert conn.execute("PRAGMA journal_mode").fetchone()[0] == "delete"
    conn.close()
    rows = read_rows(db)
    assert [r["point"] for r in rows] == [0, 1]
    assert rows[0]["objective"] is None and rows[0]["error"] == "boom"  # NaN stored as NULL
    assert rows[1]["params"] == {"gait.D": 0.01} and rows[1]["zmp_min_margin_m"] == 0.02
    frame = load_results(db)
    assert list(frame["gait.D"]) == [0.0, 0.01]
    assert list(frame["feasible"]) == [False, True]
    meta = read_meta(db)
    assert meta["points_planned"] == "2" and meta["settings"] == {"verify": False}


def test_a_point_is_never_stored_twice(tmp_path: Path, coarse) -> None:
    with Store(tmp_path / "s.sqlite", identity(coarse)) as store:
        store.write(row(0))
        with pytest.raises(sqlite3.IntegrityError):
            store.write(row(0, objective=2.0))
        with pytest.raises(ValueError, match="status must be one of"):
            store.write(row(1, status="maybe"))
        with pytest.raises(ValueError, match="unknown columns"):
            store.write(row(1, colour="red"))
    rows = read_rows(tmp_path / "s.sqlite")
    assert len(rows) == 1 and rows[0]["objective"] == 1.5


def test_resuming_the_same_sweep_keeps_its_rows(tmp_path: Path, coarse) -> None:
    db = tmp_path / "s.sqlite"
    with Store(db, identity(coarse)) as store:
        store.write(row(0))
    with Store(db, identity(coarse)) as store:
        assert store.done() == {0}


def test_another_problem_is_refused_naming_the_field(tmp_path: Path, coarse) -> None:
    db = tmp_path / "s.sqlite"
    with Store(db, identity(coarse)) as store:
        store.write(row(0))
    with pytest.raises(SweepError, match=r"another problem \(differs in gait\.step_length\)"
                       r".*--new"):
        Store(db, identity(coarse, {"gait.step_length": 0.3}))
    with pytest.raises(SweepError, match="another plan"):
        Store(db, identity(coarse, grid=("gait.D=0,0.02",)))
    with pytest.raises(SweepError, match=r"other settings .*verify"):
        Store(db, identity(coarse, verify=True))
    assert [r["point"] for r in read_rows(db)] == [0]  # refusals leave the rows alone


def test_new_discards_the_old_sweep(tmp_path: Path, coarse) -> None:
    db = tmp_path / "s.sqlite"
    with Store(db, identity(coarse)) as store:
        store.write(row(0))
    with Store(db, identity(coarse, {"gait.step_length": 0.3}), new=True) as store:
        assert store.done() == set()
    assert read_meta(db)["problem"]["gait"]["step_length"] == 0.3


def test_files_that_are_not_sweep_databases(tmp_path: Path, coarse) -> None:
    other = tmp_path / "other.sqlite"
    conn = sqlite3.connect(other)
    conn.execute("CREATE TABLE t (x)")
    conn.commit()
    conn.close()
    with pytest.raises(SweepError, match="not a sweep database"):
        Store(other, identity(coarse))
    text = tmp_path / "notes.sqlite"
    text.write_text("not a database at all, just some text that is long enough " * 20)
    with pytest.raises(SweepError, match="not a sweep database"):
        Store(text, identity(coarse))
    with pytest.raises(SweepError, match="no such sweep database"):
        load_results(tmp_path / "missing.sqlite")
    with pytest.raises(SweepError, match="is a directory"):
        Store(tmp_path, identity(coarse))
