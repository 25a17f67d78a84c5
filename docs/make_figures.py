"""The README's figures: ``docs/images/*.png``, regenerated from real solves (``make figures``).

One solve of the demo problem (``problems/seed001_human_like.toml``, as ``make demo``), its
whole-body verification with the 12-DOF seed 001 biped, and notebook 03's sweep of step
length against D on a finer grid.  Each image is drawn by optgait's own figure functions and
saved at the largest resolution in :data:`DPIS` that keeps it under :data:`MAX_BYTES`.

    python docs/make_figures.py [--out docs/images]
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")

ROOT = Path(__file__).resolve().parent.parent
PROBLEM = ROOT / "problems" / "seed001_human_like.toml"
SWEEP_OVERRIDES = {"discretisation.dt": 0.1, "solver.name": "ipopt", "solver.max_iter": 100}
"""Notebook 03's sweep: a 100 ms grid, Ipopt, points classified by its status."""
SWEEP_GRID = {"gait.step_length": "0.2:0.8:7", "gait.D": "0:0.06:7"}
"""Notebook 03's keys on a finer grid (49 points, about a minute on two cores)."""
MAX_BYTES = 200_000
"""Largest image committed for the README [bytes]."""
DPIS = (110, 100, 90, 80, 70, 60)
"""Resolutions tried, best first [dots per inch]."""

IMAGES: dict[str, str] = {
    "footprints.png": "the planned walk from above: footprints, support polygons, ZMP and "
                      "CoM paths",
    "time_series.png": "the same walk over time: CoM, ZMP and their references",
    "wholebody_stick.png": "the whole-body verification: the 12-DOF biped driven through the "
                           "plan",
    "sweep_region.png": "a sweep of step length against D: where the walk is feasible",
}
"""File name -> what it shows (the README's captions follow these)."""


def save_small(fig: Any, path: Path) -> int:
    """Save ``fig`` as PNG at the best resolution of :data:`DPIS` under :data:`MAX_BYTES`.

    Returns the size in bytes; raises ``SystemExit`` when even the smallest is too big.
    """
    for dpi in DPIS:
        fig.savefig(path, dpi=dpi, format="png", metadata={"Software": None})
        size = path.stat().st_size
        if size <= MAX_BYTES:
            return size
    raise SystemExit(f"{path}: {size} bytes at {DPIS[-1]} dpi, above {MAX_BYTES}")


def figures() -> dict[str, Callable[[], Any]]:
    """File name -> a function drawing it (the solves run once, on the first call)."""
    from optgait.pipeline import run
    from optgait.plot import gait, wholebody
    from optgait.plot.sweep import sweep_figure
    from optgait.problem import load_problem
    from optgait.sweep import sweep

    outcome = run(load_problem(PROBLEM), verify=True)
    if outcome.verification is None or outcome.status != "solved":
        raise SystemExit(f"{PROBLEM.name}: {outcome.message()}; the README shows a solved, "
                         "verified walk")
    arrays = outcome.verification.arrays()

    def sweep_region() -> Any:
        db = Path(tempfile.mkdtemp(prefix="optgait-figures-")) / "sweep.sqlite"
        rows = sweep(PROBLEM, SWEEP_GRID, overrides=SWEEP_OVERRIDES, db=db, workers=2,
                     verify=False)
        return sweep_figure(rows, "gait.step_length", "gait.D", "stability_min_margin_m")

    return {
        "footprints.png": lambda: gait.footprints_figure(outcome.solution),
        "time_series.png": lambda: gait.time_series_figure(outcome.solution),
        "wholebody_stick.png": lambda: wholebody.stick_figure(arrays),
        "sweep_region.png": sweep_region,
    }


def main(argv: Sequence[str] | None = None) -> int:
    """Write every image of :data:`IMAGES` into ``--out``."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=ROOT / "docs" / "images",
                        help="directory of the images (default: docs/images)")
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    draw = figures()
    assert set(draw) == set(IMAGES)
    for name in IMAGES:
        size = save_small(draw[name](), args.out / name)
        print(f"{os.path.relpath(args.out / name)}: {size / 1e3:.0f} kB")
    return 0


if __name__ == "__main__":
    sys.exit(main())
