"""``optgait animate DIR``: the 3-D replay and the GIF of a verified walk.

Reads an output directory of ``optgait solve`` (or ``optgait verify``) that holds the
whole-body verification (``wholebody.npz`` and the model's URDF) and writes
``animation.html`` (open it in any browser, offline) and ``animation.gif`` into it.  It
solves nothing.  Exit codes: 0 written, 2 bad input (one line on stderr, nothing written).
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path
from typing import Any


def register(subparsers: Any) -> None:
    """Add the ``animate`` command."""
    parser = subparsers.add_parser(
        "animate", help="replay a verified walk: animation.html (3-D, any browser, offline) "
        "and animation.gif, written into DIR")
    parser.add_argument("directory", metavar="DIR",
                        help="an output directory of optgait solve with the whole-body "
                        "verification (wholebody.npz)")
    parser.add_argument("--no-gif", action="store_true", help="write animation.html only")
    parser.add_argument("--gif-speed", type=float, default=2.0, metavar="X",
                        help="seconds of walk per second of GIF (default: 2)")
    parser.add_argument("--gif-fps", type=int, default=12, metavar="F",
                        help="frames per second of the GIF (default: 12)")
    parser.add_argument("--quiet", action="store_true", help="print nothing on success")
    parser.set_defaults(handler=run_animate)


def run_animate(args: argparse.Namespace) -> int:
    """Handler of ``optgait animate``."""
    from optgait.errors import ProblemError

    for flag, value in (("--gif-speed", args.gif_speed), ("--gif-fps", args.gif_fps)):
        if not (math.isfinite(value) and value > 0.0):
            raise ProblemError(flag, "", f"must be a finite number > 0, got {value:g}")
    from optgait.viz.animate import write_animations
    from optgait.viz.gif import GifSettings

    written = write_animations(Path(args.directory), gif=not args.no_gif,
                               gif_settings=GifSettings(fps=args.gif_fps,
                                                        speed=args.gif_speed))
    if not args.quiet:
        print(f"  animation {', '.join(str(p) for p in written)}")
    return 0
