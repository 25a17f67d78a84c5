"""``optgait export-urdf``: write the URDF of a problem's whole-body model (or a seed model).

The file loads into the same Pinocchio model the verification uses, once a free-flyer root
joint is added (``pin.buildModelFromXML(text, pin.JointModelFreeFlyer())``).
"""

from __future__ import annotations

import argparse
import sys
from typing import Any

SEED_NAMES = ("seed000_wap2", "seed001_biped12", "seed002_biped14")


def register(subparsers: Any) -> None:
    """Add the ``export-urdf`` command."""
    parser = subparsers.add_parser(
        "export-urdf", help="write the URDF of a problem's whole-body model (robot.model)")
    parser.add_argument("problem", nargs="?", help="problem file (TOML) naming robot.model")
    parser.add_argument("--model", choices=SEED_NAMES,
                        help="a seed model with its default standing pose, instead of a problem")
    parser.add_argument("--out", metavar="FILE",
                        help="output file (default: standard output); replaced atomically")
    parser.add_argument("--set", dest="overrides", action="append", default=[],
                        metavar="KEY=VALUE", help="override a problem field (repeatable)")
    parser.set_defaults(handler=_export)


def _export(args: argparse.Namespace) -> int:
    from optgait.errors import ProblemError
    from optgait.io import atomic_file, check_writable
    from optgait.problem import RobotModel, load_problem, parse_override
    from optgait.wholebody.models import SEED_MODELS, model_for

    if (args.problem is None) == (args.model is None):
        raise ProblemError("export-urdf", "", "give either a problem file or --model NAME "
                           f"({', '.join(SEED_NAMES)})")
    if args.out is not None:
        check_writable(args.out, what="file")
    if args.model is not None:
        if args.overrides:
            raise ProblemError("--set", "", "applies to a problem file, not to --model")
        wb = SEED_MODELS[RobotModel(args.model)]()
    else:
        overrides = dict(parse_override(text) for text in args.overrides)
        wb = model_for(load_problem(args.problem, overrides), args.problem)
    if args.out is None:
        sys.stdout.write(wb.urdf)
        return 0
    atomic_file(args.out, wb.urdf)
    print(f"{wb.name}: {wb.model.nv - 6} joints, {wb.mass:.3f} kg -> {args.out}")
    return 0
