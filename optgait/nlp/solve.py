"""Solve a built NLP with the backend ``solver.name`` asks for; ``auto`` routes it.

``auto`` (the default) takes the banded backend (:mod:`optgait.nlp.banded`) wherever it
applies, since it is much faster on every bundled problem, and hands the problem to Ipopt
(:mod:`optgait.nlp.ipopt`), the trusted general path, whenever the banded result is in doubt:

- the problem is outside the banded form (no prescribed CoM height): Ipopt;
- the banded solve fails, raises, or returns a non-finite iterate: Ipopt from the caller's
  start (``w0``: the problem's own guess in :func:`optgait.pipeline.run`, the last plan in
  the correction loop), not from the failed iterate (from one, Ipopt ran into its iteration
  limit on a walk it proves infeasible from the guess);
- the banded solve finds no feasible point (it reports ``infeasible``, or its feasibility
  phase fails): Ipopt from the caller's start is asked to confirm, with its
  ``expect_infeasible_problem`` heuristics on (restoration entered early: without them, on
  the seed 001 walk bobbing by 6 cm with the swing-reach rows, Ipopt ran into its iteration
  limit instead of proving the problem infeasible). Only Ipopt's proof confirms
  (:data:`CONFIRMED`); the result is then the banded backend's least infeasible iterate: it
  holds the integrator, dynamics and height rows by construction, so its violations name the
  families that cannot be met, where Ipopt's least infeasible point breaks the dynamics
  instead (the integrator's vertical velocity, on the walks with a minimum normal force).
  A solution Ipopt finds is the result; any other verdict leaves the problem ``failed``;
- the caller's ``accept`` test rejects a banded success (the pipeline passes the independent
  check of :mod:`optgait.check`): Ipopt, warm-started from it.

The result says which backend produced it (``SolverResult.solver``), what was asked
(``requested``), why a fallback happened (``fallback``) and what each attempt returned
(``attempts``).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

from optgait.errors import SolveError
from optgait.nlp import banded, interior_point, ipopt, timing
from optgait.nlp.build import Nlp
from optgait.nlp.result import SolverCache, SolverResult
from optgait.problem import SolverName, banded_unsupported

Array = NDArray[np.float64]

Acceptance = Callable[[SolverResult], "str | None"]
"""A caller's test of a successful result: None accepts it, else the reason it is doubted."""

__all__ = ["SolverCache", "SolverResult", "solve"]


def solve(nlp: Nlp, cache: SolverCache | None = None, w0: Array | None = None,
          accept: Acceptance | None = None,
          warm: interior_point.WarmStart | None = None) -> SolverResult:
    """Solve ``nlp`` from its initial guess (or ``w0``) with the problem's ``solver.name``.

    Args:
        nlp: The built NLP.
        cache: Built solvers to reuse (a new one when None).
        w0: Initial guess of the decision vector (default: ``nlp.w0``).
        accept: With ``auto``, a test of a banded success (None: accepted); a rejected one is
            handed to Ipopt.
        warm: The banded backend's slacks and multipliers of a solve of this NLP with other
            parameters (its ``SolverResult.warm``), with ``w0`` its solution: the banded
            interior point starts from them (falling back to ``w0`` alone where that fails,
            :func:`optgait.nlp.banded.solve`). Ipopt does not read them.

    Raises:
        SolveError: ``solver.name`` names a backend that does not take this problem
            (``banded`` or ``fatrop`` explicitly; ``auto`` never raises for it).

    """
    cache = cache or SolverCache()
    name = nlp.problem.solver.name
    if name is SolverName.FATROP:
        from optgait.nlp import fatrop  # asked for by name only: not imported by every solve

        return fatrop.solve(nlp, cache, w0)
    if name is SolverName.BANDED:
        return _banded(nlp, cache, w0, warm)
    if name is SolverName.IPOPT:
        return _ipopt(nlp, cache, w0)
    return _auto(nlp, cache, w0, accept, warm)


def _auto(nlp: Nlp, cache: SolverCache, w0: Array | None, accept: Acceptance | None,
          warm: interior_point.WarmStart | None = None) -> SolverResult:
    """The banded backend, with Ipopt wherever its result is in doubt (module docstring)."""
    reason = banded_unsupported(nlp.problem)
    if reason is not None:
        result = _ipopt(nlp, cache, w0)
        # the refusal's advice ("use solver.name = 'auto' or 'ipopt'") is for banded users
        why = reason[1].split("; use solver.name")[0]
        return _routed(result, f"the banded backend does not take this problem: {reason[0]} "
                               f"{why}", (result,))
    try:
        first = _banded(nlp, cache, w0, warm)
    except SolveError as exc:  # a structure the spline form refuses (after validation)
        result = _ipopt(nlp, cache, w0)
        return _routed(result, f"the banded backend does not take this problem: {exc}",
                       (result,))
    finite = bool(np.all(np.isfinite(first.w)))
    if first.success and finite:
        doubt = accept(first) if accept is not None else None
        if doubt is None:
            return _routed(first, None, (first,))
        return _fallback(nlp, cache, first, f"banded success rejected: {doubt}", first.w)
    no_feasible_point = first.return_status.startswith(interior_point.RESTORATION_FAILED)
    if finite and (first.infeasible or no_feasible_point):
        return _confirm(nlp, cache, first, w0)
    return _fallback(nlp, cache, first, f"banded ended with {first.return_status}", w0)


CONFIRMED = {"Infeasible_Problem_Detected", "Converged_To_Local_Infeasibility"}
"""Ipopt's verdicts that confirm infeasibility; its ``Restoration_Failed`` (a restoration
phase that got stuck) is no proof and leaves the problem ``failed``."""


def _confirm(nlp: Nlp, cache: SolverCache, first: SolverResult,
             start: Array | None) -> SolverResult:
    """Ipopt's verdict on a problem the banded solve ``first`` found no feasible point of.

    ``first`` reported infeasible, or its feasibility phase failed; Ipopt runs with its
    infeasibility heuristics.

    Ipopt's solution is the result where it finds one. Where Ipopt proves infeasibility, the
    result is ``first``'s least infeasible iterate, marked infeasible (it names the family
    that cannot be met, module docstring); any other verdict of Ipopt's is the result, and
    failed (its ``Restoration_Failed`` too).
    """
    second = _ipopt(nlp, cache, start, expect_infeasible=True)
    found = ("reported the problem infeasible" if first.infeasible
             else f"ended with {first.return_status}")
    why = f"banded {found}; Ipopt was asked to confirm"
    if second.success:
        chosen, why = second, why + "; it found a solution"
    elif second.return_status in CONFIRMED:
        chosen, why = dataclasses.replace(first, infeasible=True), why + "; it did"
    else:  # Ipopt's verdict stands, and it is no proof: failed
        chosen = dataclasses.replace(second, infeasible=False)
        why += f"; Ipopt ended with {second.return_status}, which proves nothing"
    return _combined(chosen, why, first, second)


def _fallback(nlp: Nlp, cache: SolverCache, first: SolverResult, why: str,
              start: Array | None) -> SolverResult:
    """Ipopt from ``start`` after the banded attempt ``first``; its verdict is the result."""
    return _combined(_ipopt(nlp, cache, start), why, first, None)


def _combined(chosen: SolverResult, why: str, first: SolverResult,
              second: SolverResult | None) -> SolverResult:
    """``chosen`` (``second`` where None) routed, with both attempts and their times."""
    second = chosen if second is None else second
    result = _routed(chosen, why, (first, second))
    return dataclasses.replace(result, setup_s=first.setup_s + second.setup_s,
                               solve_s=first.solve_s + second.solve_s)


def _routed(result: SolverResult, fallback: str | None,
            attempts: tuple[SolverResult, ...]) -> SolverResult:
    return dataclasses.replace(result, requested=SolverName.AUTO.value, fallback=fallback,
                               attempts=tuple((a.solver, a.return_status, a.solve_s)
                                              for a in attempts))


def _ipopt(nlp: Nlp, cache: SolverCache, w0: Array | None,
           expect_infeasible: bool = False) -> SolverResult:
    """Ipopt; with free timing its fixed-point iteration (:func:`optgait.nlp.timing.solve`)."""
    if nlp.timing is None:
        return ipopt.solve(nlp, cache, w0, expect_infeasible)
    return timing.solve(nlp, cache, w0, ipopt.solve, expect_infeasible=expect_infeasible)


def _banded(nlp: Nlp, cache: SolverCache, w0: Array | None,
            warm: interior_point.WarmStart | None = None) -> SolverResult:
    """The banded backend, anything it raises (but refusing the problem) a failed result.

    The failed result carries a one-line reason and the initial guess.
    """
    try:
        return banded.solve(nlp, cache, w0, warm=warm)
    except SolveError:
        raise
    except Exception as exc:  # a backend error is a failed solve, never a traceback
        guess = nlp.w0 if w0 is None else np.asarray(w0, dtype=float)
        return SolverResult(w=guess, objective=float("nan"), lam_g=np.zeros(len(nlp.lbg)),
                            success=False, infeasible=False,
                            return_status=f"Error_In_Step_Computation: "
                                          f"{type(exc).__name__}: {exc}".splitlines()[0],
                            iterations=0, setup_s=0.0, solve_s=0.0, solver="banded")
