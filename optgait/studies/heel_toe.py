"""Seed 001's flat-versus-human-like comparison: the longest step each foot can walk.

Seed 001 (section IV.2, Figs. 12 and 13) reports that with the step period held at 2 s,
flat-footed walking fails as the step grows from 0.3 m to 0.4 m while its heel-to-toe
walking still walks 0.4 m, and that rolling the feet lowers the ankle torque. Here each step
length of the section IV walk is planned twice, with flat feet and with rolling feet
(``gait.heel_toe``), every other setting equal, and each plan goes through optgait's whole
pipeline: the NLP, the independent check, the whole-body correction loop and the whole-body
verification (:func:`optgait.pipeline.run` with ``verify=True``). A step "walks" when its
plan is verified. Plain data: the figures are in :mod:`optgait.plot.seed001`.
"""

from __future__ import annotations

import time
from collections.abc import Iterable, Sequence
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from optgait.problem import GaitProblem

FEET = ("flat", "rolling")
"""The two walks compared: flat feet, and heel strike and toe-off (``gait.heel_toe``)."""


@dataclass(frozen=True)
class WalkResult:
    """One planned and verified walk of the comparison."""

    step_length: float
    """gait.step_length [m]."""
    feet: str
    """``flat`` or ``rolling``."""
    status: str
    """The NLP's outcome: ``solved``, ``infeasible`` or ``failed``."""
    verdict: str
    """``verified``, ``not verified``, or ``not run`` (no solved plan)."""
    reason: str
    """Why it is not verified (the NLP's outcome, or the whole body's first reason, the
    IK's failure to reach first when there is one), else ""."""
    re_solves: int
    """Re-solves of the whole-body correction loop."""
    ankle_pitch_peak_Nm: float
    """Largest |ankle pitch torque| of either ankle over the walk [N m] (NaN unless
    verified: the torques of a motion the model cannot follow mean nothing)."""
    ankle_pitch_rms_Nm: float
    """Root mean square of the ankle pitch torques over the walk and both sides [N m]."""
    knee_peak_Nm: float
    """Largest |knee torque| [N m]."""
    seconds: float
    """Wall time of the plan, correction and verification [s]."""

    @property
    def walks(self) -> bool:
        """Planned and verified by the whole-body model."""
        return self.verdict == "verified"


def walk(problem: GaitProblem, step_length: float, feet: str) -> WalkResult:
    """Plan, correct and verify ``problem`` at ``step_length`` [m] with ``feet``."""
    from optgait import pipeline

    if feet not in FEET:
        raise ValueError(f"feet must be one of {FEET}, got {feet!r}")
    variant = problem.replace({"gait.step_length": step_length,
                               "gait.heel_toe.enabled": feet == "rolling"})
    start = time.perf_counter()
    outcome = pipeline.run(variant, verify=True)
    seconds = time.perf_counter() - start
    ver = outcome.verification
    nan = float("nan")
    if ver is None:
        reason = outcome.message() if outcome.status != "solved" else outcome.not_verified_because
        return WalkResult(step_length, feet, outcome.status, "not run", reason, 0, nan, nan,
                          nan, seconds)
    re_solves = len(outcome.correction.iterations) - 1 if outcome.correction else 0
    if not ver.ok:  # the torques of a motion the model cannot follow mean nothing
        # the legs' reach first: a motion the IK cannot follow explains the other reasons
        reach = [r for r in ver.reasons if "not reached" in r]
        return WalkResult(step_length, feet, outcome.status, ver.verdict,
                          (reach or ver.reasons)[0], re_solves, nan, nan, nan, seconds)
    ankle = ver.torques("left_ankle_pitch", "right_ankle_pitch")
    knee = ver.torques("left_knee", "right_knee")
    return WalkResult(step_length, feet, outcome.status, ver.verdict, "", re_solves,
                      float(np.abs(ankle).max()), float(np.sqrt(np.mean(ankle**2))),
                      float(np.abs(knee).max()), seconds)


def compare(problem: GaitProblem, step_lengths: Iterable[float],
            feet: Sequence[str] = FEET) -> list[WalkResult]:
    """:func:`walk` for every step length and both kinds of feet, in that order."""
    return [walk(problem, float(length), kind) for length in step_lengths for kind in feet]


def longest_walked(results: Sequence[WalkResult], feet: str) -> float | None:
    """The longest step length [m] that walks (verified) with ``feet``.

    Every shorter one of the comparison must walk too; None when the shortest does not.
    """
    best = None
    for r in sorted((r for r in results if r.feet == feet), key=lambda r: r.step_length):
        if not r.walks:
            break
        best = r.step_length
    return best


def table(results: Sequence[WalkResult]) -> str:
    """A Markdown table of the comparison, one row per step length."""
    lengths = sorted({r.step_length for r in results})
    by = {(r.step_length, r.feet): r for r in results}
    lines = ["| step [m] | flat | rolling | ankle pitch peak flat / rolling [N m] | "
             "ankle pitch RMS flat / rolling [N m] |", "| --- | --- | --- | --- | --- |"]
    for length in lengths:
        pair = (by.get((length, "flat")), by.get((length, "rolling")))
        lines.append(f"| {length:.2f} | {_cell(pair[0])} | {_cell(pair[1])} | "
                     f"{_pair(pair, 'ankle_pitch_peak_Nm')} | "
                     f"{_pair(pair, 'ankle_pitch_rms_Nm')} |")
    return "\n".join(lines)


def _cell(r: WalkResult | None) -> str:
    if r is None:
        return "-"
    if r.verdict == "not run":  # the NLP's own outcome: infeasible or failed
        return f"NLP {r.status}: {r.reason}"
    return r.verdict if r.walks or not r.reason else f"{r.verdict}: {r.reason}"


def _pair(rows: tuple[WalkResult | None, WalkResult | None], attr: str) -> str:
    values = [getattr(r, attr) if r is not None else float("nan") for r in rows]
    return " / ".join("-" if not np.isfinite(v) else f"{v:.1f}" for v in values)


def to_records(results: Sequence[WalkResult]) -> list[dict[str, Any]]:
    """JSON-ready rows (a torque not computed is null)."""
    return [{k: (None if isinstance(v, float) and not np.isfinite(v) else v)
             for k, v in asdict(r).items()} | {"walks": r.walks} for r in results]
