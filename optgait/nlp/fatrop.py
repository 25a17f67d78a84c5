"""The fatrop backend: the gait NLP in the stage-wise optimal-control form fatrop takes.

fatrop (shipped with CasADi) factorises the KKT system by a Riccati recursion over the stages
instead of a general sparse LDL^T, which needs the NLP laid out as an optimal-control problem:
per stage k the states x_k and controls u_k, the constraints ordered per stage as first the
gap rows x_{k+1} - F(x_k, u_k) (identity in x_{k+1}, sign +1), then the stage's own path
rows, each depending on that stage's variables only (CasADi's ``structure_detection =
"manual"`` with ``N, nx, nu, ng``).

The gait NLP's decision vector is already stage-wise (``[com, com_vel, com_acc | zmp, jerk,
(zmp_slack)]`` per node: 9 states, 5 or 6 controls), so only the constraints change:

- the shooting gaps are rebuilt unscaled, x_{k+1} - Phi(x_k, u_k) with the same exact flow
  (:func:`optgait.nlp.constraints.integrator.flow`), since the Ipopt path scales them by
  ``1/h, 1, h`` (their multipliers are scaled back, so ``lam_g`` keeps the Ipopt path's rows);
- every other row is placed at the one stage its Jacobian touches (the rest-to-rest rows of
  the last node, which the boundary family labels node 0, go to the last stage).

What fatrop 1.1.8 (CasADi 3.8.2) cannot take, refused before anything
is built (:func:`optgait.problem.fatrop_unsupported`, also run by the problem's
validation):

- the CoM-height rows (``constraints.com_height``): a state equality at every node. fatrop
  propagates a state-only equality to the previous stage's controls through the dynamics,
  where its coefficient on the jerk is h^3/6 (1.7e-7 at 10 ms); with such small control
  coefficients at six or more consecutive stages its solve never returns from the first
  search direction (``AugSystemSolver::solve``; reproduced with a one-axis triple integrator
  and a row ``c + 1e-2 j = r`` per stage, which ``a + 0.1 j = r`` solves in one iteration);
- a periodic boundary, whose rows couple the first stage to the last (not stage-wise);
- a free amplitude ``D`` (a global variable), which needs ``com_height`` anyway.

CasADi differentiates the constraint graph itself here (expanded to SX): the fatrop interface
has no ``jac_g``/``hess_lag`` options, so the assembled per-node derivatives of
:mod:`optgait.nlp.derivatives` are not used and the set-up is much slower than Ipopt's
(7.4 s against 0.6 s at 801 nodes). Worse, the set-up grows with the square of the nodes
(6.8 s at 801, 25.6 s at 1,601 nodes, against 0.4 and 0.6 s for Ipopt): the symbolic
derivatives take 1.3 s at 801 nodes, and backtraces sampled during the set-up sit in
``casadi::FatropInterface::blocksparsity``, which builds each block pattern by assigning the
blocks one by one into a sparse matrix (``Matrix<double>::set``). That is inside CasADi 3.8.2;
fatrop is therefore no route to the 16,000-node goal yet.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np
from numpy.typing import NDArray

from optgait.errors import SolveError
from optgait.nlp.build import Nlp
from optgait.nlp.constraints.integrator import flow
from optgait.nlp.result import SolverCache, SolverResult
from optgait.problem import Solver, fatrop_unsupported

IntArray = NDArray[np.int_]
Array = NDArray[np.float64]

N_STATES = 9
"""CoM position, velocity and acceleration: the states of every stage."""


def fatrop_options(options: Solver) -> dict[str, Any]:
    """Options of fatrop itself from the problem's solver section."""
    return {"tol": options.tol, "max_iter": options.max_iter,
            "print_level": options.print_level}


@dataclass(frozen=True)
class StageForm:
    """The gait NLP's constraints rearranged for fatrop, and the way back.

    Rows of fatrop's ``g``: for each stage k < N the 9 gap rows to stage k+1, then stage k's
    path rows; the last stage has path rows only.
    """

    g: ca.MX
    """Constraint vector in fatrop's order."""
    lbg: Array
    ubg: Array
    ng: list[int]
    """Path rows per stage (length N + 1)."""
    nu: int
    """Controls per stage."""
    path_rows: IntArray
    """Row of the original ``g`` behind each path row of fatrop's, in fatrop's order."""
    gap_rows: IntArray
    """Row of the original ``g`` behind each gap row of fatrop's, in fatrop's order."""
    gap_scale: Array
    """Original multiplier = fatrop multiplier x this, per gap row (h, 1 or 1/h)."""
    path_pos: IntArray
    """Position in fatrop's ``g`` of each of ``path_rows``."""
    gap_pos: IntArray
    """Position in fatrop's ``g`` of each of ``gap_rows``."""

    def multipliers(self, lam: Array) -> Array:
        """Multipliers of the original rows from fatrop's."""
        out = np.zeros(len(self.path_rows) + len(self.gap_rows))
        out[self.path_rows] = lam[self.path_pos]
        out[self.gap_rows] = lam[self.gap_pos] * self.gap_scale
        return out


def stage_form(nlp: Nlp) -> StageForm:
    """Rearrange ``nlp``'s constraints stage by stage (see :class:`StageForm`)."""
    reason = fatrop_unsupported(nlp.problem)
    if reason is not None:
        raise SolveError(f"solver.name = 'fatrop': {reason[0]} {reason[1]}")
    layout = nlp.layout
    n, ns = layout.n, layout.stage.size
    if layout.globals.size:
        raise SolveError("solver.name = 'fatrop' takes no global decision variables, got "
                         f"{layout.globals.names()}")
    integrator = nlp.rows.rows_of("integrator")
    is_gap = np.zeros(len(nlp.lbg), bool)
    is_gap[integrator] = True
    path = np.flatnonzero(~is_gap)

    # Stage of each path row from the columns its Jacobian touches.
    sparsity = ca.jacobian_sparsity(nlp.g[[int(i) for i in path]], nlp.w)
    rows, cols = (np.asarray(a, dtype=np.int64) for a in sparsity.get_triplet())
    first = np.full(len(path), n, dtype=np.int64)
    last = np.full(len(path), -1, dtype=np.int64)
    np.minimum.at(first, rows, cols // ns)
    np.maximum.at(last, rows, cols // ns)
    spanning = np.flatnonzero((last >= 0) & (first != last))
    if len(spanning):
        i = spanning[0]
        family = nlp.rows.families[nlp.rows.family[path[i]]]
        raise SolveError(f"solver.name = 'fatrop': a '{family}' row touches nodes {first[i]} "
                         f"to {last[i]}; fatrop needs every path row at one stage")
    stage_of = np.where(last < 0, 0, last)  # a row of parameters only: any stage
    order = np.argsort(stage_of, kind="stable")
    path_sorted, stage_sorted = path[order], stage_of[order]
    ng = np.bincount(stage_sorted, minlength=n).astype(int)

    stage = layout.stage_matrix(nlp.w)
    h = layout.global_param(nlp.p, "h")
    sl = layout.stage
    c1, v1, a1 = flow(stage[sl["com"], :-1], stage[sl["com_vel"], :-1],
                      stage[sl["com_acc"], :-1], stage[sl["jerk"], :-1], h)
    gaps = stage[:N_STATES, 1:] - ca.vertcat(c1, v1, a1)  # (9, n-1)

    # Positions in fatrop's g: stage k starts after k gap blocks and the earlier path rows.
    path_start = np.concatenate([[0], np.cumsum(ng)])
    stage_start = N_STATES * np.arange(n) + path_start[:-1]
    gap_pos = (stage_start[:-1, None] + np.arange(N_STATES)[None, :]).ravel()
    path_pos = np.concatenate([stage_start[k] + N_STATES * (k < n - 1) + np.arange(ng[k])
                               for k in range(n)]).astype(np.int64)
    size = N_STATES * (n - 1) + len(path)
    perm = np.empty(size, dtype=np.int64)  # fatrop row -> row of [vec(gaps); g[path_sorted]]
    perm[gap_pos] = np.arange(N_STATES * (n - 1))
    perm[path_pos] = N_STATES * (n - 1) + np.arange(len(path))
    stacked = ca.vertcat(ca.vec(gaps), nlp.g[[int(i) for i in path_sorted]])
    g = stacked[[int(i) for i in perm]]
    lbg = np.zeros(size)
    ubg = np.zeros(size)
    lbg[path_pos], ubg[path_pos] = nlp.lbg[path_sorted], nlp.ubg[path_sorted]

    # The Ipopt path's gap rows are node-major, labelled pos_xyz, vel_xyz, acc_xyz: the same
    # order as the states, so row j of node k's block is gap row j of stage k.
    labels = [nlp.rows.labels[i] for i in nlp.rows.label[integrator[:N_STATES]]]
    expected = [f"{q}_{a}" for q in ("pos", "vel", "acc") for a in "xyz"]
    if labels != expected:  # pragma: no cover - guards a change of the integrator family
        raise SolveError(f"integrator rows are {labels}, expected {expected}")
    h_value = float(layout.global_param(nlp.p_value, "h"))
    scale = np.tile(np.repeat([h_value, 1.0, 1.0 / h_value], 3), n - 1)
    return StageForm(g=g, lbg=lbg, ubg=ubg, ng=ng.tolist(), nu=ns - N_STATES,
                     path_rows=path_sorted, gap_rows=integrator, gap_scale=scale,
                     path_pos=path_pos, gap_pos=gap_pos)


@dataclass(frozen=True)
class FatropSolver:
    """A fatrop ``nlpsol`` and the stage form it was built on."""

    function: ca.Function
    form: StageForm

    @staticmethod
    def create(nlp: Nlp) -> FatropSolver:
        """Build the stage form and the fatrop solver of ``nlp``."""
        form = stage_form(nlp)
        n = nlp.layout.n
        opts: dict[str, Any] = {"structure_detection": "manual", "N": n - 1, "nx": [N_STATES] * n,
                "nu": [form.nu] * n, "ng": form.ng, "print_time": False,
                # SX functions evaluate 10 times faster here than the MX maps: at 801 nodes
                # (111 iterations) Hessian and Jacobian evaluations took 1.0 instead of
                # 11.6 s and the solve 4.1 instead of 15.9 s; the set-up 7.4 instead of 9.2 s.
                "expand": True,
                "fatrop": fatrop_options(nlp.problem.solver)}
        problem: dict[str, Any] = {"x": nlp.w, "f": nlp.f, "g": form.g, "p": nlp.p}
        function = ca.nlpsol("gait_fatrop", "fatrop", problem, opts)
        return FatropSolver(function, form)


def solve(nlp: Nlp, cache: SolverCache, w0: Array | None = None) -> SolverResult:
    """Solve ``nlp`` with fatrop; the result reads like the Ipopt path's."""
    key = ("fatrop", nlp.structure_key(), tuple(sorted(
        fatrop_options(nlp.problem.solver).items())))
    solver, setup_s = cache.get_or_create(key, lambda: FatropSolver.create(nlp))
    start = time.perf_counter()
    out = solver.function(x0=nlp.w0 if w0 is None else w0, p=nlp.p_value, lbx=nlp.lbw,
                          ubx=nlp.ubw, lbg=solver.form.lbg, ubg=solver.form.ubg)
    solve_s = time.perf_counter() - start
    stats = solver.function.stats()
    success = bool(stats.get("success", False))
    flag = stats.get("return_status", -1)
    status = "Solve_Succeeded" if success else f"Fatrop_Return_Flag_{flag}"
    return SolverResult(w=np.asarray(out["x"]).ravel(), objective=float(out["f"]),
                        lam_g=solver.form.multipliers(np.asarray(out["lam_g"]).ravel()),
                        success=success, infeasible=False, return_status=status,
                        iterations=int(stats.get("iter_count", -1)), setup_s=setup_s,
                        solve_s=solve_s, solver="fatrop")
