"""Whole-body verification time of the seed 002 walk on a 1 ms grid (16,000 samples).

The gait is solved by the NLP on its 10 ms grid (not timed here: see nlp_scaling.py), refined
to 1 ms (the CoM cubic between the nodes, the schedule's ankles and contacts), and verified
with the 14-DOF model: IK, inverse dynamics, contact forces and checks, each stage timed.
The goal of issue 4 is under 2 s on a 2-core machine.

    python benchmarks/verify.py --repeats 5   # the 16 s walk at 1 ms, median of 5 runs
    python benchmarks/verify.py --smoke       # a 50 ms NLP refined to 10 ms (run by the tests)
    python benchmarks/verify.py --loop --repeats 5  # the correction loop's verifications at 10 ms

``--loop`` times what ``optgait solve`` verifies: the correction loop on the NLP's own grid (10
ms, 1,601 samples; 50 ms with ``--smoke``), the first verification from the coarse guess, each
re-solve's from the last joint trajectory; per iteration the median of the loop's own
``verify_s`` over the repeats, and the re-solves and Newton iterations, which must not change
with the code's speed.

Each stage is reported as the median over the repeats (and the fastest run's total), with
the load average before and after, because the machine may be shared.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import time
from pathlib import Path

from _common import machine

from optgait.pipeline import run
from optgait.problem import load_problem
from optgait.wholebody.models import model_for
from optgait.wholebody.verify import refine, verify

ROOT = Path(__file__).resolve().parent.parent
PROBLEM = ROOT / "problems" / "seed002_biped14_walk.toml"


def measure(nlp_dt: float, dt: float, repeats: int,
            path: Path = PROBLEM) -> dict[str, object]:
    """Solve on ``nlp_dt``, refine to ``dt`` and time ``verify`` (medians of ``repeats``)."""
    problem = load_problem(path, {"discretisation.dt": nlp_dt})
    start = time.perf_counter()
    outcome = run(problem)
    solve_s = time.perf_counter() - start
    fine, solution = refine(problem, outcome.solution, dt)
    model = model_for(fine)
    runs: list[dict[str, float]] = []
    load_before = os.getloadavg()[0]
    v = None
    for _ in range(max(repeats, 1)):
        start = time.perf_counter()
        v = verify(fine, solution, model)
        runs.append({"total_s": time.perf_counter() - start, **v.timing})
    assert v is not None
    median = {key: statistics.median(r[key] for r in runs) for key in runs[0]}
    return {"problem": problem.name, "nlp_dt_s": nlp_dt, "dt_s": dt, "samples": len(solution.t),
            "nlp_status": outcome.status, "nlp_solve_s": solve_s, **median,
            "total_min_s": min(r["total_s"] for r in runs),
            "us_per_sample": 1e6 * median["total_s"] / len(solution.t),
            "ik_iterations_mean": float(v.ik.iterations.mean()), "verdict": v.verdict,
            "ik_failed_samples": v.checks.get("ik_failed_samples", 0.0), "repeats": len(runs),
            "load_average_before": load_before, "load_average_after": os.getloadavg()[0]}


def measure_loop(nlp_dt: float, repeats: int, path: Path = PROBLEM) -> dict[str, object]:
    """The correction loop of ``path`` on ``nlp_dt``, ``repeats`` times: per-iteration
    verification times (medians) and the loop's outcome."""
    problem = load_problem(path, {"discretisation.dt": nlp_dt})
    model = model_for(problem)
    per_iteration: list[list[float]] = []
    cpu: list[float] = []
    outcome = None
    load_before = os.getloadavg()[0]
    for _ in range(max(repeats, 1)):
        start = time.process_time()
        outcome = run(problem, verify=True, model=model)
        cpu.append(time.process_time() - start)
        assert outcome.correction is not None, outcome.status
        for i, it in enumerate(outcome.correction.iterations):
            if len(per_iteration) <= i:
                per_iteration.append([])
            per_iteration[i].append(it.verify_s)
    assert outcome is not None and outcome.correction is not None and outcome.verification
    verify_s = [statistics.median(times) for times in per_iteration]
    return {"problem": problem.name, "nlp_dt_s": nlp_dt, "samples": len(outcome.solution.t),
            "resolves": outcome.correction.resolves, "stopped": outcome.correction.stopped,
            "solver_iterations": [it.solver_iterations
                                  for it in outcome.correction.iterations],
            "verify_s": verify_s, "verify_total_s": sum(verify_s),
            "run_cpu_median_s": statistics.median(cpu), "repeats": len(cpu),
            "verdict": outcome.verification.verdict,
            "load_average_before": load_before, "load_average_after": os.getloadavg()[0]}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--smoke", action="store_true", help="coarse grids, seconds")
    parser.add_argument("--repeats", type=int, default=1)
    parser.add_argument("--out", type=Path, help="write the results as JSON here")
    parser.add_argument("--problem", type=Path, default=PROBLEM,
                        help="another problem file (default: the seed 002 walk)")
    parser.add_argument("--loop", action="store_true",
                        help="the correction loop's verifications on the NLP grid")
    args = parser.parse_args()
    if args.loop:
        loop = measure_loop(0.05 if args.smoke else 0.01, args.repeats, args.problem)
        print(f"{loop['problem']}: correction loop, {loop['samples']} samples, "
              f"{loop['resolves']} re-solves ({loop['stopped']})")
        times = loop["verify_s"]
        assert isinstance(times, list)
        print("  verify   " + " + ".join(f"{t:.3f}" for t in times)
              + f" = {loop['verify_total_s']:.3f} s (medians of {loop['repeats']}); whole "
              f"run {loop['run_cpu_median_s']:.2f} s CPU; load average "
              f"{loop['load_average_before']:.1f} before, {loop['load_average_after']:.1f} after")
        if args.out:
            args.out.write_text(json.dumps({"machine": machine(), "rows": [loop]}, indent=2)
                                + "\n", encoding="utf-8")
        return
    nlp_dt, dt = (0.05, 0.01) if args.smoke else (0.01, 0.001)
    row = measure(nlp_dt, dt, args.repeats, args.problem)
    print(f"{row['problem']}: {row['samples']} samples at {dt * 1e3:g} ms (NLP at "
          f"{nlp_dt * 1e3:g} ms, {row['nlp_status']})")
    print(f"  verify   {row['total_s']:.3f} s median of {row['repeats']} (fastest "
          f"{row['total_min_s']:.3f} s, {row['us_per_sample']:.0f} us/sample): IK "
          f"{row['ik_s']:.3f} s ({row['ik_iterations_mean']:.2f} iterations/sample), dynamics "
          f"{row['dynamics_s']:.3f} s, checks {row['checks_s']:.3f} s")
    print(f"  verdict  {row['verdict']} ({row['ik_failed_samples']:.0f} IK samples not reached); "
          f"load average {row['load_average_before']:.1f} before, "
          f"{row['load_average_after']:.1f} after")
    if args.out:
        args.out.write_text(json.dumps({"machine": machine(), "rows": [row]}, indent=2) + "\n",
                            encoding="utf-8")


if __name__ == "__main__":
    main()
