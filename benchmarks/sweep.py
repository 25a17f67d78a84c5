"""Parameter-sweep throughput: 200 points of the seed 001 walk on a coarse grid.

A grid over step length (20 values) and vertical amplitude D (10 values) at dt = 50 ms, run
as ``optgait.sweep.sweep`` does it, on the default backend (``auto``) unless said, with

- 1 and 2 local worker processes (the speed-up), without whole-body verification;
- 2 local processes warm-starting each point from the nearest solved one (against cold);
- 2 local processes with whole-body verification and its correction loop (as ``optgait
  sweep`` runs by default), on the default backend and on Ipopt alone (``solver.name =
  ipopt``): points per second of each;
- a 2-worker Dask ``LocalCluster`` (processes, one thread each) against 2 local processes on
  the same settings: the default backend verified, the default backend without verification
  (where the per-task overhead weighs most) and Ipopt alone without verification (where the
  allocator of the Dask worker showed). Local and Dask take turns, ``--rounds`` times each
  (the verified pair ``--verified-rounds`` times), and the ratios are medians over the rounds.

The cluster runs in a process of its own, started once and warmed up (the solver stack
imported), as a cluster serving sweeps would be; this process keeps a single thread, so its
local workers fork as those of ``optgait sweep`` do. In this process, on a subset of the
points, one solver reused from the cache is also timed against a solver created per point.
The per-point overhead outside the solver is measured inside the worker (``point_s -
solve_s``: building the NLP, checking, verifying, packing the row) and at the level of the
whole sweep (``workers x wall - sum of solve_s``: also process start-up, transport, SQLite).
Rates are also given in the steady state, between the first and the last stored row, which
leaves out the start-up of the local workers.

    python benchmarks/sweep.py            # 200 points (about 15 minutes on 2 cores)
    python benchmarks/sweep.py --smoke    # 4 points at dt = 100 ms, seconds (run by the tests)
"""

from __future__ import annotations

import argparse
import importlib
import json
import os
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Generator
from contextlib import contextmanager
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
SMOKE = {"grid": {"gait.step_length": "0.15:0.3:2", "gait.D": "0:0.02:2"}, "dt": 0.1,
         "subset": 2}
WARM_IMPORTS = ("optgait.sweep.run", "optgait.pipeline", "optgait.correct",
                "optgait.wholebody.models")
"""What the cluster's workers import before the first sweep (the local workers fork from this
process, which has imported them)."""


def timed_sweep(tmp: Path, name: str, grid: dict[str, str], dt: float, solver: str = "",
                verify: bool = False, **kwargs: Any) -> tuple[pd.DataFrame, float]:
    """One sweep into a fresh database and its wall time [s] (default backend: ``auto``)."""
    overrides: dict[str, Any] = {"discretisation.dt": dt}
    if solver:
        overrides["solver.name"] = solver
    db = tmp / f"{name}.sqlite"
    db.unlink(missing_ok=True)
    # Local workers fork only from a single-threaded process (a Dask client's thread ended).
    assert kwargs.get("scheduler") or threading.active_count() == 1, threading.enumerate()
    start = time.perf_counter()
    frame = sweep(PROBLEM, grid, overrides=overrides, db=db, verify=verify, **kwargs)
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
            "median_point_s": float(frame["point_s"].median()),
            "median_solve_s": float(frame["solve_s"].median()),
            "mean_iterations": float(frame["iterations"].mean()),
            "overhead_in_worker": float(inside.mean()),
            "overhead_of_sweep": float((busy - frame["solve_s"].sum()) / busy),
            "solver_builds": int((frame["setup_s"] > 0).sum()),
            "solvers": {str(k): int(v) for k, v in frame["solver"].value_counts().items()},
            "verified": int((frame["verdict"] == "verified").sum()),
            "mean_correction_resolves": float(frame["correction_resolves"].mean())
            if frame["correction_resolves"].notna().any() else None}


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


def serve_cluster() -> None:
    """Run a 2-worker LocalCluster until standard input closes; print its address first."""
    from distributed import Client, LocalCluster

    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                      dashboard_address=None) as cluster:
        with Client(cluster) as client:  # the workers import what a point needs, once
            for module in WARM_IMPORTS:
                client.run(importlib.import_module, module)
        print(cluster.scheduler_address, flush=True)
        sys.stdin.read()


@contextmanager
def cluster_process() -> Generator[str, None, None]:
    """The address of a LocalCluster running in a process of its own (see the module)."""
    path = os.pathsep.join(p for p in (str(ROOT), os.environ.get("PYTHONPATH", "")) if p)
    proc = subprocess.Popen([sys.executable, __file__, "--serve-cluster"],
                            stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                            stderr=subprocess.DEVNULL, text=True,
                            env={**os.environ, "PYTHONPATH": path})
    try:
        assert proc.stdout is not None and proc.stdin is not None
        address = proc.stdout.readline().strip()
        if not address.startswith("tcp://"):
            raise RuntimeError(f"the cluster process did not start (exit {proc.wait()})")
        yield address
    finally:
        if proc.stdin is not None:
            proc.stdin.close()
        try:
            proc.wait(timeout=60)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


def turns(tmp: Path, name: str, address: str, rounds: int, grid: dict[str, str], dt: float,
          **kwargs: Any) -> dict[str, Any]:
    """2 local processes and the 2-worker cluster on the same sweep, taking turns."""
    local: list[tuple[pd.DataFrame, float]] = []
    dask: list[tuple[pd.DataFrame, float]] = []
    for i in range(rounds):
        local.append(timed_sweep(tmp, f"{name}-local{i}", grid, dt, workers=2, **kwargs))
        dask.append(timed_sweep(tmp, f"{name}-dask{i}", grid, dt, scheduler=address,
                                **kwargs))
    walls = [d[1] / w[1] for w, d in zip(local, dask, strict=True)]
    steady = [figures(*w, 2)["steady_points_per_s"] / figures(*d, 2)["steady_points_per_s"]
              for w, d in zip(local, dask, strict=True)]
    inside = [d[0]["point_s"].median() / w[0]["point_s"].median()
              for w, d in zip(local, dask, strict=True)]
    best_local = sorted(local, key=lambda r: r[1])[(rounds - 1) // 2]  # the median run
    best_dask = sorted(dask, key=lambda r: r[1])[(rounds - 1) // 2]
    return {"rounds": rounds,
            "local_2": {**figures(*best_local, 2), "walls_s": [w for _, w in local]},
            "dask_2": {**figures(*best_dask, 2), "walls_s": [w for _, w in dask]},
            "dask_over_local": statistics.median(walls), "dask_over_local_rounds": walls,
            "dask_over_local_steady": statistics.median(steady),
            "dask_over_local_point_in_worker": statistics.median(inside),
            "same_statuses": all(list(d[0]["status"]) == list(w[0]["status"])
                                 for w, d in zip(local, dask, strict=True))}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--smoke", action="store_true", help="4 points, seconds")
    parser.add_argument("--rounds", type=int, default=3,
                        help="turns of local and Dask without verification (default 3)")
    parser.add_argument("--verified-rounds", type=int, default=2,
                        help="turns of local and Dask with verification (default 2)")
    parser.add_argument("--out", type=Path, help="JSON file (default: "
                        "benchmarks/results/sweep.json, or sweep_smoke.json with --smoke)")
    parser.add_argument("--serve-cluster", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.serve_cluster:
        serve_cluster()
        return
    setup = SMOKE if args.smoke else FULL
    rounds = 1 if args.smoke else args.rounds
    verified_rounds = 1 if args.smoke else args.verified_rounds
    grid, dt = setup["grid"], setup["dt"]
    out = args.out or ROOT / "benchmarks" / "results" / (
        "sweep_smoke.json" if args.smoke else "sweep.json")
    results: dict[str, Any] = {"problem": str(PROBLEM.relative_to(ROOT)), "grid": grid,
                               "dt_s": dt, "machine": machine(), "smoke": args.smoke}
    with tempfile.TemporaryDirectory(prefix="optgait-bench-") as name:
        tmp = Path(name)
        one, wall1 = timed_sweep(tmp, "local1", grid, dt, workers=1)
        warm, wall_warm = timed_sweep(tmp, "warm2", grid, dt, workers=2, warm_start=True)
        with cluster_process() as address:
            # As `optgait sweep` runs by default: whole-body verification with its correction
            # loop, on the default backend (local against Dask), then on Ipopt alone.
            verified = turns(tmp, "verified", address, verified_rounds, grid, dt, verify=True)
            ipopt, wall_ipopt = timed_sweep(tmp, "ipopt2", grid, dt, solver="ipopt",
                                            workers=2, verify=True)
            plain = turns(tmp, "unverified", address, rounds, grid, dt)
            ipopt_plain = turns(tmp, "ipopt", address, rounds, grid, dt, solver="ipopt")
    two = plain["local_2"]
    results["local_1"] = figures(one, wall1, 1)
    results["local_2"] = two
    results["dask_2"] = plain["dask_2"]
    results["warm_2"] = figures(warm, wall_warm, 2)
    results["verified_2"] = verified["local_2"]
    results["verified_dask_2"] = verified["dask_2"]
    results["ipopt_verified_2"] = figures(ipopt, wall_ipopt, 2)
    results["ipopt_2"] = ipopt_plain["local_2"]
    results["ipopt_dask_2"] = ipopt_plain["dask_2"]
    results["default_over_ipopt_points_per_s"] = (results["verified_2"]["points_per_s"]
                                                  / results["ipopt_verified_2"]["points_per_s"])
    results["speed_up_1_to_2"] = wall1 / two["wall_s"]
    results["speed_up_1_to_2_steady"] = (two["steady_points_per_s"]
                                         / results["local_1"]["steady_points_per_s"])
    results["dask_vs_local"] = {"verified": verified, "unverified": plain,
                                "ipopt_unverified": ipopt_plain}
    for key, pair in results["dask_vs_local"].items():
        for side in ("local_2", "dask_2"):
            pair.pop(side)  # given above
        results["dask_over_local" + {"verified": "", "unverified": "_unverified",
                                     "ipopt_unverified": "_ipopt"}[key]] = \
            pair["dask_over_local"]
    results["warm_over_cold"] = {
        "wall": wall_warm / two["wall_s"],
        "mean_iterations": results["warm_2"]["mean_iterations"] / two["mean_iterations"],
        "mean_point_s": results["warm_2"]["mean_point_s"] / two["mean_point_s"]}
    results["same_statuses"] = {
        "dask_vs_local": all(p["same_statuses"] for p in results["dask_vs_local"].values()),
        "warm_vs_cold": list(warm["status"]) == list(one["status"]),
        "default_vs_ipopt": results["verified_2"]["solved"]
        == results["ipopt_verified_2"]["solved"]}
    results["cached_vs_rebuilt"] = cached_vs_rebuilt(grid, dt, setup["subset"])
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(results, indent=2) + "\n")
    report(results, dt, out)


def report(r: dict[str, Any], dt: float, out: Path) -> None:
    """Print the figures of a run."""
    print(f"{r['local_1']['points']} points at dt = {dt * 1e3:g} ms "
          f"(load average {r['machine']['load_average'][0]:.1f} at the start)")
    for key in ("local_1", "local_2", "dask_2", "warm_2", "verified_2", "verified_dask_2",
                "ipopt_verified_2", "ipopt_2", "ipopt_dask_2"):
        f = r[key]
        print(f"  {key:16s} wall {f['wall_s']:7.2f} s  {f['points_per_s']:6.2f} points/s  "
              f"point {f['mean_point_s']:.3f} s (solve {f['mean_solve_s']:.3f} s, "
              f"{f['mean_iterations']:.1f} it)  overhead in worker "
              f"{100 * f['overhead_in_worker']:.0f} %, of sweep "
              f"{100 * f['overhead_of_sweep']:.0f} %  solvers built {f['solver_builds']}  "
              f"{f['verified']} verified")
    print(f"  verified sweep, default backend / Ipopt alone: "
          f"{r['default_over_ipopt_points_per_s']:.2f}x the points per second")
    for key, pair in r["dask_vs_local"].items():
        rounds = ", ".join(f"{x:.2f}" for x in pair["dask_over_local_rounds"])
        print(f"  Dask / local wall, {key}: {pair['dask_over_local']:.2f} (median of "
              f"{pair['rounds']}: {rounds}; steady {pair['dask_over_local_steady']:.2f}; "
              f"point in the worker {pair['dask_over_local_point_in_worker']:.2f})")
    c = r["cached_vs_rebuilt"]
    print(f"  speed-up 1 -> 2 workers {r['speed_up_1_to_2']:.2f}x "
          f"({r['speed_up_1_to_2_steady']:.2f}x without start-up); warm / cold wall "
          f"{r['warm_over_cold']['wall']:.2f}, iterations "
          f"{r['warm_over_cold']['mean_iterations']:.2f}")
    print(f"  cached solver {c['cached_point_s']:.3f} s per point, rebuilt "
          f"{c['rebuilt_point_s']:.3f} s ({c['rebuilt_over_cached']:.2f}x)")
    print(f"  results {out}")


if __name__ == "__main__":
    main()
