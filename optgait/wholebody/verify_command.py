"""``optgait verify DIR``: the whole-body verdict on a solved gait in an output directory.

Reads ``DIR/solution.npz`` and the problem stored in ``DIR/report.json`` (its ``problem``
section), verifies the gait with the problem's whole-body model and rewrites ``DIR``
atomically with ``wholebody.npz``, the model's URDF, the figures (``figures/wholebody/``) and
the ``verification`` section of ``report.json``.  Exit codes: 0 verified, 1 not verified,
2 bad input (nothing written).
"""

from __future__ import annotations

import argparse
import copy
import json
import os
import shutil
from pathlib import Path
from typing import Any


def register(subparsers: Any) -> None:
    """Add the ``verify`` command."""
    parser = subparsers.add_parser(
        "verify", help="verify a solved gait with its whole-body model (IK, inverse "
        "dynamics, contact forces)")
    parser.add_argument("directory", metavar="DIR",
                        help="an output directory of optgait solve (solution.npz, report.json)")
    parser.add_argument("--no-figures", action="store_true", help="skip the figures")
    parser.add_argument("--quiet", action="store_true", help="print nothing when verified")
    parser.set_defaults(handler=run_verify)


def _local_urdf(raw: dict[str, Any], report: dict[str, Any], directory: Path) -> None:
    """Point a ``robot.model = "urdf"`` problem at the URDF copied into ``directory``.

    The copy is the model that verified (or will verify) the gait and it travels with the
    directory; a relative ``robot.urdf`` in the report cannot be resolved from anywhere else.
    Without a copy, a relative path is tried against ``directory``; an absolute one (written
    by ``optgait solve`` since 0.1) is kept.
    """
    robot = raw.get("robot")
    if not isinstance(robot, dict) or robot.get("model") != "urdf" \
            or not isinstance(robot.get("urdf"), str) or not robot["urdf"]:
        return
    section = report.get("verification")
    names = [section["urdf"]] if isinstance(section, dict) and \
        isinstance(section.get("urdf"), str) else []
    names.append(Path(robot["urdf"]).name)
    for name in names:
        if (directory / name).is_file():
            robot["urdf"] = str(directory / name)
            return


def read_directory(directory: Path) -> tuple[Any, Any, dict[str, Any]]:
    """The problem, the solution and the report of an output directory.

    Raises ``ProblemError`` (exit code 2) naming the file when one is missing or unreadable.
    """
    from optgait.errors import ProblemError
    from optgait.problem import problem_from_dict
    from optgait.solution import Solution

    if directory.exists() and not directory.is_dir():
        raise ProblemError(str(directory), "", "expects the output directory of optgait "
                           "solve, got a file")
    if not directory.is_dir():
        raise ProblemError(str(directory), "", "no such directory (expected the output of "
                           "optgait solve)")
    directory = Path(os.path.abspath(directory))
    report_path = directory / "report.json"
    try:
        report = json.loads(report_path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise ProblemError(str(report_path), "", "no such file") from None
    except (OSError, ValueError) as exc:
        raise ProblemError(str(report_path), "", f"cannot read it as JSON ({exc})") from None
    if not isinstance(report, dict) or not isinstance(report.get("problem"), dict):
        raise ProblemError(str(report_path), "problem", "missing: the report must hold the "
                           "resolved problem (written by optgait solve)")
    raw = copy.deepcopy(report["problem"])
    _local_urdf(raw, report, directory)
    problem = problem_from_dict(raw, f"{report_path} (problem)")
    solution_path = directory / "solution.npz"
    try:
        solution = Solution.load(solution_path)
    except FileNotFoundError:
        raise ProblemError(str(solution_path), "", "no such file") from None
    except (OSError, KeyError, ValueError) as exc:
        raise ProblemError(str(solution_path), "", f"cannot read a solution ({exc})") from None
    return problem, solution, report


def run_verify(args: argparse.Namespace) -> int:
    """Handler of ``optgait verify``."""
    from optgait.io import atomic_directory, check_writable, write_json
    from optgait.pipeline import integral_counts
    from optgait.wholebody.verify import WHOLEBODY_NPZ, save_verification, verify

    directory = Path(os.path.abspath(args.directory))
    if directory.is_dir():
        check_writable(directory)  # refuse before reading and verifying, not after
    problem, solution, report = read_directory(directory)
    from optgait.wholebody.models import model_for

    model = model_for(problem, str(directory / "report.json"))
    verification = verify(problem, solution, model)
    with atomic_directory(directory, overwrite=True) as tmp:
        for item in directory.iterdir():
            # The replay of the old verification goes with it (optgait animate DIR remakes it).
            if item.name in (WHOLEBODY_NPZ, f"{model.name}.urdf", "animation.html",
                             "animation.gif"):
                continue
            if item.is_dir():
                if item.name == "figures":
                    shutil.copytree(item, tmp / item.name,
                                    ignore=shutil.ignore_patterns("wholebody"))
                else:
                    shutil.copytree(item, tmp / item.name)
            else:
                shutil.copy2(item, tmp / item.name)
        report["verification"] = {"ran": True, **integral_counts(save_verification(
            verification, tmp, figures=not args.no_figures))}
        report["verified"] = bool(verification.ok)
        write_json(tmp / "report.json", report)
    if not args.quiet or not verification.ok:
        print(f"{problem.name}: {verification.verdict}")
        print(verification.summary())
    return 0 if verification.ok else 1
