"""Time of the closed-form pattern generators on the seed 002 walk, beside the NLP.

On the 16 s walk of ``problems/seed002_biped14_walk.toml``:

* FFT balance-weight planning (seed 002 section 4.1): the motion set-up (schedule, leg IK,
  planned ZMP) and the FFT iteration (1,000 harmonics, the iterations it needs to 0.1 mm);
* Kajita preview control of the cart-table model on the same planned ZMP: the gains (one
  Riccati equation) and the run;
* the gait NLP (``optgait.pipeline.run``: build, solver set-up, solve, check) with its banded
  backend (``nlp``, the ratios' reference) at 10 ms and, in the full mode, at 1 ms, and with
  Ipopt (``nlp_ipopt``) at ``--ipopt-dt`` only (10 ms: one Ipopt solve at 1 ms takes minutes,
  ``benchmarks/nlp_scaling.py`` times it once).

Medians of ``--repeats`` runs in this one process, and each method's ratio to the NLP.

    python benchmarks/patterns.py            # 1 ms patterns, NLP at 10 and 1 ms
    python benchmarks/patterns.py --smoke    # 4 ms patterns, NLP at 50 ms, one run (seconds)
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path
from typing import Any

import numpy as np
from _common import machine, median_time

from optgait.patterns.fft_trunk import plan_trunk, seed002_walk
from optgait.patterns.preview import preview_control, preview_gains
from optgait.pipeline import run
from optgait.problem import load_problem

ROOT = Path(__file__).resolve().parent.parent
PROBLEM = ROOT / "problems" / "seed002_biped14_walk.toml"


def measure(dt: float, nlp_dts: list[float], ipopt_dts: list[float], repeats: int,
            harmonics: int,
            tolerance: float) -> list[dict[str, Any]]:
    """One row per method."""
    problem = load_problem(PROBLEM)
    g = problem.environment.gravity
    rows: list[dict[str, Any]] = []

    walk_s, walk = median_time(lambda: seed002_walk(problem, dt=dt), repeats)
    fft_s, plan = median_time(lambda: plan_trunk(walk, n_harmonics=harmonics,
                                                 tolerance=tolerance, gravity=g), repeats)
    rows.append({"method": "fft_setup", "dt_s": dt, "samples": len(walk.t),
                 "time_s": walk_s, "detail": "schedule, leg IK, planned ZMP"})
    rows.append({"method": "fft_iteration", "dt_s": dt, "samples": len(walk.t),
                 "time_s": fft_s, "iterations": plan.iterations, "harmonics": harmonics,
                 "max_zmp_error_m": float(plan.max_error[-1]), "converged": plan.converged})
    rows.append({"method": "fft_total", "dt_s": dt, "samples": len(walk.t),
                 "time_s": walk_s + fft_s, "iterations": plan.iterations})

    masses = walk.layout.masses()
    com_height = float(masses @ plan.positions[0, :, 2] / masses.sum())
    gains_s, gains = median_time(lambda: preview_gains(dt, com_height, g), repeats)
    prev_s, prev = median_time(lambda: preview_control(walk.zmp_plan, gains), repeats)
    err = float(np.abs(prev.zmp - walk.zmp_plan).max())
    rows.append({"method": "preview_gains", "dt_s": dt, "samples": len(walk.t),
                 "time_s": gains_s, "com_height_m": com_height})
    rows.append({"method": "preview_run", "dt_s": dt, "samples": len(walk.t),
                 "time_s": prev_s, "max_zmp_error_m": err})
    rows.append({"method": "preview_total", "dt_s": dt, "samples": len(walk.t),
                 "time_s": gains_s + prev_s})

    runs = [("nlp", "banded", d) for d in nlp_dts] + [("nlp_ipopt", "ipopt", d) for d in ipopt_dts]
    for method, solver, nlp_dt in runs:
        fine = problem.replace({"discretisation.dt": nlp_dt, "solver.name": solver})
        nlp_s, outcome = median_time(lambda fine=fine: run(fine), repeats)
        rows.append({"method": method, "dt_s": nlp_dt, "samples": len(outcome.solution.t),
                     "time_s": nlp_s, "iterations": outcome.result.iterations,
                     "status": outcome.status,
                     "zmp_margin_m": outcome.check.zmp_min_margin})
    reference = {r["dt_s"]: r["time_s"] for r in rows if r["method"] == "nlp"}
    for r in rows:
        r["repeats"] = repeats
        for nlp_dt, t_nlp in reference.items():
            r[f"ratio_to_nlp_{1e3 * nlp_dt:g}ms"] = r["time_s"] / t_nlp
    return rows


def markdown(rows: list[dict[str, Any]]) -> str:
    """The rows as a Markdown table."""
    ratios = sorted({k for r in rows for k in r if k.startswith("ratio_to_nlp_")})
    head = ["method", "dt [ms]", "samples", "time [s]", "iterations", *[
        "/ NLP " + k.removeprefix("ratio_to_nlp_") for k in ratios]]
    lines = ["| " + " | ".join(head) + " |", "| --- |" + " ---: |" * (len(head) - 1)]
    for r in rows:
        cells = [r["method"], f"{1e3 * r['dt_s']:g}", f"{r['samples']:,}", f"{r['time_s']:.4f}",
                 str(r.get("iterations", "")), *[f"{r[k]:.3g}" for k in ratios]]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--dt", type=float, default=0.001, help="pattern sampling time [s]")
    parser.add_argument("--nlp-dt", type=float, nargs="+", default=[0.01, 0.001])
    parser.add_argument("--ipopt-dt", type=float, nargs="*", default=[0.01],
                        help="grids of the Ipopt rows [s]")
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--harmonics", type=int, default=1000)
    parser.add_argument("--tolerance", type=float, default=1e-4,
                        help="FFT iteration tolerance on the ZMP error [m]")
    parser.add_argument("--smoke", action="store_true",
                        help="4 ms patterns, NLP at 50 ms, one run each")
    parser.add_argument("--out", type=Path,
                        default=ROOT / "benchmarks" / "results" / "patterns.json")
    args = parser.parse_args()
    if args.smoke:
        args.dt, args.nlp_dt, args.ipopt_dt, args.repeats = 0.004, [0.05], [0.05], 1

    rows = measure(args.dt, args.nlp_dt, args.ipopt_dt, args.repeats, args.harmonics,
                   args.tolerance)
    info = machine()
    print(f"seed 002 walk, {PROBLEM.name}; medians of {args.repeats} run(s) in one process; "
          f"{info['cpus']} CPUs, {info['platform']}")
    print(markdown(rows))
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps({"machine": info, "date": time.strftime("%Y-%m-%d"),
                                    "smoke": args.smoke, "rows": rows}, indent=2) + "\n")
    print(f"written {args.out}")


if __name__ == "__main__":
    main()
