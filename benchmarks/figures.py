"""Time to draw the figures of each bundled problem: today's code against an older commit's.

Each problem is solved once (banded backend, whole-body verification on) and its figures
are then drawn again and again from the same data into a scratch directory: the three
point-mass figures of ``optgait.plot.gait_figures`` and the four whole-body figures of
``optgait.plot.wholebody.wholebody_figures``. The older path is the same two modules as
they were at ``--baseline`` (read with ``git show`` and run in this process on the same
data, each figure drawn by the two in turn), so both are measured under the same load.
Beside them, today's figures drawn into blanks (``optgait.plot.canvas.Blank``: the panels
and their ticks made before the data, as the figure server makes them while the command
solves), and the time that making the blanks took; and drawn into blanks with the texts the
figure server lays out ahead (``served``: the figures' fixed texts and likely tick labels,
``optgait.figure_workers``), and the time that learning them took. Before each figure is
timed, the texts today's canvas keeps (``optgait.plot.agg``) are forgotten, or set to what
the server keeps, so no path finds the texts the one before it drew.

    python benchmarks/figures.py                # full grids, median of 3 rounds
    python benchmarks/figures.py --smoke        # one coarse problem, one round (the tests)

Each problem's figures are also drawn from its saved files by a fresh interpreter, as
``optgait solve`` drew them once after its solve until the figure server: the import of the
figure modules and the first drawing of each figure (fonts, mathtext) are then included.
Beside it, the figure server that ``optgait solve`` now starts before its solve
(:mod:`optgait.figure_workers`), warmed up: the wall time from handing it the figures to
having them, which is what the command waits for after its solve.

Wall and CPU times are medians over the rounds; the machine may be shared, so the load
average is recorded before and after.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Mapping
from pathlib import Path
from types import ModuleType
from typing import Any

import numpy as np
from _common import machine

import optgait
from optgait.figure_workers import DRAWERS, PANELS, FigureWorkers, figure_jobs, served_texts
from optgait.pipeline import run
from optgait.plot import agg
from optgait.plot import gait as gait_plot
from optgait.plot import wholebody as wholebody_plot
from optgait.plot.canvas import Blank, learn_texts
from optgait.problem import load_problem
from optgait.solution import Solution

ROOT = Path(__file__).resolve().parent.parent
PROBLEMS = ("seed000_wap2_exo", "seed001_human_like", "seed001_human_like_sec4",
            "seed002_biped14_walk")
BASELINE = "3956c16"
"""The last commit before the figures were made fast (constrained layout, 150 dpi)."""

Draw = Callable[[Path, Blank | None], None]
"""Draws one figure into a directory (into the blank given, where the modules take one)."""


def old_modules(revision: str) -> tuple[ModuleType, ModuleType] | None:
    """``optgait.plot.gait`` and ``optgait.plot.wholebody`` as they were at ``revision``.

    ``None`` when git or the revision is not at hand (a source archive without history).
    """
    modules = []
    for name in ("gait", "wholebody"):
        try:
            source = subprocess.run(["git", "-C", str(ROOT), "show",
                                     f"{revision}:optgait/plot/{name}.py"], check=True,
                                    capture_output=True, text=True).stdout
        except (OSError, subprocess.CalledProcessError):
            return None
        spec = importlib.util.spec_from_loader(f"_baseline_{name}", loader=None)
        assert spec is not None
        module = importlib.util.module_from_spec(spec)
        exec(compile(source, f"{revision}:optgait/plot/{name}.py", "exec"), module.__dict__)
        modules.append(module)
    return modules[0], modules[1]


def figure_calls(gait: ModuleType, wholebody: ModuleType, sol: Solution,
                 data: Mapping[str, np.ndarray]) -> dict[str, Draw]:
    """Figure name -> a call drawing it (built and saved as a PNG) into a directory."""
    calls: dict[str, Draw] = {}
    for name, plot in gait.FIGURES.items():
        def draw_gait(out: Path, blank: Blank | None, plot: Any = plot, name: str = name
                      ) -> None:
            path = out / f"{name}.png"
            plot(sol, path) if blank is None else plot(sol, path, blank)
        calls[name] = draw_gait
    for name, build in wholebody.FIGURES.items():
        def draw(out: Path, blank: Blank | None, build: Any = build, name: str = name) -> None:
            fig = build(data) if blank is None else build(data, blank)
            fig.savefig(out / f"{name}.png", dpi=wholebody.DPI, format="png")
        calls[f"wholebody/{name}"] = draw
    return calls


COLD = """
import sys, time
start = time.perf_counter()
from pathlib import Path
import numpy as np
from optgait.solution import Solution
directory, out, revision = Path(sys.argv[1]), Path(sys.argv[2]), sys.argv[3]
sol = Solution.load(directory / "solution.npz")
data = dict(np.load(directory / "wholebody.npz", allow_pickle=False))
loaded = time.perf_counter()
if revision:
    sys.path.insert(0, sys.argv[4])
    from figures import old_modules
    gait, wholebody = old_modules(revision)
else:
    from optgait.plot import gait, wholebody
imported = time.perf_counter()
gait.gait_figures(sol, out / "figures")
wholebody.wholebody_figures(data, out / "figures" / "wholebody")
print(imported - loaded, time.perf_counter() - imported)
"""
"""A fresh interpreter that imports the figure modules and draws every figure once, as
``optgait solve`` does after its solve: prints the import and the drawing time [s]."""


def cold(directory: Path, revision: str) -> dict[str, float]:
    """Import and drawing time [s] of every figure in a fresh interpreter (``revision``:
    the older modules' commit, or "" for today's)."""
    with tempfile.TemporaryDirectory() as out:
        line = subprocess.run([sys.executable, "-c", COLD, str(directory), out, revision,
                               str(Path(__file__).parent)], check=True, cwd=ROOT,
                              capture_output=True, text=True).stdout
    import_s, draw_s = (float(x) for x in line.split())
    return {"import_s": import_s, "draw_s": draw_s, "total_s": import_s + draw_s}


def measure(name: str, overrides: dict[str, Any], rounds: int,
            baseline: tuple[ModuleType, ModuleType] | None, revision: str) -> dict[str, Any]:
    """Solve ``name`` once, then draw its figures ``rounds`` times on each path.

    ``baseline`` holds the older modules, read at ``revision``; without them only today's
    figures are timed.
    """
    problem = load_problem(ROOT / "problems" / f"{name}.toml", overrides)
    outcome = run(problem, verify=True)
    if outcome.verification is None:
        raise SystemExit(f"{name}: {outcome.status}, no whole-body verification to draw")
    sol, data = outcome.solution, outcome.verification.arrays()
    paths = {"new": figure_calls(gait_plot, wholebody_plot, sol, data)}
    paths["blank"] = paths["new"]  # the same calls, each given a blank made before it
    paths["served"] = paths["new"]  # into a blank, with the server's texts kept
    agg.forget_texts()
    start_cpu = time.process_time()
    learn_texts(served_texts())
    learn_cpu = time.process_time() - start_cpu
    learned = len(agg.kept_texts())
    served = agg.save_texts()
    if baseline is not None:
        paths["old"] = figure_calls(*baseline, sol, data)
    make_cpu: list[float] = []  # making each round's blanks [s]
    wall: dict[str, dict[str, list[float]]] = {p: {f: [] for f in c} for p, c in paths.items()}
    cpu: dict[str, dict[str, list[float]]] = {p: {f: [] for f in c} for p, c in paths.items()}
    with tempfile.TemporaryDirectory() as scratch:
        out = Path(scratch)
        (out / "wholebody").mkdir()
        if rounds > 1:  # warm-up of the full run: fonts, caches, mathtext
            for call in paths["new"].values():
                call(out, None)
        for _ in range(rounds):
            start_cpu = time.process_time()
            blanks = {figure: Blank(PANELS[figure.rsplit("/", 1)[-1]])
                      for figure in paths["new"]}
            make_cpu.append(time.process_time() - start_cpu)
            more = {figure: Blank(PANELS[figure.rsplit("/", 1)[-1]]) for figure in paths["new"]}
            for figure in paths["new"]:
                for path, calls in paths.items():  # each figure's paths take turns
                    blank = {"blank": blanks, "served": more}.get(path, {}).get(figure)
                    if path == "served":
                        agg.restore_texts(served)
                    else:
                        agg.forget_texts()
                    start, start_cpu = time.perf_counter(), time.process_time()
                    calls[figure](out, blank)
                    wall[path][figure].append(time.perf_counter() - start)
                    cpu[path][figure].append(time.process_time() - start_cpu)
        # The figure server of optgait solve, warmed up as it is by the end of a solve:
        # the wall time from handing it the figures to having them all.
        workers_s = []
        with FigureWorkers() as workers:
            workers.wait_ready()
            for _ in range(rounds):
                jobs = figure_jobs(sol, data, out / "workers")
                start = time.perf_counter()
                workers.submit(jobs, sol, data)
                workers.results()
                workers_s.append(time.perf_counter() - start)
        # Fresh interpreters on the saved files: what one command pays, imports included.
        outcome.solution.save(out / "solution.npz")
        outcome.verification.save(out)
        # (no blanks there: the figure server's; the smoke run: today's only)
        cold_paths = [p for p in paths if p not in ("blank", "served")] if rounds > 1 \
            else ["new"]
        cold_runs: dict[str, list[dict[str, float]]] = {path: [] for path in cold_paths}
        for _ in range(rounds):
            for path in cold_paths:  # the paths take turns here too
                cold_runs[path].append(cold(out, revision if path == "old" else ""))
    row: dict[str, Any] = {"problem": name, "samples": len(sol.t), "rounds": rounds,
                           "status": outcome.status,
                           "workers_s": statistics.median(workers_s),
                           "blank_make_cpu_s": statistics.median(make_cpu),
                           "learn_cpu_s": learn_cpu, "learned_texts": learned}
    for path, found in cold_runs.items():
        row[f"{path}_cold"] = {key: statistics.median(r[key] for r in found)
                               for key in found[0]}
    for path in paths:
        row[path] = {figure: statistics.median(times) for figure, times in wall[path].items()}
        row[f"{path}_cpu"] = {figure: statistics.median(times)
                              for figure, times in cpu[path].items()}
        row[f"{path}_total_s"] = statistics.median(
            sum(times[k] for times in wall[path].values()) for k in range(rounds))
        row[f"{path}_cpu_total_s"] = statistics.median(
            sum(times[k] for times in cpu[path].values()) for k in range(rounds))
    return row


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--smoke", action="store_true",
                        help="the seed 002 walk on a 50 ms grid, one round")
    parser.add_argument("--rounds", type=int, default=3, help="rounds of drawing per path")
    parser.add_argument("--baseline", default=BASELINE,
                        help="git revision of the older figure modules ('' for none)")
    parser.add_argument("--out", type=Path, help="write the results as JSON here")
    args = parser.parse_args()
    names = ("seed002_biped14_walk",) if args.smoke else PROBLEMS
    overrides: dict[str, Any] = {"solver.name": "banded"}
    if args.smoke:
        overrides["discretisation.dt"] = 0.05
    rounds = 1 if args.smoke else max(args.rounds, 1)
    baseline = old_modules(args.baseline) if args.baseline else None
    load_before = os.getloadavg()
    rows = [measure(name, overrides, rounds, baseline, args.baseline) for name in names]
    load_after = os.getloadavg()
    for row in rows:
        old = f", old {row['old_total_s']:.3f} s (cpu {row['old_cpu_total_s']:.3f} s)" \
            if "old" in row else ""
        print(f"{row['problem']} ({row['samples']} nodes): figures new "
              f"{row['new_total_s']:.3f} s (cpu {row['new_cpu_total_s']:.3f} s){old}")
        print(f"  into blanks made ahead: {row['blank_total_s']:.3f} s (cpu "
              f"{row['blank_cpu_total_s']:.3f} s); making them: cpu "
              f"{row['blank_make_cpu_s']:.3f} s")
        print(f"  into blanks with the server's texts: {row['served_total_s']:.3f} s (cpu "
              f"{row['served_cpu_total_s']:.3f} s); learning {row['learned_texts']} texts: "
              f"cpu {row['learn_cpu_s']:.3f} s")
        for figure, seconds in row["new"].items():
            before = f"  old {row['old'][figure]:.3f} s" if "old" in row else ""
            print(f"  {figure:34s} new {seconds:.3f} s  into a blank "
                  f"{row['blank'][figure]:.3f} s  served {row['served'][figure]:.3f} s "
                  f"(cpu {row['served_cpu'][figure]:.3f} s){before}")
        for path in ("new", "old"):
            if f"{path}_cold" in row:
                c = row[f"{path}_cold"]
                print(f"  fresh interpreter, {path}: import {c['import_s']:.3f} s + draw "
                      f"{c['draw_s']:.3f} s = {c['total_s']:.3f} s")
        print(f"  figure server of optgait solve (warm, {DRAWERS} drawers): "
              f"{row['workers_s']:.3f} s")
    print(f"optgait imported from {Path(optgait.__file__).parent}")
    print(f"load average {load_before[0]:.1f} before, {load_after[0]:.1f} after "
          f"({os.cpu_count()} CPUs; the machine may be shared)")
    if args.out:
        args.out.write_text(json.dumps({
            "rows": rows, "baseline": args.baseline if baseline else None,
            "optgait": str(Path(optgait.__file__).parent),
            "machine": machine(), "load_average_before": load_before,
            "load_average_after": load_after}, indent=2) + "\n")


if __name__ == "__main__":
    main()
