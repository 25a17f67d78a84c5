"""Write the views of a verified output directory: ``animation.html`` and ``animation.gif``.

Both are made from the directory's files only (:func:`optgait.viz.motion.load_motion`) and
appear together: each is written to a temporary file beside its target and renamed into place
once both are complete, so a failure leaves the directory as it was.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

from optgait.errors import OutputError
from optgait.viz.gif import GifSettings, write_gif
from optgait.viz.motion import load_motion
from optgait.viz.scene import SceneSettings, animation_html

HTML_NAME = "animation.html"
"""The 3-D replay in an output directory."""
GIF_NAME = "animation.gif"
"""The GIF in an output directory."""


def _temporary(target: Path) -> Path:
    """An empty file beside ``target`` with the permissions of any other output."""
    fd, name = tempfile.mkstemp(prefix=f".{target.stem}.", suffix=target.suffix,
                                dir=target.parent)
    os.close(fd)
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(name, 0o666 & ~umask)  # mkstemp makes it private; results are ordinary files
    return Path(name)


def write_animations(directory: str | Path, gif: bool = True,
                     gif_settings: GifSettings | None = None,
                     scene_settings: SceneSettings | None = None) -> list[Path]:
    """Write ``animation.html`` (and ``animation.gif`` with ``gif``) into ``directory``.

    Returns the paths written.

    Raises:
        ProblemError: The directory is not a verified output directory (nothing written).
        OutputError: A file cannot be written (nothing written).

    """
    directory = Path(directory)
    motion = load_motion(directory)  # every input error is raised here, before any file
    targets = [directory / HTML_NAME] + ([directory / GIF_NAME] if gif else [])
    temporary: list[Path] = []
    try:
        temporary = [_temporary(target) for target in targets]
        temporary[0].write_text(animation_html(motion, scene_settings), encoding="utf-8")
        if gif:
            write_gif(motion, temporary[1], gif_settings)
        for tmp, target in zip(temporary, targets, strict=True):
            os.replace(tmp, target)
    except OSError as exc:
        name = f" {exc.filename}" if exc.filename else ""
        raise OutputError(f"{directory}: cannot write{name} ({exc.strerror or exc}); "
                          "nothing was written") from None
    finally:
        for tmp in temporary:
            tmp.unlink(missing_ok=True)
    return targets
