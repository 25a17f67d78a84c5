"""Figures drawn by other processes, made ready while the main process solves.

Importing matplotlib and optgait's figure modules takes a third of a second or more, the
first figure drawn in a process loads fonts and the PNG encoder, making a figure's panels
and their ticks is a large part of drawing it, and so is measuring and laying out its
texts. :class:`FigureWorkers` starts a server process before the solve that does the first
three (one :class:`~optgait.plot.canvas.Blank` per figure), then lays out the figures' fixed
texts and likely tick labels (:func:`optgait.plot.canvas.learn_texts`) while the main
process builds, solves and verifies; the figures are then drawn by forked copies of the
server in parallel, each taking the next figure until none is left, while the main process
writes the arrays. The main process never imports matplotlib.

The server is a fresh interpreter (the caller may hold threads, which make a ``fork`` of
it unsafe, and ``multiprocessing``'s ``spawn`` would import the caller's main script
again), or, asked for by a caller that knows it holds none (``optgait solve``:
``FigureWorkers(fork=True)``, :func:`can_fork`), a fork of the caller: the server then
skips an interpreter's start and the imports the two share (NumPy, optgait's problem and
solution modules). Its copies are forked from the server, which has no threads, and so
inherit its imports and caches, draw with the cyclic garbage collector off (figures make
many cyclic objects; it cost about 15 % of the drawing) and exit, leaving the server as it
was. Jobs and outcomes travel pickled through two pipes. The server and its copies ignore
Ctrl-C, which is the caller's to handle. A server that died is replaced by drawing in the
calling process; an error inside a figure is raised in the caller, as if it had drawn the
figure itself, with a note that names the figure and holds the traceback of the process
that drew it. This module imports neither NumPy nor matplotlib, so that a caller can start
the server before it imports anything heavy itself (``optgait solve`` imports NumPy and
``optgait.solution`` first only when it forks the server, which then has them).
"""

from __future__ import annotations

import gc
import multiprocessing
import os
import pickle
import signal
import subprocess
import sys
import threading
import time
import traceback
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from multiprocessing.connection import Connection
from pathlib import Path
from types import TracebackType
from typing import TYPE_CHECKING, Any, Literal, NoReturn, TypeAlias

if TYPE_CHECKING:  # the caller starts the server before it imports NumPy: this module does not
    from multiprocessing.sharedctypes import Synchronized

    import numpy as np

    from optgait.plot.canvas import Blank
    from optgait.solution import Solution

DRAWERS = 4
"""Processes drawing at once (forked copies of the server), at most the CPUs this process
may run on: a verified solve's seven figures keep up to four of them busy."""


GAIT_FIGURES = ("footprints", "time_series", "stability_circle")
"""The keys of :data:`optgait.plot.gait.FIGURES`, in its order."""
WHOLEBODY_FIGURES = ("wholebody_torques", "wholebody_sole_forces", "wholebody_stick",
                     "wholebody_zmp")
"""The keys of :data:`optgait.plot.wholebody.FIGURES`, in its order."""
PANELS = {"footprints": 1, "time_series": 3, "stability_circle": 2, "wholebody_torques": 3,
          "wholebody_sole_forces": 4, "wholebody_stick": 3, "wholebody_zmp": 3}
"""Panels of each figure of a verified seed 002 walk (the torques have one per group of
joints): the server's blanks hold as many (one a figure needs beyond them is made then)."""


@dataclass(frozen=True)
class FigureJob:
    """One figure to draw: which module's figure, from what data, into which file."""

    family: Literal["gait", "wholebody"]
    """``gait``: :data:`optgait.plot.gait.FIGURES`, drawn from a ``Solution``;
    ``wholebody``: :data:`optgait.plot.wholebody.FIGURES`, from ``wholebody.npz``'s
    arrays."""
    name: str
    """The figure's key in that table; the file is ``<name>.png``."""
    path: Path
    """The PNG file to write (parent directories are created)."""


def figure_jobs(solution: Solution | None, wholebody: Mapping[str, np.ndarray] | None,
                figures_dir: Path) -> list[FigureJob]:
    """Every figure of an output directory's ``figures_dir``, in the order they are listed.

    The names are those of :data:`optgait.plot.gait.FIGURES` and
    :data:`optgait.plot.wholebody.FIGURES` (the whole-body ones in ``wholebody/``),
    repeated here so that listing them imports no matplotlib (a test keeps them equal).
    """
    jobs = [FigureJob("gait", name, figures_dir / f"{name}.png")
            for name in GAIT_FIGURES] if solution is not None else []
    if wholebody is not None:
        jobs += [FigureJob("wholebody", name, figures_dir / "wholebody" / f"{name}.png")
                 for name in WHOLEBODY_FIGURES]
    return jobs


def draw(job: FigureJob, solution: Solution | None,
         wholebody: Mapping[str, np.ndarray] | None, blank: Blank | None = None) -> Path:
    """Draw ``job``'s figure from the data of its family; return the PNG's path.

    ``blank``: the figure and panels made ahead for it (the same figure).
    """
    if job.family == "gait":
        from optgait.plot.gait import FIGURES

        assert solution is not None
        return FIGURES[job.name](solution, job.path, blank)
    from optgait.plot.canvas import save
    from optgait.plot.wholebody import FIGURES as WHOLEBODY

    assert wholebody is not None
    return save(WHOLEBODY[job.name](wholebody, blank), job.path)


READY = "ready"
"""The server's first message: imported, warmed up and its blanks made."""
Batch: TypeAlias = "tuple[list[FigureJob], Solution | None, Mapping[str, np.ndarray] | None]"
"""What the server draws: the jobs and the data they read."""
Outcome = tuple[Literal["ok", "error"], Any]
"""A job's result: ``("ok", path)`` or ``("error", the exception raised)``."""


class FigureWorkers:
    """A server process that imports and warms the figure modules, then draws on request.

    Use as a context manager around the work whose results the figures show; between
    :meth:`submit` and :meth:`results` the caller is free to do other work.
    """

    def __init__(self, drawers: int = DRAWERS, fork: bool = False) -> None:
        """Start the server.

        ``fork``: fork this process for it, where :func:`can_fork` allows, instead of
        starting a fresh interpreter (the caller should have imported what the figures
        need and it needs too, ``optgait.solution``, before: the server then has it).
        """
        self._reader, server_writes = _pipe()
        server_reads, self._writer = _pipe()
        drawers = max(1, min(drawers, _usable_cpus()))
        self._pending: Batch | None = None
        self._ready = False
        # The server is born ignoring Ctrl-C, the caller's to handle (an exec keeps the
        # setting; a fork cannot be reached before it is inside _serve_forked). Signals:
        # the main thread only (a fork happens only there, can_fork).
        main = threading.current_thread() is threading.main_thread()
        previous = signal.signal(signal.SIGINT, signal.SIG_IGN) if main else None
        try:
            self._process = _start(server_reads, server_writes, (self._reader, self._writer),
                                   drawers, fork and can_fork())
        finally:
            if main:
                signal.signal(signal.SIGINT, previous)
            server_reads.close()  # the server's ends: its death then ends our reads
            server_writes.close()

    def wait_ready(self) -> bool:
        """Wait until the server has warmed up and made its blanks; ``False`` if it is gone.

        (A batch sent before then has the blanks made by the time it came.)
        """
        if not self._ready and self._process is not None:
            try:
                self._ready = self._reader.recv() == READY
            except (EOFError, OSError):
                self._stop()
        return self._ready

    @property
    def pid(self) -> int | None:
        """The server's process id (``None`` once it is stopped)."""
        return None if self._process is None else self._process.pid

    def submit(self, jobs: Sequence[FigureJob], solution: Solution | None,
               wholebody: Mapping[str, np.ndarray] | None) -> None:
        """Hand ``jobs`` to the server (or keep them for :meth:`results` if it is gone)."""
        self._pending = (list(jobs), solution, wholebody)
        if self._process is None:
            return
        try:
            self._writer.send(self._pending)
        except OSError:  # the server died: the figures are drawn here instead
            self._stop()

    def results(self) -> list[Path]:
        """The PNG path of every submitted job, in order, once all are drawn.

        Raises what a figure's drawing raised.
        """
        assert self._pending is not None, "submit() first"
        jobs, solution, wholebody = self._pending
        self._pending = None
        outcomes: list[Outcome] | None = None
        if self.wait_ready():
            try:
                outcomes = self._reader.recv()
            except (EOFError, OSError):  # the server died while drawing: draw them here
                self._stop()
        if outcomes is None:
            outcomes = [("ok", draw(job, solution, wholebody)) for job in jobs]
        for kind, value in outcomes:
            if kind == "error":
                raise value
        return [Path(value) for _, value in outcomes]

    def close(self) -> None:
        """Stop the server: it exits when its connection closes."""
        self._writer.close()
        self._reader.close()
        if self._process is not None:
            try:
                self._process.wait(timeout=5.0)
            except subprocess.TimeoutExpired:
                self._stop()
            self._process = None

    def _stop(self) -> None:
        if self._process is not None:
            self._process.kill()
            self._process.wait()
            self._process = None

    def __enter__(self) -> FigureWorkers:
        return self

    def __exit__(self, kind: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        if kind is not None:  # no figures will be asked for: do not wait for the warm-up
            self._stop()
        self.close()


def _start(reads: Connection, writes: Connection, callers: tuple[Connection, ...],
           drawers: int, fork: bool) -> subprocess.Popen[bytes] | _Forked | None:
    """The server, serving on ``reads`` and ``writes``.

    A fork of this process (``fork``), else a fresh interpreter; None where neither starts
    (the figures are then drawn by the caller).
    """
    if fork:
        try:
            return _Forked.start(reads, writes, callers, drawers)
        except OSError:  # no fork here after all: the fresh interpreter
            pass
    # the collector off while the server imports and warms up (serve turns it on)
    code = (f"import gc, sys; gc.disable(); sys.path[:0] = {[p for p in sys.path if p]!r}; "
            f"from optgait.figure_workers import serve; serve({reads.fileno()}, "
            f"{writes.fileno()}, {drawers})")
    try:
        return subprocess.Popen([sys.executable, "-c", code], stdin=subprocess.DEVNULL,
                                pass_fds=(reads.fileno(), writes.fileno()))
    except (OSError, ValueError):  # no server here (no pass_fds)
        return None


def can_fork() -> bool:
    """Whether :class:`FigureWorkers` may fork this process for its server.

    Only a process with one thread (a fork keeps only the calling one, and with it any lock
    another held) and NumPy's BLAS on one thread (OpenBLAS starts its own threads when NumPy
    is imported, which the ``threading`` module does not count; ``optgait solve`` sets
    ``OPENBLAS_NUM_THREADS=1``), on a system with ``fork``.
    """
    return (hasattr(os, "fork") and threading.active_count() == 1
            and os.environ.get("OPENBLAS_NUM_THREADS") == "1")


class _Forked:
    """The server as a fork of this process.

    What :class:`FigureWorkers` needs of a ``Popen``: ``pid``, ``kill``, ``wait``.
    """

    def __init__(self, pid: int) -> None:
        self.pid = pid
        self._code: int | None = None

    @classmethod
    def start(cls, reads: Connection, writes: Connection, callers: tuple[Connection, ...],
              drawers: int) -> _Forked:
        """Fork the server, serving on ``reads`` and ``writes``.

        It closes the ``callers`` ends (else its reads would never see the caller close its).
        """
        for stream in (sys.stdout, sys.stderr):  # what is buffered would be written twice
            try:
                stream.flush()
            except (OSError, ValueError):  # a closed pipe or stream: nothing to write twice
                pass
        pid = os.fork()
        if pid == 0:
            _serve_forked(reads, writes, callers, drawers)
        return cls(pid)

    def kill(self) -> None:
        if self._code is None:
            try:
                os.kill(self.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass

    def wait(self, timeout: float | None = None) -> int:
        """Its exit status, once it has exited.

        Raises ``subprocess.TimeoutExpired`` after ``timeout`` seconds.
        """
        deadline = None if timeout is None else time.monotonic() + timeout
        while self._code is None:
            try:
                pid, status = os.waitpid(self.pid, 0 if deadline is None else os.WNOHANG)
            except ChildProcessError:  # reaped elsewhere (e.g. a SIGCHLD handler): gone
                self._code = -1
                break
            if pid:
                self._code = os.waitstatus_to_exitcode(status)
            elif deadline is not None and time.monotonic() > deadline:
                raise subprocess.TimeoutExpired(f"figure server {self.pid}", timeout or 0.0)
            else:
                time.sleep(0.005)
        return self._code


def _serve_forked(reads: Connection, writes: Connection, callers: tuple[Connection, ...],
                  drawers: int) -> NoReturn:
    """The forked server (:class:`_Forked`): serve, then exit; never back into the caller."""
    code = 1
    try:
        for conn in callers:
            conn.close()
        devnull = os.open(os.devnull, os.O_RDONLY)
        os.dup2(devnull, 0)
        os.close(devnull)
        gc.disable()  # as the fresh interpreter's: serve turns it on
        serve(reads.fileno(), writes.fileno(), drawers)
        code = 0
    except BaseException:
        traceback.print_exc()
    finally:
        os._exit(code)


def _usable_cpus() -> int:
    """The CPUs this process may run on (its affinity mask where the system has one)."""
    if hasattr(os, "sched_getaffinity"):
        return len(os.sched_getaffinity(0)) or 1
    return os.cpu_count() or 1


def _pipe() -> tuple[Connection, Connection]:
    """A one-way pipe: (the end that reads, the end that writes)."""
    read, write = os.pipe()
    return Connection(read, writable=False), Connection(write, readable=False)


def serve(receive: int, send: int, drawers: int) -> None:
    """The server of :class:`FigureWorkers`: import and warm up, then draw on request.

    Each batch is read from the file descriptor ``receive``, drawn by ``drawers`` forked
    copies of the server (which inherit its imports, caches and blanks, and leave its
    memory as it was: each copy uses up its own copy of a blank) and its outcomes written to
    ``send``, until the caller closes its end.
    """
    from optgait.plot.canvas import warm_up

    conn_in = Connection(receive, writable=False)
    conn_out = Connection(send, readable=False)
    warm_up()
    blanks: dict[str, Blank] = {}
    _make_blanks(blanks, conn_in)  # and turns the collector on
    conn_out.send(READY)
    _learn_texts(conn_in)
    fork = multiprocessing.get_context("fork")
    while True:
        _make_blanks(blanks, conn_in)  # those a batch that came early left unmade
        try:
            jobs, solution, wholebody = conn_in.recv()
        except (EOFError, OSError):  # the caller is done: exit without the slow clean-up
            sys.stdout.flush()
            sys.stderr.flush()
            os._exit(0)
        counter: Synchronized[int] = fork.Value("i", 0)
        copies = []
        for _ in range(min(drawers, len(jobs))):
            inbox, outbox = fork.Pipe(duplex=False)
            copy = fork.Process(target=_draw_copy, args=(jobs, solution, wholebody, blanks,
                                                         counter, outbox))
            copy.start()
            outbox.close()
            copies.append((copy, inbox))
        outcomes: dict[int, Outcome] = {}
        for _, inbox in copies:
            try:
                outcomes.update(inbox.recv())
            except EOFError:  # the copy died: whatever it took is drawn again here
                pass
            inbox.close()
        for i in range(len(jobs)):
            if i not in outcomes:  # without a blank: the server's stay unused
                outcomes[i] = _outcome(jobs[i], solution, wholebody)
        try:
            conn_out.send([outcomes[i] for i in range(len(jobs))])
        except (OSError, ValueError):
            os._exit(0)
        for copy, _ in copies:  # after the answer: the caller need not wait for their exit
            copy.join()


def _make_blanks(blanks: dict[str, Blank], conn: Connection) -> None:
    """Add a blank of each figure of :data:`PANELS` missing from ``blanks``.

    Until a batch is waiting on ``conn``: its figures are drawn with the blanks made by then.
    """
    from optgait.plot.canvas import Blank

    missing = [name for name in PANELS if name not in blanks]
    if not missing:
        return
    gc.disable()
    for name in missing:
        if conn.poll():
            break
        blanks[name] = Blank(PANELS[name])
    # the blanks (and the first time, the imports) live as long as the server: no
    # collection need scan them again
    gc.freeze()
    gc.enable()


def served_texts() -> list[tuple[str, float]]:
    """What the server lays out ahead, each as (text, font size [pt]).

    The figures' fixed texts, then the likely tick labels, the smallest first.
    """
    from optgait.plot import gait, wholebody
    from optgait.plot.canvas import TICK_LABEL_SIZE, tick_labels

    return [*gait.fixed_texts(), *wholebody.fixed_texts(),
            *((label, TICK_LABEL_SIZE) for label in tick_labels())]


def _learn_texts(conn: Connection) -> None:
    """Measure and lay out :func:`served_texts`, ahead.

    Until a batch is waiting on ``conn``: the copies then find most of their text work done.
    """
    from optgait.plot.canvas import learn_texts

    gc.disable()
    learn_texts(served_texts(), stop=conn.poll)
    gc.freeze()  # kept as long as the server, as the blanks
    gc.enable()


FONT_SUFFIXES = (".ttf", ".otf", ".ttc", ".afm", ".pfa", ".pfb")
"""Endings of the font files matplotlib keeps open (FreeType reads glyphs from them)."""


def own_font_files(fd_dir: Path = Path("/proc/self/fd")) -> int:
    """Give this process its own file offset in each font file it holds open; return how many.

    matplotlib keeps a font's file open and FreeType reads each glyph from it by a seek and
    a read; a forked copy shares the offset of its parent's open file, so two copies loading
    glyphs at once read each other's places (FreeType then fails with "invalid outline").
    Each such descriptor is replaced by a new open of the same file at the same offset.
    ``fd_dir``: the directory listing this process's descriptors (Linux); without it
    nothing is done.
    """
    try:
        entries = list(fd_dir.iterdir())
    except OSError:
        return 0
    count = 0
    for entry in entries:
        try:
            fd = int(entry.name)
            target = os.readlink(entry)
        except (ValueError, OSError):  # not a descriptor, or closed since the listing
            continue
        if not target.lower().endswith(FONT_SUFFIXES):
            continue
        try:
            offset = os.lseek(fd, 0, os.SEEK_CUR)
            own = os.open(target, os.O_RDONLY)
        except OSError:
            continue
        try:
            os.lseek(own, offset, os.SEEK_SET)
            os.dup2(own, fd, inheritable=False)
            count += 1
        finally:
            os.close(own)
    return count


def _draw_copy(jobs: list[FigureJob], solution: Solution | None,
               wholebody: Mapping[str, np.ndarray] | None, blanks: Mapping[str, Blank],
               counter: Synchronized[int], send: Connection) -> None:
    """A forked copy of the server: draw jobs until none is left, send their outcomes."""
    gc.disable()  # figures make many cyclic objects, and this process ends after them
    own_font_files()
    send.send(_take_jobs(jobs, solution, wholebody, blanks, counter))
    send.close()


def _take_jobs(jobs: list[FigureJob], solution: Solution | None,
               wholebody: Mapping[str, np.ndarray] | None, blanks: Mapping[str, Blank],
               counter: Synchronized[int]) -> dict[int, Outcome]:
    """Draw the next job not yet taken by another process, until none is left."""
    outcomes: dict[int, Outcome] = {}
    while True:
        with counter.get_lock():
            i = counter.value
            counter.value += 1
        if i >= len(jobs):
            return outcomes
        outcomes[i] = _outcome(jobs[i], solution, wholebody, blanks.get(jobs[i].name))


def _outcome(job: FigureJob, solution: Solution | None,
             wholebody: Mapping[str, np.ndarray] | None,
             blank: Blank | None = None) -> Outcome:
    try:
        return ("ok", draw(job, solution, wholebody, blank))
    except Exception as exc:  # raised again in the caller, which would have drawn it
        # the traceback stays in this process: the note carries it, and names the figure
        note = (f"while drawing the figure {job.name!r} in the figure process (pid "
                f"{os.getpid()}):\n{traceback.format_exc().rstrip()}")
        try:
            exc.add_note(note)
            pickle.dumps(exc)
        except Exception:  # an exception that cannot travel: its type, message and note do
            error = RuntimeError(f"{job.name}: {type(exc).__name__}: {exc}")
            error.add_note(note)
            return ("error", error)
        return ("error", exc)
