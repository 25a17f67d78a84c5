"""Helpers shared by the benchmark scripts: timing and what the machine was (imported as
``_common``: the scripts run from this directory, which Python puts first on ``sys.path``)."""

from __future__ import annotations

import os
import platform
import statistics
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
            or platform.machine(), "numpy": np.__version__, "load_average": os.getloadavg()}
