"""Rewrite the marked blocks of ``benchmarks/README.md`` from the results JSON.

A block is the text between ``<!-- BEGIN name -->`` and ``<!-- END name -->``; each name in
``RENDERERS`` turns ``benchmarks/results/<name>.json`` into Markdown, headed by the machine
and the date of the run. Text outside the markers is kept as it is; a block whose JSON is
missing is left alone (and said so), as is a renderer without markers in the README.

    python benchmarks/report.py                 # after the benchmarks (make bench)
    python benchmarks/report.py --check         # exit 1 if the README would change
"""

from __future__ import annotations

import argparse
import json
import re
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

HERE = Path(__file__).resolve().parent
README = HERE / "README.md"
RESULTS = HERE / "results"


def machine_line(data: dict[str, Any]) -> str:
    """'Machine: ...; measured DATE.' from a results file's ``machine`` and ``date``."""
    m = data.get("machine", {})
    parts = [f"{m['cpus']} CPUs" if m.get("cpus") else "", str(m.get("processor", "")),
             str(m.get("platform", "")),
             f"Python {m['python']}" if m.get("python") else "",
             f"NumPy {m['numpy']}" if m.get("numpy") else ""]
    date = data.get("date", "date not recorded")
    smoke = " (smoke mode: coarse grids, not the benchmark)" if data.get("smoke") else ""
    return f"Machine: {', '.join(p for p in parts if p)}; measured {date}{smoke}."


def render_compare_planners(data: dict[str, Any]) -> str:
    """The planner comparison table (the script's own Markdown)."""
    sys.path.insert(0, str(HERE))
    import compare_planners

    return machine_line(data) + "\n\n" + compare_planners.markdown(data)


def _iterations(row: dict[str, Any]) -> str:
    """Iterations, with those of a coarse start (``solver.coarse_dt``) after a plus."""
    coarse = row.get("coarse_iterations") or 0
    return f"{row['iterations']:.0f}" + (f" + {coarse:.0f} coarse" if coarse else "")


def render_nlp_scaling(data: dict[str, Any]) -> str:
    """Every backend on every grid, with the speed-up over Ipopt on the same grid."""
    head = ("| dt [ms] | nodes | solver | CoM height | derivatives | build [s] | setup [s] "
            "| solve [s] | total [s] | iterations | objective | vs Ipopt |")
    lines = [machine_line(data), "", head, "|" + " ---: |" * 2 + " --- |" * 3
             + " ---: |" * 7]
    for r in data["rows"]:
        kind = "assembled" if r["assembled_derivatives"] else "CasADi AD"
        if r["solver"] == "banded":
            kind = "spline form"
        elif r.get("jit"):
            kind += " + jit"
        speedup = r.get("speedup_vs_ipopt")
        objective = r.get("objective")
        lines.append(
            f"| {1e3 * r['dt_s']:g} | {r['nodes']:,} | {r['solver']} | {r['variant'].split()[0]} "
            f"| {kind} | {r['build_s']:.3f} | {r['setup_s']:.3f} | {r['solve_s']:.3f} "
            f"| {r['total_s']:.3f} | {_iterations(r)} | "
            + (f"{objective:.9g}" if objective is not None else "") + " | "
            + (f"{speedup:.1f}x" if speedup is not None else "") + " |")
    lines.append("")
    lines.append(f"Medians of {max(r['repeats'] for r in data['rows'])} runs (one above "
                 "4,001 nodes for Ipopt); 'vs Ipopt' is Ipopt's total time (assembled "
                 "derivatives, prescribed height) over the row's on the same grid. "
                 "'+ n coarse': the banded backend's start from the problem solved on a "
                 "20 ms grid (solver.coarse_dt), whose build and solve are in the row's "
                 "solve time.")
    return "\n".join(lines)


def render_scaling(data: dict[str, Any]) -> str:
    """The points of both sweeps and the fitted exponents."""
    lines = [machine_line(data), "",
             "| sweep | solver | steps | dt [ms] | nodes | total [s] | iterations "
             "| ms per iteration |", "| --- | --- |" + " ---: |" * 6]
    for r in data["rows"]:
        lines.append(f"| {r['sweep']} | {r['solver']} | {r['n_steps']} | {1e3 * r['dt_s']:g} "
                     f"| {r['nodes']:,} | {r['total_s']:.3f} | {_iterations(r)} "
                     f"| {1e3 * r['per_iteration_s']:.1f} |")
    lines += ["", "| sweep | solver | CoM height | quantity | exponent | points |",
              "| --- | --- | --- | --- | ---: | ---: |"]
    for fit in data["fits"]:
        lines.append(f"| {fit['sweep']} | {fit['solver']} | {fit['variant'].split()[0]} "
                     f"| {fit['quantity']} | {fit['alpha']:.3f} | {fit['points']} |")
    return "\n".join(lines)


RENDERERS: dict[str, Callable[[dict[str, Any]], str]] = {
    "compare_planners": render_compare_planners,
    "nlp_scaling": render_nlp_scaling,
    "scaling": render_scaling,
}
"""Block name -> renderer of ``results/<name>.json``."""


def rewrite(text: str, blocks: dict[str, str]) -> tuple[str, list[str]]:
    """``text`` with each named block's content replaced; the names that had markers."""
    done = []
    for name, body in blocks.items():
        pattern = re.compile(rf"(<!-- BEGIN {re.escape(name)} -->\n).*?(<!-- END "
                             rf"{re.escape(name)} -->)", re.DOTALL)
        if pattern.search(text) is None:
            continue
        text = pattern.sub(lambda m, body=body: m.group(1) + body.rstrip("\n") + "\n"
                           + m.group(2), text, count=1)
        done.append(name)
    return text, done


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--readme", type=Path, default=README)
    parser.add_argument("--results", type=Path, default=RESULTS)
    parser.add_argument("--check", action="store_true",
                        help="change nothing; exit 1 when the README is out of date")
    args = parser.parse_args(argv)
    blocks = {}
    for name, render in RENDERERS.items():
        path = args.results / f"{name}.json"
        if not path.exists():
            print(f"{name}: no {path}, block left as it is")
            continue
        blocks[name] = render(json.loads(path.read_text(encoding="utf-8")))
    old = args.readme.read_text(encoding="utf-8")
    new, done = rewrite(old, blocks)
    for name in blocks:
        if name not in done:
            print(f"{name}: no <!-- BEGIN {name} --> ... <!-- END {name} --> in {args.readme}")
    if args.check:
        return int(new != old)
    if new != old:
        args.readme.write_text(new, encoding="utf-8")
    print(f"{args.readme}: {', '.join(done) or 'no block'} "
          f"{'rewritten' if new != old else 'up to date'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
