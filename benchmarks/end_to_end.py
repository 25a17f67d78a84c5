"""The whole `optgait solve` command, as a user runs it: wall time and where it goes.

Each run is a fresh interpreter running ``optgait solve PROBLEM --out DIR --force`` with the
default options (``solver.name = 'auto'``: the banded backend, whole-body verification,
figures), and beside it the same command with ``--set solver.name=ipopt``. The two paths take
turns, so that the shared machine's drift hits both alike. The breakdown comes from the
report each run writes (``timing``: build, solve, verification, figures and other files) and
from a separate interpreter that only imports what the command imports (start-up); what
remains of the wall time is the interpreter itself, loading the problem and the model,
the check and writing the arrays.

    python benchmarks/end_to_end.py                 # seed 002 walk, 3 runs per path
    python benchmarks/end_to_end.py --smoke         # 50 ms grid, 1 run per path (tests)
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from _common import machine

ROOT = Path(__file__).resolve().parent.parent
RESULTS = Path(__file__).resolve().parent / "results"
IMPORTS = ("import optgait.cli, optgait.pipeline, optgait.nlp.solve, optgait.wholebody.verify, "
           "optgait.wholebody.models, optgait.plot")
PATHS = {"default (auto)": [], "ipopt": ["--set", "solver.name=ipopt"]}


def startup_s() -> float:
    """Wall time of a fresh interpreter importing what the command imports [s]."""
    start = time.perf_counter()
    subprocess.run([sys.executable, "-c", IMPORTS], check=True, cwd=ROOT)
    return time.perf_counter() - start


def one_run(problem: Path, extra: list[str], out: Path) -> dict[str, Any]:
    """One ``optgait solve`` in a fresh interpreter: wall time and the report's timing."""
    cmd = [sys.executable, "-m", "optgait.cli", "solve", str(problem), "--out", str(out),
           "--force", "--quiet", *extra]
    start = time.perf_counter()
    proc = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, check=False)
    wall = time.perf_counter() - start
    if proc.returncode not in (0, 1):
        raise SystemExit(f"{' '.join(cmd)} exited {proc.returncode}: {proc.stderr.strip()}")
    report = json.loads((out / "report.json").read_text())
    timing = report["timing"]
    return {"wall_s": wall, "exit_code": proc.returncode, "status": report["status"],
            "verified": report["verified"], "backend": report["solver"]["name"],
            "fallback": report["solver"].get("fallback"),
            "iterations": report["solver"]["iterations"], "build_s": timing["build_s"],
            "solve_s": timing["solve_s"], "verify_s": timing.get("verify_s", 0.0),
            "write_s": timing.get("write_s", 0.0)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--problem", default=str(ROOT / "problems" / "seed002_biped14_walk.toml"))
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--smoke", action="store_true", help="50 ms grid, one run per path")
    parser.add_argument("--out", default=str(RESULTS / "end_to_end.json"))
    args = parser.parse_args()
    extra = ["--set", "discretisation.dt=0.05"] if args.smoke else []
    repeats = 1 if args.smoke else args.repeats
    problem = Path(args.problem)
    runs: dict[str, list[dict[str, Any]]] = {name: [] for name in PATHS}
    starts: list[float] = []
    with tempfile.TemporaryDirectory() as tmp:
        # One unrecorded run per path first: compiled node functions and .pyc files exist
        # after it, as they do for a user from the second solve on.
        for flags in PATHS.values():
            one_run(problem, [*extra, *flags], Path(tmp) / "warm")
        for i in range(repeats):
            starts.append(startup_s())
            for name, flags in PATHS.items():
                runs[name].append(one_run(problem, [*extra, *flags], Path(tmp) / f"r{i}"))
    rows = []
    start_median = statistics.median(starts)
    for name, items in runs.items():
        med = {key: statistics.median(r[key] for r in items)
               for key in ("wall_s", "build_s", "solve_s", "verify_s", "write_s")}
        med["startup_s"] = start_median
        med["other_s"] = med["wall_s"] - sum(med[k] for k in ("startup_s", "build_s", "solve_s",
                                                                "verify_s", "write_s"))
        rows.append({"path": name, "runs": items, "median": med,
                     "backend": items[-1]["backend"], "status": items[-1]["status"],
                     "verified": items[-1]["verified"]})
    base = next(r for r in rows if r["path"] == "ipopt")["median"]["wall_s"]
    print(f"optgait solve {problem.name}{' (smoke: 50 ms)' if args.smoke else ''}, "
          f"median of {repeats}")
    print(f"{'path':16s} {'wall':>7s} {'start':>6s} {'build':>6s} {'solve':>6s} {'verify':>6s} "
          f"{'write':>6s} {'other':>6s} {'x ipopt':>7s}  backend")
    for r in rows:
        m = r["median"]
        print(f"{r['path']:16s} {m['wall_s']:7.2f} {m['startup_s']:6.2f} {m['build_s']:6.2f} "
              f"{m['solve_s']:6.2f} {m['verify_s']:6.2f} {m['write_s']:6.2f} {m['other_s']:6.2f} "
              f"{m['wall_s'] / base:7.3f}  {r['backend']} ({r['status']}, verified "
              f"{r['verified']})")
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps({"machine": machine(), "problem": problem.name,
                               "smoke": args.smoke, "repeats": repeats, "rows": rows},
                              indent=2) + "\n")


if __name__ == "__main__":
    main()
