"""Figures drawn by the server process of ``optgait.figure_workers`` (real processes).

The oracle is the same figure drawn in this process: Agg rasterises deterministically, so
the PNG files must be equal byte for byte.
"""

from __future__ import annotations

import dataclasses
import json
import multiprocessing
import os
import signal
import subprocess
import sys
import time
from multiprocessing.connection import Connection
from pathlib import Path

import numpy as np
import pytest
from conftest import ROOT, coarse_problem

from optgait.figure_workers import (
    GAIT_FIGURES,
    PANELS,
    WHOLEBODY_FIGURES,
    FigureJob,
    FigureWorkers,
    draw,
    figure_jobs,
    own_font_files,
)
from optgait.pipeline import Outcome, run, write_outcome
from optgait.plot.canvas import Blank
from optgait.plot.gait import FIGURES
from optgait.plot.wholebody import FIGURES as WHOLEBODY


@pytest.fixture(scope="module")
def verified() -> Outcome:
    """The seed 002 walk on the coarse grid, verified (every figure has its data)."""
    outcome = run(coarse_problem("seed002_biped14_walk"), verify=True)
    assert outcome.verification is not None
    return outcome


def _reference(outcome: Outcome, jobs: list[FigureJob], into: Path) -> list[bytes]:
    """Each job's PNG drawn in this process, into ``into`` instead of the job's folder."""
    assert outcome.verification is not None
    data = outcome.verification.arrays()
    return [draw(FigureJob(job.family, job.name, into / job.path.name), outcome.solution,
                 data).read_bytes() for job in jobs]


def test_job_names_are_the_figure_tables() -> None:
    assert GAIT_FIGURES == tuple(FIGURES)
    assert WHOLEBODY_FIGURES == tuple(WHOLEBODY)


def test_a_figure_drawn_into_a_blank_is_the_same_figure(verified: Outcome,
                                                        tmp_path: Path) -> None:
    """Every figure drawn into a :class:`Blank` made before its data, with as many panels
    as :data:`PANELS` says, one too few (the figure makes the rest) and one too many (the
    spare is no part of it): the PNG is the plain one, byte for byte."""
    assert verified.verification is not None
    data = verified.verification.arrays()
    jobs = figure_jobs(verified.solution, data, tmp_path / "plain")
    assert [job.name for job in jobs] == list(PANELS)
    plain = [draw(job, verified.solution, data).read_bytes() for job in jobs]
    for extra in (0, -1, 1):
        blanks = [Blank(max(PANELS[job.name] + extra, 0)) for job in jobs]
        drawn = [draw(FigureJob(job.family, job.name, tmp_path / f"blank{extra}" /
                                job.path.name), verified.solution, data, blank)
                 for job, blank in zip(jobs, blanks, strict=True)]
        assert [path.read_bytes() for path in drawn] == plain, extra
        for job, blank in zip(jobs, blanks, strict=True):  # each panel a blank had is used
            assert blank.used and len(blank.panels) == max(extra, 0), job.name
            assert len(blank.figure.axes) == PANELS[job.name], job.name


def test_a_blank_serves_one_figure(verified: Outcome) -> None:
    from optgait.plot.gait import time_series_figure

    blank = Blank(PANELS["time_series"])
    first = time_series_figure(verified.solution, blank)
    second = time_series_figure(verified.solution, blank)  # a fresh figure, not the blank's
    assert first is blank.figure and second is not first
    assert len(first.axes) == len(second.axes) == PANELS["time_series"]


def test_workers_draw_the_same_files(verified: Outcome, tmp_path: Path) -> None:
    assert verified.verification is not None
    data = verified.verification.arrays()
    jobs = figure_jobs(verified.solution, data, tmp_path / "figures")
    assert len(jobs) == len(FIGURES) + len(WHOLEBODY)
    with FigureWorkers() as workers:
        assert workers.wait_ready()  # warmed up, its blanks made, as by the end of a solve
        workers.submit(jobs, verified.solution, data)
        paths = workers.results()
        first = [path.read_bytes() for path in paths]
        workers.submit(jobs, verified.solution, data)  # the server's blanks serve again
        assert workers.results() == paths
        assert workers.pid is not None  # drawn by the server, not here
    assert paths == [job.path for job in jobs]
    reference = _reference(verified, jobs, tmp_path / "here")
    assert first == [path.read_bytes() for path in paths] == reference
    assert all(path.parent == tmp_path / "figures" / ("wholebody" if job.family ==
                                                      "wholebody" else "")
               for path, job in zip(paths, jobs, strict=True))


def test_the_served_output_directory_is_the_plain_writers(verified: Outcome,
                                                          tmp_path: Path) -> None:
    """``write_outcome`` with the figure server (as ``optgait solve`` calls it) and without
    (every figure drawn here, one after the other): the same files, byte for byte, and the
    same report apart from the time it took to write."""
    with FigureWorkers() as workers:
        write_outcome(verified, tmp_path / "served", workers=workers)
    write_outcome(verified, tmp_path / "plain")
    served, plain = ({p.relative_to(root).as_posix(): p for p in root.rglob("*") if p.is_file()}
                     for root in (tmp_path / "served", tmp_path / "plain"))
    assert sorted(served) == sorted(plain) and "figures/wholebody/wholebody_zmp.png" in served
    for name in served:
        if name != "report.json":
            assert served[name].read_bytes() == plain[name].read_bytes(), name
    reports = [json.loads(p["report.json"].read_text()) for p in (served, plain)]
    for report in reports:
        assert report["timing"].pop("write_s") > 0.0
    assert reports[0] == reports[1]


def test_a_dead_server_leaves_the_figures_to_the_caller(verified: Outcome,
                                                        tmp_path: Path) -> None:
    jobs = figure_jobs(verified.solution, None, tmp_path)  # the gait figures only
    with FigureWorkers() as workers:
        assert workers.pid is not None
        os.kill(workers.pid, signal.SIGKILL)
        time.sleep(0.2)  # the kill is asynchronous
        workers.submit(jobs, verified.solution, None)
        paths = workers.results()
        assert workers.pid is None and not workers.wait_ready()
    assert [p.read_bytes() for p in paths] == _reference(verified, jobs, tmp_path / "here")


def test_the_server_ignores_ctrl_c(verified: Outcome, tmp_path: Path) -> None:
    jobs = figure_jobs(verified.solution, None, tmp_path)[:1]
    with FigureWorkers() as workers:
        pid = workers.pid
        assert pid is not None
        os.kill(pid, signal.SIGINT)  # as a terminal's Ctrl-C reaches the process group
        workers.submit(jobs, verified.solution, None)
        assert workers.results() == [jobs[0].path]
        assert workers.pid == pid  # drawn by the server, which is still there
    assert jobs[0].path.read_bytes() == _reference(verified, jobs, tmp_path / "here")[0]


def test_an_error_in_a_figure_reaches_the_caller(verified: Outcome, tmp_path: Path) -> None:
    jobs = [FigureJob("gait", "no_such_figure", tmp_path / "x.png")]
    with FigureWorkers() as workers:
        workers.submit(jobs, verified.solution, None)
        with pytest.raises(KeyError, match="no_such_figure"):
            workers.results()
        assert workers.pid is not None  # the server survives a failed figure


def test_a_figure_failing_in_the_server_is_named_with_its_traceback(verified: Outcome,
                                                                     tmp_path: Path) -> None:
    """An error raised inside a figure's plotting code reaches the caller with a note that
    names the figure and holds the drawing process's traceback (lost in the pickle else)."""
    assert verified.verification is not None
    data = dict(verified.verification.arrays())
    del data["tau"]  # the torque figure reads it
    jobs = [job for job in figure_jobs(None, data, tmp_path)
            if job.name in ("wholebody_torques", "wholebody_zmp")]
    with FigureWorkers() as workers:
        workers.submit(jobs, None, data)
        with pytest.raises(KeyError, match="tau") as caught:
            workers.results()
        assert workers.pid is not None  # drawn by the server, which survives
    notes = "\n".join(getattr(caught.value, "__notes__", []))
    assert "'wholebody_torques'" in notes and "figure process" in notes
    assert "plot/wholebody.py" in notes and "torques_figure" in notes  # where it was raised
    assert (tmp_path / "wholebody" / "wholebody_zmp.png").is_file()  # the others are drawn


def test_a_figure_failure_writes_nothing_and_keeps_the_previous_results(
        verified: Outcome, tmp_path: Path) -> None:
    """A figure that fails in the figure process while ``write_outcome`` writes the arrays:
    the error reaches the caller naming the figure, no file of the new results is left,
    and the directory it was to replace is untouched."""
    assert verified.verification is not None
    ver = verified.verification
    broken = dataclasses.replace(verified, verification=dataclasses.replace(ver,
                                                                            tau=ver.tau[:0]))
    out = tmp_path / "out"
    out.mkdir()
    (out / "report.json").write_text("previous result\n")
    with FigureWorkers() as workers, pytest.raises(ValueError) as caught:
        write_outcome(broken, out, overwrite=True, workers=workers)
    assert "'wholebody_torques'" in "\n".join(getattr(caught.value, "__notes__", []))
    assert [p.name for p in out.iterdir()] == ["report.json"]
    assert (out / "report.json").read_text() == "previous result\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]  # no temporary sibling


def test_figure_workers_import_neither_numpy_nor_matplotlib() -> None:
    """``optgait solve`` starts the server before it imports NumPy itself."""
    code = ("import sys, optgait.figure_workers; "
            "print('numpy' in sys.modules, 'matplotlib' in sys.modules)")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=60, check=True, env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert proc.stdout.split() == ["False", "False"]


def test_solve_draws_figures_without_matplotlib_in_its_process(tmp_path: Path) -> None:
    code = ("import sys; from optgait.cli import main; "
            f"code = main(['solve', {str(ROOT / 'problems' / 'seed001_human_like.toml')!r}, "
            "'--set', 'discretisation.dt=0.05', '--out', 'out', '--quiet']); "
            "print(code, 'matplotlib' in sys.modules)")
    proc = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True,
                          text=True, timeout=120, check=False,
                          env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert proc.stdout.split() == ["0", "False"], proc.stderr
    drawn = sorted(p.relative_to(tmp_path / "out").as_posix()
                   for p in (tmp_path / "out" / "figures").rglob("*.png"))
    assert drawn == sorted([f"figures/{n}.png" for n in FIGURES]
                           + [f"figures/wholebody/{n}.png" for n in WHOLEBODY])
    assert not np.any([p.name.startswith(".") for p in tmp_path.iterdir()])


def _offset_after_the_parent_seeks(fd: int, own: bool, ready: Connection,
                                   moved: Connection) -> None:
    """A forked child: (optionally) own its font files, then report fd's offset after the
    parent moved its own."""
    count = own_font_files() if own else 0
    ready.send(count)
    moved.recv()
    ready.send(os.lseek(fd, 0, os.SEEK_CUR))


@pytest.mark.skipif(not Path("/proc/self/fd").is_dir(), reason="needs /proc/self/fd")
def test_a_forked_copy_reads_its_font_files_at_its_own_offset() -> None:
    """Two processes forked from one share the offset of each file it held open, so glyphs
    loaded at once by two copies were read from each other's places. After own_font_files
    the child's offset no longer moves with the parent's; without it, it does (the control,
    which shows the test would fail)."""
    from matplotlib.font_manager import FontProperties, findfont

    fork = multiprocessing.get_context("fork")
    with open(findfont(FontProperties()), "rb", buffering=0) as font_file:
        fd = font_file.fileno()
        for own, expected in ((True, 100), (False, 5000)):
            os.lseek(fd, 100, os.SEEK_SET)
            ready_child, ready_parent = fork.Pipe()
            moved_child, moved_parent = fork.Pipe()
            child = fork.Process(target=_offset_after_the_parent_seeks,
                                 args=(fd, own, ready_child, moved_child))
            child.start()
            count = ready_parent.recv()
            assert count >= (1 if own else 0)  # this file at least (matplotlib's too)
            os.lseek(fd, 5000, os.SEEK_SET)
            moved_parent.send(None)
            assert ready_parent.recv() == expected, own
            child.join(timeout=10)
            assert child.exitcode == 0


FORKED_SERVER = """
import json, os, signal, sys, threading, time
from pathlib import Path
os.environ["OPENBLAS_NUM_THREADS"] = "1"  # as the console script sets it, before NumPy
import numpy as np
from optgait.figure_workers import FigureJob, FigureWorkers, can_fork, draw, figure_jobs
from optgait.solution import Solution

out, data = Path(sys.argv[1]), Path(sys.argv[2])
solution = Solution.load(data / "solution.npz")
arrays = dict(np.load(data / "wholebody.npz"))
found = {"can_fork": can_fork()}
with FigureWorkers(fork=True) as workers:
    pid = workers.pid
    found["forked"] = (Path(f"/proc/{pid}/cmdline").read_bytes()
                       == Path("/proc/self/cmdline").read_bytes())
    os.kill(pid, signal.SIGINT)  # ignored, as by the fresh interpreter's server
    jobs = figure_jobs(solution, arrays, out / "served")
    workers.submit(jobs, solution, arrays)
    served = workers.results()
    found["still_served"] = workers.pid == pid
here = [draw(FigureJob(j.family, j.name, out / "here" / j.path.name), solution, arrays)
        for j in jobs]
found["same_files"] = [a.read_bytes() == b.read_bytes() for a, b in zip(served, here)]
with FigureWorkers(fork=True) as workers:  # a dead forked server: drawn here instead
    os.kill(workers.pid, signal.SIGKILL)
    time.sleep(0.2)
    jobs = figure_jobs(solution, None, out / "dead")
    workers.submit(jobs, solution, None)
    found["dead_drawn_here"] = [p.read_bytes() for p in workers.results()] == [
        p.read_bytes() for p in here[:len(jobs)]]
    found["dead_gone"] = workers.pid is None
thread = threading.Thread(target=time.sleep, args=(0.5,))
thread.start()
found["can_fork_with_a_thread"] = can_fork()
with FigureWorkers(fork=True) as workers:  # a fresh interpreter instead
    found["exec_with_a_thread"] = (Path(f"/proc/{workers.pid}/cmdline").read_bytes()
                                   != Path("/proc/self/cmdline").read_bytes())
thread.join()
print(json.dumps(found))
"""


@pytest.mark.skipif(not hasattr(os, "fork") or not Path("/proc/self/cmdline").is_file(),
                    reason="needs fork and /proc")
def test_a_forked_server_draws_the_same_files(verified: Outcome, tmp_path: Path) -> None:
    """``FigureWorkers(fork=True)`` (as ``optgait solve`` starts it) in a fresh interpreter
    with one thread: the server is a fork of it (its command line), ignores Ctrl-C, draws
    the files this process draws, byte for byte; killed, the caller draws them; with a
    second thread running, a fresh interpreter serves instead."""
    write_outcome(verified, tmp_path / "data", figures=False)
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    env.pop("OPENBLAS_NUM_THREADS", None)
    proc = subprocess.run([sys.executable, "-c", FORKED_SERVER, str(tmp_path),
                           str(tmp_path / "data")], capture_output=True, text=True,
                          timeout=120, check=False, env=env)
    assert proc.returncode == 0, proc.stderr
    found = json.loads(proc.stdout)
    assert found == {"can_fork": True, "forked": True, "still_served": True,
                     "same_files": [True] * 7, "dead_drawn_here": True, "dead_gone": True,
                     "can_fork_with_a_thread": False, "exec_with_a_thread": True}, found


def test_can_fork_asks_for_a_single_threaded_blas(monkeypatch: pytest.MonkeyPatch) -> None:
    from optgait.figure_workers import can_fork

    monkeypatch.delenv("OPENBLAS_NUM_THREADS", raising=False)
    assert not can_fork()  # OpenBLAS may have started threads of its own
    monkeypatch.setenv("OPENBLAS_NUM_THREADS", "4")
    assert not can_fork()
