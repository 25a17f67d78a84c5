"""Solve a built NLP through ``casadi.nlpsol``: Ipopt, or fatrop (:mod:`optgait.nlp.fatrop`).

The solver object (derivative functions and sparsity) costs more to create than a solve at
coarse grids, so :class:`SolverCache` keeps one per NLP structure: NLPs whose values differ
(step length, D, mu, weights...) but whose structure matches reuse it, with the new values
passed as parameters.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, TypeVar

import casadi as ca
import numpy as np
from numpy.typing import NDArray

from optgait.nlp.build import Nlp
from optgait.nlp.derivatives import derivative_functions
from optgait.problem import Solver, SolverName

Array = NDArray[np.float64]
T = TypeVar("T")

SUCCESS = {"Solve_Succeeded", "Solved_To_Acceptable_Level"}
INFEASIBLE = {"Infeasible_Problem_Detected", "Restoration_Failed",
              "Converged_To_Local_Infeasibility"}


@dataclass(frozen=True)
class SolverResult:
    """What the solver returned, before any independent check."""

    w: Array
    """Decision vector at the solver's last iterate."""
    objective: float
    lam_g: Array
    """Constraint multipliers."""
    success: bool
    infeasible: bool
    """Ipopt reported local infeasibility (or could not restore feasibility)."""
    return_status: str
    iterations: int
    setup_s: float
    """Time to create the solver (0 when it came from the cache) [s]."""
    solve_s: float
    """Time inside the solver call [s]."""
    solver: str = "ipopt"
    coarse_iterations: int = 0
    """Iterations of the coarse solve that gave the initial guess (``solver.coarse_dt``, banded
    backend; 0: none)."""


def ipopt_options(options: Solver) -> dict[str, Any]:
    """CasADi options for Ipopt from the problem's solver section."""
    return {
        "print_time": False,
        "calc_lam_p": False,
        "ipopt.print_level": options.print_level,
        "ipopt.sb": "yes",
        "ipopt.max_iter": options.max_iter,
        "ipopt.max_wall_time": options.max_wall_time,
        "ipopt.tol": options.tol,
        "ipopt.constr_viol_tol": max(options.tol, 1e-9),
        "ipopt.linear_solver": options.linear_solver.value,
    }


class SolverCache:
    """Solvers keyed by NLP structure and options. Hold one per process (not shared).

    Args:
        assembled_derivatives: Hand Ipopt the Jacobian and Hessian assembled from per-node
            derivatives (:mod:`optgait.nlp.derivatives`); ``False`` lets CasADi differentiate
            the whole graph (the baseline of ``benchmarks/nlp_scaling.py``).
        jit: Compile Ipopt's NLP functions (and the assembled derivatives) to C with the
            system's ``cc`` at set-up. Off by default: on the seed 002 walk it cut the
            function evaluations from 2.5 to 0.4 s per solve at 1,601 nodes and from 0.27 to
            0.06 s at 401, but the compilation took 13.7 and 3.6 s, so it pays only for a
            cached solver re-solved about 7 (1,601 nodes) to 17 (401 nodes) times, as in a
            sweep (measured on 2 shared vCPUs, contended).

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

    def get(self, nlp: Nlp) -> tuple[ca.Function, float]:
        """An Ipopt solver for ``nlp`` and the time spent creating it (0 when cached) [s]."""
        opts = ipopt_options(nlp.problem.solver)
        key = (nlp.structure_key(), tuple(sorted((k, str(v)) for k, v in opts.items())),
               self.jit)

        def create() -> ca.Function:
            derivs = (derivative_functions(nlp.layout, list(nlp.blocks), nlp.w, nlp.p, nlp.g)
                      if self.assembled_derivatives else {})
            if self.jit:
                jit = jit_options()
                derivs = {name: _compiled(fun, jit) for name, fun in derivs.items()}
                opts.update(jit)
            return ca.nlpsol("gait", "ipopt",
                             {"x": nlp.w, "f": nlp.f, "g": nlp.g, "p": nlp.p},
                             {**opts, **derivs})

        return self.get_or_create(key, create)


def jit_options() -> dict[str, Any]:
    """CasADi options that compile a function with the system C compiler at creation.

    CasADi writes the generated C file and the library into the working directory under a
    unique name (``optgait_jit*``) and removes them once loaded; ``-w`` silences the
    compiler's warnings about CasADi's generated code.
    """
    return {"jit": True, "compiler": "shell", "jit_cleanup": True, "jit_temp_suffix": True,
            "jit_name": "optgait_jit", "jit_options": {"flags": ["-O1", "-w"],
                                                       "verbose": False}}


def _compiled(fun: ca.Function, jit: dict[str, Any]) -> ca.Function:
    """``fun`` wrapped in a function of the same signature that is compiled by ``jit``."""
    args: list[Any] = [ca.MX.sym(fun.name_in(i), fun.sparsity_in(i))
                       for i in range(fun.n_in())]
    outs: Any = fun(*args)
    return ca.Function(fun.name() + "_jit", args, list(outs) if fun.n_out() > 1 else [outs],
                       fun.name_in(), fun.name_out(), jit)


def solve(nlp: Nlp, cache: SolverCache | None = None, w0: Array | None = None) -> SolverResult:
    """Solve ``nlp`` from its initial guess (or ``w0``) with the problem's ``solver.name``."""
    cache = cache or SolverCache()
    if nlp.problem.solver.name is SolverName.FATROP:
        from optgait.nlp import fatrop

        return fatrop.solve(nlp, cache, w0)
    if nlp.problem.solver.name is SolverName.BANDED:
        from optgait.nlp import banded

        return banded.solve(nlp, cache, w0)
    solver, setup_s = cache.get(nlp)
    start = time.perf_counter()
    out = solver(x0=nlp.w0 if w0 is None else w0, p=nlp.p_value, lbx=nlp.lbw, ubx=nlp.ubw,
                 lbg=nlp.lbg, ubg=nlp.ubg)
    solve_s = time.perf_counter() - start
    stats = solver.stats()
    status = str(stats.get("return_status", "unknown"))
    return SolverResult(w=np.asarray(out["x"]).ravel(), objective=float(out["f"]),
                        lam_g=np.asarray(out["lam_g"]).ravel(), success=status in SUCCESS,
                        infeasible=status in INFEASIBLE, return_status=status,
                        iterations=int(stats.get("iter_count", -1)), setup_s=setup_s,
                        solve_s=solve_s)
