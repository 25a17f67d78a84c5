"""Seed 001's comparison: the longest step that walks with flat and with rolling feet.

The section IV walk (step period 2 s) planned at each step length with flat feet and with
heel strike and toe-off (``gait.heel_toe``), every other setting equal; each plan goes
through the NLP, the whole-body correction loop and the whole-body verification
(``optgait.studies.heel_toe``). Seed 001 reports that flat walking fails as the step grows
from 0.3 m to 0.4 m while its heel-to-toe walking walks 0.4 m (Fig. 12), and that rolling
lowers the ankle torque (Fig. 13); ``docs/seed_errata.md`` compares.

    python benchmarks/heel_toe.py                 # 0.2-0.8 m by 0.05 m at 10 ms
    python benchmarks/heel_toe.py --dt 0.02       # the notebook's grid
    python benchmarks/heel_toe.py --smoke         # two step lengths at 50 ms (the tests)
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np
from _common import machine

from optgait.problem import load_problem
from optgait.studies import heel_toe

ROOT = Path(__file__).resolve().parent.parent
PROBLEM = ROOT / "problems" / "seed001_human_like_sec4.toml"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--dt", type=float, default=0.01, help="grid step [s]")
    parser.add_argument("--lengths", default="0.2:0.8:0.05",
                        help="step lengths [m], start:stop:step (stop included)")
    parser.add_argument("--smoke", action="store_true", help="0.3 and 0.5 m at 50 ms")
    parser.add_argument("--out", type=Path, help="write the results as JSON here, and the "
                        "table beside it (default: benchmarks/results/heel_toe.json; with "
                        "--smoke, nothing unless given)")
    args = parser.parse_args()
    if args.out is None and not args.smoke:
        args.out = ROOT / "benchmarks" / "results" / "heel_toe.json"
    if args.smoke:
        dt, lengths = 0.05, [0.3, 0.5]
    else:
        start, stop, step = (float(x) for x in args.lengths.split(":"))
        dt, lengths = args.dt, list(np.round(np.arange(start, stop + 0.5 * step, step), 6))
    problem = load_problem(PROBLEM, {"discretisation.dt": dt})
    began = time.perf_counter()
    results = heel_toe.compare(problem, lengths)
    seconds = time.perf_counter() - began
    longest = {feet: heel_toe.longest_walked(results, feet) for feet in heel_toe.FEET}
    text = heel_toe.table(results)
    print(text)
    for feet, value in longest.items():
        shown = "none" if value is None else f"{value:.2f} m"
        print(f"longest step that walks (verified), {feet} feet: {shown}")
    print(f"{len(results)} walks in {seconds:.1f} s")
    if args.out is None:
        return
    args.out.parent.mkdir(parents=True, exist_ok=True)
    data = {"problem": PROBLEM.name, "dt_s": dt, "step_lengths_m": lengths,
            "longest_walked_m": longest, "rows": heel_toe.to_records(results),
            "seconds": seconds, "machine": machine()}
    args.out.write_text(json.dumps(data, indent=2, allow_nan=False) + "\n")
    args.out.with_suffix(".md").write_text(text + "\n")


if __name__ == "__main__":
    main()
