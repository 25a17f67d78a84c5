"""glibc's allocator as in a plain process while sweep points run on a Dask worker.

A Dask nanny starts its workers with ``MALLOC_TRIM_THRESHOLD_=65536``
(``distributed.nanny.pre-spawn-environ``), so that a worker hands freed memory back to the
system soon. Setting any threshold also turns off glibc's dynamic mmap threshold: every block
of 128 KiB or more is then mapped on ``malloc`` and unmapped on ``free``, and a heap top
above 64 KiB is trimmed. Ipopt and MUMPS allocate and free such blocks at every iteration,
so each point touches thousands of fresh zeroed pages, and spends the time in page faults
(measured in ``benchmarks/README.md``, ``sweep.py``).

:func:`plain_allocator` sets the thresholds a plain process ends up with (mmap threshold at
glibc's dynamic maximum, trim threshold twice that) while points run, and restores the
worker's own thresholds, trimming the heap, once the last point running in the process has
finished: between points the worker keeps the memory policy its operator chose. A point
abandoned by its hard time limit never finishes, and the plain thresholds stay.
"""

from __future__ import annotations

import ctypes
import os
import platform
import threading
from collections.abc import Generator
from contextlib import contextmanager

M_TRIM_THRESHOLD = -1
"""``mallopt`` parameter of the trim threshold (glibc ``malloc.h``)."""
M_MMAP_THRESHOLD = -3
"""``mallopt`` parameter of the mmap threshold (glibc ``malloc.h``)."""
MMAP_THRESHOLD_DEFAULT = 128 * 1024
"""glibc's initial mmap threshold [bytes], the static one once any threshold is set."""
TRIM_THRESHOLD_DEFAULT = 128 * 1024
"""glibc's initial trim threshold [bytes]."""
MMAP_THRESHOLD_PLAIN = 4 * 1024 * 1024 * ctypes.sizeof(ctypes.c_long)
"""glibc's ``DEFAULT_MMAP_THRESHOLD_MAX`` [bytes] (32 MiB on 64-bit), the ceiling of its
dynamic mmap threshold: blocks below it come from the heap and are reused."""
TRIM_THRESHOLD_PLAIN = 2 * MMAP_THRESHOLD_PLAIN
"""Trim threshold [bytes] that glibc's dynamic rule pairs with that mmap threshold."""
ENVIRONMENT = ("MALLOC_TRIM_THRESHOLD_", "MALLOC_MMAP_THRESHOLD_")
"""Variables by which a process's starter fixed glibc's thresholds (Dask's nanny sets the
first)."""

_lock = threading.Lock()
_active = 0  # points inside plain_allocator in this process: the thresholds are process-wide


def _libc() -> ctypes.CDLL | None:
    """glibc, when this process runs on it (None elsewhere: nothing to adjust)."""
    if platform.system() != "Linux" or platform.libc_ver()[0] != "glibc":
        return None
    try:
        return ctypes.CDLL("libc.so.6")
    except OSError:
        return None


def fixed_thresholds(environ: dict[str, str] | None = None) -> tuple[int, int] | None:
    """The (trim, mmap) thresholds [bytes] this process's environment fixed, or None.

    None when neither variable is set (glibc's dynamic thresholds are in force, and are what
    :func:`plain_allocator` would emulate) or a value is not a whole number of bytes.
    """
    env = os.environ if environ is None else environ
    if not any(name in env for name in ENVIRONMENT):
        return None
    try:
        trim = int(env.get("MALLOC_TRIM_THRESHOLD_", TRIM_THRESHOLD_DEFAULT))
        mmap = int(env.get("MALLOC_MMAP_THRESHOLD_", MMAP_THRESHOLD_DEFAULT))
    except ValueError:
        return None
    return trim, mmap


@contextmanager
def plain_allocator() -> Generator[None, None, None]:
    """Run the body with a plain process's allocator thresholds (see the module).

    Does nothing where the thresholds were not fixed by the environment, or not on glibc.
    Nested and concurrent uses (worker threads) share one setting: the first entry sets it,
    the last exit restores the environment's thresholds and trims the heap.
    """
    global _active
    fixed = fixed_thresholds()
    libc = _libc() if fixed is not None else None
    if libc is None or fixed is None:
        yield
        return
    with _lock:
        if _active == 0:
            libc.mallopt(M_MMAP_THRESHOLD, MMAP_THRESHOLD_PLAIN)
            libc.mallopt(M_TRIM_THRESHOLD, TRIM_THRESHOLD_PLAIN)
        _active += 1
    try:
        yield
    finally:
        with _lock:
            _active -= 1
            if _active == 0:
                libc.mallopt(M_TRIM_THRESHOLD, fixed[0])
                libc.mallopt(M_MMAP_THRESHOLD, fixed[1])
                libc.malloc_trim(0)  # what the worker's own threshold would have given back
