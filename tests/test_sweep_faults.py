"""Sweeps that survive their infrastructure: real Dask processes and local workers killed.

A point whose worker, scheduler or connection died is no result: it gets no row, the command
exits 3 and says how many points were lost, and the same command again computes exactly those
points. The processes are real (``dask scheduler`` and ``dask worker`` on 127.0.0.1, the
sweep's own worker processes) and are killed by SIGKILL, as the kernel's out-of-memory killer
or a lost node would end them.
"""

from __future__ import annotations

import os
import re
import signal
import socket
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import psutil  # a dependency of distributed
import pytest

from optgait.pipeline import run
from optgait.problem import load_problem
from optgait.sweep import load_results

ROOT = Path(__file__).resolve().parent.parent
PROBLEM = ROOT / "problems" / "seed001_human_like.toml"
GRID = ["gait.step_length=0.1:0.4:8", "gait.D=0:0.03:8"]
"""64 points, so that a fault made once a few rows are stored lands before the sweep ends
(16 points on a 100 ms grid took 0.3 s on two local workers)."""
TOTAL = 64
DT = 0.05
"""The grid [s]."""
LOST = re.compile(r"(\d+) points? lost to faults")


def command(db: Path, *extra: str) -> list[str]:
    args = [sys.executable, "-m", "optgait.cli", "sweep", str(PROBLEM), "--set",
            f"discretisation.dt={DT}", "--db", str(db), "--no-verify", "--quiet"]
    for spec in GRID:
        args += ["--grid", spec]
    return args + list(extra)


def table(db: Path, sql: str) -> list[tuple]:
    """Rows of ``sql`` on the database, read-only (an absent file or table reads as none)."""
    try:
        conn = sqlite3.connect(f"file:{db}?mode=ro", uri=True, timeout=5.0)
        try:
            return conn.execute(sql).fetchall()
        finally:
            conn.close()
    except sqlite3.Error:
        return []


def stored(db: Path) -> set[int]:
    return {point for (point,) in table(db, "SELECT point FROM points")}


def wait_for_rows(proc: subprocess.Popen[str], db: Path, rows: int, timeout: float = 60) -> None:
    deadline = time.monotonic() + timeout
    while len(stored(db)) < rows:
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() < deadline, "no rows appeared"
        time.sleep(0.02)


def free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return int(sock.getsockname()[1])


def rerun_computes_exactly_the_missing_points(db: Path, before: set[int]) -> None:
    """The same command with local processes: only the points without a row, then exit 0."""
    rows_before = {r[0]: r[1:] for r in table(db, "SELECT point, finished_at, objective "
                                                  "FROM points")}
    done = subprocess.run(command(db, "--workers", "2"), capture_output=True, text=True,
                          timeout=120, check=False)
    assert done.returncode == 0, done.stderr
    assert f"{len(before)} of {TOTAL} points were already stored" in done.stderr
    counts = re.search(r"sweep done: (\d+) solved, 0 infeasible, 0 failed, 0 timeout",
                       done.stderr)
    assert counts is not None, done.stderr
    assert int(counts.group(1)) == TOTAL - len(before)
    after = {r[0]: r[1:] for r in table(db, "SELECT point, finished_at, objective FROM points")}
    assert set(after) == set(range(TOTAL))
    assert {p: after[p] for p in before} == rows_before  # the stored rows were left alone
    frame = load_results(db)
    assert (frame["status"] == "solved").all() and frame["error"].isna().all()
    assert sorted(p.name for p in db.parent.iterdir() if p.name.startswith(db.name)) \
        == [db.name]  # checkpointed and closed: no -wal, no -shm


def start(*args: str, env: dict[str, str] | None = None) -> subprocess.Popen[bytes]:
    """``python -m dask ARGS`` in its own session (its process group is what gets killed)."""
    return subprocess.Popen([sys.executable, "-m", "dask", *args], stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, start_new_session=True, cwd=ROOT,
                            env=None if env is None else {**os.environ, **env})


def scheduler(port: int, env: dict[str, str] | None = None) -> subprocess.Popen[bytes]:
    return start("scheduler", "--host", "127.0.0.1", "--port", str(port), "--no-dashboard",
                 env=env)


def worker(address: str) -> subprocess.Popen[bytes]:
    return start("worker", address, "--host", "127.0.0.1", "--nthreads", "1", "--no-nanny",
                 "--no-dashboard")


def kill(processes: list[subprocess.Popen[bytes]]) -> None:
    for process in processes:
        if process.poll() is None:
            os.killpg(process.pid, signal.SIGKILL)
        process.wait()


def test_killed_dask_scheduler_and_workers_lose_points_that_a_rerun_computes(
        tmp_path: Path) -> None:
    pytest.importorskip("distributed")
    port = free_port()
    address = f"tcp://127.0.0.1:{port}"
    cluster = [scheduler(port), worker(address), worker(address)]
    db = tmp_path / "sweep.sqlite"
    try:
        proc = subprocess.Popen(command(db, "--scheduler", address), stdout=subprocess.PIPE,
                                stderr=subprocess.PIPE, text=True)
        wait_for_rows(proc, db, 3)
        kill(cluster)  # the workers and the scheduler
        _, err = proc.communicate(timeout=60)
    finally:
        kill(cluster)
    assert proc.returncode == 3, err
    assert "Traceback" not in err and "sweep incomplete" in err, err
    before = stored(db)
    assert 3 <= len(before) < TOTAL, "the sweep finished before it could be killed"
    lost = LOST.search(err)
    assert lost is not None, err
    assert int(lost.group(1)) == TOTAL - len(before)  # every planned point: a row or lost
    assert "run the same command again to compute them" in err
    # The stored rows are results (solved by a Dask worker), the lost points are logged.
    frame = load_results(db)
    assert (frame["status"] == "solved").all() and frame["error"].isna().all()
    faults = table(db, "SELECT point, error FROM faults")
    assert {p for p, _ in faults} == set(range(TOTAL)) - before
    assert all(error.startswith("Dask ") for _, error in faults)
    first = frame.iloc[0]
    outcome = run(load_problem(PROBLEM, {"discretisation.dt": DT,
                                         "gait.step_length": first["gait.step_length"],
                                         "gait.D": first["gait.D"]}))
    assert first["objective"] == pytest.approx(outcome.result.objective, rel=1e-6)
    rerun_computes_exactly_the_missing_points(db, before)


def test_dask_workers_killed_under_a_live_scheduler_lose_their_points(tmp_path: Path) -> None:
    # With every worker gone Dask waits for new ones (the sweep goes on when they come); a
    # scheduler told to give up after 1 s without workers fails the tasks (NoWorkerError).
    pytest.importorskip("distributed")
    port = free_port()
    address = f"tcp://127.0.0.1:{port}"
    cluster = [scheduler(port, {"DASK_DISTRIBUTED__SCHEDULER__NO_WORKERS_TIMEOUT": "1s"})]
    workers = [worker(address)]
    db = tmp_path / "sweep.sqlite"
    try:
        proc = subprocess.Popen(command(db, "--scheduler", address), stdout=subprocess.PIPE,
                                stderr=subprocess.PIPE, text=True)
        wait_for_rows(proc, db, 3)
        kill(workers)
        _, err = proc.communicate(timeout=60)
        assert proc.returncode == 3, err
        before = stored(db)
        lost = LOST.search(err)
        assert lost is not None and int(lost.group(1)) == TOTAL - len(before), err
        assert "NoWorkerError" in err
    finally:
        kill(cluster + workers)
    frame = load_results(db)  # the rows are results; the lost points have none
    assert (frame["status"] == "solved").all() and frame["error"].isna().all()
    faults = table(db, "SELECT point, error FROM faults")
    assert {p for p, _ in faults} == set(range(TOTAL)) - before
    assert all("NoWorkerError" in error for _, error in faults)


def test_a_killed_local_worker_process_loses_only_its_point(tmp_path: Path) -> None:
    db = tmp_path / "sweep.sqlite"
    proc = subprocess.Popen(command(db, "--workers", "2"), stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    wait_for_rows(proc, db, 3)
    workers = [child for child in psutil.Process(proc.pid).children()
               if "resource_tracker" not in " ".join(child.cmdline())]
    assert len(workers) == 2, workers
    workers[0].send_signal(signal.SIGKILL)  # busy: a worker is idle only between two sends
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 3, err
    assert "1 point lost to faults" in err and "killed by SIGKILL" in err, err
    before = stored(db)
    assert len(before) == TOTAL - 1  # a fresh worker took the killed one's place
    faults = table(db, "SELECT point, error FROM faults")
    assert len(faults) == 1 and faults[0][0] not in before
    assert f"worker process {workers[0].pid} died (killed by SIGKILL)" in faults[0][1]
    report = subprocess.run([sys.executable, "-m", "optgait.cli", "sweep-report", str(db),
                             "--no-figures"], capture_output=True, text=True, timeout=60,
                            check=False)
    assert report.returncode == 0, report.stderr
    assert f"1 of {TOTAL} planned points have no row, 1 of them lost to faults" in report.stdout
    rerun_computes_exactly_the_missing_points(db, before)


def test_the_python_api_warns_of_lost_points_and_resumes_them(tmp_path: Path) -> None:
    import threading

    from optgait.sweep import sweep
    from optgait.sweep.errors import SweepFaultWarning
    from optgait.sweep.run import StartMethod

    db = tmp_path / "api.sqlite"
    grid = {"gait.step_length": [0.1, 0.2, 0.3, 0.4], "gait.D": [0.0, 0.03]}
    killed: list[int] = []

    def kill_a_busy_worker() -> None:  # as the out-of-memory killer would
        deadline = time.monotonic() + 60
        while len(stored(db)) < 2 and time.monotonic() < deadline:
            time.sleep(0.02)
        for child in psutil.Process().children():
            if "optgait.sweep.worker" in " ".join(child.cmdline()):
                child.send_signal(signal.SIGKILL)
                killed.append(child.pid)
                return

    killer = threading.Thread(target=kill_a_busy_worker)
    killer.start()
    with pytest.warns(SweepFaultWarning, match="1 point lost to faults"):
        frame = sweep(PROBLEM, grid, overrides={"discretisation.dt": 0.1}, db=db, workers=1,
                      verify=False, start_method=StartMethod.SUBPROCESS)
    killer.join()
    assert len(killed) == 1
    assert frame.attrs["lost_to_faults"] == 1 and len(frame) == 7
    assert (frame["status"] == "solved").all()
    again = sweep(PROBLEM, grid, overrides={"discretisation.dt": 0.1}, db=db, workers=1,
                  verify=False, start_method=StartMethod.SUBPROCESS)
    assert again.attrs["lost_to_faults"] == 0 and list(again["point"]) == list(range(8))
    finished = dict(zip(again["point"], again["finished_at"], strict=True))
    assert [p for p in range(8) if finished[p] > frame["finished_at"].max()] \
        == sorted(set(range(8)) - set(frame["point"]))  # only the lost point was computed
