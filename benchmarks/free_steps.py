"""Free footholds (and timing) against fixed ones: where the WAP-2 walk becomes feasible.

1. Sweep of the WAP-2 exoskeleton walk (``problems/seed000_wap2_exo.toml``) over a target
   step length L x step period T (8 x 8 points). Fixed: the problem with ``step_length = L``
   and ``step_period = T``. Free: the same problem (its footholds the nominal ones and the
   initial guess, so it contains the fixed one) with the footholds free (steps 0 to 0.7 m
   long, 0.16 to 0.35 m wide) and the target speed ``gait.speed = L / T``, the speed of the
   fixed footholds (where the problem file with ``step_length = L`` is refused at load,
   the file's own 0.2 m steps are the nominal ones). With ``--free-nominal file`` the free
   variant instead starts from the problem file's standing stance and 0.2 m steps (the
   first stances are never free): "from this stance, walk at L / T". Each point is solved
   and verified whole-body through ``pipeline.run(..., verify=True)`` (the correction loop
   included), the model loaded once. A point is *feasible* when it is solved (solver success and the
   independent check), *verified* when the whole-body verdict is too; a fixed point whose
   file is refused at load (the staggered stance out of reach) is infeasible. The free
   point's reached speed is recorded beside its target. Timed: the free point with the
   timing free as well (``FREE_TIMING``: periods 0.6 to 1.5 s around the nominal T), so the
   target speed can be reached by longer or quicker steps.
2. The seed 002 walk at 10 ms with free footholds (each step within 5 cm of the nominal
   length and width) against the fixed footholds, both with Ipopt: wall time of
   ``pipeline.run`` (build, solver set-up, solve; no verification), medians of
   ``--repeats``; the banded backend's fixed time for reference.

    python benchmarks/free_steps.py --out benchmarks/results/free_steps.json
    python benchmarks/free_steps.py --free-nominal file --out \
        benchmarks/results/free_steps_file_stance.json
    python benchmarks/free_steps.py --smoke --out /tmp/free_steps.json   # the test suite
"""

from __future__ import annotations

import argparse
import datetime
import json
import statistics
import time
from pathlib import Path
from typing import Any

import numpy as np
from _common import machine

from optgait.errors import ProblemError
from optgait.nlp.solve import SolverCache
from optgait.pipeline import run
from optgait.problem import GaitProblem, load_problem
from optgait.wholebody.models import model_for

ROOT = Path(__file__).resolve().parent.parent
WAP2 = ROOT / "problems" / "seed000_wap2_exo.toml"
SEED002 = ROOT / "problems" / "seed002_biped14_walk.toml"
FREE_STEPS = {"gait.footsteps.optimise": True, "gait.footsteps.step_length_min": 0.0,
              "gait.footsteps.step_length_max": 0.7, "gait.footsteps.step_width_min": 0.16,
              "gait.footsteps.step_width_max": 0.35}
"""The free variant's footholds: every step 0 to 0.7 m long (the legs reach 0.844 m),
0.16 m (the soles' inner edges 8 cm apart) to 0.35 m wide."""
FREE_TIMING = {"gait.timing.optimise": True, "gait.timing.step_period_min": 0.6,
               "gait.timing.step_period_max": 1.5, "gait.timing.takeoff_min": 0.1,
               "gait.timing.takeoff_max": 0.4, "gait.timing.landing_min": 0.1,
               "gait.timing.landing_max": 0.4, "gait.timing.single_support_min": 0.15}
"""The timed variant's timing (with the free footholds): every step 0.6 to 1.5 s (the
sweep's periods), double supports 0.1 to 0.4 s (nominal 0.21 s), at least 0.15 s of single
support (the 0.6 s step's nominal single support is 0.18 s)."""
KINDS = ("fixed", "free", "timed")
"""The variants of every point: fixed footholds, free footholds, free footholds and timing."""


def _point(problem: GaitProblem | None, model: Any, refused: str = "") -> dict[str, Any]:
    """Solve and verify one problem; its status, verdict, time and steps."""
    if problem is None:
        return {"status": "refused", "verified": False, "time_s": 0.0, "reason": refused}
    start = time.perf_counter()
    outcome = run(problem, SolverCache(), verify=True, model=model)
    elapsed = time.perf_counter() - start
    report = outcome.report()
    steps = report["footsteps"]
    verified = bool(outcome.verification is not None and outcome.verification.ok)
    return {"status": outcome.status, "verified": verified, "time_s": elapsed,
            "solver": outcome.result.solver, "speed_m_s": steps["average_speed_m_s"],
            "step_lengths_m": steps["step_lengths_m"],
            "step_periods_s": report["step_timing"]["step_periods_s"],
            "reason": "" if verified else (outcome.message() if outcome.status != "solved"
                                            else "; ".join(outcome.verification.reasons[:1])
                                            if outcome.verification else "")}


def sweep(lengths: list[float], periods: list[float], dt: float,
          extra: dict[str, Any] | None = None,
          free_nominal: str = "target") -> list[dict[str, Any]]:
    """Fixed and free footholds at every (step length, step period) point.

    ``extra``: overrides of every point (the smoke mode: one verification, no re-solve).
    ``free_nominal``: the free variant's nominal steps, ``target`` (L) or ``file`` (0.2 m).
    """
    base = load_problem(WAP2, {"discretisation.dt": dt, **(extra or {})})
    model = model_for(base)
    rows = []
    for period in periods:
        for length in lengths:
            fixed_problem: GaitProblem | None = None
            refused = ""
            try:
                fixed_problem = base.replace({"gait.step_length": length,
                                              "gait.step_period": period})
            except ProblemError as exc:
                refused = str(exc)
            nominal = (fixed_problem if free_nominal == "target" else None) or base.replace(
                {"gait.step_period": period})
            free_problem = nominal.replace({**FREE_STEPS, "gait.speed": length / period})
            fixed = _point(fixed_problem, model, refused)
            free = _point(free_problem, model)
            timed = _point(free_problem.replace(FREE_TIMING), model)
            rows.append({"step_length_m": length, "step_period_s": period,
                         "target_speed_m_s": length / period, "fixed": fixed, "free": free,
                         "timed": timed})
            print(f"L = {length:.3f} m, T = {period:.3f} s: fixed {fixed['status']}"
                  f"{_verdict(fixed)} ({fixed['time_s']:.1f} s), "
                  f"free {free['status']}{_verdict(free)} "
                  f"({free['time_s']:.1f} s, {free['speed_m_s']:.3f} of "
                  f"{length / period:.3f} m/s), timed {timed['status']}{_verdict(timed)} "
                  f"({timed['time_s']:.1f} s, {timed['speed_m_s']:.3f} m/s, periods "
                  f"{min(timed['step_periods_s']):.2f}-{max(timed['step_periods_s']):.2f} s)",
                  flush=True)
    return rows


def _verdict(point: dict[str, Any]) -> str:
    """' verified' or ' not verified' for a solved point; nothing for one that is not."""
    if point["status"] != "solved":
        return ""
    return " verified" if point["verified"] else " not verified"


def summary(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """Fractions feasible and verified, median times, speeds reached by the free points."""
    out: dict[str, Any] = {"points": len(rows)}
    for kind in KINDS:
        points = [r[kind] for r in rows]
        out[f"{kind}_feasible"] = sum(p["status"] == "solved" for p in points) / len(rows)
        out[f"{kind}_verified"] = sum(p["verified"] for p in points) / len(rows)
        timed = [p["time_s"] for p in points if p["status"] != "refused"]
        out[f"{kind}_median_s"] = statistics.median(timed) if timed else None
    for kind in KINDS[1:]:
        rescued = [r for r in rows if r["fixed"]["status"] != "solved"
                   and r[kind]["status"] == "solved"]
        out[f"{kind}_feasible_where_fixed_is_not"] = len(rescued) / len(rows)
        out[f"{kind}_verified_where_fixed_is_not"] = sum(
            r[kind]["verified"] and not r["fixed"]["verified"] for r in rows) / len(rows)
        solved = [r for r in rows if r[kind]["status"] == "solved"]
        errors = [abs(r[kind]["speed_m_s"] - r["target_speed_m_s"]) / r["target_speed_m_s"]
                  for r in solved]
        out[f"{kind}_speed_within_2pct"] = sum(e <= 0.02 for e in errors) / len(rows)
    return out



def seed002_ratio(dt: float, repeats: int) -> dict[str, Any]:
    """Free against fixed footholds on the seed 002 walk, Ipopt both (medians)."""
    fixed = load_problem(SEED002, {"discretisation.dt": dt, "solver.name": "ipopt"})
    gait = fixed.gait
    free = fixed.replace({"gait.footsteps.optimise": True,
                          "gait.footsteps.step_length_min": gait.step_length - 0.05,
                          "gait.footsteps.step_length_max": gait.step_length + 0.05,
                          "gait.footsteps.step_width_min": gait.step_width - 0.05,
                          "gait.footsteps.step_width_max": gait.step_width + 0.05})
    banded = fixed.replace({"solver.name": "banded"})
    run(banded)  # warm-up: the banded backend's compiled forms
    times: dict[str, list[float]] = {"fixed": [], "free": [], "banded": []}
    outcomes: dict[str, Any] = {}
    for _ in range(max(repeats, 1)):
        for name, problem in (("fixed", fixed), ("free", free), ("banded", banded)):
            start = time.perf_counter()
            outcomes[name] = run(problem, SolverCache())
            times[name].append(time.perf_counter() - start)
    med = {name: statistics.median(t) for name, t in times.items()}
    return {"dt_s": dt, "nodes": len(outcomes["fixed"].solution.t), "repeats": repeats,
            "fixed_ipopt_s": med["fixed"], "free_ipopt_s": med["free"],
            "fixed_banded_s": med["banded"], "ratio_free_to_fixed_ipopt": med["free"] / med[
                "fixed"],
            "times_s": times,
            "status": {name: o.status for name, o in outcomes.items()},
            "objective": {name: o.result.objective for name, o in outcomes.items()},
            "iterations": {name: o.result.iterations for name, o in outcomes.items()},
            "free_step_lengths_m": outcomes["free"].report()["footsteps"]["step_lengths_m"]}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--smoke", action="store_true",
                        help="2 x 1 points at 100 ms and seed 002 at 100 ms (seconds)")
    parser.add_argument("--dt", type=float, default=0.02, help="grid of the sweep [s]")
    parser.add_argument("--repeats", type=int, default=3, help="seed 002 runs (medians)")
    parser.add_argument("--free-nominal", choices=["target", "file"], default="target",
                        help="the free variant's nominal steps: the target L (default) or "
                             "the problem file's")
    parser.add_argument("--out", type=Path, help="write the results as JSON here")
    args = parser.parse_args()
    extra: dict[str, Any] = {}
    if args.smoke:  # no re-solve of the correction loop: seconds, not minutes
        lengths, periods, dt, seed_dt, repeats = [0.25, 0.6], [1.0], 0.1, 0.1, 1
        extra = {"wholebody.correction_iterations": 0}
    else:
        lengths = [float(x) for x in np.round(np.linspace(0.2, 0.65, 8), 4)]
        periods = [float(x) for x in np.round(np.linspace(0.6, 1.5, 8), 4)]
        dt, seed_dt, repeats = args.dt, 0.01, args.repeats
    started = time.perf_counter()
    rows = sweep(lengths, periods, dt, extra, args.free_nominal)
    result: dict[str, Any] = {"sweep": {"dt_s": dt, "lengths_m": lengths, "overrides": extra,
                                        "free_nominal": args.free_nominal,
                                        "periods_s": periods, "summary": summary(rows),
                                        "rows": rows}}
    print("sweep:", json.dumps(result["sweep"]["summary"]))
    seed = seed002_ratio(seed_dt, repeats)
    result["seed002"] = seed
    print(f"seed 002 at {seed_dt * 1e3:g} ms ({seed['nodes']} nodes): fixed Ipopt "
          f"{seed['fixed_ipopt_s']:.2f} s, free Ipopt {seed['free_ipopt_s']:.2f} s, ratio "
          f"{seed['ratio_free_to_fixed_ipopt']:.2f}; fixed banded {seed['fixed_banded_s']:.2f} s")
    result["wall_s"] = time.perf_counter() - started
    result["machine"] = machine()
    result["date"] = datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    result["smoke"] = args.smoke
    if args.out:
        args.out.write_text(json.dumps(result, indent=2) + "\n", encoding="utf-8")


if __name__ == "__main__":
    main()
