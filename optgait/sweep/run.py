"""Evaluating sweep points: one full solve (and verification) per point, in parallel.

Two executors yield the same rows:

- :func:`run_local`: ``workers`` processes of this machine, each with its own
  :class:`~optgait.nlp.solve.SolverCache`, so points that share an NLP structure re-solve one
  built solver. The parent hands out one point at a time and kills a worker whose point
  overruns its hard time limit (the point is recorded as ``timeout`` and a fresh worker takes
  the next point);
- :func:`run_dask`: the tasks of an existing Dask distributed cluster; each worker thread keeps
  its own workspace, and points run with a plain process's allocator thresholds
  (:mod:`optgait.sweep.allocator`: a Dask nanny fixes its own). Rows travel back to the
  client, which alone writes the database.

A point's time limit is enforced twice: the solver's own ``max_wall_time`` is set to the limit
(a clean stop, recorded as ``timeout``), and a hard limit of :func:`hard_limit` seconds stops
the point wherever it is (a worker process is killed; on Dask the stuck thread is abandoned).

Faults of the infrastructure are not results. :func:`evaluate` turns every failure of the
point itself (an exception while building, solving or verifying, a failed or infeasible
solve) into a row, so anything else that ends a point is the machinery's: a local worker
process that died (killed, out of memory, crashed), and any exception a Dask future raises
(the worker died, ``KilledWorker``, the scheduler connection was lost, the future was
cancelled, the task could not be unpickled on the worker). Such a point yields a
:func:`fault_row` (key ``fault``, no ``status``): it is not stored, and the next run computes it.
"""

from __future__ import annotations

import enum
import io
import json
import multiprocessing
import multiprocessing.connection
import os
import signal
import socket
import subprocess
import sys
import threading
import time
from collections import deque
from collections.abc import Generator, Sequence
from concurrent.futures import ThreadPoolExecutor
from concurrent.futures import TimeoutError as FutureTimeout
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from optgait.nlp.solve import SolverCache
from optgait.problem import GaitProblem
from optgait.solution import Solution
from optgait.sweep.allocator import plain_allocator
from optgait.sweep.errors import SweepError
from optgait.sweep.plan import Value

if TYPE_CHECKING:
    from optgait.wholebody.base import WholeBodyModel

WARM_START_DEFAULT = False
"""Warm-start each point from the nearest solved one? Measured (``benchmarks/sweep.py`` and a
20-point grid of the seed 001 walk at dt = 50 ms, step length 0.1 to 0.4 m by D 0 to 3 cm,
in one process): from the nearest neighbour's primal solution Ipopt needed 12.1 iterations
per point against 10.1 from the problem's LIP guess, and each point took 28 % longer (the
interior-point method pushes the iterate back into the interior and restarts its barrier
either way; only the primal values can be handed over). So it is off."""

TIMEOUT_STATUSES = {"Maximum_WallTime_Exceeded", "Maximum_CpuTime_Exceeded"}
READY = "ready"
"""What a local worker process sends once it has imported the solver stack."""
MEMORY = 256
"""Solved points a workspace remembers as warm-start candidates."""


def hard_limit(point_timeout: float, grace: float | None = None) -> float:
    """Wall time after which a point is stopped from outside [s].

    The limit plus a grace (default: half of the limit, at least 2 s) for building the NLP,
    checking and verifying: the solver's own limit (the point timeout) normally stops the
    point first.
    """
    return point_timeout + (max(2.0, 0.5 * point_timeout) if grace is None else grace)


@dataclass(frozen=True)
class Options:
    """How each point is evaluated."""

    verify: bool = True
    """Run the whole-body verification on solved points whose problem names a whole-body
    model (``robot.model``; the verdict stays empty for ``none``)."""
    warm_start: bool = WARM_START_DEFAULT
    """Start from the nearest point this worker has solved (else the problem's own guess)."""
    point_timeout: float | None = None
    """Wall-time limit of one point [s] (None: only the problem's ``solver.max_wall_time``)."""
    timeout_grace: float | None = None
    """Time beyond ``point_timeout`` before the hard stop [s] (None: :func:`hard_limit`'s)."""
    keep_solutions: bool = False
    """Return each point's ``solution.npz`` bytes (under ``solution_npz``) with its row."""
    scales: dict[str, float] = field(default_factory=dict)
    """Span of each numeric swept key, for warm-start distances (1 when absent)."""


@dataclass(frozen=True)
class Task:
    """One point to evaluate."""

    index: int
    values: dict[str, Value]
    problem: GaitProblem
    """The point's validated problem (base problem with ``values`` applied)."""


class Workspace:
    """What one worker (process or thread) keeps between points: solvers and solved points."""

    def __init__(self) -> None:
        self.cache = SolverCache()
        self.solved: deque[tuple[int, dict[str, Value], Solution]] = deque(maxlen=MEMORY)
        self.models: dict[str, WholeBodyModel] = {}

    def model(self, problem: GaitProblem) -> WholeBodyModel:
        """The whole-body model of ``problem``, loaded once per robot and foot."""
        from optgait.wholebody.models import model_for

        key = json.dumps([problem.to_dict()["robot"], problem.to_dict()["foot"]],
                         sort_keys=True)
        if key not in self.models:
            self.models[key] = model_for(problem)
        return self.models[key]

    def nearest(self, values: dict[str, Value],
                scales: dict[str, float]) -> tuple[int, Solution] | None:
        """The remembered solved point closest to ``values`` (scaled Euclidean distance)."""
        best: tuple[float, int, Solution] | None = None
        for index, other, solution in self.solved:
            d2 = 0.0
            for key, value in values.items():
                a, b = value, other.get(key)
                if isinstance(a, (int, float)) and isinstance(b, (int, float)) \
                        and not isinstance(a, bool) and not isinstance(b, bool):
                    d2 += ((float(a) - float(b)) / (scales.get(key) or 1.0)) ** 2
                elif a != b:
                    d2 += 1.0
            if best is None or d2 < best[0]:
                best = (d2, index, solution)
        return None if best is None else (best[1], best[2])


def worker_name() -> str:
    """``host:pid`` of this process."""
    return f"{socket.gethostname()}:{os.getpid()}"


def evaluate(task: Task, options: Options, workspace: Workspace) -> dict[str, Any]:
    """Solve, check and (optionally) verify one point; every outcome becomes a row.

    Never raises for a point's own failure: an exception while building, solving, checking,
    verifying or describing the result is recorded in the row's ``error`` with status
    ``failed``. So whatever ends a point without a row is its infrastructure's fault.
    """
    start = time.perf_counter()
    try:
        return _evaluate(task, options, workspace, start)
    except Exception as exc:  # a point's failure is data, never the sweep's end
        return {"point": task.index, "params": dict(task.values), "worker": worker_name(),
                "status": "failed", "error": f"{type(exc).__name__}: {exc}",
                "point_s": time.perf_counter() - start}


def _evaluate(task: Task, options: Options, workspace: Workspace,
              start: float) -> dict[str, Any]:
    """The body of :func:`evaluate`: build, solve, check, verify, describe."""
    from optgait.nlp.build import guess_from_solution
    from optgait.pipeline import run

    row: dict[str, Any] = {"point": task.index, "params": dict(task.values),
                           "worker": worker_name()}
    try:
        problem = task.problem
        if options.point_timeout is not None:
            limit = min(problem.solver.max_wall_time, options.point_timeout)
            problem = problem.replace({"solver.max_wall_time": limit}, "--point-timeout")
        warm = None
        if options.warm_start:
            near = workspace.nearest(task.values, options.scales)
            if near is not None:
                warm = guess_from_solution(problem, near[1])
                row["warm_from"] = near[0]
        outcome = run(problem, workspace.cache, warm)
    except Exception as exc:  # a point's failure is data, never the sweep's end
        row.update(status="failed", error=f"{type(exc).__name__}: {exc}",
                   point_s=time.perf_counter() - start)
        return row
    res, chk = outcome.result, outcome.check
    status = "timeout" if res.return_status in TIMEOUT_STATUSES else outcome.status
    row.update(status=status, objective=res.objective, iterations=res.iterations,
               solve_s=res.solve_s, build_s=outcome.nlp.build_s + res.setup_s,
               setup_s=res.setup_s, solver=res.solver,
               zmp_min_margin_m=chk.zmp_min_margin, friction_max_usage=chk.friction_max_usage,
               stability_min_margin_m=chk.stability_min_margin,
               return_status=res.return_status)
    if status != "solved":
        row["error"] = outcome.message()
    else:
        workspace.solved.append((task.index, dict(task.values), outcome.solution))
        if options.verify and problem.robot.model.value != "none":  # as pipeline.run does
            try:
                from optgait.correct import correct

                # the loop's re-solves share the point's time limit
                left = (None if options.point_timeout is None
                        else options.point_timeout - (time.perf_counter() - start))
                done = correct(outcome.nlp, res, outcome.solution, workspace.cache,
                               workspace.model(problem), time_limit_s=left,
                               chk=outcome.check)
                checked = done.verification
                row["verdict"] = str(checked.verdict)
                row["reasons"] = json.dumps(list(checked.reasons)) if checked.reasons else None
                row["torque_max_Nm"] = checked.to_dict()["checks"]["torque_max_Nm"]
                row["correction_resolves"] = done.correction.resolves
                row["wholebody_zmp_margin_m"] = checked.checks["zmp_margin_min_m"]
                # the corrected plan's figures; the re-solves' time in the solve time
                row.update(objective=done.result.objective,
                           zmp_min_margin_m=done.check.zmp_min_margin,
                           friction_max_usage=done.check.friction_max_usage,
                           stability_min_margin_m=done.check.stability_min_margin,
                           solve_s=res.solve_s + sum(it.solve_s for it in
                                                     done.correction.iterations[1:]))
            except Exception as exc:  # not verified: the gait was not shown to be feasible
                row["verdict"] = "not verified"
                row["error"] = f"verification failed: {type(exc).__name__}: {exc}"
    if options.keep_solutions:
        buffer = io.BytesIO()
        outcome.solution.save(buffer)  # type: ignore[arg-type]  # np.savez takes a file
        row["solution_npz"] = buffer.getvalue()
    row["point_s"] = time.perf_counter() - start
    return row


FAULT = "fault"
"""Key of a row that is no result: why the point's infrastructure failed (see the module)."""


def fault_row(task: Task, reason: str, worker: str | None = None) -> dict[str, Any]:
    """The row of a point lost to a fault of its worker, scheduler or connection."""
    return {"point": task.index, "params": dict(task.values), FAULT: reason, "worker": worker}


def timeout_row(task: Task, limit: float, where: str) -> dict[str, Any]:
    """The row of a point stopped from outside after ``limit`` seconds."""
    return {"point": task.index, "params": dict(task.values), "status": "timeout",
            "error": f"stopped after the hard limit of {limit:.3g} s ({where})",
            "point_s": limit, "worker": where}


# ------------------------------------------------------------------------------------------
# Local worker processes


class StartMethod(str, enum.Enum):
    """How local worker processes are started."""

    FORK = "fork"
    """A fork of this process, which has imported the solver stack already: milliseconds.
    Chosen only while this process runs a single thread (forking threads is unsafe)."""
    SUBPROCESS = "subprocess"
    """A fresh interpreter (``python -m optgait.sweep.worker FD``) that imports the solver
    stack itself (about 1.5 s, mostly SciPy): nothing of this process (threads, the caller's
    ``__main__``) is inherited. Used from notebooks and other threaded callers."""


def start_method() -> StartMethod:
    """:attr:`StartMethod.FORK` where it exists and this process runs one thread."""
    if hasattr(os, "fork") and sys.platform != "darwin" and threading.active_count() == 1:
        return StartMethod.FORK
    return StartMethod.SUBPROCESS


def _serve(conn: multiprocessing.connection.Connection, options: Options | None) -> None:
    """Evaluate the tasks received on ``conn`` until it closes (or a None task arrives).

    ``options`` None: the first message is the :class:`Options`.
    """
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent handles Ctrl-C and stops us
    workspace = Workspace()
    try:
        if options is None:
            options = conn.recv()
        assert options is not None
        conn.send(READY)  # imports done: the parent's clock for our first point starts now
        while True:
            task = conn.recv()
            if task is None:
                return
            conn.send(evaluate(task, options, workspace))
    except (EOFError, OSError):  # the parent is gone
        return


def _serve_forked(conn: multiprocessing.connection.Connection, options: Options,
                  inherited: list[int]) -> None:
    """Body of a forked worker.

    It first closes the parent's ends of every pipe it inherited, so that each worker sees the
    end of its pipe when the parent dies (even by SIGKILL) and exits.
    """
    for fd in inherited:
        try:
            os.close(fd)
        except OSError:
            pass
    _serve(conn, options)


def worker_main(fd: int) -> None:
    """Body of a subprocess worker: serve the socket ``fd`` (see :class:`StartMethod`)."""
    _serve(multiprocessing.connection.Connection(fd), None)


class _Worker:
    """One local worker process, started as ``method`` says."""

    def __init__(self, options: Options, method: StartMethod,
                 others: Sequence[_Worker] = ()) -> None:
        self.process: subprocess.Popen[bytes] | None = None
        self.forked: Any = None
        if method is StartMethod.FORK:
            ctx = multiprocessing.get_context("fork")
            self.conn, theirs = ctx.Pipe()
            inherited = [self.conn.fileno(), *(w.conn.fileno() for w in others
                                               if not w.conn.closed)]
            self.forked = ctx.Process(target=_serve_forked, args=(theirs, options, inherited),
                                      daemon=True)
            self.forked.start()
            theirs.close()
        else:
            mine, other = socket.socketpair()
            self.process = subprocess.Popen(
                [sys.executable, "-m", "optgait.sweep.worker", str(other.fileno())],
                pass_fds=(other.fileno(),), stdin=subprocess.DEVNULL,
                stdout=subprocess.DEVNULL)
            other.close()
            self.conn = multiprocessing.connection.Connection(mine.detach())
            self.conn.send(options)
        self.ready = False
        self.task: Task | None = None
        self.started = 0.0

    @property
    def pid(self) -> int | None:
        """Process id."""
        return self.process.pid if self.process is not None else self.forked.pid

    def exit_code(self) -> int | None:
        """Exit code once the process has ended (waits up to 5 s), else None."""
        if self.process is not None:
            try:
                return self.process.wait(timeout=5.0)
            except subprocess.TimeoutExpired:
                return None
        self.forked.join(timeout=5.0)
        code: int | None = self.forked.exitcode
        return code

    def stop(self, kill: bool = False) -> None:
        """Ask the process to finish (or kill it) and reap it."""
        if not kill:
            try:
                self.conn.send(None)
            except OSError:
                kill = True
        if kill:
            (self.process or self.forked).kill()
        if self.exit_code() is None:
            (self.process or self.forked).kill()
            self.exit_code()
        self.conn.close()


def _exit_text(code: int | None) -> str:
    """``killed by SIGKILL``, ``exit code 1`` (a process's end as people say it)."""
    if code is None:
        return "exit code unknown"
    if code < 0:
        try:
            return f"killed by {signal.Signals(-code).name}"
        except ValueError:
            return f"killed by signal {-code}"
    return f"exit code {code}"


class LocalPool:
    """``workers`` local processes evaluating ``tasks``, one point at a time each.

    The processes start when the pool is made (before, e.g., a progress bar starts a thread);
    :meth:`rows` yields each row as its point finishes; closing that generator, or an
    exception in its consumer (Ctrl-C), stops every worker.
    """

    def __init__(self, tasks: Sequence[Task], options: Options, workers: int | None = None,
                 method: StartMethod | None = None) -> None:
        self.tasks, self.options = list(tasks), options
        self.method = method or start_method()
        count = max(1, min(workers or os.cpu_count() or 1, len(self.tasks)))
        self.pool: list[_Worker] = []
        for _ in range(count if tasks else 0):
            self.pool.append(_Worker(options, self.method, self.pool))

    def rows(self) -> Generator[dict[str, Any], None, None]:
        """Rows of the finished points, in the order they finish."""
        options, pool = self.options, self.pool
        pending = deque(self.tasks)
        limit = None if options.point_timeout is None \
            else hard_limit(options.point_timeout, options.timeout_grace)
        try:
            while pending or any(w.task is not None for w in pool):
                for i, worker in enumerate(pool):
                    if worker.ready and worker.task is None and pending:
                        given = pending.popleft()
                        try:
                            worker.conn.send(given)
                        except OSError:  # died while idle: its point never started
                            pending.appendleft(given)
                            worker.stop(kill=True)
                            pool[i] = _Worker(options, self.method, pool)
                            continue
                        worker.task, worker.started = given, time.monotonic()
                waiting = [w for w in pool if w.task is not None or not w.ready]
                busy = [w for w in waiting if w.task is not None]
                wait = None
                if limit is not None and busy:
                    wait = max(0.0, min(w.started + limit for w in busy) - time.monotonic())
                ready = multiprocessing.connection.wait([w.conn for w in waiting], timeout=wait)
                for i, worker in enumerate(pool):
                    task = worker.task
                    if worker.conn in ready:
                        try:
                            message = worker.conn.recv()
                        except (EOFError, OSError):
                            code = worker.exit_code()
                            worker.stop(kill=True)
                            if task is None:
                                raise SweepError("a sweep worker process exited while "
                                                 f"starting (exit code {code}); see its "
                                                 "message above") from None
                            pool[i] = _Worker(options, self.method, pool)
                            yield fault_row(task, f"the worker process {worker.pid} died "
                                            f"({_exit_text(code)}) while evaluating the point",
                                            f"{socket.gethostname()}:{worker.pid}")
                            continue
                        if not worker.ready:
                            worker.ready = message == READY
                            continue
                        worker.task = None
                        yield message
                    elif task is not None and limit is not None \
                            and time.monotonic() - worker.started >= limit:
                        row = timeout_row(task, limit, f"worker process {worker.pid} killed")
                        worker.stop(kill=True)
                        pool[i] = _Worker(options, self.method, pool)
                        yield row
        finally:
            self.close()

    def close(self) -> None:
        """Stop every worker (killing those still evaluating a point)."""
        for worker in self.pool:
            worker.stop(kill=worker.task is not None)
        self.pool = []


def run_local(tasks: Sequence[Task], options: Options, workers: int | None = None,
              method: StartMethod | None = None) -> Generator[dict[str, Any], None, None]:
    """Evaluate ``tasks`` in ``workers`` local processes (default: one per core).

    Yields each row as its point finishes (see :class:`LocalPool`).
    """
    return LocalPool(tasks, options, workers, method).rows()


# ------------------------------------------------------------------------------------------
# Dask distributed


_local = threading.local()


def _evaluate_plain(task: Task, options: Options, workspace: Workspace) -> dict[str, Any]:
    """:func:`evaluate` with the allocator of a plain process (a Dask nanny fixes its own)."""
    with plain_allocator():
        return evaluate(task, options, workspace)


def evaluate_on_worker(task: Task, options: Options) -> dict[str, Any]:
    """A Dask task: :func:`evaluate` with this worker thread's workspace and hard limit."""
    workspace: Workspace | None = getattr(_local, "workspace", None)
    if workspace is None:
        workspace = _local.workspace = Workspace()
    if options.point_timeout is None:
        return _evaluate_plain(task, options, workspace)
    executor: ThreadPoolExecutor | None = getattr(_local, "executor", None)
    if executor is None:
        executor = _local.executor = ThreadPoolExecutor(max_workers=1)
    limit = hard_limit(options.point_timeout, options.timeout_grace)
    future = executor.submit(_evaluate_plain, task, options, workspace)
    try:
        return future.result(timeout=limit)
    except FutureTimeout:
        # The stuck thread cannot be killed; leave it (and its solvers) behind.
        executor.shutdown(wait=False)
        _local.executor = None
        _local.workspace = None
        return timeout_row(task, limit, f"{worker_name()} thread abandoned")


CONNECT_TIMEOUT = 30.0
"""How long :func:`connect` waits for a Dask scheduler to answer [s]."""


def connect(scheduler: Any, timeout: float | None = None) -> Any:
    """A ``distributed.Client`` of ``scheduler`` (an address, or a ``Client`` returned as is).

    Raises:
        SweepError: The scheduler does not answer within ``timeout`` seconds (default
            :data:`CONNECT_TIMEOUT`).

    """
    from distributed import Client

    if isinstance(scheduler, Client):
        return scheduler
    try:
        return Client(scheduler, timeout=CONNECT_TIMEOUT if timeout is None else timeout)
    except (OSError, TimeoutError, ValueError) as exc:
        raise SweepError(f"--scheduler {scheduler}: cannot reach the Dask scheduler "
                         f"({type(exc).__name__}: {exc})") from None


CLOSE_TIMEOUT = 10.0
"""How long closing a Dask client may take [s] (its scheduler may be gone)."""


def close_client(client: Any) -> None:
    """Close a ``distributed.Client``, quietly when its scheduler is gone.

    After a lost scheduler, the client's reconnection attempt, cancelled by the close, logs
    a traceback that says nothing the sweep's own summary does not.
    """
    import logging

    logger = logging.getLogger("distributed.client")
    level = logger.level
    if client.status != "running":
        logger.setLevel(logging.CRITICAL)
    try:
        client.close(timeout=CLOSE_TIMEOUT)
    except Exception:  # closing is best effort: the rows are stored already
        pass
    finally:
        logger.setLevel(level)


DASK_BATCH_MAX = 4
"""Most points one Dask task evaluates in a row. Each task costs its worker's event loop
messages (the task, its state, the result fetched by the client) whatever the point's size;
a few points per task spread that over them, and the limit keeps load balance and the
points lost with a task small."""
DASK_BATCHES_PER_THREAD = 8
"""Fewest tasks per worker thread before points are batched (the load balance of the tail)."""


def batch_size(points: int, threads: int) -> int:
    """Points per Dask task for ``points`` points on ``threads`` worker threads."""
    return max(1, min(DASK_BATCH_MAX, points // (DASK_BATCHES_PER_THREAD * max(1, threads))))


def evaluate_batch_on_worker(tasks: Sequence[Task], options: Options) -> list[dict[str, Any]]:
    """A Dask task: :func:`evaluate_on_worker` for each of ``tasks``, in order."""
    return [evaluate_on_worker(task, options) for task in tasks]


def run_dask(tasks: Sequence[Task], options: Options,
             scheduler: Any) -> Generator[dict[str, Any], None, None]:
    """Evaluate ``tasks`` on a Dask cluster: ``scheduler`` is an address or a ``Client``.

    Points travel in batches of :func:`batch_size` (one Dask task each). Yields rows as
    tasks complete; a task that fails (a fault: see the module) yields a fault row for each
    of its points. Closing the iterator cancels the remaining tasks (and closes a client it
    made itself).
    """
    from distributed import Client, as_completed

    own = not isinstance(scheduler, Client)
    client = connect(scheduler)
    futures: dict[Any, list[Task]] = {}
    try:
        size = batch_size(len(tasks), sum(client.nthreads().values()))
        for start in range(0, len(tasks), size):
            batch = list(tasks[start:start + size])
            key = f"optgait-points-{batch[0].index}-{os.getpid()}-{time.time_ns()}"
            future = client.submit(evaluate_batch_on_worker, batch, options, pure=False,
                                   key=key)
            futures[future] = batch
        for future in as_completed(list(futures)):
            try:
                rows = future.result()
            except Exception as exc:  # evaluate() returns the point's own failures as rows
                text = (str(exc).strip().splitlines() or [""])[0].replace(future.key, "<point>")
                rows = [fault_row(task, f"Dask {type(exc).__name__}: {text}")
                        for task in futures[future]]
            yield from rows
    finally:
        pending = [f for f in futures if not f.done()]
        if pending and client.status == "running":
            client.cancel(pending)
        if own:
            close_client(client)
