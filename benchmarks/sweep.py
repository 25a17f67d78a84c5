"""Parameter-sweep throughput: 200 points of the seed 001 walk on a coarse grid.

A grid over step length (20 values) and vertical amplitude D (10 values) at dt = 50 ms, run
as ``optgait.sweep.sweep`` does it, on the default backend (``auto``) unless said, with

- 1 and 2 local worker processes (the speed-up),
- a 2-worker Dask ``LocalCluster`` (processes, one thread each) against 2 local processes,
- 2 local processes warm-starting each point from the nearest solved one (against cold),
- 2 local processes with whole-body verification, on the default backend and on Ipopt alone,

and, in this process on a subset of the points, one solver reused from the cache against a
solver created per point. The per-point overhead outside Ipopt is measured inside the worker
(``point_s - solve_s``: building the NLP, checking, packing the row) and at the level of the
whole sweep (``workers x wall - sum of solve_s``: also process start-up, transport, SQLite).
Rates are also given in the steady state, between the first and the last stored row, which
leaves out the start-up of the local worker processes (about 1.5 s each, mostly importing
SciPy), as a running Dask cluster has none.

    python benchmarks/sweep.py            # 200 points (a few minutes on 2 cores)
    python benchmarks/sweep.py --smoke    # 6 points at dt = 100 ms, seconds (run by the tests)
"""

from __future__ import annotations

import argparse
import importlib
import json
import statistics
import tempfile
import time
from pathlib import Path
from typing import Any

import pandas as pd
from _common import machine

from optgait.nlp.solve import SolverCache
from optgait.pipeline import run
from optgait.problem import load_problem
from optgait.sweep import sweep

ROOT = Path(__file__).resolve().parent.parent
PROBLEM = ROOT / "problems" / "seed001_human_like.toml"
FULL = {"grid": {"gait.step_length": "0.1:0.4:20", "gait.D": "0:0.03:10"}, "dt": 0.05,
        "subset": 10}
SMOKE = {"grid": {"gait.step_length": "0.15:0.3:3", "gait.D": "0:0.02:2"}, "dt": 0.1,
         "subset": 2}


def timed_sweep(tmp: Path, name: str, grid: dict[str, str], dt: float, solver: str = "",
                verify: bool = False, **kwargs: Any) -> tuple[pd.DataFrame, float]:
    """One sweep into a fresh database and its wall time [s] (default backend: ``auto``)."""
    overrides: dict[str, Any] = {"discretisation.dt": dt}
    if solver:
        overrides["solver.name"] = solver
    start = time.perf_counter()
    frame = sweep(PROBLEM, grid, overrides=overrides, db=tmp / f"{name}.sqlite",
                  verify=verify, **kwargs)
    return frame, time.perf_counter() - start


def figures(frame: pd.DataFrame, wall: float, workers: int) -> dict[str, Any]:
    """Throughput and overhead of one sweep."""
    solved = frame[frame["status"] == "solved"]
    inside = (frame["point_s"] - frame["solve_s"]) / frame["point_s"]
    busy = workers * wall
    finished = frame["finished_at"].sort_values().to_numpy(float)
    steady = (len(finished) - 1) / (finished[-1] - finished[0]) if len(finished) > 1 \
        and finished[-1] > finished[0] else float("nan")
    return {"points": len(frame), "solved": len(solved), "wall_s": wall,
            "points_per_s": len(frame) / wall,
            "steady_points_per_s": steady,
            "mean_point_s": float(frame["point_s"].mean()),
            "mean_solve_s": float(frame["solve_s"].mean()),
            "mean_iterations": float(frame["iterations"].mean()),
            "overhead_in_worker": float(inside.mean()),
            "overhead_of_sweep": float((busy - frame["solve_s"].sum()) / busy),
            "solver_builds": int((frame["setup_s"] > 0).sum())}


def cached_vs_rebuilt(grid: dict[str, str], dt: float, count: int) -> dict[str, Any]:
    """Mean time of a point with one cached solver and with a solver created per point."""
    from optgait.sweep.api import plan_from

    points = list(plan_from(grid).points)[:count]
    problems = [load_problem(PROBLEM, {"discretisation.dt": dt, **p}) for p in points]
    cache = SolverCache()
    run(problems[0], cache)  # the one creation a cached worker pays
    out: dict[str, Any] = {"points": count}
    for label, make in (("cached", lambda: cache), ("rebuilt", SolverCache)):
        times, setups = [], []
        for problem in problems:
            start = time.perf_counter()
            outcome = run(problem, make())
            times.append(time.perf_counter() - start)
            setups.append(outcome.result.setup_s)
        out[f"{label}_point_s"] = statistics.mean(times)
        out[f"{label}_setup_s"] = statistics.mean(setups)
    out["rebuilt_over_cached"] = out["rebuilt_point_s"] / out["cached_point_s"]
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--smoke", action="store_true", help="6 points, seconds")
    parser.add_argument("--out", type=Path, help="JSON file (default: "
                        "benchmarks/results/sweep.json, or sweep_smoke.json with --smoke)")
    args = parser.parse_args()
    setup = SMOKE if args.smoke else FULL
    grid, dt = setup["grid"], setup["dt"]
    out = args.out or ROOT / "benchmarks" / "results" / (
        "sweep_smoke.json" if args.smoke else "sweep.json")
    results: dict[str, Any] = {"problem": str(PROBLEM.relative_to(ROOT)), "grid": grid,
                               "dt_s": dt, "machine": machine(), "smoke": args.smoke}
    with tempfile.TemporaryDirectory(prefix="optgait-bench-") as name:
        tmp = Path(name)
        one, wall1 = timed_sweep(tmp, "local1", grid, dt, workers=1)
        two, wall2 = timed_sweep(tmp, "local2", grid, dt, workers=2)
        warm, wall_warm = timed_sweep(tmp, "warm2", grid, dt, workers=2, warm_start=True)
        # With whole-body verification, as `optgait sweep` runs by default: the default
        # backend against Ipopt alone.
        verified, wall_verified = timed_sweep(tmp, "verified2", grid, dt, workers=2,
                                              verify=True)
        ipopt, wall_ipopt = timed_sweep(tmp, "ipopt2", grid, dt, solver="ipopt", workers=2,
                                        verify=True)
        from distributed import Client, LocalCluster

        start = time.perf_counter()
        with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                          dashboard_address=None) as cluster:
            # A running cluster whose workers have imported the solver stack, as a cluster
            # serving sweeps would be (the local workers fork from this process, which has).
            with Client(cluster) as client:
                client.run(importlib.import_module, "optgait.sweep.run")
            cluster_start = time.perf_counter() - start
            dask, wall_dask = timed_sweep(tmp, "dask2", grid, dt,
                                          scheduler=cluster.scheduler_address)
    results["local_1"] = figures(one, wall1, 1)
    results["local_2"] = figures(two, wall2, 2)
    results["dask_2"] = {**figures(dask, wall_dask, 2), "cluster_start_s": cluster_start}
    results["warm_2"] = figures(warm, wall_warm, 2)
    results["verified_2"] = figures(verified, wall_verified, 2)
    results["ipopt_verified_2"] = figures(ipopt, wall_ipopt, 2)
    results["default_over_ipopt_points_per_s"] = (results["verified_2"]["points_per_s"]
                                                  / results["ipopt_verified_2"]["points_per_s"])
    results["speed_up_1_to_2"] = wall1 / wall2
    results["dask_over_local"] = wall_dask / wall2
    # Without the start-up of the local workers (the Dask cluster was running already):
    results["dask_over_local_steady"] = (results["local_2"]["steady_points_per_s"]
                                         / results["dask_2"]["steady_points_per_s"])
    results["speed_up_1_to_2_steady"] = (results["local_2"]["steady_points_per_s"]
                                         / results["local_1"]["steady_points_per_s"])
    results["warm_over_cold"] = {
        "wall": wall_warm / wall2,
        "mean_iterations": results["warm_2"]["mean_iterations"]
        / results["local_2"]["mean_iterations"],
        "mean_point_s": results["warm_2"]["mean_point_s"] / results["local_2"]["mean_point_s"]}
    results["same_statuses"] = {
        "dask_vs_local": list(dask["status"]) == list(two["status"]),
        "warm_vs_cold": list(warm["status"]) == list(two["status"]),
        "default_vs_ipopt": list(verified["status"]) == list(ipopt["status"])}
    results["cached_vs_rebuilt"] = cached_vs_rebuilt(grid, dt, setup["subset"])
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(results, indent=2) + "\n")
    r = results
    print(f"{r['local_1']['points']} points at dt = {dt * 1e3:g} ms "
          f"(load average {r['machine']['load_average'][0]:.1f} at the start)")
    for key in ("local_1", "local_2", "dask_2", "warm_2", "verified_2", "ipopt_verified_2"):
        f = r[key]
        print(f"  {key:16s} wall {f['wall_s']:7.2f} s  {f['points_per_s']:6.2f} points/s  "
              f"point {f['mean_point_s']:.3f} s (solve {f['mean_solve_s']:.3f} s, "
              f"{f['mean_iterations']:.1f} it)  overhead in worker "
              f"{100 * f['overhead_in_worker']:.0f} %, of sweep "
              f"{100 * f['overhead_of_sweep']:.0f} %  solvers built {f['solver_builds']}")
    print(f"  verified sweep, default backend / Ipopt alone: "
          f"{r['default_over_ipopt_points_per_s']:.2f}x the points per second")
    c = r["cached_vs_rebuilt"]
    print(f"  speed-up 1 -> 2 workers {r['speed_up_1_to_2']:.2f}x "
          f"({r['speed_up_1_to_2_steady']:.2f}x without start-up); Dask / local wall "
          f"{r['dask_over_local']:.2f} ({r['dask_over_local_steady']:.2f} without the local "
          f"start-up); warm / cold wall {r['warm_over_cold']['wall']:.2f}, iterations "
          f"{r['warm_over_cold']['mean_iterations']:.2f}")
    print(f"  cached solver {c['cached_point_s']:.3f} s per point, rebuilt "
          f"{c['rebuilt_point_s']:.3f} s ({c['rebuilt_over_cached']:.2f}x)")
    print(f"  results {out}")


if __name__ == "__main__":
    main()
