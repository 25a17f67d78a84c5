"""Command line: ``optgait solve | problems``.

Exit codes: 0 success, 1 the gait is infeasible or the solve failed (the report is still
written), 2 bad input (one line on stderr, no traceback, nothing written).
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

from optgait.errors import OptgaitError, ProblemError

BUNDLED = Path(__file__).resolve().parent.parent / "problems"


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="optgait", description="Gait trajectory optimisation "
                                     "with CasADi and Ipopt.")
    sub = parser.add_subparsers(dest="command", required=True)

    solve = sub.add_parser("solve", help="solve a problem file and write its results")
    solve.add_argument("problem", help="problem file (TOML)")
    solve.add_argument("--set", dest="overrides", action="append", default=[],
                       metavar="KEY=VALUE",
                       help="override a field, e.g. --set gait.step_length=0.3 (repeatable)")
    solve.add_argument("--out", help="output directory (default: out/<problem name>)")
    solve.add_argument("--force", action="store_true",
                       help="replace an existing output directory (atomically)")
    solve.add_argument("--warm-start", metavar="DIR",
                       help="start from the solution.npz in DIR (resampled onto this grid)")
    solve.add_argument("--no-figures", action="store_true", help="skip the figures")
    solve.add_argument("--quiet", action="store_true", help="print nothing on success")

    sub.add_parser("problems", help="list the bundled problem files")
    return parser


def _solve(args: argparse.Namespace) -> int:
    from optgait.io import atomic_directory
    from optgait.pipeline import run, write_outcome
    from optgait.problem import load_problem, parse_override

    overrides = dict(parse_override(text) for text in args.overrides)
    problem = load_problem(args.problem, overrides)
    out = Path(args.out) if args.out else Path("out") / Path(args.problem).stem
    # Refuse a bad output directory before spending time on the solve.
    if out.exists() and (not out.is_dir() or not args.force):
        with atomic_directory(out, overwrite=args.force):
            pass
    warm = None
    if args.warm_start:
        from optgait.nlp.build import guess_from_solution
        from optgait.solution import Solution

        path = Path(args.warm_start) / "solution.npz"
        try:
            previous = Solution.load(path)
        except (OSError, KeyError, ValueError) as exc:
            raise ProblemError("--warm-start", str(path), f"cannot read a solution ({exc})") \
                from None
        warm = guess_from_solution(problem, previous)
    outcome = run(problem, warm=warm)
    write_outcome(outcome, out, overwrite=args.force, figures=not args.no_figures)
    if not args.quiet or outcome.status != "solved":
        print(outcome.summary())
        print(f"  results   {out}/ (solution.npz, report.json"
              f"{', figures/' if not args.no_figures else ''})")
    return 0 if outcome.status == "solved" else 1


def _problems() -> int:
    from optgait.problem import load_problem

    for path in sorted(BUNDLED.glob("*.toml")):
        problem = load_problem(path)
        print(f"{path.name:36s} {problem.description}")
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``optgait`` command."""
    args = _parser().parse_args(argv)
    try:
        if args.command == "solve":
            return _solve(args)
        return _problems()
    except OptgaitError as exc:
        print(f"optgait: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("optgait: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
