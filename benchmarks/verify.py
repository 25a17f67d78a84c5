"""Whole-body verification time of the seed 002 walk on a 1 ms grid (16,000 samples).

The gait is solved by the NLP on its 10 ms grid (not timed here: see nlp_scaling.py), refined
to 1 ms (the CoM cubic between the nodes, the schedule's ankles and contacts), and verified
with the 14-DOF model: IK, inverse dynamics, contact forces and checks, each stage timed.
The goal of issue 4 is under 2 s on a 2-core machine.

    python benchmarks/verify.py            # the 16 s walk at 1 ms, once
    python benchmarks/verify.py --smoke    # a 50 ms NLP refined to 10 ms (run by the tests)
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time
from pathlib import Path

from optgait.pipeline import run
from optgait.problem import load_problem
from optgait.wholebody.models import model_for
from optgait.wholebody.verify import refine, verify

ROOT = Path(__file__).resolve().parent.parent
PROBLEM = ROOT / "problems" / "seed002_biped14_walk.toml"


def measure(nlp_dt: float, dt: float, repeats: int,
            path: Path = PROBLEM) -> dict[str, object]:
    """Solve on ``nlp_dt``, refine to ``dt`` and time ``verify`` (best of ``repeats``)."""
    problem = load_problem(path, {"discretisation.dt": nlp_dt})
    start = time.perf_counter()
    outcome = run(problem)
    solve_s = time.perf_counter() - start
    fine, solution = refine(problem, outcome.solution, dt)
    model = model_for(fine)
    best: dict[str, float] | None = None
    verdict = ""
    checks: dict[str, float] = {}
    iterations = 0.0
    for _ in range(repeats):
        start = time.perf_counter()
        v = verify(fine, solution, model)
        total = time.perf_counter() - start
        if best is None or total < best["total_s"]:
            best = {"total_s": total, **v.timing}
            verdict, checks = v.verdict, v.checks
            iterations = float(v.ik.iterations.mean())
    assert best is not None
    return {"problem": problem.name, "nlp_dt_s": nlp_dt, "dt_s": dt, "samples": len(solution.t),
            "nlp_status": outcome.status, "nlp_solve_s": solve_s, **best,
            "us_per_sample": 1e6 * best["total_s"] / len(solution.t),
            "ik_iterations_mean": iterations, "verdict": verdict,
            "ik_failed_samples": checks.get("ik_failed_samples", 0.0), "repeats": repeats}


def machine() -> dict[str, object]:
    """What this ran on."""
    return {"platform": platform.platform(), "python": platform.python_version(),
            "cpus": os.cpu_count(), "processor": platform.processor() or platform.machine()}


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
    print(f"  verify   {row['total_s']:.3f} s ({row['us_per_sample']:.0f} us/sample): IK "
          f"{row['ik_s']:.3f} s ({row['ik_iterations_mean']:.2f} iterations/sample), dynamics "
          f"{row['dynamics_s']:.3f} s, checks {row['checks_s']:.3f} s")
    print(f"  verdict  {row['verdict']} ({row['ik_failed_samples']:.0f} IK samples not reached)")
    if args.out:
        args.out.write_text(json.dumps({"machine": machine(), "rows": [row]}, indent=2) + "\n",
                            encoding="utf-8")


if __name__ == "__main__":
    main()
