"""The whole `optgait solve` command, as a user runs it: wall time and where it goes.

Each run is a fresh interpreter running ``optgait solve PROBLEM --out DIR --force`` with the
default options (``solver.name = 'auto'``: the banded backend, whole-body verification and
its correction loop, figures), and beside it the same command with
``--set solver.name=ipopt``, and the default command of older commits (``--baseline REV
...``, each exported with ``git archive`` and run from its own tree on the same problem
file). The
paths take turns, so that the shared machine's drift hits them alike.

The breakdown comes from the report each run writes: ``build`` (the NLP and the solver's
set-up), ``solve`` (the first solve), ``verify`` (every whole-body verification of the
correction loop), ``resolve`` (the loop's re-solves), ``write`` (figures, arrays and the
URDF; the figures are drawn by other processes from this commit on). ``start`` is a
separate interpreter importing what the command imports before it solves; ``other`` is the
rest of the wall time: loading the problem and the model, the checks, the report, the
interpreter's clean-up at exit (which ``optgait solve`` skips from the ``e2e`` branch on:
``cli.entry``). On a shared machine the wall times follow the other processes' load;
the CPU times of the command's own process (``cpu``: what its wall time is made of on an
idle machine with a core to spare) and of all its processes (``cpu+``) follow it less.

    python benchmarks/end_to_end.py                 # seed 002 walk, 3 runs per path
    python benchmarks/end_to_end.py --baseline 1e721b2 d8738a6   # two older commits too
    python benchmarks/end_to_end.py --smoke         # 50 ms grid, 1 run per path, no warm-up
                                                    # (tests)
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from _common import export, machine, tree_env

ROOT = Path(__file__).resolve().parent.parent
RESULTS = Path(__file__).resolve().parent / "results"
IMPORTS = ("import optgait.cli, optgait.pipeline, optgait.correct, optgait.nlp.solve, "
           "optgait.wholebody.verify, optgait.wholebody.models")
"""What the command imports before it solves (the figure modules come later, if at all)."""
BASELINE = "1e721b2"
"""The last commit before the command was made fast (figures drawn after the solve, in the
command's own process)."""
STAGES = ("startup_s", "build_s", "solve_s", "verify_s", "resolve_s", "write_s")


def startup_s(tree: Path) -> float:
    """Wall time of a fresh interpreter importing what the command imports [s].

    It ends with ``os._exit``: the clean-up of an interpreter's exit is not start-up (it is
    in ``other``, for the commands that have it).
    """
    start = time.perf_counter()
    subprocess.run([sys.executable, "-c", f"{IMPORTS}; import os; os._exit(0)"], check=True,
                   cwd=tree, env=_env(tree))
    return time.perf_counter() - start


def _env(tree: Path) -> dict[str, str]:
    return tree_env(tree)


COMMAND = """
import os, resource, runpy, sys
cpu_file = sys.argv.pop(1)
sys.argv[0] = "optgait"
command_pid = os.getpid()
def record():
    own = resource.getrusage(resource.RUSAGE_SELF)
    with open(cpu_file, "w") as f:
        f.write(str(own.ru_utime + own.ru_stime))
exit_now = os._exit
def timed_exit(code):
    if os.getpid() == command_pid:  # (a forked figure server exits by os._exit too)
        record()
    exit_now(code)
os._exit = timed_exit
try:
    runpy.run_module("optgait.cli", run_name="__main__", alter_sys=True)
except SystemExit:
    record()
    raise
"""
"""``python -m optgait.cli ARGS`` that also writes the CPU time of its own process [s]: at
its ``os._exit`` (``optgait solve`` ends so, ``cli.entry``) or at ``sys.exit`` (older
trees); not at that of a process forked from it (the figure server, its copies)."""


def _children_cpu() -> float:
    """CPU time of this process's waited-for children and their descendants [s]."""
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def one_run(tree: Path, problem: Path, extra: list[str], out: Path) -> dict[str, Any]:
    """One ``optgait solve`` in a fresh interpreter: wall and CPU time, the report's timing.

    ``cpu_main_s`` is the command's own process (on an idle machine, the work its wall time
    waits for); ``cpu_all_s`` adds the processes it started (the figure server).
    """
    cpu_file = out.parent / f"{out.name}.cpu"
    cmd = [sys.executable, "-c", COMMAND, str(cpu_file), "solve", str(problem), "--out",
           str(out), "--force", "--quiet", *extra]
    before = _children_cpu()
    start = time.perf_counter()
    proc = subprocess.run(cmd, cwd=tree, env=_env(tree), capture_output=True, text=True,
                          check=False)
    wall = time.perf_counter() - start
    cpu_all = _children_cpu() - before
    if proc.returncode not in (0, 1):
        raise SystemExit(f"optgait solve {problem} {' '.join(extra)} in {tree} exited "
                         f"{proc.returncode}: {proc.stderr.strip()}")
    report = json.loads((out / "report.json").read_text())
    timing = report["timing"]
    loop = report.get("correction", {}).get("iterations", [])
    verify = (sum(it["verify_s"] for it in loop) if loop else timing.get("verify_s", 0.0))
    return {"wall_s": wall, "cpu_main_s": float(cpu_file.read_text()), "cpu_all_s": cpu_all,
            "exit_code": proc.returncode, "status": report["status"],
            "verified": report["verified"], "backend": report["solver"]["name"],
            "fallback": report["solver"].get("fallback"),
            "iterations": report["solver"]["iterations"],
            "resolves": report.get("correction", {}).get("resolves", 0),
            "objective": report["objective"], "build_s": timing["build_s"],
            "solve_s": loop[0]["solve_s"] if loop else timing["solve_s"], "verify_s": verify,
            "resolve_s": sum(it["solve_s"] for it in loop[1:]),
            "write_s": timing.get("write_s", 0.0)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--problem", default=str(ROOT / "problems" / "seed002_biped14_walk.toml"))
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--smoke", action="store_true",
                        help="50 ms grid, one run per path, no warm-up, no baseline")
    parser.add_argument("--baseline", nargs="*", default=[BASELINE],
                        help="git revisions whose default command is timed too (none: only "
                             "this tree)")
    parser.add_argument("--out", default=str(RESULTS / "end_to_end.json"))
    args = parser.parse_args()
    extra = ["--set", "discretisation.dt=0.05"] if args.smoke else []
    repeats = 1 if args.smoke else args.repeats
    problem = Path(args.problem).resolve()
    revisions = [] if args.smoke else [r for r in args.baseline if r]
    load_before = os.getloadavg()
    with tempfile.TemporaryDirectory() as tmp:
        paths: dict[str, tuple[Path, list[str]]] = {
            "default (auto)": (ROOT, []), "ipopt": (ROOT, ["--set", "solver.name=ipopt"])}
        baselines = {}
        for revision in revisions:
            tree = export(revision, Path(tmp), ROOT)
            if tree is not None:
                baselines[revision] = tree
                paths[f"default at {revision}"] = (tree, [])
        runs: dict[str, list[dict[str, Any]]] = {name: [] for name in paths}
        starts: dict[Path, list[float]] = {tree: [] for tree, _ in paths.values()}
        # One unrecorded run per path first: compiled node functions and .pyc files exist
        # after it, as they do for a user from the second solve on (the smoke mode's times
        # are not compared, so it runs none).
        for tree, flags in ([] if args.smoke else paths.values()):
            one_run(tree, problem, [*extra, *flags], Path(tmp) / "warm")
        for i in range(repeats):
            for tree in starts:
                starts[tree].append(startup_s(tree))
            for name, (tree, flags) in paths.items():
                runs[name].append(one_run(tree, problem, [*extra, *flags],
                                          Path(tmp) / f"r{i}"))
    load_after = os.getloadavg()
    rows = []
    for name, items in runs.items():
        med = {key: statistics.median(r[key] for r in items)
               for key in ("wall_s", "cpu_main_s", "cpu_all_s", *STAGES[1:])}
        med["startup_s"] = statistics.median(starts[paths[name][0]])
        med["other_s"] = med["wall_s"] - sum(med[k] for k in STAGES)
        rows.append({"path": name, "runs": items, "median": med,
                     "backend": items[-1]["backend"], "status": items[-1]["status"],
                     "verified": items[-1]["verified"], "resolves": items[-1]["resolves"],
                     "objective": items[-1]["objective"]})
    walls = {r["path"]: r["median"]["wall_s"] for r in rows}
    print(f"optgait solve {problem.name}{' (smoke: 50 ms)' if args.smoke else ''}, "
          f"median of {repeats} [s]")
    print(f"{'path':20s} {'wall':>6s} {'start':>6s} {'build':>6s} {'solve':>6s} {'verify':>6s} "
          f"{'resolve':>7s} {'write':>6s} {'other':>6s} {'cpu':>5s} {'cpu+':>5s} {'x ipopt':>7s}"
          + "".join(f" {'x ' + rev:>10s}" for rev in baselines) + "  backend")
    for r in rows:
        m = r["median"]
        versus = "".join(f" {m['wall_s'] / walls[f'default at {rev}']:10.3f}"
                         for rev in baselines)
        print(f"{r['path']:20s} {m['wall_s']:6.2f} {m['startup_s']:6.2f} {m['build_s']:6.2f} "
              f"{m['solve_s']:6.2f} {m['verify_s']:6.2f} {m['resolve_s']:7.2f} "
              f"{m['write_s']:6.2f} {m['other_s']:6.2f} {m['cpu_main_s']:5.2f} "
              f"{m['cpu_all_s']:5.2f} {m['wall_s'] / walls['ipopt']:7.3f}"
              f"{versus}  {r['backend']} ({r['status']}, verified {r['verified']}, "
              f"{r['resolves']} re-solves)")
    print("cpu: CPU time of the command's own process, cpu+: with the processes it started "
          "(the figure server) [s]")
    print(f"load average {load_before[0]:.1f} before, {load_after[0]:.1f} after "
          f"({os.cpu_count()} CPUs; the machine may be shared)")
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps({"machine": machine(), "problem": problem.name,
                               "smoke": args.smoke, "repeats": repeats,
                               "baseline": list(baselines) or None,
                               "load_average_before": load_before,
                               "load_average_after": load_after, "rows": rows},
                              indent=2) + "\n")


if __name__ == "__main__":
    main()
