"""Batch parameter sweeps: plan points, run them (local processes or Dask), store rows.

``optgait.sweep.plan`` turns ``--grid`` specifications into points, ``optgait.sweep.store``
keeps one SQLite row per finished point (resumable), ``optgait.sweep.run`` evaluates them,
and :func:`optgait.sweep.api.sweep` is the one-call form for notebooks. ``sweep`` and
``load_results`` are imported on first use, so that ``optgait --help`` (which imports
``optgait.sweep.command``) does not load the solver stack.
"""

from __future__ import annotations

from typing import Any

__all__ = ["load_results", "sweep"]


def __getattr__(name: str) -> Any:
    if name in __all__:
        from optgait.sweep import api

        return getattr(api, name)
    raise AttributeError(f"module 'optgait.sweep' has no attribute {name!r}")
