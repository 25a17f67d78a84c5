"""The whole-body correction loop: plan, correct, verify.

The gait NLP plans a point mass; the whole-body model's ZMP also counts the rate of change
of the links' angular momentum, the balance weight's CoM height drift and the finite
differences of the joint trajectory, and lands up to a few centimetres away. The loop closes
that gap the way seed 002's iterated FFT planning and two-stage preview control do, here on
the NLP:

1. solve the NLP; verify the plan with the whole-body model (IK, inverse dynamics);
2. ``delta_k`` = whole-body ZMP - point-mass ZMP at every node k;
3. give the NLP ``delta`` as parameters: each node's support polygon ``a_i p <= b_i`` becomes
   ``a_i (p + delta_k) <= b_i`` (``polygon_b -= a_i . delta_k``) and its ZMP reference
   ``p_ref - delta_k``, so that the constraints and the tracking term hold for the
   whole-body ZMP ``p + delta``;
4. re-solve on the same built solver (the corrections change ``Nlp.p_value`` only, so the
   Ipopt solver of :class:`~optgait.nlp.solve.SolverCache` and the banded backend's
   compiled node functions are reused), from the last solution (the banded interior point
   from its slacks and multipliers too, :class:`~optgait.nlp.interior_point.WarmStart`,
   where its Newton matrix is folded: :data:`optgait.nlp.banded.DUAL_WARM_FOLDED_ONLY`);
   verify again, the IK starting from the last joint trajectory;
5. the same for the hips the stability circle and the swing reach read
   (``wholebody.correct_hips``): the NLP puts them at ``com + (0, +-w/2, -l_h)``, the model
   where its kinematics put them (on the seed 001 biped up to 10 cm away: its CoM is ahead
   of its pelvis and sways relative to it); their difference enters as the node parameters
   ``hip_correction_<side>``, so the NLP keeps the model's own hips within the legs' reach;
6. stop when the corrections the verification asks for differ from the ones the solve used
   by less than ``wholebody.correction_tol`` at every node (the whole-body ZMP and hips are
   then that close to the plan's), or after ``wholebody.correction_iterations`` re-solves.
   The iteration is accelerated (:class:`AndersonMixer`).

``delta`` depends on the plan only weakly (through the motion's accelerations), so the
fixed-point iteration contracts. Samples where the IK failed or the feet would have to
pull carry no whole-body ZMP; their corrections are interpolated from their neighbours'.
A sample next to one the IK did not reach is left out too (its acceleration, a central
difference, carries the jump). Where the IK fails at no fewer samples after two re-solves,
or the corrections settle while it still fails somewhere, the legs cannot follow the plan
and the loop stops (never "converged": the unreached samples were not compared); the
report names each check still violated and when.

This module sits above :mod:`optgait.nlp` and :mod:`optgait.wholebody` (neither imports the
other) and is called by :func:`optgait.pipeline.run`.
"""

from __future__ import annotations

import dataclasses
import functools
import time
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from optgait.check import CheckReport, check
from optgait.iterates import CheckedIterates
from optgait.nlp.build import Nlp
from optgait.nlp.solve import SolverCache, SolverResult, solve
from optgait.problem import GaitProblem
from optgait.solution import Solution, from_result, nominal_hip_shift
from optgait.wholebody.base import WholeBodyModel
from optgait.wholebody.verify import Verification, hip_trajectories, verify

Array = NDArray[np.float64]


@dataclass(frozen=True)
class Iteration:
    """One solve of the loop and the verification of its plan."""

    index: int
    """0: the uncorrected plan; i: the i-th re-solve."""
    correction_max_m: float
    """Largest |delta| (ZMP) the solve was corrected by [m]."""
    hip_correction_max_m: float
    """Largest distance between the model's hip and the NLP's ``com - offset`` that the
    solve was corrected by [m] (0 with ``wholebody.correct_hips = false``)."""
    change_m: float
    """Largest difference, over the nodes, between the correction the verification asks for
    and the one the solve used [m], ZMP or hips: the larger of the two below."""
    zmp_change_m: float
    """The ZMP part: the whole-body ZMP's largest distance from the planned one [m]."""
    hip_change_m: float
    """The hip part: the model's hips' largest distance from the NLP's corrected hips [m]."""
    zmp_margin_min_m: float
    """Smallest margin of the whole-body ZMP inside the support polygon [m]."""
    planned_zmp_margin_min_m: float
    """Smallest margin of the planned (corrected) ZMP inside the support polygon [m]."""
    verdict: str
    """``verified`` or ``not verified``."""
    reasons: tuple[str, ...]
    """Why not (empty when verified)."""
    violated: tuple[tuple[str, float], ...]
    """The whole-body check (a ``verification.checks`` key) and the time [s] of each
    reason."""
    objective: float
    """The solve's objective (of the corrected NLP)."""
    solver: str
    """The backend that solved it (``auto`` may hand a banded result to Ipopt)."""
    solver_status: str
    solver_iterations: int
    dual_warm_start: str | None
    """What the banded re-solve did with the last solve's slacks and multipliers
    (``SolverResult.dual_warm_start``; None: none were handed over)."""
    solve_s: float
    """Wall time of the solve [s] (0 for the first, timed by the caller)."""
    verify_s: float
    """Wall time of the verification [s]."""

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form."""
        return {**dataclasses.asdict(self), "reasons": list(self.reasons),
                "violated": [{"check": key, "t": t} for key, t in self.violated]}


@dataclass(frozen=True)
class Correction:
    """The loop's iterations and why it stopped."""

    iterations: tuple[Iteration, ...]
    max_iterations: int
    """``wholebody.correction_iterations``."""
    tol_m: float
    """``wholebody.correction_tol`` [m]."""
    converged: bool
    """The last verified correction changed by less than ``tol_m``."""
    stopped: str
    """Why the loop stopped, in words."""
    chosen: int
    """Index of the iteration whose plan is returned: the last one, unless it is not
    verified and an earlier one is (then the latest verified one)."""

    @property
    def resolves(self) -> int:
        """Re-solves made (iterations after the first)."""
        return len(self.iterations) - 1

    def to_dict(self) -> dict[str, Any]:
        """The ``correction`` section of ``report.json``."""
        last = self.iterations[self.chosen]
        return {"converged": self.converged, "stopped": self.stopped,
                "resolves": self.resolves, "max_iterations": self.max_iterations,
                "tol_m": self.tol_m, "chosen": self.chosen,
                "final_change_m": last.change_m, "reasons": list(last.reasons),
                "violated": [{"check": key, "t": t, "after_resolves": self.chosen}
                             for key, t in last.violated],
                "iterations": [it.to_dict() for it in self.iterations]}

    def summary(self) -> str:
        """A few lines for the terminal: one per iteration, then the outcome."""
        lines = [f"  correction {self.stopped}",
                 "    re-solve: change ZMP, hips | whole-body ZMP margin | verdict | "
                 "iterations, solve + verify"]
        for it in self.iterations:
            lines.append(f"    {it.index:2d}: {1e3 * it.zmp_change_m:6.2f}, "
                         f"{1e3 * it.hip_change_m:6.2f} mm | {1e3 * it.zmp_margin_min_m:6.1f} mm | "
                         f"{it.verdict} | {it.solver_iterations}, {it.solve_s:.2f} + "
                         f"{it.verify_s:.2f} s")
        if self.chosen != len(self.iterations) - 1:  # an earlier plan verified, a later not
            lines.append(f"  returned  the plan of re-solve {self.chosen} "
                         f"({self.iterations[self.chosen].verdict}), not the last one")
        if self.iterations[self.chosen].reasons:
            lines.append(f"  still violated (the plan of re-solve {self.chosen}, after "
                         f"{self.resolves} re-solves): "
                         + "; ".join(self.iterations[self.chosen].reasons))
        return "\n".join(lines)


@dataclass(frozen=True)
class Corrected:
    """The plan the loop returns, its check and verification, and the loop's record."""

    nlp: Nlp
    result: SolverResult
    solution: Solution
    check: CheckReport
    verification: Verification
    correction: Correction


def corrected_nlp(nlp: Nlp, correction: Array) -> Nlp:
    """The uncorrected ``nlp`` with the whole-body corrections (N, 8) as parameters.

    Columns: ``delta`` (2, the ZMP) and the left and right hip corrections (3 each) [m].
    Only the parameter values change: ``polygon_b -= a_i . delta`` per edge and node,
    ``zmp_ref -= delta``, ``hip_correction_<side>``; every solver built for ``nlp`` solves
    the result.
    """
    layout = nlp.layout
    delta = correction[:, :2]
    node = layout.node_param_matrix(nlp.p_value).copy()  # (node_params.size, N)
    a = nlp.schedule.polygon_a  # (N, edges, 2): unit outward normals, 0 on padding edges
    node[layout.node_params["polygon_b"]] -= np.einsum("nkj,nj->kn", a, delta)
    node[layout.node_params["zmp_ref"]] -= delta.T
    if "zmp_correction" in layout.node_params:  # free footholds' polygons read delta itself
        node[layout.node_params["zmp_correction"]] = delta.T
    node[layout.node_params["hip_correction_left"]] = correction[:, 2:5].T
    node[layout.node_params["hip_correction_right"]] = correction[:, 5:8].T
    p = nlp.p_value.copy()
    p[: layout.node_params.size * layout.n] = node.T.reshape(-1)
    return dataclasses.replace(nlp, p_value=p)


def wholebody_correction(problem: GaitProblem, verification: Verification,
                         solution: Solution, hips: bool = True) -> Array:
    """The corrections (N, 8) the verification asks for (columns of :func:`corrected_nlp`).

    ``delta``: whole-body ZMP minus point-mass ZMP; the hips: the model's hip frames minus
    the NLP's ``com + nominal_hip_shift`` (0 without ``hips``). Where the model gives no
    ZMP (the sample is unloaded: the feet would pull; or its IK or a neighbour's did not
    converge: the motion's finite differences there carry the IK's jumps), the ZMP
    corrections, and where the IK did not converge the hip corrections, are
    interpolated in time from the samples that have one (0 where none has).
    """
    zmp = verification.contact.zmp
    out = np.zeros((len(zmp), 8))
    out[:, :2] = np.nan_to_num(zmp) - solution.zmp
    if hips:
        left, right = (verification.hips if verification.hips is not None
                       else hip_trajectories(verification.model, verification.q))
        shift = nominal_hip_shift(problem)
        out[:, 2:5] = left - (solution.com + shift)
        out[:, 5:8] = right - (solution.com + shift * np.array([1.0, -1.0, 1.0]))
    # the ZMP needs the accelerations of the sample and its neighbours, the hips only q;
    # across samples without them, the corrections of their neighbours (linear in time):
    # the hips there are where a reach problem is, and the loop may remove it
    reached = np.asarray(verification.ik.converged, dtype=bool)
    masks = ((slice(0, 2), np.isfinite(zmp).all(axis=1) & _untainted(reached)),
             (slice(2, 8), reached))
    for cols, ok in masks:
        if not ok.all():
            out[:, cols] = _interpolated(solution.t, out[:, cols], ok)
    return out


def _interpolated(t: Array, values: Array, ok: NDArray[np.bool_]) -> Array:
    """``values`` (N, k) with the rows where ``ok`` is False interpolated in time.

    From the rows where it is True; 0 where none is.
    """
    if not ok.any():
        return np.zeros_like(values)
    good = np.flatnonzero(ok)
    return np.column_stack([np.interp(t, t[good], col[good]) for col in values.T])


def _untainted(converged: NDArray[np.bool_]) -> NDArray[np.bool_]:
    """Samples whose IK and both neighbours' converged.

    The accelerations are central second differences of the joint trajectory
    (``ik.joint_derivatives``), so a sample next to one the IK did not reach carries that
    sample's jump: an error e in q costs about 4 e / dt^2 in the acceleration, metres of
    whole-body ZMP at a 10 ms grid for a millimetre of IK residual.
    """
    ok = np.asarray(converged, dtype=bool).copy()
    ok[1:] &= converged[:-1]
    ok[:-1] &= converged[1:]
    return ok


ANDERSON_MEMORY = 2
"""Past steps the Anderson mixing of :class:`AndersonMixer` combines (0: the damped
fixed-point iteration). 2 took the fewest re-solves over the bundled problems, where the
plain iteration alternated on the seed 002 walk (benchmarks/README.md, "Measurements behind
the solver constants")."""
ANDERSON_DAMPING = 0.5
"""beta: the fraction of the residual each step takes (the first step's correction is
half the one asked for), which damps the alternating mode of the seed 002 walk."""


class AndersonMixer:
    """Anderson acceleration of the fixed-point iteration ``x <- G(x)``.

    Walker and Ni (2011), with mixing ``beta`` and ``m`` past differences. With residuals
    ``f_j = G(x_j) - x_j`` and differences ``dX``, ``dF`` of the last ``m + 1`` iterates
    and residuals, the next iterate is ``x_k + beta f_k - (dX + beta dF) gamma`` where
    ``gamma`` minimises ``|f_k - dF gamma|``: the combination of the last steps that the
    linearised map predicts to have the smallest residual (``m = 0``: the damped step
    ``x_k + beta f_k``). A residual larger than the last one restarts the memory, so a poor
    prediction costs one iteration.
    """

    def __init__(self, memory: int, beta: float = 1.0) -> None:
        self.memory = memory
        self.beta = beta
        self.xs: list[Array] = []
        self.gs: list[Array] = []

    def next(self, x: Array, g: Array) -> Array:
        """The iterate after ``x`` whose map value is ``g``."""
        beta = self.beta
        f = (g - x).ravel()
        if self.xs and np.linalg.norm(f) > np.linalg.norm(self.gs[-1] - self.xs[-1]):
            self.xs, self.gs = [], []
        self.xs.append(x.ravel().copy())
        self.gs.append(g.ravel().copy())
        self.xs, self.gs = self.xs[-self.memory - 1:], self.gs[-self.memory - 1:]
        if len(self.xs) < 2 or self.memory == 0:
            return (x.ravel() + beta * f).reshape(g.shape)
        xs = np.array(self.xs)
        fs = np.array(self.gs) - xs
        d_f = np.diff(fs, axis=0).T  # (n, m)
        d_x = np.diff(xs, axis=0).T
        gamma = np.linalg.lstsq(d_f, f, rcond=None)[0]
        return (x.ravel() + beta * f - (d_x + beta * d_f) @ gamma).reshape(g.shape)


def _largest(values: Array) -> float:
    """Largest row norm of the ZMP (N, 2) or hip (N, 6: both hips) columns [m]."""
    if values.shape[1] == 2:
        return float(np.linalg.norm(values, axis=1).max())
    return float(max(np.linalg.norm(values[:, :3], axis=1).max(),
                     np.linalg.norm(values[:, 3:], axis=1).max()))


def _iteration(index: int, used: Array, wanted: Array, chk: CheckReport,
               ver: Verification, result: SolverResult, solve_s: float) -> Iteration:
    zmp_change, hip_change = _largest((wanted - used)[:, :2]), _largest((wanted - used)[:, 2:])
    return Iteration(
        index=index, correction_max_m=_largest(used[:, :2]),
        hip_correction_max_m=_largest(used[:, 2:]), change_m=max(zmp_change, hip_change),
        zmp_change_m=zmp_change, hip_change_m=hip_change,
        zmp_margin_min_m=float(ver.checks["zmp_margin_min_m"]),
        planned_zmp_margin_min_m=float(chk.zmp_min_margin), verdict=ver.verdict,
        reasons=tuple(ver.reasons), violated=tuple(ver.violated), objective=result.objective,
        solver=result.solver, solver_status=result.return_status,
        solver_iterations=result.iterations, dual_warm_start=result.dual_warm_start,
        solve_s=solve_s,
        verify_s=float(sum(ver.timing.values())))


def _corrected_solution(nlp: Nlp, result: SolverResult, correction: Array) -> Solution:
    """The solution of the corrected ``nlp``, with the ZMP part of ``correction``.

    Its hip corrections are in the parameters that ``from_result`` reads.
    """
    return dataclasses.replace(from_result(nlp, result),
                               zmp_correction=correction[:, :2].copy())


def correct(nlp: Nlp, result: SolverResult, solution: Solution, cache: SolverCache | None,
            model: WholeBodyModel, time_limit_s: float | None = None,
            chk: CheckReport | None = None) -> Corrected:
    """Verify the solved, uncorrected plan ``solution`` of ``nlp`` and correct it.

    The loop of the module docstring, with the problem's ``[wholebody]`` settings; with
    ``correction_iterations = 0`` this is one verification. ``cache`` holds the solver that
    solved ``nlp`` (default: a new one, built at the first re-solve). ``time_limit_s``: no
    re-solve starts that the last iteration's time says would end after this many seconds
    from the call (a sweep's point timeout); the loop then stops and says so. ``chk``:
    the independent check of ``solution`` where the caller has it (default: checked here).
    """
    started = time.perf_counter()
    problem = nlp.problem
    settings = problem.wholebody
    cache = cache or SolverCache()
    chk = check(solution, problem) if chk is None else chk
    ver = verify(problem, solution, model)
    used = np.zeros((len(solution.t), 8))
    wanted = wholebody_correction(problem, ver, solution, settings.correct_hips)
    plans = [(nlp, result, solution, chk, ver)]
    mixer = AndersonMixer(ANDERSON_MEMORY, ANDERSON_DAMPING)
    iterations = [_iteration(0, used, wanted, chk, ver, result, result.solve_s)]
    converged = iterations[-1].change_m < settings.correction_tol and ver.ik.ok
    stopped = ""
    while not converged and len(iterations) <= settings.correction_iterations:
        if iterations[-1].change_m < settings.correction_tol:
            # a fixed point that leaves samples unreached: the corrections there are
            # their neighbours', so the whole-body ZMP was not compared where it matters
            stopped = (f"stopped after {len(iterations) - 1} re-solves: the whole-body IK "
                       f"cannot follow the plan ({ver.ik.failure()}), and the corrections "
                       "no longer change")
            break
        last = iterations[-1].solve_s + iterations[-1].verify_s
        if time_limit_s is not None and time.perf_counter() - started + last > time_limit_s:
            stopped = (f"stopped after {len(iterations) - 1} re-solves: another would end "
                       f"after the time limit of {time_limit_s:.3g} s")
            break
        failed = [int(np.sum(~plan[4].ik.converged)) for plan in plans[-3:]]
        if len(failed) == 3 and failed[-1] and failed[-1] >= failed[-2] >= failed[-3]:
            # the legs cannot follow the plan, and two corrections did not help
            stopped = (f"stopped after {len(iterations) - 1} re-solves: the whole-body IK "
                       f"cannot follow the plan ({ver.ik.failure()}), and two corrections "
                       "did not change that")
            break
        used = mixer.next(used, wanted)
        fixed = corrected_nlp(nlp, used)
        start = time.perf_counter()
        checked = CheckedIterates(problem, functools.partial(_corrected_solution, fixed,
                                                             correction=used))
        result = solve(fixed, cache, w0=plans[-1][1].w, accept=checked.accept,
                       warm=plans[-1][1].warm)
        solve_s = time.perf_counter() - start
        solution, chk = checked.of(result)
        if not (result.success and chk.ok):
            families = [fc.name for fc in chk.violated()]
            stopped = (f"stopped: re-solve {len(iterations)} with the correction was not "
                       f"solved ({result.return_status}"
                       + (f"; violated: {', '.join(families)}" if families else "") + ")")
            break
        ver = verify(problem, solution, model, q_guess=plans[-1][4].ik.q)
        wanted = wholebody_correction(problem, ver, solution, settings.correct_hips)
        plans.append((fixed, result, solution, chk, ver))
        iterations.append(_iteration(len(iterations), used, wanted, chk, ver, result,
                                     solve_s))
        converged = iterations[-1].change_m < settings.correction_tol and ver.ik.ok
    if converged:
        stopped = (f"converged after {len(iterations) - 1} re-solves: whole-body ZMP "
                   f"{1e3 * iterations[-1].zmp_change_m:.2f} mm, hips "
                   f"{1e3 * iterations[-1].hip_change_m:.2f} mm from the plan at most "
                   f"(tolerance {1e3 * settings.correction_tol:.2f} mm)")
    elif not stopped:
        stopped = (f"not converged after {len(iterations) - 1} re-solves: whole-body ZMP "
                   f"{1e3 * iterations[-1].zmp_change_m:.2f} mm, hips "
                   f"{1e3 * iterations[-1].hip_change_m:.2f} mm from the plan at most "
                   f"(tolerance {1e3 * settings.correction_tol:.2f} mm)")
        if settings.correction_iterations == 0:
            stopped = "off (wholebody.correction_iterations = 0): the plan verified once"
    chosen = len(plans) - 1
    if not plans[chosen][4].ok:
        chosen = next((i for i in range(chosen, -1, -1) if plans[i][4].ok), chosen)
    nlp_c, result_c, solution_c, chk_c, ver_c = plans[chosen]
    result_c = dataclasses.replace(result_c, setup_s=plans[0][1].setup_s)  # built once
    return Corrected(nlp_c, result_c, solution_c, chk_c, ver_c,
                     Correction(iterations=tuple(iterations),
                                max_iterations=settings.correction_iterations,
                                tol_m=settings.correction_tol, converged=converged,
                                stopped=stopped, chosen=chosen))
