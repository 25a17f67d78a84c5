"""Solve time of the seed 002 walk against the number of steps and against the grid.

Two sweeps, each a log-log line fitted to time = C nodes^alpha (least squares on the logs):

- *steps*: 2 to 64 steps of the seed 002 walk on the 10 ms grid (the walk, and so the number
  of nodes, grows with the steps; the 2 s standing phases stay);
- *grid*: the 4-step walk on grids from 40 ms to 2 ms.

For each point: build, solver set-up and solve times (medians of ``--repeats`` runs in this
process), iterations and return status. The exponent is fitted to the total time (build +
set-up + solve) and to the time per iteration, which separates the growth of one iteration
from a change in the iteration count. The goal of the benchmark issue is linear growth
(alpha = 1).

By default both the ``banded`` backend (``optgait.nlp.banded``) and Ipopt run; Ipopt only
up to ``--ipopt-max-nodes`` (default 4,001: above, one Ipopt solve takes minutes).
``--solvers banded ipopt fatrop`` adds fatrop rows; fatrop does not take the prescribed CoM height
(``optgait.nlp.fatrop``), so its rows, and Ipopt rows on the same variant for comparison, solve
the walk with ``constraints.com_height.enabled = false`` ("free height"). fatrop's set-up grows
with the square of the nodes (25.6 s at 1,601), so its points stop at ``--fatrop-max-nodes``.

    python benchmarks/scaling.py             # full sweeps (minutes; run on a quiet machine)
    python benchmarks/scaling.py --smoke     # coarse grids, seconds (run by the tests)

Writes ``benchmarks/results/scaling.json`` and ``scaling.png`` (next to ``--out``).
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
from pathlib import Path
from typing import Any

import numpy as np
from _common import machine

from optgait.nlp import banded, build_nlp
from optgait.nlp.solve import SolverCache, solve
from optgait.problem import SolverName, load_problem, total_duration

ROOT = Path(__file__).resolve().parent.parent
PROBLEM = ROOT / "problems" / "seed002_biped14_walk.toml"

FULL_STEPS = [2, 4, 8, 16, 32, 64]
FULL_STEPS_DT = 0.01
FULL_GRID = [0.04, 0.02, 0.01, 0.005, 0.002]
GRID_STEPS = 4
SMOKE_STEPS = [2, 3, 4]
SMOKE_STEPS_DT = 0.1
SMOKE_GRID = [0.25, 0.1]


def measure(n_steps: int, dt: float, solver: str, repeats: int,
            free_height: bool = False) -> dict[str, Any]:
    """Median build, set-up and solve times of one walk on one grid with one solver."""
    overrides: dict[str, Any] = {"gait.n_steps": n_steps, "discretisation.dt": dt,
                                 "solver.name": solver}
    if free_height:
        overrides["constraints.com_height.enabled"] = False
    problem = load_problem(PROBLEM, overrides)
    build, setup, solve_s, iters, coarse, statuses = [], [], [], [], [], []
    nodes = 0
    for _ in range(repeats):
        start = time.perf_counter()
        nlp = build_nlp(problem)
        build.append(time.perf_counter() - start)
        cache = SolverCache()
        banded.forget_forms()  # set-up timed in every run, as for Ipopt
        result = solve(nlp, cache)
        setup.append(result.setup_s)
        solve_s.append(result.solve_s)
        iters.append(result.iterations)
        coarse.append(result.coarse_iterations)
        statuses.append(result.return_status)
        nodes = nlp.layout.n
    total = [b + s + v for b, s, v in zip(build, setup, solve_s, strict=True)]
    iterations = statistics.median(iters)
    return {"solver": solver, "variant": "free height" if free_height else "prescribed height",
            "n_steps": n_steps, "dt_s": dt, "nodes": nodes,
            "build_s": statistics.median(build), "setup_s": statistics.median(setup),
            "solve_s": statistics.median(solve_s), "total_s": statistics.median(total),
            "iterations": iterations, "coarse_iterations": statistics.median(coarse),
            "per_iteration_s": statistics.median(solve_s) / max(iterations, 1),
            "status": statuses[-1], "all_solved": all(s == statuses[0] for s in statuses)
            and statuses[0] in ("Solve_Succeeded", "Solved_To_Acceptable_Level"),
            "repeats": repeats}


def nodes_of(n_steps: int, dt: float) -> int:
    """Nodes of the walk with ``n_steps`` steps on a ``dt`` grid (without building it)."""
    problem = load_problem(PROBLEM, {"gait.n_steps": n_steps, "discretisation.dt": dt})
    return round(total_duration(problem) / dt) + 1


def fit_exponent(nodes: list[int], seconds: list[float]) -> dict[str, float]:
    """Least-squares fit of log(seconds) = log(C) + alpha log(nodes)."""
    if len(nodes) < 2:
        raise ValueError(f"an exponent needs at least two grids, got {len(nodes)}")
    x = np.log(np.asarray(nodes, float))
    y = np.log(np.asarray(seconds, float))
    alpha, log_c = np.polyfit(x, y, 1)
    return {"alpha": float(alpha), "C_s": float(np.exp(log_c))}


def series(rows: list[dict[str, Any]]) -> list[tuple[str, str]]:
    """The (solver, variant) pairs measured, in a fixed order."""
    return sorted({(r["solver"], r["variant"]) for r in rows})


def fits(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """One fit per (sweep, solver and variant, timed quantity)."""
    out = []
    for sweep in ("steps", "grid"):
        for solver, variant in series(rows):
            sel = [r for r in rows if r["sweep"] == sweep and r["solver"] == solver
                   and r["variant"] == variant]
            if len(sel) < 2:
                continue
            for quantity in ("total_s", "solve_s", "per_iteration_s"):
                out.append({"sweep": sweep, "solver": solver, "variant": variant,
                            "quantity": quantity,
                            "points": len(sel),
                            **fit_exponent([r["nodes"] for r in sel],
                                           [r[quantity] for r in sel])})
    return out


def plot(rows: list[dict[str, Any]], fit_rows: list[dict[str, Any]], path: Path) -> None:
    """Log-log figure: total time against nodes, one panel per sweep, fitted lines."""
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure
    from matplotlib.ticker import NullFormatter

    fig = Figure(figsize=(10, 4.2))
    steps_dt = next((r["dt_s"] for r in rows if r["sweep"] == "steps"), float("nan"))
    titles = {"steps": f"number of steps ({steps_dt * 1e3:g} ms grid)",
              "grid": f"grid resolution ({GRID_STEPS} steps)"}
    for i, sweep in enumerate(("steps", "grid")):
        ax = fig.add_subplot(1, 2, i + 1)
        for solver, variant in series(rows):
            sel = [r for r in rows if r["sweep"] == sweep and r["solver"] == solver
                   and r["variant"] == variant]
            if not sel:
                continue
            name = f"{solver}, {variant}"
            nodes = np.array([r["nodes"] for r in sel], float)
            total = np.array([r["total_s"] for r in sel], float)
            (line,) = ax.loglog(nodes, total, "o", label=f"{name}: measured")
            fit = next((f for f in fit_rows if f["sweep"] == sweep and f["solver"] == solver
                        and f["variant"] == variant and f["quantity"] == "total_s"), None)
            if fit is not None:
                grid = np.geomspace(nodes.min(), nodes.max(), 50)
                ax.loglog(grid, fit["C_s"] * grid ** fit["alpha"], "-", color=line.get_color(),
                          label=f"{name}: fit, exponent {fit['alpha']:.2f}")
            for r in sel:
                label = f"{r['n_steps']}" if sweep == "steps" else f"{r['dt_s'] * 1e3:g} ms"
                ax.annotate(label, (r["nodes"], r["total_s"]), textcoords="offset points",
                            xytext=(4, -10), fontsize=7)
        ax.xaxis.set_minor_formatter(NullFormatter())
        ax.set_xlabel("nodes")
        ax.set_ylabel("build + set-up + solve [s]")
        ax.set_title(titles[sweep], fontsize=10)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7, loc="best")
    fig.suptitle("seed 002 walk: solve time against problem size (log-log)", fontsize=11)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, nargs="+", default=FULL_STEPS)
    parser.add_argument("--steps-dt", type=float, default=FULL_STEPS_DT,
                        help="grid of the steps sweep [s]")
    parser.add_argument("--dt", type=float, nargs="+", default=FULL_GRID,
                        help="grids of the resolution sweep [s]")
    parser.add_argument("--solvers", nargs="+",
                        default=[SolverName.BANDED.value, SolverName.IPOPT.value],
                        choices=[s.value for s in SolverName])
    parser.add_argument("--ipopt-max-nodes", type=int, default=4001,
                        help="skip Ipopt on grids larger than this")
    parser.add_argument("--repeats", type=int, default=1)
    parser.add_argument("--fatrop-max-nodes", type=int, default=2000,
                        help="skip fatrop on grids larger than this")
    parser.add_argument("--free-height", action="store_true",
                        help="every solver on the free-height variant (fatrop always is)")
    parser.add_argument("--smoke", action="store_true", help="coarse grids, one run each")
    parser.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "results" /
                        "scaling.json")
    args = parser.parse_args()
    if args.smoke:
        args.steps, args.steps_dt, args.dt, args.repeats = (SMOKE_STEPS, SMOKE_STEPS_DT,
                                                            SMOKE_GRID, 1)

    rows: list[dict[str, Any]] = []
    print(f"seed 002 walk, {PROBLEM.name}; medians of {args.repeats} run(s); "
          f"{machine()['cpus']} CPUs, {machine()['platform']}")
    print(f"{'sweep':>6} {'solver':>7} {'height':>10} {'steps':>5} {'dt [ms]':>8} {'nodes':>7} "
          f"{'build [s]':>10} {'setup [s]':>10} {'solve [s]':>10} {'total [s]':>10} "
          f"{'iters':>6} {'ms/iter':>8}  status", flush=True)
    plan = [("steps", n, args.steps_dt) for n in args.steps] + \
           [("grid", GRID_STEPS, dt) for dt in args.dt]
    runs = [(solver, args.free_height) for solver in args.solvers if solver != "fatrop"]
    if SolverName.FATROP.value in args.solvers:
        runs += [(SolverName.FATROP.value, True)] + (
            [] if args.free_height else [(SolverName.IPOPT.value, True)])
    for solver, free_height in runs:
        # One untimed solve first: the first build pays for imports and CasADi's plug-in
        # loading (2.5 s here), which would otherwise land on the smallest grid.
        measure(min(args.steps), max([*args.dt, args.steps_dt]), solver, 1, free_height)
        for sweep, n_steps, dt in plan:
            if solver == SolverName.FATROP.value and nodes_of(n_steps, dt) > args.fatrop_max_nodes:
                continue
            if solver == SolverName.IPOPT.value and nodes_of(n_steps, dt) > args.ipopt_max_nodes:
                continue
            row = {"sweep": sweep, **measure(n_steps, dt, solver, args.repeats, free_height)}
            rows.append(row)
            height = "free" if free_height else "prescribed"
            print(f"{sweep:>6} {solver:>7} {height:>10} {n_steps:5d} {dt * 1e3:8.1f} "
                  f"{row['nodes']:7d} {row['build_s']:10.3f} {row['setup_s']:10.3f} "
                  f"{row['solve_s']:10.3f} {row['total_s']:10.3f} {row['iterations']:6.0f} "
                  f"{1e3 * row['per_iteration_s']:8.1f}  {row['status']}", flush=True)
    fit_rows = fits(rows)
    for f in fit_rows:
        print(f"{f['sweep']:>6} {f['solver']:>7} {f['variant']:>17} {f['quantity']:>16}: exponent "
              f"{f['alpha']:.3f} over {f['points']} grids")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    figure = args.out.with_suffix(".png")
    plot(rows, fit_rows, figure)
    args.out.write_text(json.dumps({"machine": machine(), "date": time.strftime("%Y-%m-%d"),
                                    "problem": PROBLEM.name, "smoke": args.smoke,
                                    "rows": rows, "fits": fit_rows,
                                    "figure": figure.name}, indent=2) + "\n")
    print(f"written {args.out} and {figure}")


if __name__ == "__main__":
    main()
