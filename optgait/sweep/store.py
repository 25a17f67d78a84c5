"""The sweep database: one SQLite row per finished point, safe to kill and resume.

While a sweep runs the file is in WAL mode with ``synchronous = FULL``: each row is one
transaction, committed as its point finishes, so a sweep killed at any moment (Ctrl-C,
SIGKILL, power loss) keeps every committed row whole and loses at most the points that were
running. Closing checkpoints the log and returns the file to the rollback-journal mode, so a
finished sweep is one file (no ``-wal``, ``-shm``), which readers open without creating either.
The point number is the primary key, so a point can never be stored twice. A ``meta`` table
holds the resolved problem, the plan and their SHA-256 digests; reopening the file for a
different problem or plan is refused unless the caller starts anew.

A row is a point's result. A point lost to its infrastructure (its worker process, Dask worker
or scheduler died, a connection was lost) has no row, so the next run computes it; each such
loss is logged in the ``faults`` table (point, reason, worker, time), which the rows never read.
"""

from __future__ import annotations

import json
import math
import os
import sqlite3
import time
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from optgait import __version__
from optgait.io import nearest_existing, probe_folder
from optgait.sweep.errors import SweepError
from optgait.sweep.plan import digest

STATUSES = ("solved", "infeasible", "failed", "timeout")
VERDICTS = ("verified", "not verified")
"""Whole-body verdicts of a solved, verified point (``verdict`` is NULL when not verified)."""

FIGURES: tuple[tuple[str, str, str], ...] = (
    ("objective", "REAL", "objective value at the solution"),
    ("iterations", "INTEGER", "solver iterations"),
    ("solve_s", "REAL", "time inside the solver [s]"),
    ("build_s", "REAL", "NLP build plus solver creation [s]"),
    ("setup_s", "REAL", "solver creation alone (0 s when the worker's cache had it) [s]"),
    ("point_s", "REAL", "wall time of the whole point in its worker [s]"),
    ("zmp_min_margin_m", "REAL", "smallest ZMP distance inside the support polygon [m]"),
    ("friction_max_usage", "REAL", "largest |F_t| / (mu F_n)"),
    ("stability_min_margin_m", "REAL", "smallest stance-hip margin to the annulus [m]"),
    ("torque_max_Nm", "REAL", "largest whole-body joint torque [N m]"),
)
"""Numeric key figures of a point: column name, SQL type, meaning."""

COLUMNS: tuple[tuple[str, str], ...] = (
    ("point", "INTEGER PRIMARY KEY"),
    ("params", "TEXT NOT NULL"),
    ("status", "TEXT NOT NULL CHECK (status IN ('solved', 'infeasible', 'failed', 'timeout'))"),
    *((name, kind) for name, kind, _ in FIGURES),
    ("verdict", "TEXT"),
    ("reasons", "TEXT"),
    ("return_status", "TEXT"),
    ("solver", "TEXT"),
    ("error", "TEXT"),
    ("warm_from", "INTEGER"),
    ("worker", "TEXT"),
    ("finished_at", "REAL"),
)
"""Columns of the ``points`` table (``params``: JSON object key -> value; ``reasons``: why
the whole-body verification said ``not verified``, a JSON array of one sentence per reason;
``solver``: the backend that produced the result, ``SolverResult.solver``: ipopt, banded,
fatrop; NULL for a point that never reached a solver; ``error``: why a point failed, or why its
verification could not run)."""
ADDED = ("reasons", "solver")
"""Columns added since the first release: a database without them gets them on opening
(NULL in its old rows) and reads back with them empty."""

NAMES = tuple(name for name, _ in COLUMNS)

FAULTS_TABLE = ("CREATE TABLE IF NOT EXISTS faults (id INTEGER PRIMARY KEY, point INTEGER NOT "
                "NULL, error TEXT NOT NULL, worker TEXT, at REAL NOT NULL)")
"""One row per point lost to a fault of its infrastructure (never a result)."""
LEGACY_FAULTS = "status = 'failed' AND (error LIKE 'Dask: %' OR error LIKE " \
    "'the worker process died%')"
"""Rows that releases before the ``faults`` table stored as ``failed`` for a point lost to its
infrastructure (every exception of a Dask future, a dead local worker): not results, so they
move to ``faults`` when the file is opened, and the run computes those points."""


@dataclass(frozen=True)
class Identity:
    """What a database is a sweep of."""

    problem: dict[str, Any]
    """The resolved base problem (``GaitProblem.to_dict()``)."""
    plan: dict[str, Any]
    """The plan (``Plan.to_dict()``)."""
    settings: dict[str, Any]
    """Options that change what a row means (e.g. whether points are verified)."""

    def digests(self) -> dict[str, str]:
        """SHA-256 digests of the three parts."""
        return {"problem_sha256": digest(self.problem), "plan_sha256": digest(self.plan),
                "settings_sha256": digest(self.settings)}


def _differences(old: Any, new: Any, prefix: str = "") -> list[str]:
    """Dotted keys whose values differ between two nested dictionaries."""
    if isinstance(old, dict) and isinstance(new, dict):
        out: list[str] = []
        for key in sorted(set(old) | set(new)):
            out += _differences(old.get(key), new.get(key), f"{prefix}{key}.")
        return out
    return [] if old == new else [prefix.rstrip(".") or "(value)"]


class Store:
    """An open sweep database (one per process; only the sweep's client writes)."""

    def __init__(self, path: str | Path, identity: Identity, new: bool = False) -> None:
        """Open or create ``path`` for the sweep ``identity``.

        Args:
            path: The SQLite file (its directory is created).
            identity: The problem, plan and settings of this sweep.
            new: Delete an existing database first instead of resuming it.

        Raises:
            SweepError: The file holds another sweep (and ``new`` is false), or is not a
                sweep database.

        """
        self.path = Path(path)
        self.reclaimed = 0
        """Rows of earlier releases that recorded a fault as ``failed`` (moved to ``faults``)."""
        if self.path.exists() and self.path.is_dir():
            raise SweepError(f"{self.path}: is a directory, not a database file")
        _writable(self.path)
        if new:
            for suffix in ("", "-wal", "-shm", "-journal"):
                Path(f"{self.path}{suffix}").unlink(missing_ok=True)
        existed = self.path.exists()
        try:
            self._conn = sqlite3.connect(self.path, timeout=30.0, isolation_level=None)
            self._conn.execute("PRAGMA journal_mode = WAL")
            self._conn.execute("PRAGMA synchronous = FULL")
            self._setup(identity)
        except sqlite3.OperationalError as exc:
            if not existed:  # e.g. a read-only file system: leave nothing behind
                for suffix in ("", "-wal", "-shm", "-journal"):
                    Path(f"{self.path}{suffix}").unlink(missing_ok=True)
                raise SweepError(f"{self.path}: cannot create the database ({exc})") from None
            raise SweepError(f"{self.path}: cannot open the database ({exc})") from None
        except sqlite3.DatabaseError as exc:
            raise SweepError(f"{self.path}: not a sweep database ({exc})") from None

    def _setup(self, identity: Identity) -> None:
        conn = self._conn
        tables = {row[0] for row in conn.execute("SELECT name FROM sqlite_master "
                                                 "WHERE type = 'table'")}
        wanted = identity.digests()
        if "meta" in tables:
            meta = dict(conn.execute("SELECT key, value FROM meta"))
            self._refuse_other(meta, identity, wanted)
            have = {row[1] for row in conn.execute("PRAGMA table_info(points)")}
            for name in ADDED:
                if name not in have:
                    conn.execute(f"ALTER TABLE points ADD COLUMN {name} "
                                 f"{dict(COLUMNS)[name]}")
            conn.execute(FAULTS_TABLE)
            with self._conn_tx():
                self.reclaimed = conn.execute(
                    "INSERT INTO faults (point, error, worker, at) SELECT point, error, worker, "
                    f"coalesce(finished_at, 0) FROM points WHERE {LEGACY_FAULTS}").rowcount
                conn.execute(f"DELETE FROM points WHERE {LEGACY_FAULTS}")
            return
        if tables:
            raise SweepError(f"{self.path}: an SQLite file that is not a sweep database "
                             f"(tables {', '.join(sorted(tables))}); give another --db")
        columns = ",\n  ".join(f"{name} {kind}" for name, kind in COLUMNS)
        conn.execute("BEGIN IMMEDIATE")
        try:
            conn.execute("CREATE TABLE meta (key TEXT PRIMARY KEY, value TEXT NOT NULL)")
            conn.execute(f"CREATE TABLE points (\n  {columns}\n)")
            conn.execute(FAULTS_TABLE)
            meta_rows = {**wanted, "problem": json.dumps(identity.problem, sort_keys=True),
                         "plan": json.dumps(identity.plan, sort_keys=True),
                         "settings": json.dumps(identity.settings, sort_keys=True),
                         "points_planned": str(len(identity.plan["points"])),
                         "created_at": str(time.time()), "optgait_version": __version__}
            conn.executemany("INSERT INTO meta VALUES (?, ?)", meta_rows.items())
            conn.execute("COMMIT")
        except BaseException:
            conn.execute("ROLLBACK")
            raise

    def _refuse_other(self, meta: dict[str, str], identity: Identity,
                      wanted: dict[str, str]) -> None:
        hint = "use --new to discard its rows and start again, or give another --db"
        if meta.get("problem_sha256") != wanted["problem_sha256"]:
            try:
                fields = _differences(json.loads(meta.get("problem", "{}")), identity.problem)
            except ValueError:
                fields = []
            what = f" (differs in {', '.join(fields[:6])}{', ...' if len(fields) > 6 else ''})" \
                if fields else ""
            raise SweepError(f"{self.path}: holds a sweep of another problem{what}; {hint}")
        if meta.get("plan_sha256") != wanted["plan_sha256"]:
            raise SweepError(f"{self.path}: holds a sweep with another plan (grid, random or "
                             f"Latin-hypercube points); {hint}")
        if meta.get("settings_sha256") != wanted["settings_sha256"]:
            try:
                fields = _differences(json.loads(meta.get("settings", "{}")),
                                      identity.settings)
            except ValueError:
                fields = []
            raise SweepError(f"{self.path}: holds a sweep made with other settings "
                             f"({', '.join(fields) or 'settings'}); {hint}")

    def done(self) -> set[int]:
        """Numbers of the points that have a row."""
        return {row[0] for row in self._conn.execute("SELECT point FROM points")}

    def outcomes(self) -> dict[int, tuple[str, str | None]]:
        """Point number -> (status, verdict) of every stored row."""
        return {point: (status, verdict) for point, status, verdict in
                self._conn.execute("SELECT point, status, verdict FROM points")}

    def record_fault(self, point: int, error: str, worker: str | None = None) -> None:
        """Log that ``point`` was lost to a fault of its infrastructure (it stays unstored)."""
        with self._conn_tx():
            self._conn.execute("INSERT INTO faults (point, error, worker, at) "
                               "VALUES (?, ?, ?, ?)", (point, error, worker, time.time()))

    def write(self, row: dict[str, Any]) -> None:
        """Store one finished point in its own transaction.

        Raises:
            ValueError: ``row`` has an unknown column or status.
            sqlite3.IntegrityError: The point already has a row.

        """
        unknown = set(row) - set(NAMES)
        if unknown:
            raise ValueError(f"unknown columns {sorted(unknown)}")
        if row.get("status") not in STATUSES:
            raise ValueError(f"status must be one of {', '.join(STATUSES)}, got "
                             f"{row.get('status')!r}")
        values = {name: _sql(row.get(name)) for name in NAMES}
        if isinstance(row.get("params"), dict):
            values["params"] = json.dumps(row["params"], sort_keys=True)
        values["finished_at"] = values["finished_at"] or time.time()
        marks = ", ".join("?" for _ in NAMES)
        with self._conn_tx():
            self._conn.execute(f"INSERT INTO points ({', '.join(NAMES)}) VALUES ({marks})",
                               [values[name] for name in NAMES])

    def write_many(self, rows: Iterable[dict[str, Any]]) -> None:
        """Store several rows, each in its own transaction."""
        for row in rows:
            self.write(row)

    def _conn_tx(self) -> _Transaction:
        return _Transaction(self._conn)

    def close(self) -> None:
        """Checkpoint the log into the file, leave WAL mode, and close.

        Committed rows are on disk already; this only removes the ``-wal`` and ``-shm`` files.
        While another process reads the file (e.g. ``sweep-report`` during the run) SQLite
        cannot leave WAL mode: the file then stays in WAL mode, which is just as safe.
        """
        try:
            self._conn.execute("PRAGMA wal_checkpoint(TRUNCATE)")
            self._conn.execute("PRAGMA journal_mode = DELETE")
        except sqlite3.OperationalError:  # busy: another connection has the file open
            pass
        finally:
            self._conn.close()

    def __enter__(self) -> Store:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class _Transaction:
    """``BEGIN IMMEDIATE`` ... ``COMMIT`` (``ROLLBACK`` on any exception)."""

    def __init__(self, conn: sqlite3.Connection) -> None:
        self.conn = conn

    def __enter__(self) -> None:
        self.conn.execute("BEGIN IMMEDIATE")

    def __exit__(self, kind: object, *rest: object) -> None:
        self.conn.execute("COMMIT" if kind is None else "ROLLBACK")


def check_writable(path: str | Path, what: str = "", directory: bool = False) -> None:
    """Refuse, before anything is created, a file (or ``directory``) that cannot be made.

    The nearest existing ancestor must be a directory this process may write in; an
    existing ``path`` must be of the right kind (and a file writable).

    Raises:
        SweepError: One line naming ``what`` (e.g. ``--csv``) and ``path``, and why.

    """
    path = Path(path)
    head = f"{what} {path}" if what else str(path)
    if path.exists():
        if directory and not path.is_dir():
            raise SweepError(f"{head}: exists and is not a directory")
        if not directory and path.is_dir():
            raise SweepError(f"{head}: is a directory, not a file")
    existing = path if directory and path.is_dir() else nearest_existing(path.parent)
    if not existing.is_dir():
        raise SweepError(f"{head}: cannot be created ({existing} is not a directory)")
    try:
        probe_folder(existing)
    except OSError as exc:
        raise SweepError(f"{head}: cannot be created (cannot write in {existing}: "
                         f"{exc.strerror or type(exc).__name__})") from None
    if path.is_file() and not os.access(path, os.W_OK):
        raise SweepError(f"{head}: cannot be written (permission denied)")


def _writable(path: Path) -> None:
    """:func:`check_writable` for a database, then its directory made.

    SQLite writes the file and, in WAL mode, its ``-wal`` and ``-shm`` siblings.
    """
    check_writable(path, "--db")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise SweepError(f"--db {path}: cannot create its directory "
                         f"({exc.strerror or exc})") from None


def _sql(value: Any) -> Any:
    """A value SQLite stores as is: NumPy scalars unwrapped, non-finite floats as NULL."""
    if hasattr(value, "item") and not isinstance(value, (str, bytes)):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def read_meta(path: str | Path) -> dict[str, Any]:
    """The ``meta`` table of a sweep database, JSON fields decoded."""
    with _read_only(path) as conn:
        meta: dict[str, Any] = dict(conn.execute("SELECT key, value FROM meta"))
    for key in ("problem", "plan", "settings"):
        if key in meta:
            meta[key] = json.loads(meta[key])
    return meta


class _read_only:
    """``with _read_only(path) as conn``: a read-only connection to a sweep database."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        if not self.path.is_file():
            raise SweepError(f"{self.path}: no such sweep database")

    def __enter__(self) -> sqlite3.Connection:
        try:
            self.conn = sqlite3.connect(f"file:{self.path}?mode=ro", uri=True, timeout=30.0)
            self.conn.execute("SELECT 1 FROM points LIMIT 1")
            self.conn.execute("SELECT 1 FROM meta LIMIT 1")
        except sqlite3.DatabaseError as exc:
            raise SweepError(f"{self.path}: not a sweep database ({exc})") from None
        return self.conn

    def __exit__(self, *exc: object) -> None:
        self.conn.close()


def read_rows(path: str | Path) -> list[dict[str, Any]]:
    """Every stored point as a dictionary (``params`` decoded), in point order."""
    with _read_only(path) as conn:
        have = {row[1] for row in conn.execute("PRAGMA table_info(points)")}
        names = [name for name in NAMES if name in have]
        cursor = conn.execute(f"SELECT {', '.join(names)} FROM points ORDER BY point")
        rows = [{**dict.fromkeys(NAMES), **dict(zip(names, values, strict=True))}
                for values in cursor]
    for row in rows:
        row["params"] = json.loads(row["params"])
    return rows


def read_faults(path: str | Path) -> list[dict[str, Any]]:
    """Every logged fault (``point``, ``error``, ``worker``, ``at``), oldest first.

    A database of a release before the ``faults`` table reads as none.
    """
    with _read_only(path) as conn:
        try:
            cursor = conn.execute("SELECT point, error, worker, at FROM faults ORDER BY id")
        except sqlite3.OperationalError:  # no such table
            return []
        return [dict(zip(("point", "error", "worker", "at"), values, strict=True))
                for values in cursor]
