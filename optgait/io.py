"""Output directories written atomically.

Results are first written to a hidden temporary sibling of the target directory and renamed
into place when complete, so an interrupted run or a failure never leaves a half-written
directory, and an existing directory is replaced only once the new one is whole.
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np

from optgait.errors import OutputError


@contextlib.contextmanager
def atomic_directory(target: str | Path, overwrite: bool) -> Iterator[Path]:
    """Yield a temporary directory that becomes ``target`` when the block succeeds.

    Args:
        target: The final directory.
        overwrite: Replace an existing ``target``; otherwise an existing one is an error
            (raised before anything is written).

    """
    target = Path(target)
    if target.exists() and not target.is_dir():
        raise OutputError(f"{target}: exists and is not a directory")
    if target.exists() and not overwrite:
        raise OutputError(f"{target}: already exists (use --force to replace it)")
    target.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent))
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp, 0o777 & ~umask)  # mkdtemp makes it private; results are ordinary files
    try:
        yield tmp
        backup = None
        if target.exists():
            backup = target.with_name(f".{target.name}.old-{os.getpid()}")
            os.replace(target, backup)
        os.replace(tmp, target)
        if backup is not None:
            shutil.rmtree(backup, ignore_errors=True)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise


def _json_default(value: Any) -> Any:
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, Path):
        return str(value)
    raise TypeError(f"not JSON serialisable: {type(value).__name__}")


def _finite(value: Any) -> Any:
    """Replace non-finite floats (not valid JSON) by None, recursively."""
    if isinstance(value, float) and not np.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: _finite(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_finite(v) for v in value]
    return value


def write_json(path: str | Path, data: dict[str, Any]) -> None:
    """Write ``data`` as indented JSON (NaN and infinities written as null)."""
    text = json.dumps(_finite(json.loads(json.dumps(data, default=_json_default))), indent=2,
                      allow_nan=False)
    Path(path).write_text(text + "\n", encoding="utf-8")
