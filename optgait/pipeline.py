"""Problem to results in one call: build, solve, check, report; and writing them out.

Used by the command line, the sweeps and the notebooks, so that all of them produce the same
``solution.npz`` and ``report.json``.
"""

from __future__ import annotations

import dataclasses
import math
import os
import time
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from optgait import __version__
from optgait.check import TOLERANCE, CheckReport
from optgait.figure_workers import draw, figure_jobs
from optgait.fmt import number
from optgait.footholds import report_section as footsteps_section
from optgait.io import atomic_directory, write_json
from optgait.iterates import CheckedIterates
from optgait.nlp.build import Nlp, build_nlp
from optgait.nlp.result import SolverCache, SolverResult
from optgait.nlp.solve import solve
from optgait.problem import GaitProblem
from optgait.solution import Solution, from_result
from optgait.timing import report_section as timing_section

if TYPE_CHECKING:
    from optgait.correct import Correction
    from optgait.figure_workers import FigureWorkers
    from optgait.wholebody.base import WholeBodyModel
    from optgait.wholebody.verify import Verification


@dataclass(frozen=True)
class Outcome:
    """Everything one solve produced."""

    problem: GaitProblem
    nlp: Nlp
    result: SolverResult
    solution: Solution
    check: CheckReport
    verification: Verification | None = None
    """The whole-body verdict (``run(..., verify=True)`` on a solved gait with a model)."""
    correction: Correction | None = None
    """The whole-body correction loop's record (:mod:`optgait.correct`), with the verdict."""
    not_verified_because: str = ""
    """Why no whole-body verification ran (set by :func:`run`; empty when it ran)."""
    warm_start_from: str = ""
    """The solution the solve started from (``optgait solve --warm-start``), or "" for the
    problem's own guess (``solver.warm_start``)."""

    @property
    def status(self) -> str:
        """``solved``, ``infeasible`` or ``failed``.

        ``solved`` needs both the solver's success and the independent check; a solver success
        that the check contradicts is ``failed``.
        """
        if self.result.success and self.check.ok:
            return "solved"
        if self.result.infeasible:
            return "infeasible"
        return "failed"

    def message(self) -> str:
        """One line for people."""
        if self.status == "solved":
            coarse = (f" (after {self.result.coarse_iterations} on a coarse grid)"
                      if self.result.coarse_iterations else "")
            return (f"solved in {self.result.iterations} iterations{coarse}; objective "
                    f"{self.result.objective:.6g}")
        backend = {"ipopt": "Ipopt"}.get(self.result.solver, self.result.solver)
        parts = [f"{backend}: {self.result.return_status}"]
        if self.result.success and not self.check.ok:
            parts.append("the solver reported success but the independent check disagrees")
        parts += [fc.describe() for fc in self.check.violated()]
        return "; ".join(parts)

    def report(self) -> dict[str, Any]:
        """The content of ``report.json``."""
        sol, res, chk = self.solution, self.result, self.check
        problem = self.problem.to_dict()
        robot = problem.get("robot", {})
        if robot.get("urdf"):  # re-loadable from any working directory
            robot["urdf"] = os.path.abspath(robot["urdf"])
        return {
            "status": self.status,
            "verified": None if self.verification is None else bool(self.verification.ok),
            "message": self.message(),
            "solver": {"name": res.solver, "requested": res.requested or res.solver,
                       "fallback": res.fallback, "iterations": res.iterations,
                       "coarse_iterations": res.coarse_iterations,
                       "return_status": res.return_status,
                       "warm_start_from": self.warm_start_from or None,
                       "linearisations": res.linearisations,
                       "attempts": [{"backend": b, "return_status": st, "solve_s": t}
                                    for b, st, t in res.attempts]},
            "timing": {"build_s": self.nlp.build_s + res.setup_s, "solve_s": res.solve_s,
                       "nlp_build_s": self.nlp.build_s, "solver_setup_s": res.setup_s,
                       "verify_s": (sum(self.verification.timing.values())
                                    if self.verification is not None else 0.0),
                       "correction_s": (sum(it.solve_s + it.verify_s for it in
                                            self.correction.iterations[1:])
                                        if self.correction is not None else 0.0)},
            "objective": res.objective if math.isfinite(res.objective) else None,
            "violations": _violations(chk),
            "violated": [fc.describe() for fc in chk.violated()],
            "key_figures": {
                "zmp_min_margin_m": chk.zmp_min_margin,
                "friction_max_usage": chk.friction_max_usage,
                "stability_min_margin_m": chk.stability_min_margin,
                "D_m": sol.D,
                "duration_s": float(sol.t[-1]),
                "distance_m": float(sol.com[-1, 0] - sol.com[0, 0]),
            },
            "grid": {"nodes": len(sol.t), "dt_s": float(np.diff(sol.t[:2])[0]),
                     "uniform": bool(np.allclose(np.diff(sol.t), np.diff(sol.t[:2])[0])),
                     "variables": self.nlp.layout.nw, "constraints": len(self.nlp.lbg)},
            "problem": problem,
            "version": __version__,
            "glossary": GLOSSARY,
            "verification": self.verification_section(),
            "footsteps": footsteps_section(sol, self.problem),
            "step_timing": timing_section(sol, self.problem),
        } | ({"correction": self.correction.to_dict()} if self.correction else {})

    def verification_section(self) -> dict[str, Any]:
        """``report.json``'s ``verification``: whether it ran and, if not, why not."""
        if self.verification is None:
            return {"ran": False, "reason": self.unverified_reason()}
        return {"ran": True, **integral_counts(self.verification.to_dict())}

    def unverified_reason(self) -> str:
        """Why the gait was not verified ("" when the verification ran)."""
        if self.verification is not None:
            return ""
        return (self.not_verified_because
                or _why_not_verified(self.problem, self.status, True) or "not run")

    def summary(self) -> str:
        """A short human summary for the terminal."""
        chk, res = self.check, self.result
        lines = [
            f"{self.problem.name}: {self.status} ({res.return_status}, {res.iterations} "
            f"iterations)",
            f"  solver    {backend_line(res)}",
            f"  grid      {len(self.solution.t)} nodes over {self.solution.t[-1]:.2f} s"
            + (f", started from {self.warm_start_from}" if self.warm_start_from else ""),
            f"  time      build {self.nlp.build_s + res.setup_s:.2f} s, solve "
            f"{res.solve_s:.2f} s",
            f"  objective {res.objective:.6g}",
            f"  margins   (to the physical limits, before safety margins) ZMP "
            f"{number(1e3 * chk.zmp_min_margin, 1, least=0.0, tol=1e3 * TOLERANCE)} mm, "
            f"stability circle "
            f"{number(1e3 * chk.stability_min_margin, 1, least=0.0, tol=1e3 * TOLERANCE)} mm,"
            f" friction usage "
            f"{number(100 * chk.friction_max_usage, 0, most=100.0, tol=100 * TOLERANCE)} %",
        ]
        lines += [f"  violated  {fc.describe()}" for fc in chk.violated()]
        roll = self.problem.gait.heel_toe
        if roll.enabled:
            lines.append(f"  feet      rolling: toe-off {roll.toe_off_angle:g} deg on the toe "
                         f"edge, heel strike {roll.heel_strike_angle:g} deg on the heel edge, "
                         f"heel-off {roll.heel_off(self.problem.gait):.3g} s into each step")
        if self.problem.gait.footsteps.optimise:
            steps = footsteps_section(self.solution, self.problem)
            speed = (f"; average speed {steps['average_speed_m_s']:.3f} m/s (target "
                     f"{self.problem.gait.speed:g})" if self.problem.gait.speed is not None
                     and "average_speed_m_s" in steps else "")
            lines.append("  footsteps chosen lengths "
                         + ", ".join(f"{x:.3f}" for x in steps["step_lengths_m"])
                         + " m, widths " + ", ".join(f"{x:.3f}" for x in steps["step_widths_m"])
                         + " m" + speed)
        if self.problem.gait.timing.optimise:
            timed = timing_section(self.solution, self.problem)
            speed = ""
            if not self.problem.gait.footsteps.optimise and self.problem.gait.speed is not None:
                reached = footsteps_section(self.solution, self.problem)["average_speed_m_s"]
                speed = (f"; average speed {reached:.3f} m/s (target "
                         f"{self.problem.gait.speed:g})" if reached is not None else "")
            lines.append("  timing    chosen step periods "
                         + ", ".join(f"{x:.3f}" for x in timed["step_periods_s"])
                         + " s (double supports "
                         + ", ".join(f"{a:.3f}/{b:.3f}" for a, b in
                                     zip(timed["takeoff_s"], timed["landing_s"], strict=True))
                         + f" s), total {timed['total_time_s']:.3f} s"
                         + (f", {self.result.linearisations} linearisations"
                            if self.result.linearisations > 1 else "") + speed)
        if self.verification is not None:
            lines.append(self.verification.summary())
        else:
            lines.append(f"  whole body not verified, verification not run: "
                         f"{self.unverified_reason()}")
        if self.correction is not None:
            lines.append(self.correction.summary())
        return "\n".join(lines)


GLOSSARY: dict[str, str] = {
    "verified": "the whole-body verdict: true (verified), false (not verified; exit code 1) "
                "or null (not run: no robot.model, --no-verify, or the gait was not solved)",
    "verification.ran": "whether the whole-body verification ran; when false, "
                        "verification.reason says why (no robot.model, --no-verify, the gait "
                        "was not solved) and the exit code is that of the solve alone",
    "violations.<family>.slack": "distance inside the constraint as the NLP poses it, "
                                 "safety margins included, in that family's unit; negative "
                                 "means violated by that much ('margin' is the same number, "
                                 "kept for older readers)",
    "solver.name": "the backend that produced the result (ipopt, banded or fatrop); "
                   "solver.requested is what the problem asked for (auto: banded, with "
                   "Ipopt where banded does not apply or its result is in doubt), "
                   "solver.fallback why auto handed over to Ipopt (null: it did not)",
    "timing.write_s": "time to write the figures, solution.npz, wholebody.npz and the URDF "
                      "(optgait solve has the figures drawn by other processes meanwhile; "
                      "this report takes milliseconds more) [s]",
    "solver.coarse_iterations": "banded backend: iterations of the solve on the coarse grid "
                                "(solver.coarse_dt) that started this one, not counted in "
                                "solver.iterations; its time is in timing.solve_s",
    "key_figures.distance_m": "how far the CoM moves forward (x) from the first node to the "
                              "last [m]",
    "key_figures.*_margin_m": "distance to the physical limit (the sole's support polygon, "
                              "the stability annulus), before the safety margins are taken "
                              "off [m]",
    "correction": "the whole-body correction loop ([wholebody]): one entry per solve in "
                  "'iterations' (0: the uncorrected plan); the returned plan is 'chosen'; "
                  "'violated' names each whole-body check still failing and when",
    "step_timing": "each step's period, takeoff and landing double supports and single "
                   "support [s] (the chosen ones with gait.timing.optimise, with their bounds; "
                   "else the problem's), the phase durations and the total time",
    "grid.uniform": "whether the nodes are evenly spaced (false with free timing: each phase "
                    "has its own step, its duration over its node count; grid.dt_s is then the "
                    "first one)",
    "solver.linearisations": "free timing: Ipopt solves of the vertical spline's fixed-point "
                             "iteration (their iterations summed in solver.iterations); 1 "
                             "otherwise",
}
"""What the easily confused keys of ``report.json`` mean (written into the report)."""


def _violations(chk: CheckReport) -> dict[str, Any]:
    """``chk.to_dict()`` with a single unit per check and the slack named as such."""
    table: dict[str, Any] = {}
    for name, fc in chk.families.items():
        entry = fc.to_dict()
        entry["unit"] = fc.worst_unit
        entry["slack"] = fc.margin
        table[name] = entry
    return table


def backend_line(res: SolverResult) -> str:
    """'banded (auto)' or 'ipopt (auto: banded ended with ...)' for the summary."""
    requested = res.requested or res.solver
    if requested == res.solver:
        return res.solver
    if res.fallback is None:
        return f"{res.solver} ({requested})"
    return f"{res.solver} ({requested}: {res.fallback})"


def integral_counts(section: dict[str, Any]) -> dict[str, Any]:
    """Sample counts (``*_samples``) as integers, not as floats."""
    checks = section.get("checks")
    if isinstance(checks, dict):
        section["checks"] = {k: int(v) if k.endswith("_samples") and isinstance(v, float)
                             and float(v).is_integer() else v for k, v in checks.items()}
    return section


def run(problem: GaitProblem, cache: SolverCache | None = None,
        warm: np.ndarray | None = None, verify: bool = False,
        model: WholeBodyModel | None = None) -> Outcome:
    """Build, solve and check ``problem``.

    With ``verify``, a solved gait whose problem names a whole-body model (``robot.model``)
    is also verified with it and corrected until the whole-body ZMP meets the plan
    (:func:`optgait.correct.correct`, ``[wholebody]``); ``model`` is that model when the
    caller has loaded it already (default: loaded from the problem).
    """
    nlp = build_nlp(problem, warm=warm)
    checked = CheckedIterates(problem, lambda res: from_result(nlp, res))
    # auto hands a banded success to Ipopt when the independent check contradicts it
    result = solve(nlp, cache, accept=checked.accept)
    solution, report = checked.of(result)
    outcome = Outcome(problem, nlp, result, solution, report)
    if verify and outcome.status == "solved" and problem.robot.model.value != "none":
        from optgait.correct import correct
        from optgait.wholebody.models import model_for

        done = correct(nlp, result, solution, cache, model or model_for(problem), chk=report)
        outcome = Outcome(problem, done.nlp, done.result, done.solution, done.check,
                          done.verification, done.correction)
    else:
        outcome = dataclasses.replace(outcome, not_verified_because=_why_not_verified(
            problem, outcome.status, verify))
    return outcome


def _why_not_verified(problem: GaitProblem, status: str, verify: bool) -> str:
    """Why :func:`run` does not verify the gait, or "" when it does."""
    if problem.robot.model.value == "none":
        return "no whole-body model named (robot.model = 'none')"
    if not verify:
        return "not requested (run(..., verify=False))"
    if status != "solved":
        return f"the gait was not solved ({status})"
    return ""


def write_outcome(outcome: Outcome, out_dir: str | Path, overwrite: bool = False,
                  figures: bool = True, animate: bool = False,
                  workers: FigureWorkers | None = None) -> Path:
    """Write ``solution.npz``, ``report.json`` and figures atomically into ``out_dir``.

    A verified outcome also writes ``wholebody.npz``, the model's URDF and the whole-body
    figures (``figures/wholebody/``), and with ``animate`` its 3-D replay and GIF
    (``animation.html``, ``animation.gif``: :mod:`optgait.viz`). ``workers`` draw the
    figures while the arrays are written (default: drawn here, one after the other).
    """
    out_dir = Path(out_dir)
    with atomic_directory(out_dir, overwrite) as tmp:
        start = time.perf_counter()
        ver = outcome.verification
        arrays = None if ver is None else ver.arrays()
        jobs = figure_jobs(outcome.solution, arrays, tmp / "figures") if figures else []
        if workers is not None and jobs:  # drawn while the arrays are written
            workers.submit(jobs, outcome.solution, arrays)
        outcome.solution.save(tmp / "solution.npz")
        report = outcome.report()
        if ver is not None:
            from optgait.wholebody.verify import save_verification

            report["verification"] = {"ran": True, **integral_counts(
                save_verification(ver, tmp, figures=False))}
        if jobs:
            paths = (workers.results() if workers is not None else
                     [draw(job, outcome.solution, arrays) for job in jobs])
            drawn = {job.name: path.relative_to(tmp).as_posix()
                     for job, path in zip(jobs, paths, strict=True)}
            report["figures"] = {job.name: drawn[job.name] for job in jobs
                                 if job.family == "gait"}
            if ver is not None:
                report["verification"]["figures"] = {job.name: drawn[job.name] for job in jobs
                                                     if job.family == "wholebody"}
        report["timing"]["write_s"] = time.perf_counter() - start
        write_json(tmp / "report.json", report)
        if animate and outcome.verification is not None:
            from optgait.viz.animate import write_animations

            write_animations(tmp)  # reads the files above, as optgait animate DIR does
    return out_dir
