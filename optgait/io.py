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


def nearest_existing(path: Path) -> Path:
    """``path`` itself or its closest ancestor that exists."""
    while not path.exists() and path != path.parent:
        path = path.parent
    return path


def _is_cwd(path: Path) -> bool:
    try:
        return os.path.samefile(os.getcwd(), path)
    except OSError:
        return False


def _reason(exc: OSError) -> str:
    return exc.strerror or type(exc).__name__


def check_writable(target: str | Path, what: str = "directory") -> Path:
    """Refuse, before any work, an output location that cannot be created or written.

    Creates and removes a probe directory in the closest existing ancestor of ``target``'s
    folder, where :func:`atomic_directory` makes its temporary sibling (a permission bit can
    lie: read-only mounts, ``/proc``); nothing is left behind.

    Args:
        target: The output directory (``what = "directory"``) or file (``"file"``).
        what: Which kind of output ``target`` names, for the message.

    Returns:
        ``target`` made absolute.

    Raises:
        OutputError: One line naming ``target`` and the reason.

    """
    target = Path(os.path.abspath(Path(target).expanduser()))
    if what == "directory" and target.exists() and not target.is_dir():
        raise OutputError(f"{target}: exists and is not a directory")
    if what == "file" and target.is_dir():
        raise OutputError(f"{target}: is a directory; a file name is expected")
    if target == target.parent:
        raise OutputError(f"{target}: the file-system root cannot be an output {what}")
    folder = nearest_existing(target.parent)  # where the temporary sibling is made
    if not folder.is_dir():
        raise OutputError(f"{target}: cannot be created ({folder} is not a directory)")
    try:
        probe_folder(folder)
    except OSError as exc:
        raise OutputError(f"{target}: cannot write in {folder} ({_reason(exc)})") from None
    return target


def probe_folder(folder: Path) -> None:
    """Create and remove an entry in ``folder``; an ``OSError`` says why it cannot take one.

    A real attempt, because a permission bit can lie (read-only mounts, ``/proc``, root).
    """
    os.rmdir(tempfile.mkdtemp(prefix=".optgait-probe.", dir=folder))


def _umask() -> int:
    """The process's umask (reading it means setting it: set it straight back)."""
    umask = os.umask(0o077)
    os.umask(umask)
    return umask


def atomic_file(target: str | Path, text: str) -> Path:
    """Write ``text`` to the file ``target`` atomically, as an ordinary file.

    The text goes to a hidden temporary sibling that replaces ``target`` when complete. Its
    mode is that of any file the process creates (0666 less the umask, 0644 usually), not
    the 0600 of :func:`tempfile.mkstemp`, so it matches the other outputs.

    Raises:
        OutputError: ``target`` is a directory, its folder does not exist, or any OSError
            while writing (one line; ``target`` is left as it was).

    """
    path = Path(target)
    if path.is_dir():
        raise OutputError(f"{path}: is a directory; a file name is expected")
    folder = path.parent if str(path.parent) else Path(".")
    if not folder.is_dir():
        raise OutputError(f"{path}: the folder {folder} does not exist")
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=folder)
    except OSError as exc:
        raise OutputError(f"{path}: cannot write in {folder} ({_reason(exc)})") from None
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as handle:
            os.fchmod(handle.fileno(), 0o666 & ~_umask())  # mkstemp's 0600 is for secrets
            handle.write(text)
        os.replace(tmp, path)
    except OSError as exc:
        Path(tmp).unlink(missing_ok=True)
        raise OutputError(f"{path}: cannot write it ({_reason(exc)}); nothing was "
                          "written") from None
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


@contextlib.contextmanager
def atomic_directory(target: str | Path, overwrite: bool) -> Iterator[Path]:
    """Yield a temporary directory that becomes ``target`` when the block succeeds.

    Args:
        target: The final directory; relative paths, ``.`` and trailing slashes are resolved
            against the working directory first.
        overwrite: Replace an existing ``target``; otherwise an existing one is an error
            (raised before anything is written).

    Raises:
        OutputError: ``target`` exists and may not be replaced, or any OSError while
            creating, writing or renaming (one line; the temporary directory is removed and
            ``target`` is left as it was).

    """
    target = Path(os.path.abspath(Path(target).expanduser()))
    if target.exists() and not target.is_dir():
        raise OutputError(f"{target}: exists and is not a directory")
    if target.exists() and not overwrite:
        raise OutputError(f"{target}: already exists (use --force to replace it)")
    if target == target.parent:
        raise OutputError(f"{target}: the file-system root cannot be an output directory")
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(prefix=f".{target.name}.", suffix=".tmp",
                                    dir=target.parent))
    except OSError as exc:
        raise OutputError(f"{target}: cannot create it ({_reason(exc)})") from None
    try:
        os.chmod(tmp, 0o777 & ~_umask())  # mkdtemp makes it private; results are not
        yield tmp
        inside = _is_cwd(target)
        backup = None
        if target.exists():
            backup = target.with_name(f".{target.name}.old-{os.getpid()}")
            os.replace(target, backup)
        try:
            os.replace(tmp, target)
        except OSError:
            if backup is not None:
                os.replace(backup, target)
            raise
        if inside:  # the working directory was the old target: follow it to the new one
            os.chdir(target)
        if backup is not None:
            shutil.rmtree(backup, ignore_errors=True)
    except OSError as exc:
        shutil.rmtree(tmp, ignore_errors=True)
        name = f" {exc.filename}" if exc.filename else ""
        raise OutputError(f"{target}: cannot write{name} ({_reason(exc)}); nothing was "
                          "written") from None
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
    """Replace non-finite floats (not valid JSON) by None, and -0.0 by 0.0, recursively."""
    if isinstance(value, float) and not np.isfinite(value):
        return None
    if isinstance(value, float) and value == 0.0:
        return 0.0  # a zero slack or violation reads 0.0, not -0.0
    if isinstance(value, dict):
        return {k: _finite(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_finite(v) for v in value]
    return value


def write_json(path: str | Path, data: dict[str, Any]) -> None:
    """Write ``data`` as indented JSON (NaN and infinities written as null, -0.0 as 0.0)."""
    text = json.dumps(_finite(json.loads(json.dumps(data, default=_json_default))), indent=2,
                      allow_nan=False)
    Path(path).write_text(text + "\n", encoding="utf-8")
