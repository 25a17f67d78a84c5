"""Sweep points on a Dask worker get a plain process's glibc thresholds, and give them back.

The oracle is the kernel's count of minor page faults: with the threshold a Dask nanny sets
(``MALLOC_TRIM_THRESHOLD_=65536``) every 1 MiB block is mapped afresh and each of its 256
pages faults on first write; with a plain process's thresholds the freed block is reused.
"""

from __future__ import annotations

import json
import os
import platform
import subprocess
import sys
from pathlib import Path

import pytest

from optgait.sweep.allocator import (
    MMAP_THRESHOLD_DEFAULT,
    TRIM_THRESHOLD_DEFAULT,
    fixed_thresholds,
)

ROOT = Path(__file__).resolve().parent.parent
glibc = pytest.mark.skipif(platform.system() != "Linux" or platform.libc_ver()[0] != "glibc",
                           reason="glibc's allocator only")

CHURN = r"""
import ctypes, json, resource
from optgait.sweep.allocator import plain_allocator
libc = ctypes.CDLL("libc.so.6")
libc.malloc.restype = ctypes.c_void_p
libc.free.argtypes = [ctypes.c_void_p]
def faults():
    return resource.getrusage(resource.RUSAGE_SELF).ru_minflt
def churn(blocks=40, size=1 << 20):  # minor faults of writing fresh 1 MiB blocks
    start = faults()
    for _ in range(blocks):
        p = libc.malloc(size)
        ctypes.memset(p, 1, size)
        libc.free(p)
    return faults() - start
out = {"before": churn()}
a, b = plain_allocator(), plain_allocator()
a.__enter__()
churn(1)  # the heap grows once
out["inside"] = churn()
b.__enter__()
a.__exit__(None, None, None)  # another point still runs: the plain thresholds stay
out["one_left"] = churn()
b.__exit__(None, None, None)
out["after"] = churn()
print(json.dumps(out))
"""


def churn(env: dict[str, str]) -> dict[str, int]:
    """Page faults of the same allocations around :func:`plain_allocator`, fresh process."""
    clean = {k: v for k, v in os.environ.items() if not k.startswith("MALLOC_")}
    path = os.pathsep.join(p for p in (str(ROOT), os.environ.get("PYTHONPATH", "")) if p)
    proc = subprocess.run([sys.executable, "-c", CHURN], capture_output=True, text=True,
                          check=True, timeout=60, env={**clean, **env, "PYTHONPATH": path})
    faults: dict[str, int] = json.loads(proc.stdout)
    return faults


@glibc
def test_a_dask_trim_threshold_is_lifted_while_points_run_and_restored_after() -> None:
    faults = churn({"MALLOC_TRIM_THRESHOLD_": "65536"})
    pages = 40 * 256  # 40 blocks of 1 MiB, 4 KiB pages
    # The nanny's threshold: every block mapped afresh, every page faults.
    assert faults["before"] >= 0.9 * pages, faults
    # Inside (and while any point is inside): the block is reused, at most a few pages fault.
    assert faults["inside"] < 0.05 * pages, faults
    assert faults["one_left"] < 0.05 * pages, faults
    # The last point out: the worker's own policy again.
    assert faults["after"] >= 0.9 * pages, faults


@glibc
def test_a_plain_process_is_left_alone() -> None:
    faults = churn({})
    # glibc's dynamic threshold adapts after the first freed block: few faults before,
    # inside and after.
    assert all(n < 0.1 * 40 * 256 for n in faults.values()), faults


def test_only_thresholds_fixed_by_the_environment_are_managed() -> None:
    assert fixed_thresholds({}) is None
    assert fixed_thresholds({"MALLOC_TRIM_THRESHOLD_": "65536"}) \
        == (65536, MMAP_THRESHOLD_DEFAULT)
    assert fixed_thresholds({"MALLOC_MMAP_THRESHOLD_": "1048576"}) \
        == (TRIM_THRESHOLD_DEFAULT, 1048576)
    assert fixed_thresholds({"MALLOC_TRIM_THRESHOLD_": "64k"}) is None  # not bytes: hands off
