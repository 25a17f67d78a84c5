"""Whole-body verification time of the seed 002 walk on a 1 ms grid (16,000 samples).

The gait is solved by the NLP on its 10 ms grid (not timed here: see nlp_scaling.py), refined
to 1 ms (the CoM cubic between the nodes, the schedule's ankles and contacts), and verified
with the 14-DOF model: IK, inverse dynamics, contact forces and checks, each stage timed.
The goal of issue 4 is under 2 s on a 2-core machine.

    python benchmarks/verify.py --repeats 5   # the 16 s walk at 1 ms, median of 5 runs
    python benchmarks/verify.py --smoke       # a 50 ms NLP refined to 10 ms (run by the tests)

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


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--smoke", action="store_true", help="coarse grids, seconds")
    parser.add_argument("--repeats", type=int, default=1)
    parser.add_argument("--out", type=Path, help="write the results as JSON here")
    parser.add_argument("--problem", type=Path, default=PROBLEM,
                        help="another problem file (default: the seed 002 walk)")
    args = parser.parse_args()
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
