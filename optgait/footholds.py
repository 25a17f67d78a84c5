"""Free footholds, NumPy side: which footholds the NLP chooses and how each node reads them.

With ``[gait.footsteps] optimise = true`` the planar position of every foothold after the
first stance of each foot is a decision variable (a periodic walk keeps its last foothold of
each foot nominal: they repeat the first ones shifted by the walk). The NLP's variables are
the deviations ``delta_j = F_j - N_j`` of the free footholds from the nominal ones of
``[gait]``, so the nominal schedule is the point ``delta = 0`` and every quantity of a node
is its nominal value plus a fixed linear combination of deviations:

- an ankle in contact on foothold j: ``ankle_k = N_j + delta_j``;
- a swinging ankle between footholds j0 and j1: ``ankle_k = nominal_k + (1 - b_k) delta_j0 +
  b_k delta_j1`` with ``b_k`` the swing path's blend at node k (fixed per node: it depends
  on the timing only, and the path is affine in its end points);
- the support-centre ZMP reference: ``ref_k = nominal_k + w_k delta_aL + (1 - w_k) delta_aR``
  with ``w_k`` the load share and ``a`` the foothold each foot's reference is anchored to
  (its last foothold, or its next one before it first lands). The human-like reference is
  translated the same way (the foothold under it carries it along), which is its exact
  recomputation only for translations common to its three footholds.

Each step is bounded relative to the other foot's foothold it is taken from: step length
``F_j,x - F_p,x`` and step width ``+-(F_j,y - F_p,y)`` (left foot to the left). Everything
here depends on the problem and the schedule only; :mod:`optgait.nlp.footholds` builds the
CasADi side from it, and the independent check (:mod:`optgait.check`) recomputes the step
bounds from the saved footholds with :func:`step_slacks`.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from optgait.errors import ProblemError
from optgait.problem import BoundaryKind, GaitProblem, Side, step_width_min
from optgait.schedule import Foothold, Schedule, swing_path
from optgait.timing import saved_durations, step_periods

if TYPE_CHECKING:
    from optgait.solution import Solution

Array = NDArray[np.float64]
IntArray = NDArray[np.int_]
SIDES = (Side.LEFT, Side.RIGHT)


def is_free(problem: GaitProblem) -> bool:
    """The problem's footholds are decision variables."""
    return problem.gait.footsteps.optimise


def _periodic(problem: GaitProblem) -> bool:
    boundary = problem.constraints.boundary
    return boundary.enabled and boundary.kind is BoundaryKind.PERIODIC


def free_count(problem: GaitProblem) -> int:
    """Number of free footholds: every landed one, less the last of each foot if periodic."""
    if not is_free(problem):
        return 0
    n = problem.gait.n_steps
    return n - (min(n, 2) if _periodic(problem) else 0)


@dataclass(frozen=True)
class FootholdPlan:
    """The footholds of a schedule as nominal positions plus deviations (module docstring)."""

    sides: tuple[Side, ...]
    """(S,) side of each foothold, in the order of ``Schedule.footholds``."""
    nominal: Array
    """(S, 2) nominal positions [m]."""
    free: IntArray
    """(S,) index of each foothold's deviation among the free ones, -1 when fixed."""
    previous: IntArray
    """(S,) the other foot's foothold each step is taken from, -1 for the first stances."""
    t_on: Array
    """(S,) time each foothold starts [s]."""
    slots: IntArray
    """(N, 2, 2) per node and side (left, right): the footholds (from, to) its ankle reads;
    in contact (j, -1), swinging (before, after)."""
    weights: Array
    """(N, 2, 2) the weights of ``slots``: (1, 0) in contact, (1 - b, b) swinging."""
    anchors: IntArray
    """(N, 2) the foothold each foot's ZMP reference is anchored to."""

    @property
    def n_free(self) -> int:
        """Number of free footholds (two variables each)."""
        return int(np.sum(self.free >= 0))

    @property
    def steps(self) -> IntArray:
        """Indices of the footholds a step lands on (all but the first stances)."""
        return np.flatnonzero(self.previous >= 0)

    def positions(self, deviation: Array) -> Array:
        """(S, 2) foothold positions for free deviations (n_free, 2) [m]."""
        out = self.nominal.copy()
        mask = self.free >= 0
        out[mask] += np.asarray(deviation, float).reshape(-1, 2)[self.free[mask]]
        return out

    def full_deviation(self, deviation: Array) -> Array:
        """(S, 2) deviations of every foothold (0 for the fixed ones) [m]."""
        return self.positions(deviation) - self.nominal

    def reference(self, nominal_ref: Array, load_left: Array, deviation: Array) -> Array:
        """The ZMP reference (N, 2) of the footholds ``nominal + deviation`` [m]."""
        dev = self.full_deviation(deviation)
        w = np.asarray(load_left, float)[:, None]
        return (nominal_ref + w * dev[self.anchors[:, 0]]
                + (1.0 - w) * dev[self.anchors[:, 1]])

    def ankle_xy(self, nominal_ankle: Array, side: Side, deviation: Array) -> Array:
        """(N, 2) ankle positions on the ground of one foot for ``deviation`` [m]."""
        dev = np.vstack([self.full_deviation(deviation), np.zeros((1, 2))])  # -1: no slot
        i = SIDES.index(side)
        slots, weights = self.slots[:, i], self.weights[:, i]
        return (np.asarray(nominal_ankle, float)[:, :2] + weights[:, :1] * dev[slots[:, 0]]
                + weights[:, 1:] * dev[slots[:, 1]])

    def group_keys(self) -> NDArray[np.int_]:
        """(N, 6) what a node reads: its slots and anchors (runs of equal rows share terms)."""
        return np.column_stack([self.slots.reshape(len(self.slots), -1), self.anchors])


def plan_for(problem: GaitProblem, schedule: Schedule) -> FootholdPlan:
    """The foothold parametrisation of ``problem`` on its (nominal) ``schedule``.

    Raises :class:`~optgait.errors.ProblemError` for step bounds no footholds can meet
    (:func:`check_reachable`), before any solver is asked.
    """
    holds = schedule.footholds
    n_holds = len(holds)
    eps = 1e-9 * max(float(schedule.t[-1]), 1.0)
    t_on = np.array([fh.t_on for fh in holds])
    previous = np.full(n_holds, -1)
    for j, fh in enumerate(holds):
        if fh.t_on <= eps:
            continue
        others = [i for i, o in enumerate(holds) if o.side is not fh.side
                  and o.t_on <= fh.t_on + eps and o.t_off >= fh.t_on - eps]
        previous[j] = max(others, key=lambda i: holds[i].t_on)
    free = np.full(n_holds, -1)
    landed = [j for j in range(n_holds) if previous[j] >= 0]
    if _periodic(problem):  # the last foothold of each foot repeats the first
        last = {side: max(j for j in range(n_holds) if holds[j].side is side)
                for side in SIDES}
        landed = [j for j in landed if j not in last.values()]
    free[landed] = np.arange(len(landed))

    n = schedule.n
    t = schedule.t
    slots = np.full((n, 2, 2), -1)
    weights = np.zeros((n, 2, 2))
    anchors = np.zeros((n, 2), dtype=int)
    foot = problem.foot
    for i, side in enumerate(SIDES):
        own = [j for j in range(n_holds) if holds[j].side is side]
        on = np.full(n, -1)
        for j in own:
            mask = (t >= holds[j].t_on - eps) & (t <= holds[j].t_off + eps)
            on[mask] = j
            slots[mask, i, 0] = j
            weights[mask, i, 0] = 1.0
        for before, after in itertools.pairwise(own):
            mask = (t > holds[before].t_off + eps) & (t < holds[after].t_on - eps)
            blend = _blend(t[mask], holds[before], holds[after], foot.ankle_height,
                           problem.gait.swing_height)
            slots[mask, i] = (before, after)
            weights[mask, i, 0] = 1.0 - blend
            weights[mask, i, 1] = blend
        idx = np.arange(n)
        last_on = np.maximum.accumulate(np.where(on >= 0, idx, -1))
        next_on = np.minimum.accumulate(np.where(on >= 0, idx, n)[::-1])[::-1]
        anchors[:, i] = on[np.where(last_on >= 0, last_on, next_on)]
    plan = FootholdPlan(sides=tuple(fh.side for fh in holds),
                        nominal=np.array([fh.position for fh in holds], dtype=float),
                        free=free, previous=previous, t_on=t_on, slots=slots,
                        weights=weights, anchors=anchors)
    check_reachable(problem, plan)
    return plan


def check_reachable(problem: GaitProblem, plan: FootholdPlan) -> None:
    """Refuse step bounds that no placement of the free footholds can meet.

    The bounds are linear and separate in x and y: a box per foothold (the nominal box, a
    point for a fixed foothold, the line otherwise) and an interval on its difference to
    the foothold it is taken from. The steps form a tree rooted at the first stances, so
    one pass from the last foothold back narrows each foothold to the positions its later
    steps can still meet; an empty interval means the NLP is infeasible whatever the CoM.
    Raises :class:`~optgait.errors.ProblemError` naming the bound to widen.
    """
    steps = problem.gait.footsteps
    order = np.argsort(plan.t_on, kind="stable")
    sign = np.array([1.0 if side is Side.LEFT else -1.0 for side in plan.sides])
    w_min = step_width_min(problem)
    axes = (("x", np.full(len(sign), steps.step_length_min),
             np.full(len(sign), steps.step_length_max)),
            ("y", np.where(sign > 0, w_min, -steps.step_width_max),
             np.where(sign > 0, steps.step_width_max, -w_min)))
    for axis, (name, lo_step, hi_step) in enumerate(axes):
        j = _first_unreachable(plan, order, axis, lo_step, hi_step, steps.nominal_box)
        if j is None:
            continue
        alone = (j if steps.nominal_box is None
                 else _first_unreachable(plan, order, axis, lo_step, hi_step, None))
        where = (f"the steps from foothold {j} on ({plan.sides[j].value}, nominal {name} = "
                 f"{plan.nominal[j, axis]:.3f} m)")
        if alone is None:
            raise ProblemError(problem.name, "gait.footsteps.nominal_box",
                               f"{steps.nominal_box:g} m around the nominal footholds leaves "
                               f"no placement that meets the step bounds along {name} for "
                               f"{where}; widen the box or the step bounds")
        field, bounds = (("step_length", (steps.step_length_min, steps.step_length_max))
                         if name == "x" else ("step_width", (w_min, steps.step_width_max)))
        too_long = bool(np.any(_nominal_steps(plan, axis, sign) > bounds[1]))
        where = (f"the steps from foothold {alone} on ({plan.sides[alone].value}, nominal "
                 f"{name} = {plan.nominal[alone, axis]:.3f} m)")
        raise ProblemError(problem.name, f"gait.footsteps.{field}_{'max' if too_long else 'min'}",
                           f"no footholds meet the {field.replace('_', ' ')} bounds "
                           f"[{bounds[0]:g}, {bounds[1]:g}] m: {where} cannot meet them "
                           "between the fixed footholds; widen them")


def _first_unreachable(plan: FootholdPlan, order: IntArray, axis: int, lo_step: Array,
                       hi_step: Array, box: float | None) -> int | None:
    """The foothold whose interval empties along ``axis`` (module check), or None."""
    tol = 1e-9
    nominal = plan.nominal[:, axis]
    half = np.where(plan.free >= 0, np.inf if box is None else box, 0.0)
    lo, hi = nominal - half, nominal + half
    for j in order[::-1]:  # later footholds first: each narrows the one it steps from
        if lo[j] > hi[j] + tol:
            return int(j)
        p = plan.previous[j]
        if p >= 0:
            lo[p] = max(lo[p], lo[j] - hi_step[j])
            hi[p] = min(hi[p], hi[j] - lo_step[j])
    bad = np.flatnonzero(lo > hi + tol)
    return int(bad[0]) if len(bad) else None


def _nominal_steps(plan: FootholdPlan, axis: int, sign: Array) -> Array:
    """The nominal step of each landed foothold along ``axis`` (width signed to the left)."""
    land = plan.steps
    step = plan.nominal[land, axis] - plan.nominal[plan.previous[land], axis]
    return step if axis == 0 else sign[land] * step


def _blend(t: Array, before: Foothold, after: Foothold, ankle_height: float,
           clearance: float) -> Array:
    """The swing path's weight on its end point at times ``t``: the path between unit ends.

    Read from :func:`optgait.schedule.swing_path` itself (it is affine in its end points),
    so the NLP's ankles are the schedule's for any footholds.
    """
    unit_before = Foothold(before.side, (0.0, 0.0), before.t_on, before.t_off)
    unit_after = Foothold(after.side, (1.0, 0.0), after.t_on, after.t_off)
    return swing_path(t, unit_before, unit_after, ankle_height, clearance)[:, 0]


def hull_edges(vertices: list[tuple[int, int, Array]]) -> list[tuple[tuple[int, int],
                                                                     tuple[int, int]]]:
    """Edges of the convex hull of labelled points, counter-clockwise.

    ``vertices``: (foot, vertex index, position (2,)) of every sole corner in contact.
    Returns ``((foot, vertex), (foot, vertex))`` per edge, from its start to its end
    (Andrew's monotone chain, collinear points dropped, as ``geometry.convex_hull``).
    """
    pts = sorted(vertices, key=lambda v: (float(v[2][0]), float(v[2][1])))

    def cross(o: Array, a: Array, b: Array) -> float:
        return float((a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0]))

    def chain(points: list[tuple[int, int, Array]]) -> list[tuple[int, int, Array]]:
        out: list[tuple[int, int, Array]] = []
        for p in points:
            while len(out) >= 2 and cross(out[-2][2], out[-1][2], p[2]) <= 1e-15:
                out.pop()
            out.append(p)
        return out

    ring = chain(pts)[:-1] + chain(pts[::-1])[:-1]
    labels = [(v[0], v[1]) for v in ring]
    return [(labels[i], labels[(i + 1) % len(labels)]) for i in range(len(labels))]


# --------------------------------------------------------------------------------------
# Results: the chosen steps, recomputed from saved arrays


def step_geometry(footholds: Array, sides: Any) -> tuple[IntArray, IntArray, Array, Array]:
    """Landed footholds, the footholds they step from, step lengths and widths [m].

    From saved arrays only: footholds (S, 2) in time order and their sides (S,) ``left`` /
    ``right``; the first foothold of each foot is a stance, every later one the landing of a
    step from the other foot's latest foothold before it.
    """
    sides = [str(s) for s in np.asarray(sides)]
    seen: dict[str, int] = {}
    landed, previous = [], []
    for j, side in enumerate(sides):
        other = "right" if side == "left" else "left"
        if side in seen and other in seen:
            landed.append(j)
            previous.append(seen[other])
        seen[side] = j
    land = np.array(landed, dtype=int)
    prev = np.array(previous, dtype=int)
    f = np.asarray(footholds, float).reshape(-1, 2)
    length = f[land, 0] - f[prev, 0] if len(land) else np.zeros(0)
    sign = np.array([1.0 if sides[j] == "left" else -1.0 for j in land])
    width = sign * (f[land, 1] - f[prev, 1]) if len(land) else np.zeros(0)
    return land, prev, length, width


def step_slacks(sol: Solution, problem: GaitProblem) -> tuple[Array, Array, list[str]]:
    """Slack of every step's bounds (steps, 6) [m], the landing times [s] and the labels.

    Columns: step length above its minimum, below its maximum, the width likewise, and the
    distance inside the box around the nominal foothold along x and y (inf without one).
    """
    steps = problem.gait.footsteps
    land, _, length, width = step_geometry(sol.footholds, sol.foothold_side)
    box = np.inf if steps.nominal_box is None else steps.nominal_box
    off = np.abs(np.asarray(sol.footholds, float)[land]
                 - np.asarray(sol.footholds_nominal, float)[land])
    slack = np.column_stack([length - steps.step_length_min, steps.step_length_max - length,
                             width - step_width_min(problem), steps.step_width_max - width,
                             box - off[:, 0], box - off[:, 1]])
    times = []
    count = {"left": 0, "right": 0}
    for j in land:
        side = str(np.asarray(sol.foothold_side)[j])
        touch = np.flatnonzero(sol.touchdown_left if side == "left" else sol.touchdown_right)
        times.append(float(sol.t[touch[count[side]]]) if count[side] < len(touch) else
                     float("nan"))
        count[side] += 1
    labels = ["length_min", "length_max", "width_min", "width_max", "box_x", "box_y"]
    return slack, np.array(times), labels


def hull_order_kept(sol: Solution) -> bool:
    """Whether every support polygon of ``sol`` has the corner pairs of its nominal one.

    Where it does, the free-foothold support rows are the exact hull (margin included,
    :mod:`optgait.nlp.constraints.zmp_footholds`); where not, they were conservative. From
    saved arrays: each ankle in contact is matched to its foot's nearest chosen foothold,
    whose nominal position gives the nominal polygon.
    """
    if len(sol.footholds) == 0 or len(sol.footholds_nominal) != len(sol.footholds):
        return True
    sides = np.asarray(sol.foothold_side).astype(str)
    chosen, nominal = np.asarray(sol.footholds, float), np.asarray(sol.footholds_nominal, float)
    soles = (np.asarray(sol.sole_left, float), np.asarray(sol.sole_right, float))
    states: set[tuple[tuple[int, int], ...]] = set()
    for k in range(len(sol.t)):
        key: list[tuple[int, int]] = []
        for i, (side, ankle, contact) in enumerate((("left", sol.ankle_left, sol.contact_left),
                                                    ("right", sol.ankle_right,
                                                     sol.contact_right))):
            if contact[k]:
                own = np.flatnonzero(sides == side)
                key.append((i, int(own[np.argmin(np.linalg.norm(
                    chosen[own] - ankle[k, :2], axis=1))])))
        states.add(tuple(key))
    for state in states:
        edges = []
        for positions in (chosen, nominal):
            corners = [(i, v, positions[j] + offset) for i, j in state
                       for v, offset in enumerate(soles[i])]
            edges.append(hull_edges(corners))
        if set(edges[0]) != set(edges[1]):
            return False
    return True


def report_section(sol: Solution, problem: GaitProblem) -> dict[str, Any]:
    """``report.json``'s ``footsteps``: the chosen steps, their nominal values and bounds."""
    steps = problem.gait.footsteps
    _, _, length, width = step_geometry(sol.footholds, sol.foothold_side)
    _, _, nominal_length, nominal_width = step_geometry(sol.footholds_nominal,
                                                        sol.foothold_side)
    periods = step_periods(saved_durations(sol, problem))  # the chosen ones with free timing
    walking = float(np.sum(periods))
    f = np.asarray(sol.footholds, float)
    speed = (float((f[-2:, 0].mean() - f[:2, 0].mean()) / walking)
             if len(f) >= 3 and walking > 0 else None)
    section: dict[str, Any] = {
        "optimised": bool(steps.optimise),
        "footholds_m": f.tolist(),
        "foothold_side": [str(s) for s in np.asarray(sol.foothold_side)],
        "step_lengths_m": length.tolist(), "step_widths_m": width.tolist(),
        "step_periods_s": [float(p) for p in periods],
        # The problem's own numbers, differences of its footholds: rounded to a nanometre so
        # that 0.2 m reads 0.2, not 0.20000000000000007.
        "nominal_step_lengths_m": np.round(nominal_length, 9).tolist(),
        "nominal_step_widths_m": np.round(nominal_width, 9).tolist(),
        "average_speed_m_s": speed,
    }
    if steps.optimise:
        section["support_polygon_exact"] = hull_order_kept(sol)
        section["bounds"] = {"step_length_m": [steps.step_length_min, steps.step_length_max],
                             "step_width_m": [step_width_min(problem), steps.step_width_max],
                             "nominal_box_m": steps.nominal_box}
    if problem.gait.speed is not None:  # free footholds, free timing or both
        section["target_speed_m_s"] = problem.gait.speed
    return section
