"""Command line: ``optgait solve | precheck | problems`` and the commands of the sub-packages.

A sub-package adds a command by listing its module in ``COMMAND_MODULES``; the module defines
``register(subparsers)``, which adds its parser and sets ``handler`` (a function of the parsed
arguments returning the exit code).  Heavy imports belong inside the handler, so that
``optgait --help`` stays fast.

Exit codes (``EXIT_CODES``, also in ``optgait solve --help``): 0 success, 1 the gait is
infeasible or the solve failed (the report is still written), the whole-body verification
finds it "not verified", or the pre-step check finds the step unstable, 2 bad input (one line
on stderr, no traceback, nothing written), 130 interrupted.  A solved gait whose
verification did not run (no ``robot.model``, ``--no-verify``) exits 0; the summary and
``report.json``'s ``verification.reason`` say why it was not verified.
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import gc
import importlib
import math
import os
import signal
import sys
from collections.abc import Callable, MutableMapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, TypeVar

from optgait import __version__
from optgait.errors import OptgaitError, ProblemError

if TYPE_CHECKING:
    from optgait.pipeline import Outcome
    from optgait.problem import GaitProblem
    from optgait.solution import Solution

BUNDLED = Path(__file__).resolve().parent.parent / "problems"

#: Modules that add commands (each defines ``register(subparsers)``).
COMMAND_MODULES: tuple[str, ...] = ("optgait.sweep.command", "optgait.wholebody.urdf_command",
                                     "optgait.wholebody.verify_command", "optgait.viz.command")

EXIT_CODES = """\
exit codes of optgait solve:
  0  solved, and verified by the whole-body model when the verification ran; a solve
     without a robot.model or with --no-verify is not verified and still exits 0 (the
     summary and report.json's verification.reason say why)
  1  infeasible or failed (the report is still written), or the whole-body
     verification ran and says "not verified"
  2  bad input: one line on stderr, nothing written
  130  interrupted (Ctrl-C): nothing written"""
"""What each exit code of ``optgait solve`` means (the epilog of ``optgait solve --help``)."""

EXIT_CODES_ALL = """\
exit codes: 0 success; 1 a negative answer (infeasible, failed, not verified, unstable; the
results are still written); 2 bad input (one line on stderr, nothing written); 130
interrupted.  `optgait solve --help` details them."""


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="optgait", description="Gait trajectory optimisation "
                                     "with CasADi and Ipopt.", epilog=EXIT_CODES_ALL,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--version", action="version", version=f"optgait {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)

    solve = sub.add_parser("solve", help="solve a problem file and write its results",
                           description="Solve a problem file and write its results.",
                           epilog=EXIT_CODES,
                           formatter_class=argparse.RawDescriptionHelpFormatter)
    solve.add_argument("problem", help="problem file (TOML)")
    solve.add_argument("--set", dest="overrides", action="append", default=[],
                       metavar="KEY=VALUE",
                       help="override a field, e.g. --set gait.step_length=0.3 (repeatable)")
    solve.add_argument("--out", help="output directory (default: out/<problem name>)")
    solve.add_argument("--force", action="store_true",
                       help="replace an existing output directory (atomically)")
    solve.add_argument("--warm-start", metavar="DIR|FILE",
                       help="start from a solution (an output directory or its "
                       "solution.npz), resampled onto this grid")
    solve.add_argument("--no-figures", action="store_true", help="skip the figures")
    solve.add_argument("--no-verify", action="store_true",
                       help="skip the whole-body verification (run by default when the "
                       "problem names a robot.model)")
    solve.add_argument("--animate", action="store_true",
                       help="also write animation.html (3-D replay) and animation.gif of the "
                       "verified walk (as optgait animate DIR)")
    solve.add_argument("--quiet", action="store_true", help="print nothing on success")

    pre = sub.add_parser("precheck", help="judge one step before it starts: the hip inside "
                         "the stability circle over a LIP step (seed 000)",
                         epilog="exit codes: 0 stable, 1 unstable, 2 bad input")
    pre.add_argument("problem", help="problem file (TOML): the robot, gravity and step timing")
    pre.add_argument("--hip-height", type=float, required=True, metavar="H",
                     help="hip height above the stance foot at step start [m]")
    pre.add_argument("--hip-x", type=float, required=True, metavar="X",
                     help="hip position forward of the stance foot at step start [m]")
    pre.add_argument("--hip-vx", type=float, metavar="V",
                     help="initial hip (CoM) velocity [m/s] (default: the velocity that "
                     "carries the hip symmetrically over the foot, x(T) = -x(0))")
    pre.add_argument("--step-time", type=float, metavar="T",
                     help="step duration [s] (default: the problem's single support, "
                     "gait.step_period - gait.takeoff - gait.landing)")
    pre.add_argument("--set", dest="overrides", action="append", default=[],
                     metavar="KEY=VALUE",
                     help="override a field, e.g. --set robot.knee_flexion_max=140 (repeatable)")

    sub.add_parser("problems", help="list the bundled problem files")
    solve.set_defaults(handler=_solve, quick_exit=True)
    pre.set_defaults(handler=_precheck)
    sub.choices["problems"].set_defaults(handler=lambda args: _problems())
    for module in COMMAND_MODULES:
        importlib.import_module(module).register(sub)
    return parser


def _precheck(args: argparse.Namespace) -> int:
    from optgait.leg import precheck
    from optgait.problem import load_problem, parse_override

    overrides = dict(parse_override(text) for text in args.overrides)
    problem = load_problem(args.problem, overrides)
    robot, gait = problem.robot, problem.gait
    step_time = gait.step_period - gait.takeoff - gait.landing if args.step_time is None \
        else args.step_time
    given = {"--hip-height": args.hip_height, "--hip-x": args.hip_x,
             "--hip-vx": args.hip_vx, "--step-time": step_time}
    for flag, value in given.items():
        if value is not None and not math.isfinite(value):
            raise ProblemError(flag, "", f"must be a finite number, got {value}")
    if args.hip_height <= 0.0:
        raise ProblemError("--hip-height", "", f"must be > 0 (the hip above the foot), got "
                           f"{args.hip_height:g} m")
    if args.hip_height + robot.hip_offset <= 0.0:
        raise ProblemError("--hip-height", "", f"{args.hip_height:g} m puts the CoM "
                           f"(robot.hip_offset = {robot.hip_offset:g} m above the hip) at or "
                           "below the foot")
    if step_time <= 0.0:
        raise ProblemError("--step-time", "", f"must be > 0, got {step_time:g} s")
    res = precheck(robot, args.hip_x, args.hip_height, args.hip_vx, step_time,
                   problem.environment.gravity)
    rule = "given" if res.velocity_given else "symmetric over the foot"
    print(f"{problem.name}: {res.step_time:g} s step from hip x = {res.hip_x0:+.4f} m, "
          f"z = {res.hip_z:.4f} m, vx = {res.hip_vx:+.4f} m/s ({rule}); CoM height "
          f"{res.com_height:.4f} m, T_c = {res.time_constant:.4f} s")
    print(f"  circle      r_min {res.r_min:.4f} m, r_max {res.r_max:.4f} m (knee "
          f"{robot.knee_flexion_min:g} to {robot.knee_flexion_max:g} deg, hip "
          f"{robot.hip_flexion_min:g} to {robot.hip_flexion_max:g} deg)")
    print(f"  verdict     {res.verdict}" + (f": {res.reason}" if res.reason else ""))
    print(f"  margin      {res.min_margin:+.4f} m at t = {res.min_margin_time:.3f} s")
    if not res.stable:
        if res.height_change is None:
            print("  correction  no initial CoM height makes this step stable")
        else:
            verb = "raise" if res.height_change > 0 else "lower"
            print(f"  correction  {verb} the CoM by {abs(res.height_change):.4f} m (hip height "
                  f"{res.hip_z + res.height_change:.4f} m)")
        if res.position_change is not None:
            verb = "forward" if res.position_change > 0 else "back"
            print(f"  or          move the CoM {verb} by {abs(res.position_change):.4f} m "
                  f"(hip x {res.hip_x0 + res.position_change:+.4f} m)")
    return 0 if res.stable else 1


def _solve(args: argparse.Namespace) -> int:
    with contextlib.ExitStack() as stack:
        workers = None
        if not args.no_figures:  # matplotlib imported and warmed while this process solves
            from optgait.figure_workers import FigureWorkers, can_fork  # imports no NumPy

            if can_fork():  # a fork of this process, which then shares NumPy and these
                import optgait.solution  # noqa: F401
            workers = stack.enter_context(FigureWorkers(fork=True))
        from optgait.io import atomic_directory, check_writable
        from optgait.problem import load_problem, parse_override

        overrides = dict(parse_override(text) for text in args.overrides)
        problem = load_problem(args.problem, overrides)
        shown = args.out if args.out else str(Path("out") / Path(args.problem).stem)
        # Refuse a bad output directory before spending time on the solve.
        out = check_writable(shown)
        if out.exists() and not args.force:
            with atomic_directory(out, overwrite=False):
                pass
        if args.animate and (args.no_verify or problem.robot.model.value == "none"):
            raise ProblemError("--animate", "", "replays the whole-body verification: "
                               + ("drop --no-verify" if args.no_verify else
                                  "the problem names no robot.model"))
        from optgait.pipeline import write_outcome

        outcome = _solve_outcome(args, problem)
        write_outcome(outcome, out, overwrite=args.force, figures=not args.no_figures,
                      animate=args.animate, workers=workers)
    verified = outcome.verification is None or outcome.verification.ok
    code = 0 if outcome.status == "solved" and verified else 1
    if not args.quiet or code:
        try:
            files = ["solution.npz", "report.json"]
            if outcome.verification is not None:
                files += ["wholebody.npz", f"{outcome.verification.model.name}.urdf"]
            if not args.no_figures:
                files.append("figures/")
            if args.animate and outcome.verification is not None:
                files += ["animation.html", "animation.gif"]
            print(outcome.summary())
            print(f"  results   {shown.rstrip('/') or '/'}/ ({', '.join(files)})")
        except BrokenPipeError:  # piped into e.g. `head`: the results are written already
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
    return code


def _solve_outcome(args: argparse.Namespace, problem: GaitProblem) -> Outcome:
    """Load the model and the warm start that ``args`` name, then build, solve, verify."""
    from optgait.pipeline import run

    model = None
    if not args.no_verify and problem.robot.model.value != "none":
        from optgait.wholebody.models import model_for

        model = model_for(problem, args.problem)  # a bad URDF or frame: refused before solving
    warm = None
    if args.warm_start:
        from optgait.nlp.build import guess_from_solution

        warm = guess_from_solution(problem, _warm_solution(args.warm_start))
    outcome = _interruptible(lambda: run(problem, warm=warm, verify=not args.no_verify,
                                         model=model))
    if args.no_verify and problem.robot.model.value != "none":
        outcome = dataclasses.replace(outcome, not_verified_because="skipped (--no-verify)")
    if args.warm_start:
        outcome = dataclasses.replace(outcome, warm_start_from=str(args.warm_start))
    return outcome


def _warm_solution(given: str) -> Solution:
    """The solution ``--warm-start`` names: an output directory or its ``solution.npz``."""
    from optgait.solution import Solution

    path = Path(given)
    if path.is_dir():
        path = path / "solution.npz"
    try:
        return Solution.load(path)
    except FileNotFoundError:
        raise ProblemError("--warm-start", str(path), "no such file (give an output directory "
                           "of optgait solve or its solution.npz)") from None
    except (OSError, KeyError, ValueError) as exc:
        raise ProblemError("--warm-start", str(path), f"cannot read a solution ({exc})") \
            from None


T = TypeVar("T")


def _interruptible(task: Callable[[], T]) -> T:
    """Run ``task``; a Ctrl-C during it raises KeyboardInterrupt afterwards.

    A solver in compiled code may turn an interrupt inside one of its callbacks into a
    failed solve that returns normally (fatrop through CasADi; Ipopt's solve raises itself,
    :mod:`optgait.nlp.ipopt`); without this, that half-finished iterate would be written
    over a good result.
    """
    interrupted = []

    def handler(signum: int, frame: object) -> None:
        interrupted.append(signum)
        raise KeyboardInterrupt

    previous = signal.signal(signal.SIGINT, handler)
    try:
        result = task()
    finally:
        signal.signal(signal.SIGINT, previous)
    if interrupted:
        raise KeyboardInterrupt
    return result


def _problems() -> int:
    from optgait.problem import load_problem

    for path in sorted(BUNDLED.glob("*.toml")):
        problem = load_problem(path)
        print(f"{path.name:36s} {problem.description}")
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Run the ``optgait`` command ``argv`` (default: ``sys.argv[1:]``); return its exit code."""
    return _run(_parser().parse_args(argv))


BLAS_THREAD_VARIABLES = ("OPENBLAS_NUM_THREADS", "GOTO_NUM_THREADS", "OMP_NUM_THREADS")
"""The environment variables OpenBLAS (NumPy's BLAS) reads for its thread count, in its order."""


def single_threaded_blas(environ: MutableMapping[str, str]) -> bool:
    """Set ``OPENBLAS_NUM_THREADS=1`` in ``environ`` unless one of its thread variables is set.

    optgait's BLAS calls are small (node blocks, batched 20 x 20 matrices), and OpenBLAS's
    threads spin between them on the core that the figure process or a sweep's other
    worker needs: on one thread the seed 002 walk's ``optgait solve`` takes less CPU and
    wall time, with the same results to the bit (benchmarks/README.md). Returns whether it
    set the variable; a user's own setting is kept.
    """
    if any(name in environ for name in BLAS_THREAD_VARIABLES):
        return False
    environ["OPENBLAS_NUM_THREADS"] = "1"
    return True


def entry() -> None:
    """The ``optgait`` console script: :func:`main`, then the process exits.

    NumPy's BLAS runs on one thread (:func:`single_threaded_blas`; set before anything
    imports NumPy, and inherited by the figure server and a sweep's workers).

    ``optgait solve``, a process that ends with its command, runs without the cyclic
    garbage collector, whose passes over the objects of every imported module (NumPy,
    CasADi, Pinocchio) found nothing to free (the same peak memory without it, on a
    1 ms grid too), and ends without the interpreter's clean-up (freeing those objects),
    which nothing needs by then: every file is closed and the figure server has exited.
    benchmarks/README.md has the costs. The other commands (sweeps with their workers) run
    and exit as usual.
    """
    single_threaded_blas(os.environ)  # before NumPy is imported: OpenBLAS reads it then
    args = _parser().parse_args()
    if getattr(args, "quick_exit", False):
        gc.disable()
    code = _run(args)
    if getattr(args, "quick_exit", False):
        for stream in (sys.stdout, sys.stderr):
            with contextlib.suppress(OSError, ValueError):  # a closed pipe: nothing to say
                stream.flush()
        os._exit(code)
    sys.exit(code)


def _run(args: argparse.Namespace) -> int:
    try:
        code: int = args.handler(args)
        return code
    except OptgaitError as exc:
        print(f"optgait: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("optgait: interrupted; nothing was written", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    entry()
