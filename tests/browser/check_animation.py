"""Render an ``animation.html`` in headless Chromium and check that the walk shows and moves.

Usage: ``python tests/browser/check_animation.py OUT/animation.html --shots DIR``
(``make test-browser`` solves the seed 002 walk with ``--animate`` first).

The page is opened from disk (``file://``) with no network needed.  Screenshots:

- ``t1.png``, ``t2.png``: the page paused at two times (``#t=T&clean``: no legend, no
  controls), a quarter and three fifths into the walk;
- ``play1.png``, ``play2.png``: the page playing by itself, after two virtual-time budgets.

Each screenshot must show a 3-D scene, not a blank or a failed WebGL canvas: enough pixels
of the left leg's blue, of the right leg's red and of the body's dark grey (the page shows
nothing else in those colours once legend and controls are hidden); the two of each pair must
differ in the scene.  Exit code 0 when every check passes, 1 otherwise (a line per failure).
"""

from __future__ import annotations

import argparse
import json
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
from PIL import Image

WINDOW = (1280, 720)
"""Browser window [px]."""
MIN_PIXELS = 150
"""Fewest pixels of each leg's and of the body's colour in a screenshot: a thigh alone covers
some 400 at this window size."""
MIN_CHANGED = 4000
"""Fewest pixels that must change between the two screenshots of a pair: two screenshots of
the playing page after the same virtual time differed by some 1500 (load timing), two times
of the walk by over 10 000."""
BUDGET_MS = 8000
"""Virtual time the page gets before a paused screenshot [ms] (loading the inline scene)."""


def browser() -> str:
    """Path of a Chromium or Chrome executable."""
    for name in ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable"):
        found = shutil.which(name)
        if found:
            return found
    raise SystemExit("check_animation: no chromium on PATH (make test-browser installs it)")


def screenshot(exe: str, url: str, path: Path, budget_ms: int) -> np.ndarray:
    """Take one headless screenshot of ``url``; returns its RGB pixels."""
    path.unlink(missing_ok=True)
    command = [exe, "--headless", "--no-sandbox", "--disable-gpu", "--enable-unsafe-swiftshader",
               "--hide-scrollbars", "--mute-audio", "--no-first-run",
               f"--window-size={WINDOW[0]},{WINDOW[1]}",
               f"--virtual-time-budget={budget_ms}", f"--screenshot={path}", url]
    proc = subprocess.run(command, capture_output=True, text=True, timeout=180, check=False)
    if not path.is_file():
        raise SystemExit(f"check_animation: no screenshot from {url}: {proc.stderr[-2000:]}")
    with Image.open(path) as image:
        return np.asarray(image.convert("RGB"), dtype=int)


def colour_counts(rgb: np.ndarray) -> dict[str, int]:
    """Pixels that read as the left leg (blue), the right leg (red) and the body (dark grey).

    Thresholds on channel differences, so that the viewer's shading of #1f77b4, #d62728 and
    #4d4d4d still counts; the background gradient (white to #ccd6e6) counts as none.
    """
    r, g, b = rgb[..., 0], rgb[..., 1], rgb[..., 2]
    grey = (np.abs(r - g) < 12) & (np.abs(g - b) < 12) & (r < 110)
    return {"left (blue)": int(np.count_nonzero((b - r > 80) & (b - g > 25))),
            "right (red)": int(np.count_nonzero((r - b > 80) & (r - g > 80))),
            "body (dark grey)": int(np.count_nonzero(grey))}


def check_pair(name: str, first: np.ndarray, second: np.ndarray) -> list[str]:
    """Failures of one pair of screenshots (empty: passed)."""
    failures = []
    for label, shot in (("first", first), ("second", second)):
        distinct = len(np.unique(shot.reshape(-1, 3), axis=0))
        counts = colour_counts(shot)
        print(f"  {name} {label}: {distinct} colours, " +
              ", ".join(f"{k} {v} px" for k, v in counts.items()))
        if distinct < 50:
            failures.append(f"{name}: the {label} screenshot is blank ({distinct} colours)")
        for key, count in counts.items():
            if count < MIN_PIXELS:
                failures.append(f"{name}: the {label} screenshot shows no {key} "
                                f"({count} px < {MIN_PIXELS})")
    changed = int(np.count_nonzero(np.any(np.abs(first - second) > 30, axis=-1)))
    print(f"  {name}: {changed} px changed")
    if changed < MIN_CHANGED:
        failures.append(f"{name}: the two screenshots do not differ ({changed} px changed "
                        f"< {MIN_CHANGED})")
    return failures


def page_info(page: Path) -> dict[str, float]:
    """The replay's start and duration, from the page's ``optgait-info`` block."""
    found = re.search(r'<script type="application/json" id="optgait-info">(.*?)</script>',
                      page.read_text(encoding="utf-8"), re.S)
    if not found:
        raise SystemExit(f"check_animation: {page} is not an optgait animation page")
    info = json.loads(found.group(1))
    return {"start": float(info["start"]), "duration": float(info["duration"])}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("page", type=Path, help="an animation.html")
    parser.add_argument("--shots", type=Path, default=Path("out/browser"),
                        help="directory for the screenshots (default: out/browser)")
    args = parser.parse_args(argv)
    page = args.page.resolve()
    info = page_info(page)
    args.shots.mkdir(parents=True, exist_ok=True)
    exe = browser()
    print(f"check_animation: {page} in {exe}")
    url = page.as_uri()
    times = [info["start"] + f * info["duration"] for f in (0.25, 0.6)]
    paused = [screenshot(exe, f"{url}#t={t:.3f}&clean", args.shots / f"t{i + 1}.png",
                         BUDGET_MS) for i, t in enumerate(times)]
    playing = [screenshot(exe, f"{url}#clean", args.shots / f"play{i + 1}.png", budget)
               for i, budget in enumerate((BUDGET_MS, BUDGET_MS + 4000))]
    failures = check_pair(f"paused at t = {times[0]:.2f} s and {times[1]:.2f} s", *paused)
    failures += check_pair("playing, 4 s apart", *playing)
    for failure in failures:
        print(f"FAILED {failure}")
    print(f"check_animation: {'failed' if failures else 'passed'}; screenshots in "
          f"{args.shots}")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
