"""Helpers shared by the benchmark scripts: timing and what the machine was (imported as
``_common``: the scripts run from this directory, which Python puts first on ``sys.path``)."""

from __future__ import annotations

import os
import platform
import statistics
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any


def run_times(fn: Callable[[], Any], repeats: int) -> tuple[list[float], Any]:
    """Wall times [s] of ``repeats`` calls in order, and the last call's value."""
    times, value = [], None
    for _ in range(repeats):
        start = time.perf_counter()
        value = fn()
        times.append(time.perf_counter() - start)
    return times, value


def median_time(fn: Callable[[], Any], repeats: int) -> tuple[float, Any]:
    """Median wall time [s] of ``repeats`` calls, and the last call's value."""
    times, value = run_times(fn, repeats)
    return statistics.median(times), value


def machine() -> dict[str, object]:
    """What this ran on: platform, Python, NumPy, CPU count and model, load average."""
    import numpy as np

    cpu = ""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return {"platform": platform.platform(), "python": platform.python_version(),
            "cpus": os.cpu_count(), "processor": cpu or platform.processor()
            or platform.machine(), "numpy": np.__version__, "load_average": os.getloadavg(),
            "speed_probe_s": speed_probe()}


def speed_probe() -> float:
    """Seconds for a fixed pure-Python loop (best of 3): this machine's speed at the time.

    The same virtual machine ran the same code twice as slowly at one hour as at another; a
    run's times compare with another run's only in proportion to their probes.
    """
    best = float("inf")
    for _ in range(3):
        start = time.perf_counter()
        total = 0
        for i in range(1_000_000):
            total += i
        best = min(best, time.perf_counter() - start)
    return best


def export(revision: str, into: Path, root: Path) -> Path | None:
    """The tree of ``revision`` of the repository at ``root`` (``git archive``) under
    ``into``, its package byte-compiled; None without git history.

    Compiled as a checkout that has run once is: with ``PYTHONDONTWRITEBYTECODE`` set (as on
    the shared machine) every run of an uncompiled tree compiles its modules again, a tenth
    of a second or more of start-up; compile the checkout being measured too (``python -m
    compileall optgait``).
    """
    tree = into / f"optgait-{revision}"
    tree.mkdir()
    try:
        archive = subprocess.run(["git", "-C", str(root), "archive", revision],
                                 check=True, capture_output=True).stdout
        subprocess.run(["tar", "-x", "-C", str(tree)], input=archive, check=True)
    except (OSError, subprocess.CalledProcessError):
        return None
    subprocess.run([sys.executable, "-m", "compileall", "-q", str(tree / "optgait")],
                   check=False, capture_output=True)
    return tree


def tree_env(tree: Path) -> dict[str, str]:
    """The environment that makes ``tree``'s optgait the one imported.

    Without ``PYTHONDONTWRITEBYTECODE`` (some sandboxes set it), so that the first run
    writes the ``.pyc`` files that an installed optgait has and later runs read them.
    """
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    return {**env, "PYTHONPATH": str(tree)}
