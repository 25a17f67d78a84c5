"""A sweep in one call: plan, resume from the database, run the missing points, store rows.

:func:`execute` is what ``optgait sweep`` runs; :func:`sweep` wraps it for notebooks and
returns the rows as a pandas DataFrame; :func:`load_results` reads a database back.
"""

from __future__ import annotations

import sys
import tempfile
import time
import warnings
from collections import Counter
from collections.abc import Generator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from tqdm import tqdm

from optgait.io import atomic_directory
from optgait.problem import GaitProblem, load_problem
from optgait.sweep.codes import ExitCode
from optgait.sweep.errors import SweepError, SweepFaultWarning
from optgait.sweep.plan import (
    MAX_POINTS,
    Mode,
    Plan,
    Resolved,
    axes_from,
    check_keys,
    make_plan,
    refuse_overlap,
    resolve,
    typed,
    unit_of,
)
from optgait.sweep.run import (
    FAULT,
    WARM_START_DEFAULT,
    LocalPool,
    Options,
    StartMethod,
    Task,
    close_client,
    connect,
    run_dask,
)
from optgait.sweep.store import (
    NAMES,
    STATUSES,
    VERDICTS,
    Identity,
    Store,
    read_meta,
    read_rows,
)

if TYPE_CHECKING:
    import pandas as pd


@dataclass
class Summary:
    """What a sweep run did, and the state of the whole sweep in its database afterwards."""

    planned: int
    """Points in the plan."""
    resumed: int
    """Points already in the database before this run."""
    counts: dict[str, int] = field(default_factory=lambda: dict.fromkeys(STATUSES, 0))
    """Rows written by this run, by status."""
    verdicts: dict[str, int] = field(default_factory=lambda: dict.fromkeys(VERDICTS, 0))
    """Solved rows written by this run, by whole-body verdict (unverified rows in none)."""
    elapsed_s: float = 0.0
    """Wall time of this run [s]."""
    interrupted: bool = False
    """Stopped by Ctrl-C (the finished rows are kept)."""
    lost: int = 0
    """Points of this run lost to faults of their infrastructure (not stored)."""
    faults: list[str] = field(default_factory=list)
    """Why each of those points was lost, in the order they were lost."""
    reclaimed: int = 0
    """Rows of an earlier release that had stored a fault as ``failed``: moved to the
    ``faults`` table when the database was opened, so this run computed those points."""
    stored: int = 0
    """Points of the plan with a row after this run (resumed ones included)."""
    not_feasible: int = 0
    """Of those, the rows that are not solved-and-verified-where-verified."""

    @property
    def written(self) -> int:
        """Rows written by this run."""
        return sum(self.counts.values())

    @property
    def exit_code(self) -> ExitCode:
        """The command's exit code (see :class:`optgait.sweep.codes.ExitCode`)."""
        if self.interrupted:
            return ExitCode.INTERRUPTED
        if self.lost or self.stored < self.planned:
            return ExitCode.FAULTS
        return ExitCode.NOT_FEASIBLE if self.not_feasible else ExitCode.FEASIBLE

    def text(self) -> str:
        """One line for people."""
        verdicts = f" ({verdict_text(self.verdicts)})" if any(self.verdicts.values()) else ""
        parts = ", ".join(f"{n} {status}{verdicts if status == 'solved' else ''}"
                          for status, n in self.counts.items())
        head = "interrupted" if self.interrupted else "incomplete" if self.lost else "done"
        tail = ""
        if self.reclaimed:
            tail += (f"; {_points(self.reclaimed)} that an earlier release had stored as "
                     "failed after a fault of its workers or scheduler computed again")
        if self.lost:
            reason, count = Counter(self.faults).most_common(1)[0]
            more = f"; {self.lost - count} for other reasons" if count < self.lost else ""
            tail += (f"; {_points(self.lost)} lost to faults of the workers, scheduler or "
                     f"connections, not stored ({count}: {reason}{more}): run the same "
                     "command again to compute them")
        missing = self.planned - self.stored - self.lost
        if missing > 0:
            tail += f"; {missing} points left (run the same command again to resume)"
        elif not self.lost and not self.interrupted and self.not_feasible:
            tail += (f"; {self.not_feasible} of the {self.planned} points are infeasible, "
                     "failed, timed out or not verified")
        return (f"sweep {head}: {parts} in {self.elapsed_s:.1f} s; {self.resumed} of "
                f"{self.planned} points were already stored{tail}")


def _points(n: int) -> str:
    """``1 point``, ``3 points``."""
    return f"{n} point{'' if n == 1 else 's'}"


def verdict_text(verdicts: Mapping[str, int]) -> str:
    """``4 verified, 2 not verified`` (the solved rows by whole-body verdict)."""
    return ", ".join(f"{verdicts.get(v, 0)} {v}" for v in VERDICTS)


def plan_from(grid: Mapping[str, Any] | Sequence[str], random: int | None = None,
              lhs: int | None = None, seed: int = 0, max_points: int = MAX_POINTS) -> Plan:
    """A plan from grid specifications and the choice of full grid, random or LHS.

    A plan of more than ``max_points`` points is refused before it is made.
    """
    if random is not None and lhs is not None:
        raise SweepError("--random and --lhs exclude each other")
    if max_points < 1:
        raise SweepError(f"--max-points must be at least 1, got {max_points}")
    axes = axes_from(grid, max_points)
    if random is not None:
        return make_plan(axes, Mode.RANDOM, random, seed, max_points)
    if lhs is not None:
        return make_plan(axes, Mode.LHS, lhs, seed, max_points)
    return make_plan(axes, max_points=max_points)


def execute(problem: GaitProblem, plan: Plan, db: str | Path, *, workers: int | None = None,
            scheduler: Any = None, verify: bool = True, warm_start: bool = WARM_START_DEFAULT,
            point_timeout: float | None = None, timeout_grace: float | None = None,
            keep_solutions: str | Path | None = None, new: bool = False,
            progress: bool = False, start_method: StartMethod | None = None) -> Summary:
    """Run the points of ``plan`` missing from ``db`` and store one row per point.

    Args:
        problem: The base problem (overrides applied); each point changes the plan's keys.
        plan: The points.
        db: SQLite file; created, or resumed when it holds this very sweep.
        workers: Local worker processes (default: the number of cores).
        scheduler: A Dask scheduler address (``tcp://HOST:PORT``) or ``distributed.Client``;
            None runs local processes.
        verify: Verify each solved point with the whole-body model.
        warm_start: Start each point from the nearest point its worker solved.
        point_timeout: Wall-time limit of one point [s] (the solver's own limit).
        timeout_grace: Time beyond ``point_timeout`` before a point is stopped from outside
            [s] (default: :func:`optgait.sweep.run.hard_limit`'s).
        keep_solutions: Directory for each point's ``point-NNNNN/solution.npz``.
        new: Discard an existing database instead of resuming it.
        progress: Show a progress bar on stderr.
        start_method: How local workers start (default:
            :func:`optgait.sweep.run.start_method`).

    Every check that needs no solve runs before the database is touched: the values'
    types against the problem fields (:func:`optgait.sweep.plan.typed`), the whole-body
    model (with ``verify``, as ``optgait solve`` loads it), the Dask scheduler.

    Raises:
        SweepError: Bad plan, unreachable scheduler, unwritable or foreign database.
        ProblemError: ``verify`` and the problem's whole-body model cannot be loaded.

    """
    if point_timeout is not None and not point_timeout > 0:
        raise SweepError(f"--point-timeout must be > 0 s, got {point_timeout}")
    if workers is not None and workers < 1:
        raise SweepError(f"--workers must be at least 1, got {workers}")
    if timeout_grace is not None and not timeout_grace >= 0:
        raise SweepError(f"timeout_grace must be >= 0 s, got {timeout_grace}")
    start = time.perf_counter()
    check_keys(problem, plan)
    plan = typed(plan)
    points = resolve(problem, plan)
    if verify and problem.robot.model.value != "none":
        from optgait.wholebody.models import model_for

        model_for(problem)  # a missing URDF or frame: refused here, not once per point
    identity = Identity(problem.to_dict(), plan.to_dict(), {"verify": verify})
    scales = {}
    for axis in plan.axes:
        numeric = [float(v) for p in plan.points for v in [p[axis.key]]
                   if isinstance(v, (int, float)) and not isinstance(v, bool)]
        if numeric and max(numeric) > min(numeric):
            scales[axis.key] = max(numeric) - min(numeric)
    options = Options(verify=verify, warm_start=warm_start, point_timeout=point_timeout,
                      timeout_grace=timeout_grace, keep_solutions=keep_solutions is not None,
                      scales=scales)
    keep = Path(keep_solutions) if keep_solutions is not None else None
    client = connect(scheduler) if scheduler is not None else None
    try:
        with Store(db, identity, new=new) as store:
            return _execute(store, points, options, workers, client, keep, progress,
                            start_method, start)
    finally:
        if client is not None and client is not scheduler:
            close_client(client)


def _execute(store: Store, points: list[Resolved], options: Options, workers: int | None,
             client: Any, keep: Path | None, progress: bool,
             start_method: StartMethod | None, start: float) -> Summary:
    """The body of :func:`execute` once the database is open."""
    done = store.done()
    summary = Summary(planned=len(points), resumed=len(done), reclaimed=store.reclaimed)
    todo = [p for p in points if p.index not in done]
    tasks = [Task(p.index, p.values, p.problem) for p in todo if p.problem is not None]
    rows: Generator[dict[str, Any], None, None] | None = None
    pool = None
    if tasks and client is None:  # workers start before the progress bar's thread
        pool = LocalPool(tasks, options, workers, start_method)
        rows = pool.rows()
    elif tasks:
        rows = run_dask(tasks, options, client)
    bar = _progress(len(todo), progress)
    try:
        for point in todo:
            if point.problem is None:
                _store(store, keep, {"point": point.index, "params": point.values,
                                     "status": "failed", "error": point.error}, summary, bar)
        for row in rows or ():
            _store(store, keep, row, summary, bar)
    except KeyboardInterrupt:
        summary.interrupted = True
    finally:
        if rows is not None:
            rows.close()
        if pool is not None:
            pool.close()
        bar.close()
        summary.elapsed_s = time.perf_counter() - start
    planned = {p.index for p in points}
    outcomes = {k: v for k, v in store.outcomes().items() if k in planned}
    summary.stored = len(outcomes)
    summary.not_feasible = sum(1 for status, verdict in outcomes.values()
                               if status != "solved" or verdict not in (None, "verified"))
    return summary


class _Bar(tqdm):
    """A tqdm bar without tqdm's monitor thread.

    A parent with a second thread could not fork its next sweep's workers (see
    :func:`optgait.sweep.run.start_method`).
    """

    monitor_interval = 0


def _progress(total: int, show: bool) -> Any:
    return _Bar(total=total, desc="sweep", unit="pt", file=sys.stderr, disable=not show,
                dynamic_ncols=True, smoothing=0.1)


def _store(store: Store, keep: Path | None, row: dict[str, Any], summary: Summary,
           bar: Any) -> None:
    """Write a point's solution (when kept), then its row; count it.

    A point lost to a fault (a :func:`optgait.sweep.run.fault_row`) gets no row: the fault is
    logged and counted, and the next run computes the point.
    """
    if FAULT in row:
        store.record_fault(row["point"], row[FAULT], row.get("worker"))
        summary.lost += 1
        summary.faults.append(row[FAULT])
        bar.set_postfix({"lost": summary.lost}, refresh=False)
        bar.update(1)
        return
    npz = row.pop("solution_npz", None)
    if keep is not None and npz is not None:
        with atomic_directory(keep / f"point-{row['point']:05d}", overwrite=True) as tmp:
            (tmp / "solution.npz").write_bytes(npz)
    store.write({k: v for k, v in row.items() if k in NAMES})
    summary.counts[row["status"]] += 1
    if row.get("verdict") in summary.verdicts:
        summary.verdicts[row["verdict"]] += 1
    bar.set_postfix({s[:4]: n for s, n in summary.counts.items() if n}, refresh=False)
    bar.update(1)


def sweep(problem_or_path: GaitProblem | str | Path,
          grid: Mapping[str, Any] | Sequence[str] = (), *,
          overrides: Mapping[str, Any] | None = None, random: int | None = None,
          lhs: int | None = None, seed: int = 0, db: str | Path | None = None,
          workers: int | None = None, scheduler: Any = None, verify: bool = True,
          warm_start: bool = WARM_START_DEFAULT, point_timeout: float | None = None,
          timeout_grace: float | None = None, keep_solutions: str | Path | None = None,
          new: bool = False, progress: bool = False,
          start_method: StartMethod | None = None,
          max_points: int = MAX_POINTS) -> pd.DataFrame:
    """Sweep a problem over ``grid`` and return one row per point as a DataFrame.

    Example::

        df = sweep("problems/seed001_human_like.toml",
                   {"gait.step_length": "0.15:0.35:5", "gait.D": [0.0, 0.02, 0.04]},
                   overrides={"discretisation.dt": 0.05}, verify=False)

    Args:
        problem_or_path: A problem, or a problem file.
        grid: Key -> ``"START:STOP:COUNT"``, ``"LOW:HIGH"`` or a list of values; or
            ``--grid`` strings ``"KEY=..."``.
        overrides: ``--set`` values applied to the base problem first.
        random: Draw this many random points instead of the full grid.
        lhs: Draw this many Latin-hypercube points instead of the full grid.
        seed: Seed of ``random`` and ``lhs``.
        db: SQLite file to store (and resume) the rows; None uses a temporary file.
        workers: Local worker processes (default: the number of cores).
        scheduler: Dask scheduler address or ``distributed.Client`` (None: local processes).
        verify: Verify each solved point with the whole-body model.
        warm_start: Warm-start each point from the nearest solved one.
        point_timeout: Wall-time limit of one point [s].
        timeout_grace: Time beyond ``point_timeout`` before the hard stop [s].
        keep_solutions: Directory for each point's ``solution.npz``.
        new: Discard an existing ``db`` instead of resuming it.
        progress: Show a progress bar on stderr.
        start_method: How local workers start (default: fork when this process runs one
            thread, else a fresh interpreter; see :class:`optgait.sweep.run.StartMethod`).
        max_points: Largest plan accepted (:data:`optgait.sweep.plan.MAX_POINTS`).

    Returns:
        The stored rows (see :func:`load_results`), the points of this plan only.
        ``frame.attrs["lost_to_faults"]`` counts the points of this run lost to faults of
        their infrastructure: they have no row, a :class:`SweepFaultWarning` says so, and
        the same call again (same ``db``) computes exactly them.

    """
    if isinstance(problem_or_path, GaitProblem):
        problem = problem_or_path.replace(dict(overrides)) if overrides else problem_or_path
    else:
        problem = load_problem(problem_or_path, dict(overrides or {}))
    plan = plan_from(grid, random, lhs, seed, max_points)
    refuse_overlap(overrides or {}, plan)
    kwargs = {"workers": workers, "scheduler": scheduler, "verify": verify,
              "warm_start": warm_start, "point_timeout": point_timeout,
              "timeout_grace": timeout_grace,
              "keep_solutions": keep_solutions, "new": new, "progress": progress,
              "start_method": start_method}
    if db is None:
        with tempfile.TemporaryDirectory(prefix="optgait-sweep-") as tmp:
            summary = execute(problem, plan, Path(tmp) / "sweep.sqlite", **kwargs)
            frame = load_results(Path(tmp) / "sweep.sqlite")
    else:
        summary = execute(problem, plan, db, **kwargs)
        frame = load_results(db)
    if summary.interrupted:
        raise KeyboardInterrupt
    frame.attrs["lost_to_faults"] = summary.lost
    if summary.lost:
        warnings.warn(f"{_points(summary.lost)} lost to faults of the workers, scheduler or "
                      f"connections ({summary.faults[0]}); they have no row: run the same "
                      "sweep again (same db) to compute them", SweepFaultWarning, stacklevel=2)
    return frame


def load_results(db: str | Path) -> pd.DataFrame:
    """The rows of a sweep database: one per stored point, in point order.

    Columns: ``point``; one column per swept key (e.g. ``gait.step_length``); ``status``
    (solved, infeasible, failed, timeout); ``feasible`` (solved, and verified when verified);
    the key figures of :data:`optgait.sweep.store.FIGURES`; ``verdict``; ``return_status``;
    ``reasons`` (why the whole-body verification said not verified: a JSON array of
    sentences, ``json.loads`` gives the list);
    ``solver`` (the backend that solved the point: ipopt, banded, fatrop);
    ``error``; ``warm_from``; ``worker``; ``finished_at`` (Unix time [s]).

    ``frame.attrs["parameters"]`` lists the swept keys and ``frame.attrs["units"]`` their
    units (``""`` for none).
    """
    import pandas as pd

    rows = read_rows(db)
    plan = read_meta(db).get("plan", {})
    keys: list[str] = [axis["key"] for axis in plan.get("axes", [])]
    for row in rows:
        keys += [k for k in row["params"] if k not in keys]
    records = []
    for row in rows:
        record: dict[str, Any] = {"point": row["point"]}
        record.update({key: row["params"].get(key) for key in keys})
        record.update({k: v for k, v in row.items() if k not in ("point", "params")})
        records.append(record)
    columns = ["point", *keys, *[n for n in NAMES if n not in ("point", "params")]]
    frame = pd.DataFrame.from_records(records, columns=columns)
    feasible = frame["status"] == "solved"
    verified = frame["verdict"].notna()
    frame.insert(len(keys) + 2, "feasible", feasible & (~verified | (frame["verdict"]
                                                                      == "verified")))
    frame.attrs["parameters"] = keys
    frame.attrs["units"] = {key: unit_of(key) for key in keys}
    return frame
