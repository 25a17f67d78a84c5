"""Side by side: optgait's NLP against the planners a user would otherwise pick (issue 6).

On the same walks, in one process, each planner makes a CoM trajectory on the problem's grid:

* ``banded``: optgait's gait NLP solved by its banded interior point
  (``solver.name = "banded"``, ``optgait.nlp.banded``; build, set-up, solve and check, cold
  start, the node functions' compiled library from the disk cache, as in any run after the
  first on a machine), the reference of the ratio column;
* ``nlp``: the same NLP with Ipopt (the default backend); left out of the 1 ms case, where
  one Ipopt solve takes minutes (``benchmarks/nlp_scaling.py`` times it);
* ``preview``: Kajita's ZMP preview control of the cart-table model
  (``optgait.patterns.preview``; gains and run; Qe = 1, R = 1e-6, 1.6 s preview) on the ZMP
  reference the NLP tracks, at the problem's standing CoM height, starting at rest;
* ``fft``: seed 002's balance-weight planning by FFT (``optgait.patterns.fft_trunk``; the
  walk's set-up and the iteration, 1,000 harmonics, to 0.1 mm), seed 002 only: its CoM is the
  nine point masses' CoM;
* ``drake``: Drake's ``ZmpPlanner`` (closed-form LIPM, Tedrake et al. 2015; weights Qy = I,
  R = 1e-4 I, see ``DRAKE_R``) on the same reference as preview control, the ZMP held linear
  between the nodes, its CoM sampled on the grid. It needs pydrake (``pip install -e
  '.[bench]'``, the ``drake`` PyPI package); without it the row is skipped and the output
  says so.

Every CoM becomes a ``Solution`` with ``optgait.solution.from_trajectory`` (the problem's
footholds and contacts, point-mass ZMP) and is judged by optgait's own ``check`` and
whole-body ``verify``, exactly as the NLP's. The closed-form planners keep the CoM height
constant and enforce neither the stability circle nor the friction cone nor the ZMP margin;
the WAP-2 cases (a lower CoM, a low friction coefficient) show where that matters.

Wall times are medians of ``--repeats`` runs in this one process, the planners of a case taking
turns (round-robin), after one warm-up run of each, whose time is recorded too (``first_s``:
a process's first solve also imports and loads what later ones reuse); quality from the
last run.

    python benchmarks/compare_planners.py            # the cases below, full grids
    python benchmarks/compare_planners.py --smoke    # coarse grids, one run each (seconds)
    python benchmarks/compare_planners.py --set constraints.friction.mu=0.3 --cases wap2
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
from _common import machine, run_times

from optgait.check import check
from optgait.patterns.reference import zmp_reference
from optgait.pipeline import run
from optgait.problem import GaitProblem, SolverName, load_problem, parse_override
from optgait.schedule import build_schedule
from optgait.solution import Solution, from_trajectory

ROOT = Path(__file__).resolve().parent.parent
PROBLEMS = ROOT / "problems"
RESULTS = ROOT / "benchmarks" / "results"
PLANNERS = ("banded", "nlp", "preview", "fft", "drake")
REFERENCE = "banded"
"""The planner of the ratio column: optgait's fastest NLP path."""
FFT_HARMONICS = 1000
DRAKE_R = 1e-4
"""Drake's weight R on the CoM acceleration (Qy = I on the ZMP error). Its default, 0.1,
leaves the ZMP 44 mm outside the support polygon on the WAP-2 walk; 1e-4 tracks to 0.5 mm."""
PAD_S = 1.6
"""Rest before and after the closed-form planners' reference: the preview horizon [s]."""
FFT_TOLERANCE = 1e-4
"""The FFT iteration's stopping tolerance on the multi-mass ZMP error [m]."""
DRAKE_MISSING = ("Drake's ZmpPlanner skipped: pydrake is not importable (install the optional "
                 "extra: pip install -e '.[bench]', the drake package from PyPI)")


@dataclass(frozen=True)
class Case:
    """One walk of the comparison."""

    name: str
    """Short name (table rows, ``--cases``)."""
    problem: str
    """Problem file name in ``problems/``."""
    overrides: dict[str, Any]
    """``--set``-style overrides of the problem [SI]."""
    planners: tuple[str, ...]
    """Planners run on it."""
    what: str
    """One line for the table."""
    smoke_dt: float = 0.05
    """Grid step of the smoke mode [s]."""


CASES = (
    Case("seed002_10ms", "seed002_biped14_walk.toml", {"discretisation.dt": 0.01}, PLANNERS,
         "seed 002 16 s walk, 10 ms"),
    Case("seed002_1ms", "seed002_biped14_walk.toml", {"discretisation.dt": 0.001},
         ("banded", "preview", "fft", "drake"), "seed 002 16 s walk, 1 ms", smoke_dt=0.025),
    Case("seed001", "seed001_human_like.toml", {}, ("banded", "nlp", "preview", "drake"),
         "seed 001 human-like periodic walk, 10 ms"),
    # The swing-reach rows are off here: with them the NLP refuses the walk (no plan keeps
    # the swing leg in reach at this height), and the case compares the stance legs.
    Case("wap2_high_com", "seed000_wap2_exo.toml",
         {"robot.com_height": 0.88, "constraints.swing_reach.enabled": False},
         ("banded", "nlp", "preview", "drake"), "WAP-2 exoskeleton walk, CoM raised from 0.8035 to "
         "0.88 m, swing reach off: at constant height the stance legs leave the stability "
         "circle (the whole-body model's flat-footed swing leg reaches no sample at this "
         "height, for any planner: only the point-mass checks tell them apart)",
         smoke_dt=0.02),
    Case("wap2_low_mu", "seed000_wap2_exo.toml", {"constraints.friction.mu": 0.08},
         ("banded", "nlp", "preview", "drake"), "WAP-2 exoskeleton walk, mu = 0.08 instead of "
         "0.6 (the whole-body split gives the unloading foot of each double support more than "
         "0.2 F_n tangentially, for any planner: only the point-mass friction tells them "
         "apart)",
         smoke_dt=0.02),
)


@dataclass
class Row:
    """One planner on one case: its time and the checks of its CoM."""

    planner: str
    time_s: float
    status: str
    metrics: dict[str, float] = field(default_factory=dict)
    detail: str = ""
    violated: list[str] = field(default_factory=list)
    """The problem's constraint families that optgait's check finds violated."""
    times_s: list[float] = field(default_factory=list)
    """Every timed run, in order (the median is ``time_s``)."""
    first_s: float = math.nan
    """The warm-up run before them (NaN without one)."""


def drake_planner() -> Any | None:
    """pydrake's ZmpPlanner class, or None when pydrake is not importable."""
    try:
        from pydrake.planning import ZmpPlanner
    except ImportError:
        try:  # older Drake releases kept it with the controllers
            from pydrake.systems.controllers import ZmpPlanner  # type: ignore[no-redef]
        except ImportError:
            return None
    return ZmpPlanner


# --------------------------------------------------------------------------------------
# The planners: each returns (Solution, status, detail)


def constant_height(problem: GaitProblem, xy: np.ndarray, vel: np.ndarray, acc: np.ndarray,
                    jerk: np.ndarray | None) -> Solution:
    """A solution from a horizontal CoM at the problem's standing CoM height."""
    n = len(xy)
    z = np.full((n, 1), problem.robot.com_height)
    zero = np.zeros((n, 1))
    return from_trajectory(problem, np.hstack([xy, z]), np.hstack([vel, zero]),
                           np.hstack([acc, zero]),
                           None if jerk is None else np.hstack([jerk, zero]))


def plan_nlp(problem: GaitProblem, solver: SolverName = SolverName.IPOPT) -> tuple[
        Solution, str, str]:
    """optgait's NLP with one backend, cold start (a fresh solver cache)."""
    outcome = run(replace(problem, solver=replace(problem.solver, name=solver)))
    return (outcome.solution, outcome.status,
            f"{outcome.result.iterations} {solver.value} iterations "
            f"({outcome.result.return_status}), objective {outcome.result.objective:.9g}")


def padded_reference(problem: GaitProblem) -> tuple[np.ndarray, np.ndarray, int]:
    """The NLP's ZMP reference with PAD_S of rest before and after, its times, the offset.

    Both closed-form planners start at rest; the reference of a walk moves from its first
    node on (the standing start shifts the ZMP towards the first stance foot), so without a
    lead-in their CoM would have to jump. This is how they are used: the pattern starts
    with the robot standing still.
    """
    schedule = build_schedule(problem)
    ref = zmp_reference(problem, schedule)
    h = schedule.h
    pad = round(PAD_S / h)
    padded = np.vstack([np.repeat(ref[:1], pad, axis=0), ref, np.repeat(ref[-1:], pad, axis=0)])
    t = (np.arange(len(padded)) - pad) * h
    return t, padded, pad


def plan_preview(problem: GaitProblem) -> tuple[Solution, str, str]:
    """Kajita preview control on the NLP's ZMP reference (with a lead-in at rest)."""
    from optgait.patterns.preview import preview_control, preview_gains

    _, ref, pad = padded_reference(problem)
    n = len(ref) - 2 * pad
    gains = preview_gains(problem.discretisation.dt, problem.robot.com_height,
                          problem.environment.gravity)
    res = preview_control(ref, gains)
    part = slice(pad, pad + n)
    return (constant_height(problem, res.com[part], res.com_vel[part], res.com_acc[part],
                            res.com_jerk[part]), "planned", f"preview {gains.preview_time:g} s")


def plan_drake(problem: GaitProblem, planner_class: Any) -> tuple[Solution, str, str]:
    """Drake's ZmpPlanner on the NLP's ZMP reference (first-order hold, lead-in at rest)."""
    from pydrake.trajectories import PiecewisePolynomial

    t, ref, pad = padded_reference(problem)
    zmp_d = PiecewisePolynomial.FirstOrderHold(t, ref.T)
    planner = planner_class()
    x0 = np.array([ref[0, 0], ref[0, 1], 0.0, 0.0])
    planner.Plan(zmp_d, x0, problem.robot.com_height, problem.environment.gravity, np.eye(2),
                 DRAKE_R * np.eye(2))
    com_traj = planner.get_nominal_com()
    vel_traj = planner.get_nominal_comd()
    acc_traj = planner.get_nominal_comdd()
    grid = t[pad:len(t) - pad]
    xy = np.array([com_traj.value(tk).ravel() for tk in grid])
    vel = np.array([vel_traj.value(tk).ravel() for tk in grid])
    acc = np.array([acc_traj.value(tk).ravel() for tk in grid])
    return constant_height(problem, xy, vel, acc, None), "planned", f"Qy = I, R = {DRAKE_R:g} I"


def plan_fft(problem: GaitProblem) -> tuple[Solution, str, str]:
    """Seed 002's FFT balance-weight planning; the CoM of its nine point masses."""
    from optgait.patterns.fft_trunk import plan_trunk, seed002_walk

    h = problem.discretisation.dt
    walk = seed002_walk(problem, dt=h)
    harmonics = min(FFT_HARMONICS, len(walk.t) // 2)  # a coarse (smoke) grid holds fewer
    plan = plan_trunk(walk, n_harmonics=harmonics, tolerance=FFT_TOLERANCE,
                      gravity=problem.environment.gravity)
    masses = walk.layout.masses()
    com = np.einsum("i,nij->nj", masses, plan.positions) / masses.sum()
    acc = np.einsum("i,nij->nj", masses, plan.accelerations) / masses.sum()
    # The walk is one period of N samples; the next period starts shifted by the advance.
    shift = np.array([walk.advance, 0.0, 0.0])
    ext = np.vstack([com[-1:] - shift, com, com[:1] + shift])
    vel = (ext[2:] - ext[:-2]) / (2.0 * h)
    com = np.vstack([com, com[:1] + shift])
    vel = np.vstack([vel, vel[:1]])
    acc = np.vstack([acc, acc[:1]])
    status = "planned" if plan.converged else "not converged"
    return (from_trajectory(problem, com, vel, acc), status,
            f"{harmonics} harmonics, {plan.iterations} solves, ZMP error "
            f"{1e3 * plan.max_error[-1]:.3f} mm")


# --------------------------------------------------------------------------------------
# Quality


def quality(problem: GaitProblem, solution: Solution) -> tuple[dict[str, float], list[str]]:
    """optgait's check and whole-body verification of one planner's CoM.

    Returns the numbers and the names of the constraint families the check finds violated.
    """
    from optgait.wholebody.verify import verify

    chk = check(solution, problem)
    ver = verify(problem, solution)
    c = ver.checks
    names = ver.torque_names()
    ankle = [i for i, name in enumerate(names) if "ankle" in name]
    torques = np.abs(ver.tau[:, 6:])
    jerk = np.linalg.norm(solution.com_jerk[:-1], axis=1)
    family = chk.families
    return {
        "zmp_margin_point_mass_m": chk.zmp_min_margin,
        "zmp_outside_point_mass_m": max(0.0, -chk.zmp_min_margin),
        "zmp_margin_wholebody_m": c["zmp_margin_min_m"],
        "zmp_outside_wholebody_m": max(0.0, -c["zmp_margin_min_m"]),
        "zmp_distance_wholebody_m": c["zmp_distance_max_m"],
        "friction_usage_point_mass": chk.friction_max_usage,
        "friction_usage_wholebody": c["friction_usage_max"],
        "stability_margin_m": chk.stability_min_margin,
        "stability_violation_m": family["stability_circle"].violation,
        "sole_force_min_N": c["sole_normal_force_min_N"],
        "ankle_torque_max_Nm": float(torques[:, ankle].max()) if ankle else math.nan,
        "torque_max_Nm": c["torque_max_Nm"],
        "jerk_rms_m_per_s3": float(np.sqrt(np.mean(jerk**2))),
        "ik_failed_samples": c["ik_failed_samples"],
        "verified": float(ver.ok),
        "check_ok": float(chk.ok),
        "families_violated": float(len(chk.violated())),
    }, [fc.name for fc in chk.violated()]


def run_case(case: Case, problem: GaitProblem, repeats: int, drake: Any | None,
             planners: tuple[str, ...], warm_up: bool = True) -> list[Row]:
    """Time every planner on ``problem`` and judge its CoM."""
    makers: dict[str, Callable[[], tuple[Solution, str, str]]] = {
        "nlp": lambda: plan_nlp(problem),
        "banded": lambda: plan_nlp(problem, SolverName.BANDED),
        "preview": lambda: plan_preview(problem),
        "fft": lambda: plan_fft(problem)}
    if drake is not None:
        makers["drake"] = lambda: plan_drake(problem, drake)
    names = [name for name in planners if name in makers]
    times: dict[str, list[float]] = {name: [] for name in names}
    first: dict[str, float] = dict.fromkeys(names, math.nan)
    last: dict[str, tuple[Solution, str, str]] = {}
    if warm_up:
        for name in names:
            (first[name],), last[name] = run_times(makers[name], 1)
    # Round-robin, so that the shared machine's drifts reach every planner alike (the
    # ratios are the point).
    for _ in range(repeats):
        for name in names:
            (seconds,), last[name] = run_times(makers[name], 1)
            times[name].append(seconds)
    rows = []
    for name in names:
        solution, status, detail = last[name]
        seconds = statistics.median(times[name])
        row = Row(name, seconds, status, detail=detail, times_s=times[name],
                  first_s=first[name])
        try:
            row.metrics, row.violated = quality(problem, solution)
        except ValueError as exc:  # e.g. a CoM that falls faster than gravity
            row.status, row.detail = "not judged", str(exc)
        rows.append(row)
        print(f"  {case.name:14s} {name:8s} {seconds:9.4f} s  {status}  {detail}", flush=True)
    return rows


# --------------------------------------------------------------------------------------
# Output

COLUMNS = (
    ("time [s]", "time_s", "{:.4g}", 1.0),
    ("/ banded NLP", "ratio", "{:.3g}", 1.0),
    ("ZMP out, point mass [mm]", "zmp_outside_point_mass_m", "{:.1f}", 1e3),
    ("ZMP out, whole body [mm]", "zmp_outside_wholebody_m", "{:.1f}", 1e3),
    ("friction usage, point mass", "friction_usage_point_mass", "{:.2f}", 1.0),
    ("friction usage, whole body", "friction_usage_wholebody", "{:.2f}", 1.0),
    ("stability margin [mm]", "stability_margin_m", "{:.1f}", 1e3),
    ("sole force min [N]", "sole_force_min_N", "{:.1f}", 1.0),
    ("ankle torque max [N m]", "ankle_torque_max_Nm", "{:.1f}", 1.0),
    ("jerk RMS [m/s^3]", "jerk_rms_m_per_s3", "{:.3g}", 1.0),
    ("IK samples not reached", "ik_failed_samples", "{:.0f}", 1.0),
    ("constraints violated", "violated", "{}", 1.0),
    ("whole body", "verdict", "{}", 1.0),
)


def cell(row: dict[str, Any], key: str, fmt: str, scale: float) -> str:
    """One table cell of a result row."""
    if key == "verdict":
        if not row["metrics"]:
            return row["status"]
        return "verified" if row["metrics"]["verified"] else "**not verified**"
    if key == "violated":
        return ", ".join(row.get("violated", [])) or "none"
    value = row.get(key, row["metrics"].get(key))
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return ""
    return fmt.format(value * scale)


def markdown(data: dict[str, Any]) -> str:
    """The comparison table (Markdown) of a results dictionary."""
    head = ["case", "planner", *[c[0] for c in COLUMNS]]
    lines = ["| " + " | ".join(head) + " |", "| --- | --- |" + " ---: |" * (len(COLUMNS) - 2)
             + " --- | --- |"]
    for case in data["cases"]:
        for r in case["rows"]:
            cells = [f"{case['name']} ({case['nodes']:,} nodes)", r["planner"],
                     *[cell(r, key, fmt, scale) for _, key, fmt, scale in COLUMNS]]
            lines.append("| " + " | ".join(cells) + " |")
    notes = [f"- {case['name']}: {case['what']}." for case in data["cases"]]
    notes += [f"- {note}" for note in data.get("notes", [])]
    return "\n".join([*lines, "", *notes])


def figure(data: dict[str, Any], path: Path) -> None:
    """Bar charts of time ratio and the key quality numbers, one group per case."""
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    panels = (("ratio", "wall time / banded NLP's", 1.0, "log"),
              ("zmp_margin_wholebody_m", "whole-body ZMP margin [mm]", 1e3, "symlog"),
              ("friction_usage_point_mass", "friction usage |F_t| / (mu F_n), point mass",
               1.0, "linear"),
              ("stability_margin_m", "stability-circle margin [mm]", 1e3, "linear"))
    colours = {"banded": "tab:purple", "nlp": "tab:blue", "preview": "tab:orange",
               "fft": "tab:green", "drake": "tab:red"}
    fig = Figure(figsize=(12, 7.5))
    axes = fig.subplots(2, 2).ravel()
    cases = data["cases"]
    width = 0.8 / len(PLANNERS)
    for ax, (key, label, scale, yscale) in zip(axes, panels, strict=True):
        for j, planner in enumerate(PLANNERS):
            xs, ys = [], []
            for i, case in enumerate(cases):
                for r in case["rows"]:
                    value = r.get(key, r["metrics"].get(key))
                    if r["planner"] == planner and value is not None and math.isfinite(value):
                        xs.append(i + (j - 2.0) * width)
                        ys.append(value * scale)
            if xs:
                ax.bar(xs, ys, width, color=colours[planner], label=planner)
        if yscale == "symlog":
            ax.set_yscale("symlog", linthresh=10.0)
        else:
            ax.set_yscale(yscale)
        if yscale != "log":
            ax.axhline(1.0 if key.startswith("friction") else 0.0, color="k", lw=0.8,
                       ls="--")
        ax.set_xticks(range(len(cases)), [c["name"] for c in cases], rotation=20, fontsize=8)
        ax.set_ylabel(label)
        ax.grid(axis="y", alpha=0.3)
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="upper center", ncol=len(labels),
               bbox_to_anchor=(0.5, 0.95))
    fig.suptitle("Planners side by side, judged by optgait's check and whole-body verification"
                 f" ({data['date']}{', smoke' if data['smoke'] else ''})")
    fig.tight_layout(rect=(0.0, 0.0, 1.0, 0.92))
    fig.savefig(path, dpi=110)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--smoke", action="store_true",
                        help="coarse grids, one run each (seconds)")
    parser.add_argument("--repeats", type=int, default=5,
                        help="timed runs per planner, after one warm-up run")
    parser.add_argument("--cases", nargs="+", metavar="PREFIX",
                        help="only the cases whose names start with one of these")
    parser.add_argument("--set", dest="overrides", action="append", default=[],
                        metavar="FIELD=VALUE", help="override a problem field in every case")
    parser.add_argument("--out", type=Path, default=RESULTS,
                        help="directory of compare_planners.{md,json,png}")
    args = parser.parse_args(argv)
    repeats = 1 if args.smoke else args.repeats
    extra: dict[str, Any] = dict(parse_override(text) for text in args.overrides)
    drake = drake_planner()
    notes = []
    if drake is None:
        notes.append(DRAKE_MISSING)
        print(DRAKE_MISSING)
    selected = [c for c in CASES if not args.cases
                or any(c.name.startswith(prefix) for prefix in args.cases)]
    if not selected:
        print(f"no case matches {args.cases}; cases: {', '.join(c.name for c in CASES)}",
              file=sys.stderr)
        return 2
    cases = []
    for case in selected:
        overrides = {**case.overrides, **extra}
        if args.smoke:
            overrides["discretisation.dt"] = case.smoke_dt
        problem = load_problem(PROBLEMS / case.problem, overrides)
        rows = run_case(case, problem, repeats, drake, case.planners, warm_up=not args.smoke)
        nlp = next((r.time_s for r in rows if r.planner == REFERENCE), math.nan)
        cases.append({
            "name": case.name, "what": case.what, "problem": case.problem,
            "overrides": overrides, "dt_s": problem.discretisation.dt,
            "nodes": build_schedule(problem).n,
            "rows": [{"planner": r.planner, "time_s": r.time_s, "ratio": r.time_s / nlp,
                      "times_s": r.times_s,
                      "first_s": None if math.isnan(r.first_s) else r.first_s,
                      "status": r.status,
                      "detail": r.detail,
                      "metrics": r.metrics, "violated": r.violated}
                     for r in rows]})
    turns = "" if args.smoke else ", the planners of a case in turn, after a warm-up run of each"
    notes += ["Times are wall-clock medians of "
              f"{repeats} run(s) in one process{turns}; "
              "'/ banded NLP' is the ratio to optgait's NLP "
              "with its banded backend on the same case (build, set-up and solve, check; cold "
              "start; 'nlp' is the same NLP with Ipopt). The banded backend keeps its node "
              "functions per process (optgait.nlp.banded.FORMS_KEPT), which the warm-up run "
              "creates; every run's time, the warm-up's too, is in compare_planners.json "
              "('times_s', 'first_s').",
              "ZMP out: largest distance outside the support polygon (0: inside); friction "
              "usage, sole force and ankle torque from the whole-body verification; "
              "stability margin: smallest distance of a stance hip inside its stability "
              "circle (negative: outside). Where the whole-body IK cannot reach a sample, the "
              "joint trajectory jumps there and the whole-body forces at it are meaningless.",
              "preview and drake plan at the constant standing CoM height and start at rest; "
              "fft's CoM is that of seed 002's nine point masses; the legs of every row are "
              "the problem's schedule.",
              "Constraints violated: the families of optgait's check; integrator and "
              "com_height are the NLP's own transcription (jerk held per node) and height "
              "sinusoid, which a planner with another model misses by construction, and "
              "boundary its rest-to-rest or periodic ends."]
    data = {"machine": machine(), "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
            "smoke": args.smoke, "repeats": repeats, "drake": drake is not None,
            "cases": cases, "notes": notes}
    table = markdown(data)
    print(table)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "compare_planners.md").write_text(table + "\n", encoding="utf-8")
    (args.out / "compare_planners.json").write_text(json.dumps(data, indent=2) + "\n",
                                                    encoding="utf-8")
    figure(data, args.out / "compare_planners.png")
    print(f"written {args.out / 'compare_planners.md'}, .json and .png")
    return 0


if __name__ == "__main__":
    sys.exit(main())
