"""Build and solve time of the seed 002 walk against the grid (1,600 to 16,000 nodes).

For each grid: time to build the NLP expressions, to set up the Ipopt solver (derivatives,
sparsity), to solve, and Ipopt's iterations; medians over ``--repeats`` runs in this one
process. The baseline, in the same process, lets CasADi differentiate the whole graph
instead of assembling per-node derivatives (``--baseline-max-nodes`` limits it to the grids
where it finishes in reasonable time). With ``--fatrop-max-nodes`` (default 1601 in full
mode, off in smoke mode; fatrop's set-up grows with the square of the nodes) the grids up to
that size also get fatrop rows: fatrop does not take the prescribed CoM height
(``optgait.nlp.fatrop``), so those rows, and an Ipopt row on the same variant beside them,
solve the walk with ``constraints.com_height.enabled = false``.
``--jit-max-nodes`` (default 1601 in full mode, off in smoke mode) adds rows with the NLP
functions compiled at set-up (``SolverCache(jit=True)``) and prints after how many solves of
one cached solver the compilation has paid for itself.

Every grid also gets a row of the ``banded`` backend (``optgait.nlp.banded``, the same NLP in
B-spline form, banded interior point), and the speed-up of each backend over Ipopt on that
grid. Ipopt takes minutes at 1 ms, so grids above ``--ipopt-repeat-max-nodes`` (default 4001)
time Ipopt once instead of ``--repeats`` times.

    python benchmarks/nlp_scaling.py                # 10, 4 and 1 ms grids
    python benchmarks/nlp_scaling.py --smoke        # coarse grids, seconds (run by the tests)
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
from pathlib import Path
from typing import Any

from _common import machine

from optgait.nlp import banded, build_nlp
from optgait.nlp.solve import SolverCache, solve
from optgait.problem import load_problem

ROOT = Path(__file__).resolve().parent.parent
PROBLEM = ROOT / "problems" / "seed002_biped14_walk.toml"


def measure(dt: float, repeats: int, assembled: bool, solver: str = "ipopt",
            free_height: bool = False, jit: bool = False) -> dict[str, Any]:
    """Median build, set-up and solve times for one grid."""
    overrides: dict[str, Any] = {"discretisation.dt": dt, "solver.name": solver}
    if free_height:
        overrides["constraints.com_height.enabled"] = False
    problem = load_problem(PROBLEM, overrides)
    build, setup, solve_s, iters, coarse, status = [], [], [], [], [], ""
    nodes, objective = 0, float("nan")
    for _ in range(repeats):
        start = time.perf_counter()
        nlp = build_nlp(problem)
        build.append(time.perf_counter() - start)
        cache = SolverCache(assembled_derivatives=assembled, jit=jit)
        banded.forget_forms()  # the banded node functions too are created in every run
        result = solve(nlp, cache)  # creates the solver: its set-up time is in the result
        setup.append(result.setup_s)
        solve_s.append(result.solve_s)
        iters.append(result.iterations)
        coarse.append(result.coarse_iterations)
        status = result.return_status
        nodes = nlp.layout.n
        objective = result.objective
    total = [b + s + v for b, s, v in zip(build, setup, solve_s, strict=True)]
    return {"dt_s": dt, "nodes": nodes, "build_s": statistics.median(build),
            "setup_s": statistics.median(setup), "solve_s": statistics.median(solve_s),
            "total_s": statistics.median(total), "iterations": statistics.median(iters),
            "coarse_iterations": statistics.median(coarse),
            "status": status, "assembled_derivatives": assembled, "repeats": repeats,
            "solver": solver, "variant": "free height" if free_height else "prescribed height",
            "jit": jit, "objective": objective}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--dt", type=float, nargs="+", default=[0.01, 0.004, 0.001])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--baseline-max-nodes", type=int, default=4001,
                        help="run the CasADi-AD baseline up to this many nodes")
    parser.add_argument("--fatrop-max-nodes", type=int, default=None,
                        help="fatrop rows (free-height variant) up to this many nodes "
                        "(default 1601; smoke: none)")
    parser.add_argument("--jit-max-nodes", type=int, default=None,
                        help="rows with compiled NLP functions up to this many nodes "
                        "(default 1601; smoke: none)")
    parser.add_argument("--ipopt-repeat-max-nodes", type=int, default=4001,
                        help="above this many nodes Ipopt runs once (it takes minutes)")
    parser.add_argument("--smoke", action="store_true", help="coarse grids, one run each")
    parser.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "results" /
                        "nlp_scaling.json")
    args = parser.parse_args()
    if args.smoke:
        args.dt, args.repeats, args.baseline_max_nodes = [0.1, 0.05], 1, 400
    if args.fatrop_max_nodes is None:
        args.fatrop_max_nodes = 0 if args.smoke else 1601
    if args.jit_max_nodes is None:
        args.jit_max_nodes = 0 if args.smoke else 1601

    # One untimed solve per backend first: the first build pays for imports and CasADi's
    # plug-in loading, which would otherwise land on the first grid.
    for solver in ("banded", "ipopt"):
        measure(0.1, 1, assembled=True, solver=solver)
    rows = []
    for dt in args.dt:
        rows.append(measure(dt, args.repeats, assembled=True, solver="banded"))
        nodes = rows[-1]["nodes"]
        rows.append(measure(dt, args.repeats if nodes <= args.ipopt_repeat_max_nodes else 1,
                            assembled=True))
        if nodes <= args.baseline_max_nodes:
            rows.append(measure(dt, args.repeats, assembled=False))
        if nodes <= args.fatrop_max_nodes:
            # CasADi differentiates fatrop's graph itself (no assembled derivatives there).
            rows.append(measure(dt, args.repeats, assembled=False, solver="fatrop",
                                free_height=True))
            rows.append(measure(dt, args.repeats, assembled=True, free_height=True))
        if nodes <= args.jit_max_nodes:
            plain = next(r for r in rows if r["dt_s"] == dt and r["solver"] == "ipopt")
            rows.append(measure(dt, args.repeats, assembled=True, jit=True))
            saved = plain["solve_s"] - rows[-1]["solve_s"]
            extra = rows[-1]["setup_s"] - plain["setup_s"]
            rows[-1]["jit_break_even_solves"] = extra / saved if saved > 0 else None
    print(f"seed 002 walk, {PROBLEM.name}; medians of {args.repeats} run(s); "
          f"{machine()['cpus']} CPUs, {machine()['platform']}")
    print(f"{'dt [ms]':>8} {'nodes':>7} {'solver':>7} {'height':>10} {'derivatives':>15} "
          f"{'build [s]':>10} {'setup [s]':>10} "
          f"{'solve [s]':>10} {'total [s]':>10} {'iters':>6} {'us/node':>8}  status")
    for r in rows:
        per_node = 1e6 * float(r["total_s"]) / float(r["nodes"])
        kind = "assembled" if r["assembled_derivatives"] else "casadi AD"
        kind += " + jit" if r.get("jit") else ""
        height = r["variant"].split()[0]
        print(f"{1e3 * float(r['dt_s']):8.1f} {r['nodes']:7d} {r['solver']:>7} {height:>10} "
              f"{kind:>15} {r['build_s']:10.3f} "
              f"{r['setup_s']:10.3f} {r['solve_s']:10.3f} {r['total_s']:10.3f} "
              f"{r['iterations']:6.0f} {per_node:8.0f}  {r['status']}")
    for dt in args.dt:
        same = [r for r in rows if r["dt_s"] == dt]
        ipopt = next(r for r in same if r["solver"] == "ipopt" and r["assembled_derivatives"]
                     and r["variant"] == "prescribed height" and not r["jit"])
        for r in same:
            r["speedup_vs_ipopt"] = ipopt["total_s"] / r["total_s"]
        banded = next(r for r in same if r["solver"] == "banded")
        print(f"{ipopt['nodes']} nodes: banded {banded['total_s']:.3f} s, Ipopt "
              f"{ipopt['total_s']:.3f} s: {banded['speedup_vs_ipopt']:.1f}x; objectives "
              f"{banded['objective']:.9g} and {ipopt['objective']:.9g}")
    for r in rows:
        if r.get("jit"):
            even = r["jit_break_even_solves"]
            print(f"jit at {r['nodes']} nodes: compiling pays for itself after "
                  + (f"{even:.1f} solves of one cached solver" if even else "no number of solves"))
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps({"machine": machine(), "date": time.strftime("%Y-%m-%d"),
                                    "rows": rows}, indent=2) + "\n")
    print(f"written {args.out}")


if __name__ == "__main__":
    main()
