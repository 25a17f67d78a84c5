"""What every backend returns, and the per-process cache of built solvers.

Every backend (:mod:`optgait.nlp.ipopt`, :mod:`optgait.nlp.banded`, :mod:`optgait.nlp.fatrop`)
imports this module and none imports another backend; :mod:`optgait.nlp.solve` chooses
between them.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, TypeVar

import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:  # (the interior point's type only: this module imports no backend)
    from optgait.nlp.interior_point import WarmStart

Array = NDArray[np.float64]
T = TypeVar("T")


@dataclass(frozen=True)
class SolverResult:
    """What the solver returned, before any independent check."""

    w: Array
    """Decision vector at the solver's returned iterate (finite; the least infeasible one
    when the banded backend fails or finds the problem infeasible)."""
    objective: float
    lam_g: Array
    """Constraint multipliers."""
    success: bool
    infeasible: bool
    """The solver reported local infeasibility (or could not restore feasibility)."""
    return_status: str
    iterations: int
    setup_s: float
    """Time to create the solver (0 when it came from the cache) [s]."""
    solve_s: float
    """Time inside the solver call [s]."""
    solver: str = "ipopt"
    """The backend that produced this result: ``ipopt``, ``banded`` or ``fatrop``."""
    coarse_iterations: int = 0
    """Iterations of the coarse solve that gave the initial guess (``solver.coarse_dt``, banded
    backend; 0: none)."""
    requested: str = ""
    """``solver.name`` as the problem asked (``auto`` routes to a backend); empty: the same
    as ``solver``."""
    fallback: str | None = None
    """Why ``auto`` handed the problem to Ipopt (None: it did not)."""
    attempts: tuple[tuple[str, str, float], ...] = ()
    """``(backend, return_status, solve_s)`` of every backend ``auto`` ran, in order."""
    linearisations: int = 1
    """Solves of the free-timing fixed-point iteration (``optgait.nlp.timing``); 1 without."""
    lam_x: Array | None = None
    """Bound multipliers (Ipopt; None from the other backends): a free-timing re-solve
    starts from them."""
    warm: WarmStart | None = None
    """The banded interior point's final slacks and multipliers (a banded success; None
    otherwise): a re-solve of the same NLP with changed parameters starts from them."""
    dual_warm_start: str | None = None
    """What a banded solve handed a :class:`~optgait.nlp.interior_point.WarmStart` did with
    it: ``kept`` (it converged from there), ``dropped after <k> iterations (<status>)`` (it
    then solved from the primal start, ``iterations`` counting both), ``not of these
    rows`` (another structure's) or ``not on the augmented form (a fine grid)``
    (:data:`optgait.nlp.banded.DUAL_WARM_FOLDED_ONLY`), both then the primal start; None:
    none was handed over."""


class SolverCache:
    """Built solvers keyed by NLP structure and options. Hold one per process (not shared).

    Args:
        assembled_derivatives: Hand Ipopt the Jacobian and Hessian assembled from per-node
            derivatives (:mod:`optgait.nlp.derivatives`); ``False`` lets CasADi differentiate
            the whole graph (the baseline of ``benchmarks/nlp_scaling.py``).
        jit: Compile Ipopt's NLP functions (and the assembled derivatives) to C with the
            system's ``cc`` at set-up. Off by default: the compilation takes seconds, so it
            pays only for a cached solver re-solved many times, as in a sweep
            (``benchmarks/README.md``).

    """

    def __init__(self, assembled_derivatives: bool = True, jit: bool = False) -> None:
        self.assembled_derivatives = assembled_derivatives
        self.jit = jit
        self._solvers: dict[tuple[object, ...], Any] = {}

    def get_or_create(self, key: tuple[object, ...], create: Callable[[], T]) -> tuple[T, float]:
        """The solver cached under ``key``, else ``create()``; and its creation time [s]."""
        if key in self._solvers:
            return self._solvers[key], 0.0
        start = time.perf_counter()
        solver = create()
        self._solvers[key] = solver
        return solver, time.perf_counter() - start
