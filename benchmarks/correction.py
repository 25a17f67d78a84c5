"""What the whole-body correction loop costs: time and iterations per bundled problem.

For each bundled problem on a 10 ms grid (and the seed 002 walk at 1 ms with ``--fine``),
in one process: the one-shot path (build, solve, verify once:
``wholebody.correction_iterations = 0``) against the loop (``optgait.correct``, the
problem's ``[wholebody]`` settings), each timed end to end through ``pipeline.run`` with the
whole-body model loaded once beforehand (as ``optgait solve`` does). A first untimed run
loads the banded backend's compiled node functions; the rows are medians of ``--repeats``
runs, one-shot and loop taking turns.

    python benchmarks/correction.py --repeats 3          # the four problems at 10 ms
    python benchmarks/correction.py --repeats 3 --fine   # and the seed 002 walk at 1 ms
    python benchmarks/correction.py --fine-only          # the seed 002 walk at 1 ms alone
    python benchmarks/correction.py --smoke              # seed 002 at 50 ms (the tests)
    python benchmarks/correction.py --baseline d8738a6 --repeats 5   # against a commit

With ``--resolves`` each re-solve of the loop (the problems' default backend, ``auto``) is
solved again twice from the last plan: from its primal point alone (the start before the
banded interior point took the last solve's slacks and multipliers,
``interior_point.WarmStart``) and from the dual start the loop takes, each the median of
``--repeats`` solves, with both objectives' distance from the optimum (the banded backend at
``solver.tol`` 1e-11), the two starts taking turns. Re-solve k is the last one of the loop
stopped after k re-solves (``wholebody.correction_iterations = k``), from the plan of the
loop stopped after k - 1.

    python benchmarks/correction.py --resolves --repeats 5   # the four problems at 10 ms

With ``--baseline REV ...`` each run is a process of its own (the warm-up run included),
the current tree's and each revision's (exported with ``git archive``) taking turns, so
that the shared machine's drift hits them alike; the rows give each tree's medians and the
ratios to the current tree's.

The goal of issue 13: the whole loop at 10 ms under 1 s for the seed 002 walk with the banded
backend.
"""

from __future__ import annotations

import argparse
import dataclasses
import functools
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np
from _common import export, machine, run_times, tree_env

from optgait.nlp.build import Nlp
from optgait.nlp.solve import SolverCache, solve
from optgait.pipeline import Outcome, run
from optgait.problem import load_problem
from optgait.wholebody.models import model_for

ROOT = Path(__file__).resolve().parent.parent
BUNDLED = ("seed000_wap2_exo", "seed001_human_like", "seed001_human_like_sec4",
           "seed002_biped14_walk")


def _timed(problem: Any, model: Any) -> tuple[float, Outcome]:
    start = time.perf_counter()
    outcome = run(problem, SolverCache(), verify=True, model=model)
    return time.perf_counter() - start, outcome


def measure(name: str, dt: float, solver: str, repeats: int,
            problems: Path = ROOT / "problems") -> dict[str, object]:
    """One-shot and loop of ``name`` at ``dt`` with ``solver`` (medians of ``repeats``)."""
    path = problems / f"{name}.toml"
    loop_problem = load_problem(path, {"discretisation.dt": dt, "solver.name": solver})
    once_problem = loop_problem.replace({"wholebody.correction_iterations": 0})
    model = model_for(loop_problem)
    run(once_problem, verify=True, model=model)  # warm-up: compiled forms, caches
    once_times, loop_times = [], []
    once = loop = None
    load_before = os.getloadavg()[0]
    for _ in range(max(repeats, 1)):
        t, once = _timed(once_problem, model)
        once_times.append(t)
        t, loop = _timed(loop_problem, model)
        loop_times.append(t)
    assert once is not None and loop is not None
    assert once.verification is not None and loop.verification is not None
    corr = loop.correction
    assert corr is not None
    its = corr.iterations
    return {
        "problem": name, "dt_s": dt, "solver": solver, "nodes": len(loop.solution.t),
        "once_s": statistics.median(once_times), "loop_s": statistics.median(loop_times),
        "loop_min_s": min(loop_times), "repeats": len(loop_times),
        "resolves": corr.resolves, "converged": corr.converged, "stopped": corr.stopped,
        "changes_mm": [1e3 * it.change_m for it in its],
        "solve_s": [it.solve_s for it in its], "verify_s": [it.verify_s for it in its],
        "solver_iterations": [it.solver_iterations for it in its],
        "once_verdict": once.verification.verdict, "loop_verdict": loop.verification.verdict,
        "once_zmp_margin_mm": 1e3 * once.verification.checks["zmp_margin_min_m"],
        "loop_zmp_margin_mm": 1e3 * loop.verification.checks["zmp_margin_min_m"],
        "designed_margin_mm": 1e3 * loop_problem.constraints.zmp.margin,
        "once_zmp_distance_mm": 1e3 * once.verification.checks["zmp_distance_max_m"],
        "loop_zmp_distance_mm": 1e3 * loop.verification.checks["zmp_distance_max_m"],
        "load_average_before": load_before, "load_average_after": os.getloadavg()[0],
    }


def _tightened(nlp: Nlp, tol: float) -> Nlp:
    """``nlp`` with ``solver.tol`` set to ``tol`` (the same NLP)."""
    problem = nlp.problem
    return dataclasses.replace(nlp, problem=dataclasses.replace(
        problem, solver=dataclasses.replace(problem.solver, tol=tol)))


def resolves(name: str, dt: float, repeats: int,
             problems: Path = ROOT / "problems") -> list[dict[str, object]]:
    """Each re-solve of ``name``'s loop at ``dt`` from the primal and from the dual start."""
    problem = load_problem(problems / f"{name}.toml", {"discretisation.dt": dt})
    model = model_for(problem)
    loop = run(problem, SolverCache(), verify=True, model=model)
    assert loop.correction is not None
    count = loop.correction.resolves
    # the loop stopped after k re-solves, for every k: re-solve k is the last one of loop k
    loops = [run(problem.replace({"wholebody.correction_iterations": k}), SolverCache(),
                 verify=True, model=model) for k in range(count + 1)]
    rows: list[dict[str, object]] = []
    for k in range(1, count + 1):
        before, this = loops[k - 1], loops[k]
        assert this.correction is not None and this.correction.chosen == k
        fixed, last = this.nlp, before.result
        cache = SolverCache()
        solve(fixed, cache, w0=last.w)  # (the form made once, untimed)
        primal_times, dual_times = [], []
        for _ in range(max(repeats, 1)):  # taking turns, so that the machine's drift hits both
            (took,), primal = run_times(functools.partial(solve, fixed, cache, w0=last.w), 1)
            primal_times.append(took)
            (took,), dual = run_times(functools.partial(solve, fixed, cache, w0=last.w,
                                                        warm=last.warm), 1)
            dual_times.append(took)
        optimum = solve(_tightened(fixed, 1e-11), cache, w0=last.w)
        com = fixed.layout.stage["com"]
        rows.append({
            "problem": name, "dt_s": dt, "resolve": k, "solver": dual.solver,
            "loop_objective": this.result.objective, "loop_iterations": this.result.iterations,
            "primal_iterations": primal.iterations, "dual_iterations": dual.iterations,
            "primal_s": statistics.median(primal_times), "dual_s": statistics.median(dual_times),
            "dual_warm_start": dual.dual_warm_start, "optimum": optimum.objective,
            "optimum_status": optimum.return_status,
            "primal_gap": (primal.objective - optimum.objective) / abs(optimum.objective),
            "dual_gap": (dual.objective - optimum.objective) / abs(optimum.objective),
            "com_dual_vs_primal_m": float(np.abs(fixed.layout.stage_matrix(dual.w)[com]
                                                 - fixed.layout.stage_matrix(primal.w)[com]
                                                 ).max()),
            "load_average": os.getloadavg()[0]})
    return rows


def _one_process(tree: Path, name: str, dt: float, solver: str) -> dict[str, Any]:
    """:func:`measure` with one repeat in a fresh interpreter importing ``tree``'s optgait."""
    # the tree's own problem files: an older loader refuses tables added since
    proc = subprocess.run([sys.executable, __file__, "--child", name, str(dt), solver,
                           str(tree / "problems")],
                          cwd=Path(__file__).parent, env=tree_env(tree), check=True,
                          capture_output=True, text=True)
    row: dict[str, Any] = json.loads(proc.stdout.splitlines()[-1])
    return row


def against(revisions: list[str], cases: list[tuple[str, float]], solver: str,
            repeats: int) -> list[dict[str, Any]]:
    """Each case in this tree and in each revision's, one process per run, taking turns."""
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        trees = {"this tree": ROOT}
        for revision in revisions:
            tree = export(revision, Path(tmp), ROOT)
            if tree is None:
                raise SystemExit(f"cannot export {revision} (no git history?)")
            trees[revision] = tree
        for name, dt in cases:
            runs: dict[str, list[dict[str, Any]]] = {label: [] for label in trees}
            for _ in range(max(repeats, 1)):
                for label, tree in trees.items():
                    runs[label].append(_one_process(tree, name, dt, solver))
            mine = statistics.median(r["loop_s"] for r in runs["this tree"])
            for label, items in runs.items():
                loop = statistics.median(r["loop_s"] for r in items)
                row = {"tree": label, "problem": name, "dt_s": dt, "solver": solver,
                       "once_s": statistics.median(r["once_s"] for r in items),
                       "loop_s": loop, "loop_vs_this_tree": loop / mine,
                       "verify_s": statistics.median(sum(r["verify_s"]) for r in items),
                       "solve_s": statistics.median(sum(r["solve_s"]) for r in items),
                       "runs": items}
                rows.append(row)
                last = items[-1]
                print(f"{name} at {dt * 1e3:g} ms, {label}: one-shot {row['once_s']:.3f} s, "
                      f"loop {loop:.3f} s ({loop / mine:.2f} x this tree's; verifications "
                      f"{row['verify_s']:.3f} s, solves {row['solve_s']:.3f} s), "
                      f"{last['resolves']} re-solves, {last['loop_verdict']}, margin "
                      f"{last['loop_zmp_margin_mm']:.2f} mm; load average "
                      f"{last['load_average_before']:.1f}")
    return rows


def main() -> None:
    if len(sys.argv) == 6 and sys.argv[1] == "--child":  # one run, for against()
        print(json.dumps(measure(sys.argv[2], float(sys.argv[3]), sys.argv[4], 1,
                                 Path(sys.argv[5]))))
        return
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--smoke", action="store_true", help="seed 002 at 50 ms, seconds")
    parser.add_argument("--fine", action="store_true", help="also seed 002 at 1 ms")
    parser.add_argument("--fine-only", action="store_true", help="only seed 002 at 1 ms")
    parser.add_argument("--repeats", type=int, default=1)
    parser.add_argument("--solver", default="banded", choices=["banded", "ipopt"])
    parser.add_argument("--out", type=Path, help="write the results as JSON here")
    parser.add_argument("--resolves", action="store_true",
                        help="each re-solve from the primal and from the dual start")
    parser.add_argument("--baseline", nargs="+", default=[],
                        help="git revisions to time beside this tree, one process per run")
    args = parser.parse_args()
    cases = ([("seed002_biped14_walk", 0.05)] if args.smoke
             else [(name, 0.01) for name in BUNDLED])
    if args.fine_only and not args.smoke:
        cases = []
    if (args.fine or args.fine_only) and not args.smoke:
        cases.append(("seed002_biped14_walk", 0.001))
    if args.baseline and not args.smoke:
        rows = against(args.baseline, cases, args.solver, args.repeats)
        if args.out:
            args.out.write_text(json.dumps({"machine": machine(), "baseline": args.baseline,
                                            "rows": rows}, indent=2) + "\n", encoding="utf-8")
        return
    replayed: list[dict[str, object]] = []
    if args.resolves or args.smoke:
        replayed = [row for name, dt in cases for row in resolves(name, dt, args.repeats)]
        for r in replayed:
            print(f"{r['problem']} at {float(r['dt_s']) * 1e3:g} ms, re-solve {r['resolve']}: "
                  f"primal start {r['primal_iterations']} iterations {r['primal_s']:.3f} s, "
                  f"dual start {r['dual_iterations']} iterations {r['dual_s']:.3f} s "
                  f"({r['dual_warm_start']}); from the optimum {r['primal_gap']:.1e} and "
                  f"{r['dual_gap']:.1e} relative, CoM {r['com_dual_vs_primal_m']:.1e} m apart")
        if not args.smoke:
            if args.out:
                args.out.write_text(json.dumps({"machine": machine(), "resolves": replayed},
                                               indent=2) + "\n", encoding="utf-8")
            return
    rows = []
    for name, dt in cases:
        row = measure(name, dt, args.solver, args.repeats)
        rows.append(row)
        changes = " -> ".join(f"{c:.2f}" for c in row["changes_mm"])  # type: ignore[attr-defined]
        print(f"{name} at {dt * 1e3:g} ms ({row['solver']}, {row['nodes']} nodes): one-shot "
              f"{row['once_s']:.2f} s ({row['once_verdict']}, margin "
              f"{row['once_zmp_margin_mm']:.1f} mm), loop {row['loop_s']:.2f} s "
              f"({row['loop_verdict']}, margin {row['loop_zmp_margin_mm']:.1f} mm of "
              f"{row['designed_margin_mm']:.1f}), {row['resolves']} re-solves, change "
              f"{changes} mm; load average {row['load_average_before']:.1f} -> "
              f"{row['load_average_after']:.1f}")
    if args.out:
        extra = {"resolves": replayed} if args.smoke else {}
        args.out.write_text(json.dumps({"machine": machine(), "rows": rows, **extra}, indent=2)
                            + "\n", encoding="utf-8")


if __name__ == "__main__":
    main()
