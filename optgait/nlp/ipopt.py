"""Ipopt (MUMPS) through ``casadi.nlpsol``: every problem, and the trusted reference.

The solver object (derivative functions and sparsity) costs more to create than a solve at
coarse grids, so :class:`~optgait.nlp.result.SolverCache` keeps one per NLP structure: NLPs
whose values differ (step length, D, mu, weights...) but whose structure matches reuse it,
with the new values passed as parameters.

Ctrl-C during a solve stops Ipopt at its next iteration and then raises
``KeyboardInterrupt`` (:class:`_Interrupt`, in the main thread). Left to Python's own
handler, the interrupt surfaces inside one of CasADi's function evaluations: Ipopt then
returned a failed solve (``NonIpopt_Exception_Thrown``) as if nothing had been asked, or,
where CasADi swallows it (its issue 2006), ran on to its end, minutes on a fine grid.
"""

from __future__ import annotations

import signal
import threading
import time
from types import FrameType, TracebackType
from typing import Any

import casadi as ca
import numpy as np
from numpy.typing import NDArray

from optgait.nlp.build import Nlp
from optgait.nlp.derivatives import derivative_functions
from optgait.nlp.result import SolverCache, SolverResult
from optgait.problem import Solver

Array = NDArray[np.float64]

SUCCESS = {"Solve_Succeeded", "Solved_To_Acceptable_Level"}
INFEASIBLE = {"Infeasible_Problem_Detected", "Restoration_Failed",
              "Converged_To_Local_Infeasibility"}


def ipopt_options(options: Solver, expect_infeasible: bool = False) -> dict[str, Any]:
    """CasADi options for Ipopt from the problem's solver section.

    ``expect_infeasible``: Ipopt's ``expect_infeasible_problem`` heuristics (restoration is
    entered early), for confirming a verdict of infeasibility; Ipopt may still solve a
    feasible problem with them, or stop in restoration, which proves nothing.
    """
    opts: dict[str, Any] = {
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
    if expect_infeasible:
        opts["ipopt.expect_infeasible_problem"] = "yes"
    return opts


def solver_for(nlp: Nlp, cache: SolverCache, expect_infeasible: bool = False,
               warm: bool = False) -> tuple[ca.Function, float]:
    """An Ipopt solver for ``nlp`` and the time spent creating it (0 when cached) [s].

    ``warm``: with the options of a start from multipliers (:data:`WARM_START`).
    """
    opts = ipopt_options(nlp.problem.solver, expect_infeasible)
    if warm:
        opts.update(WARM_START)
    key = ("ipopt", nlp.structure_key(), tuple(sorted((k, str(v)) for k, v in opts.items())),
           cache.jit, cache.assembled_derivatives)

    def create() -> ca.Function:
        derivs = (derivative_functions(nlp.layout, list(nlp.blocks), nlp.w, nlp.p, nlp.g)
                  if cache.assembled_derivatives else {})
        if cache.jit:
            jit = jit_options()
            derivs = {name: _compiled(fun, jit) for name, fun in derivs.items()}
            opts.update(jit)
        stop = _StopRequest()
        solver = ca.nlpsol("gait", "ipopt", {"x": nlp.w, "f": nlp.f, "g": nlp.g, "p": nlp.p},
                           {**opts, **derivs, "iteration_callback": stop})
        setattr(solver, STOP_ATTRIBUTE, stop)  # (CasADi keeps no reference to the callback)
        return solver

    return cache.get_or_create(key, create)


STOP_ATTRIBUTE = "optgait_stop"
"""The attribute of a solver of :func:`solver_for` that holds its :class:`_StopRequest`."""


class _StopRequest(ca.Callback):
    """Ipopt's iteration callback: 1 (stop the solve) once ``event`` is set.

    It reads none of the iterate (its inputs are empty), so an iteration costs one Python
    call.
    """

    def __init__(self) -> None:
        ca.Callback.__init__(self)
        self.event: threading.Event | None = None
        """Set by :class:`_Interrupt` on Ctrl-C during the solve (None: no solve running)."""
        self.construct("optgait_stop_request", {})

    def get_n_in(self) -> int:
        return int(ca.nlpsol_n_out())

    def get_n_out(self) -> int:
        return 1

    def get_name_in(self, i: int) -> str:
        return str(ca.nlpsol_out(i))

    def get_name_out(self, i: int) -> str:
        return "stop"

    def get_sparsity_in(self, i: int) -> ca.Sparsity:
        return ca.Sparsity(0, 0)

    def eval(self, arg: Any) -> list[int]:
        return [int(self.event is not None and self.event.is_set())]


class _Interrupt:
    """Ctrl-C during one solve of a solver of :func:`solver_for`: stop, then raise.

    In the main thread, with SIGINT not ignored, SIGINT also sets the solver's stop request
    for the duration: where CasADi turns the interrupt into a failed evaluation that Ipopt
    survives, Ipopt stops at its next iteration; and the exit raises ``KeyboardInterrupt``,
    whatever the solve returned or raised meanwhile. Elsewhere (a sweep's worker thread: no
    signals there) it does nothing.
    """

    def __init__(self, solver: ca.Function) -> None:
        self.stop: _StopRequest | None = getattr(solver, STOP_ATTRIBUTE, None)
        self.event = threading.Event()
        self.previous: Any = None
        self.installed = False

    def _handler(self, signum: int, frame: FrameType | None) -> None:
        self.event.set()
        raise KeyboardInterrupt  # as Python's own: an evaluation it reaches fails at once

    def __enter__(self) -> _Interrupt:
        if (self.stop is not None and threading.current_thread() is threading.main_thread()
                and signal.getsignal(signal.SIGINT) is not signal.SIG_IGN):
            self.previous = signal.signal(signal.SIGINT, self._handler)
            self.stop.event = self.event
            self.installed = True
        return self

    def __exit__(self, kind: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        if self.installed:
            assert self.stop is not None
            self.stop.event = None
            signal.signal(signal.SIGINT, self.previous)
        if self.event.is_set():  # whatever the solve made of it (a failed or raised solve)
            raise KeyboardInterrupt from exc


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


WARM_START = {"ipopt.warm_start_init_point": "yes", "ipopt.mu_init": 1e-6,
              "ipopt.warm_start_bound_push": 1e-9, "ipopt.warm_start_bound_frac": 1e-9,
              "ipopt.warm_start_slack_bound_push": 1e-9,
              "ipopt.warm_start_slack_bound_frac": 1e-9,
              "ipopt.warm_start_mult_bound_push": 1e-9}
"""Ipopt's options for a start from a solution and its multipliers (``multipliers``): the
barrier starts small and the point is not pushed off its active bounds, since the problem
changed little (a free-timing re-linearisation, :mod:`optgait.nlp.timing`)."""


def solve(nlp: Nlp, cache: SolverCache, w0: Array | None = None,
          expect_infeasible: bool = False,
          multipliers: tuple[Array, Array] | None = None) -> SolverResult:
    """Solve ``nlp`` with Ipopt from its initial guess (or ``w0``).

    ``expect_infeasible``: see :func:`ipopt_options`. ``multipliers``: the bound and
    constraint multipliers (lam_x, lam_g) of a solution ``w0`` of a nearby problem, for a
    warm start (:data:`WARM_START`).
    """
    extra = {} if multipliers is None else {"lam_x0": multipliers[0],
                                            "lam_g0": multipliers[1]}
    solver, setup_s = solver_for(nlp, cache, expect_infeasible, multipliers is not None)
    start = time.perf_counter()
    with _Interrupt(solver):  # Ctrl-C: Ipopt stops at its next iteration, then this raises
        out = solver(x0=nlp.w0 if w0 is None else np.clip(w0, nlp.lbw, nlp.ubw),
                     p=nlp.p_value, lbx=nlp.lbw, ubx=nlp.ubw, lbg=nlp.lbg, ubg=nlp.ubg, **extra)
    solve_s = time.perf_counter() - start
    stats = solver.stats()
    status = str(stats.get("return_status", "unknown"))
    return SolverResult(w=np.asarray(out["x"]).ravel(), objective=float(out["f"]),
                        lam_g=np.asarray(out["lam_g"]).ravel(), success=status in SUCCESS,
                        infeasible=status in INFEASIBLE, return_status=status,
                        iterations=int(stats.get("iter_count", -1)), setup_s=setup_s,
                        solve_s=solve_s, lam_x=np.asarray(out["lam_x"]).ravel())
