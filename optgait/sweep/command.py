"""``optgait sweep`` and ``optgait sweep-report``.

``optgait sweep PROBLEM.toml --grid gait.step_length=0.2:0.5:16 --grid gait.D=0:0.05:11
--db out/sweep.sqlite`` runs every missing point of the plan (resuming the database) with a
progress bar on stderr and prints a summary (rows by status, the solved ones by whole-body
verdict, points lost to faults). Exit codes (:class:`optgait.sweep.codes.ExitCode`, about every
point of the plan in the database): 0 all stored, solved and verified where verified; 1 all
stored, some infeasible, failed, timed out or not verified; 2 bad input (nothing run, no
database made): a grid value its field cannot take, a key both ``--set`` and swept, a plan
above ``--max-points``, a whole-body model that does not load (when verifying), an
unreachable ``--scheduler``, a ``--db`` that cannot be written; 3 some points lost to faults
of their workers, scheduler or connections (not stored; the same command computes exactly
them); 130 interrupted by Ctrl-C (the finished rows are kept; the same command resumes).

``optgait sweep-report DB`` draws figures of the stored rows over one or two swept keys and
exports the rows as CSV or Parquet. Every option and destination is checked, and every
figure drawn, before the first file is written; each file is written under a temporary name
and renamed when complete.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path
from typing import Any

from optgait.sweep.codes import EPILOG, ExitCode

DEFAULT_FIGURES = ("objective", "zmp_min_margin_m", "friction_max_usage",
                   "stability_min_margin_m", "torque_max_Nm", "iterations", "solve_s")


def register(subparsers: Any) -> None:
    """Add the ``sweep`` and ``sweep-report`` commands."""
    run = subparsers.add_parser(
        "sweep", help="solve a problem over a grid (or random / Latin-hypercube points) of "
        "parameter values; resumable, parallel, one SQLite row per point",
        description="Solve a problem at every point of a grid (or of random / "
        "Latin-hypercube samples) and store one SQLite row per point; the same command "
        "again computes only the points without a row.",
        epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    run.add_argument("problem", help="problem file (TOML)")
    run.add_argument("--grid", action="append", default=[], metavar="KEY=SPEC",
                     help="a swept key: KEY=START:STOP:COUNT (inclusive), KEY=a,b,c, or "
                     "KEY=LOW:HIGH for --random/--lhs (repeatable)")
    run.add_argument("--set", dest="overrides", action="append", default=[],
                     metavar="KEY=VALUE", help="override a field of every point, as in solve")
    run.add_argument("--db", required=True, help="SQLite database of the rows (resumed when "
                     "it holds this sweep)")
    pick = run.add_mutually_exclusive_group()
    pick.add_argument("--random", type=int, metavar="N", help="N uniformly random points "
                      "instead of the full grid")
    pick.add_argument("--lhs", type=int, metavar="N", help="N Latin-hypercube points instead "
                      "of the full grid")
    run.add_argument("--seed", type=int, default=0, help="seed of --random/--lhs (default 0)")
    run.add_argument("--workers", type=int, metavar="N",
                     help="local worker processes (default: the number of cores, "
                     f"{os.cpu_count() or 1} here)")
    run.add_argument("--scheduler", metavar="tcp://HOST:PORT",
                     help="run the points on this Dask distributed scheduler instead")
    run.add_argument("--point-timeout", type=float, metavar="S",
                     help="wall-time limit of one point [s]; an overrun is recorded as timeout")
    run.add_argument("--no-verify", action="store_true",
                     help="skip the whole-body verification of solved points")
    warm = run.add_mutually_exclusive_group()
    warm.add_argument("--warm-start", dest="warm_start", action="store_true", default=None,
                      help="start each point from the nearest point its worker solved")
    warm.add_argument("--cold-start", dest="warm_start", action="store_false",
                      help="start each point from the problem's own initial guess")
    run.add_argument("--keep-solutions", metavar="DIR",
                     help="save each point's solution.npz as DIR/point-NNNNN/solution.npz")
    run.add_argument("--new", action="store_true",
                     help="discard the rows of an existing --db and start again")
    run.add_argument("--max-points", type=int, metavar="N", default=None,
                     help="largest plan accepted (default 100,000; a larger plan is refused "
                     "before anything runs)")
    run.add_argument("--quiet", action="store_true", help="no progress bar")
    run.set_defaults(handler=_sweep)

    rep = subparsers.add_parser("sweep-report", help="figures and CSV/Parquet of a sweep "
                                "database")
    rep.add_argument("db", help="SQLite database written by optgait sweep")
    rep.add_argument("--x", metavar="KEY", help="swept key on the x axis (default: the first)")
    rep.add_argument("--y", metavar="KEY", help="swept key on the y axis (default: the second, "
                     "if any; 'none' for line plots)")
    rep.add_argument("--figure", action="append", default=[], metavar="NAME",
                     help=f"key figure to draw (repeatable; default: {', '.join(DEFAULT_FIGURES)}"
                     " where present)")
    rep.add_argument("--csv", metavar="FILE", help="write every row as CSV")
    rep.add_argument("--parquet", metavar="FILE", help="write every row as Parquet (needs "
                     "pyarrow)")
    rep.add_argument("--out", metavar="DIR", help="directory of the figures (default: "
                     "DB without its suffix, plus _report)")
    rep.add_argument("--no-figures", action="store_true", help="only export")
    rep.set_defaults(handler=_report)


def _sweep(args: argparse.Namespace) -> int:
    from optgait.problem import load_problem, parse_override
    from optgait.sweep.api import execute, plan_from
    from optgait.sweep.plan import MAX_POINTS, refuse_overlap
    from optgait.sweep.run import WARM_START_DEFAULT

    overrides = dict(parse_override(text) for text in args.overrides)
    plan = plan_from(args.grid, args.random, args.lhs, args.seed,
                     MAX_POINTS if args.max_points is None else args.max_points)
    refuse_overlap(overrides, plan)
    problem = load_problem(args.problem, overrides)
    summary = execute(problem, plan, args.db, workers=args.workers, scheduler=args.scheduler,
                      verify=not args.no_verify,
                      warm_start=WARM_START_DEFAULT if args.warm_start is None
                      else args.warm_start,
                      point_timeout=args.point_timeout, keep_solutions=args.keep_solutions,
                      new=args.new, progress=not args.quiet)
    print(summary.text(), file=sys.stderr)
    code = summary.exit_code
    if code is not ExitCode.INTERRUPTED:
        print(f"rows in {args.db}; figures: optgait sweep-report {args.db}")
    return int(code)


def _report(args: argparse.Namespace) -> int:
    from optgait.sweep.api import load_results, verdict_text
    from optgait.sweep.errors import SweepError
    from optgait.sweep.store import VERDICTS, check_writable, read_faults, read_meta

    frame = load_results(args.db)
    params: list[str] = list(frame.attrs["parameters"])
    x, y, names = _choices(frame, params, args)
    if args.parquet:
        try:
            import pyarrow  # noqa: F401
        except ImportError:
            raise SweepError("--parquet needs pyarrow, which is not installed "
                             "(pip install pyarrow), or use --csv") from None
    db = Path(args.db)
    out = Path(args.out) if args.out else db.with_name(f"{db.stem}_report")
    # Every destination is checked before anything is written.
    for flag, target in (("--csv", args.csv), ("--parquet", args.parquet)):
        if target:
            check_writable(target, flag)
    if not args.no_figures:
        check_writable(out, "--out", directory=True)
    pngs = [] if args.no_figures else _figures(frame, x, y, names)
    written: list[str] = []
    if args.csv:
        _write(Path(args.csv), "--csv", lambda tmp: frame.to_csv(tmp, index=False))
        written.append(args.csv)
    if args.parquet:
        _write(Path(args.parquet), "--parquet", lambda tmp: frame.to_parquet(tmp, index=False))
        written.append(args.parquet)
    for name, data in pngs:
        _write(out / name, "--out", lambda tmp, data=data: tmp.write_bytes(data))
        written.append(str(out / name))
    counts = frame["status"].value_counts()
    verdicts = frame["verdict"].value_counts()
    parts = [f"{counts.get(s, 0)} {s}" for s in ("solved", "infeasible", "failed", "timeout")]
    if frame["verdict"].notna().any():
        parts[0] += " (" + verdict_text({v: int(verdicts.get(v, 0)) for v in VERDICTS}) + ")"
    print(f"{args.db}: {len(frame)} points ({', '.join(parts)}); "
          f"{int(frame['feasible'].sum())} feasible")
    planned = int(read_meta(args.db).get("points_planned", len(frame)))
    if planned > len(frame):
        lost = {f["point"] for f in read_faults(args.db)} - set(frame["point"])
        why = f", {len(lost)} of them lost to faults of workers or scheduler" if lost else ""
        print(f"  {planned - len(frame)} of {planned} planned points have no row{why}: "
              "the same optgait sweep command computes them")
    for path in written:
        print(f"  wrote {path}")
    return 0


def _choices(frame: Any, params: list[str],
             args: argparse.Namespace) -> tuple[str, str | None, list[str]]:
    """The x and y keys and the key figures asked for, each checked.

    Also with ``--no-figures``, so that a typo is never silently ignored.
    """
    from optgait.sweep.errors import SweepError
    from optgait.sweep.store import FIGURES

    for flag, key in (("--x", args.x), ("--y", args.y)):
        if key is not None and key != "none" and key not in params:
            raise SweepError(f"{flag} {key}: not a swept key of {args.db} (swept: "
                             f"{', '.join(params) or 'none'})")
    allowed = [name for name, _, _ in FIGURES]
    for name in args.figure:
        if name not in allowed:
            raise SweepError(f"--figure {name}: not a key figure (choose from "
                             f"{', '.join(allowed)})")
        if not frame[name].notna().any():
            raise SweepError(f"--figure {name}: no point of {args.db} has a value"
                             + (" (the points were not verified)" if name == "torque_max_Nm"
                                else ""))
    if not params:
        if args.no_figures:
            return "", None, []
        raise SweepError(f"{args.db}: no swept keys stored")
    x = args.x or params[0]
    if args.y == "none":
        y = None
    else:
        y = args.y or next((p for p in params if p != x), None)
    if y == x:
        raise SweepError(f"--y {y}: the same key as --x")
    names = args.figure or [n for n in DEFAULT_FIGURES if frame[n].notna().any()]
    return x, y, names


def _figures(frame: Any, x: str, y: str | None, names: list[str]) -> list[tuple[str, bytes]]:
    """Each figure's file name and PNG bytes (drawn before anything is written)."""
    import io

    from optgait.plot.sweep import sweep_figure

    out = []
    for name in names:
        fig = sweep_figure(frame, x, y, name)
        buffer = io.BytesIO()
        fig.savefig(buffer, format="png", dpi=110)
        suffix = f"{x}_{y}" if y else x
        out.append((f"{name}__{suffix}.png", buffer.getvalue()))
    return out


def _write(path: Path, flag: str, write: Any) -> None:
    """``write(tmp)`` into a sibling temporary file, renamed to ``path`` when complete."""
    import contextlib
    import os

    from optgait.sweep.errors import SweepError

    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        write(tmp)
        os.replace(tmp, path)
    except OSError as exc:
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise SweepError(f"{flag} {path}: cannot be written ({exc.strerror or exc})") from None
