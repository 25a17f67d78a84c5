"""build_nlp: a pure function from a problem to an inspectable NLP.

The NLP is assembled from per-node CasADi SX functions, one per constraint family, each
mapped over the family's nodes with ``Function.map`` and called on whole-trajectory MX
matrices: no Python loop adds constraints node by node, and the derivatives CasADi builds
are maps of per-node derivative functions, so their construction does not grow with the
grid the way an expanded SX graph does (measured in ``benchmarks/nlp_scaling.py``). Nothing
is solved here; see :func:`optgait.nlp.solve.solve`.
"""

from __future__ import annotations

import math
import threading
import time
from collections import OrderedDict
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import cached_property
from typing import TYPE_CHECKING, Any

import casadi as ca
import numpy as np
from numpy.typing import NDArray

from optgait.footholds import FootholdPlan, free_count, is_free, plan_for
from optgait.nlp import objective
from optgait.nlp.constraints.base import ConstraintFamily, NodeRows, Symbols
from optgait.nlp.constraints.boundary import Boundary
from optgait.nlp.constraints.com_height import ComHeight, shape_states, vertical_ends
from optgait.nlp.constraints.dynamics import Dynamics
from optgait.nlp.constraints.footsteps import (
    FootstepBounds,
    nominal_speed,
    regularity_cost,
    speed_cost,
)
from optgait.nlp.constraints.friction import FrictionCone
from optgait.nlp.constraints.integrator import Integrator
from optgait.nlp.constraints.stability_circle import StabilityCircle
from optgait.nlp.constraints.swing_reach import SwingReach
from optgait.nlp.constraints.zmp import ZmpPolygon
from optgait.nlp.derivatives import Block
from optgait.nlp.footholds import node_runs, on_footholds, structure
from optgait.nlp.layout import Layout, columns
from optgait.nlp.timing import (
    StepPeriods,
    linearisation,
    on_phases,
    split_nodes,
    total_time_cost,
)
from optgait.nlp.timing import regularity_cost as timing_regularity_cost
from optgait.nlp.timing import speed_cost as timed_speed_cost
from optgait.patterns import lip
from optgait.patterns.reference import zmp_reference
from optgait.problem import GaitProblem, Side, WarmStart, annulus
from optgait.schedule import Schedule, build_schedule, height_shape
from optgait.timing import PhaseGrid, duration_bounds, nominal_durations, phase_grid, shape_at
from optgait.timing import is_free as timing_free

if TYPE_CHECKING:
    from optgait.solution import Solution

Array = NDArray[np.float64]


@dataclass(frozen=True)
class RowInfo:
    """Where each constraint row comes from: family, node and component label."""

    families: tuple[str, ...]
    labels: tuple[str, ...]
    family: NDArray[np.int16]
    """Index into ``families`` of each row."""
    label: NDArray[np.int16]
    """Index into ``labels`` of each row."""
    node: NDArray[np.int32]
    """Node of each row."""

    def rows_of(self, family: str) -> NDArray[np.int_]:
        """Row indices of one family."""
        return np.flatnonzero(self.family == self.families.index(family))


@dataclass(frozen=True)
class Nlp:
    """An NLP for ``casadi.nlpsol``: min f(w, p) s.t. lbg <= g(w, p) <= ubg, lbw <= w <= ubw.

    The symbolic graph (``w``, ``p``, ``f``, ``g``) is assembled from the family blocks on
    first use: the ``banded`` backend reads the blocks only and never needs it.
    """

    problem: GaitProblem
    schedule: Schedule
    layout: Layout
    lbw: Array
    ubw: Array
    lbg: Array
    ubg: Array
    p_value: Array
    """Numeric parameter values of this problem."""
    w0: Array
    """Initial guess."""
    zmp_ref: Array
    """ZMP reference of the tracking term (N, 2)."""
    rows: RowInfo
    blocks: tuple[Block, ...]
    """Per-family node functions, for the assembled derivatives."""
    build_s: float = field(default=0.0)
    """Wall time to build [s]."""
    warm_started: bool = False
    """``w0`` is a given initial guess (``build_nlp(..., warm=...)``), not the closed-form
    one."""
    footholds: FootholdPlan | None = None
    """The free footholds' parametrisation (``gait.footsteps.optimise``); None: fixed."""
    structure_extra: tuple[object, ...] = ()
    """What else fixes the expressions (free footholds: the runs and their hull edges)."""
    timing: PhaseGrid | None = None
    """The phases' node counts with free timing (``gait.timing.optimise``); None: fixed."""

    @cached_property
    def _graph(self) -> tuple[ca.MX, ca.MX, ca.MX, ca.MX]:
        """``(w, p, f, g)``: every block's node function mapped over its nodes."""
        layout = self.layout
        w = ca.MX.sym("w", layout.nw)
        p = ca.MX.sym("p", layout.np_)
        stage = layout.stage_matrix(w)
        node_par = layout.node_param_matrix(p)
        glob = ca.vertcat(p[layout.node_params.size * layout.n:],
                          w[layout.stage.size * layout.n:])
        g_parts: list[ca.MX] = []
        f: ca.MX | None = None
        for block in self.blocks:
            values = block.fun.map(len(block.nodes))(
                columns(stage, block.nodes), columns(node_par, block.nodes), glob,
                columns(stage, block.partners), columns(node_par, block.partners))
            if block.row_offset is None:  # free footholds: one cost block per run
                f = ca.sum2(values) if f is None else f + ca.sum2(values)
            else:
                g_parts.append(ca.vec(values))
        return w, p, ca.MX(0) if f is None else f, ca.vertcat(*g_parts)

    @property
    def w(self) -> ca.MX:
        """Decision variables (symbolic)."""
        return self._graph[0]

    @property
    def p(self) -> ca.MX:
        """Parameters (symbolic)."""
        return self._graph[1]

    @property
    def f(self) -> ca.MX:
        """Objective."""
        return self._graph[2]

    @property
    def g(self) -> ca.MX:
        """Constraint rows, in the order of ``rows``."""
        return self._graph[3]

    def structure_key(self) -> tuple[object, ...]:
        """Identifies NLPs that can share one solver.

        Two NLPs share a solver when they differ only in parameter values: same grid and
        contact nodes, and the same switches that change the constraint expressions
        themselves (see :func:`structure_settings`).
        """
        key = (self.layout.n, self.layout.nw, self.layout.np_, len(self.lbg),
               self.rows.families, self.rows.labels,
               tuple(np.flatnonzero(self.schedule.contact_left)),
               tuple(np.flatnonzero(self.schedule.contact_right)),
               structure_settings(self.problem))
        return (*key, self.structure_extra) if self.structure_extra else key


def structure_settings(problem: GaitProblem) -> tuple[object, ...]:
    """Problem settings that change the NLP's expressions rather than its parameter values."""
    cons = problem.constraints
    return (cons.dynamics.enabled, cons.zmp.enabled, cons.stability_circle.enabled,
            cons.stability_circle.hip_angle, cons.swing_reach.enabled,
            cons.swing_reach.hip_angle, cons.friction.enabled, cons.com_height.enabled,
            cons.com_height.D_free, cons.boundary.enabled, cons.boundary.kind.value,
            problem.gait.n_steps % 2, problem.objective.zmp_margin > 0.0)


def layout_for(problem: GaitProblem, n: int) -> Layout:
    """The variable layout of ``problem`` on ``n`` nodes (optional variables as switched on)."""
    with_slack = problem.objective.zmp_margin > 0.0 and problem.constraints.zmp.enabled
    d_free = problem.constraints.com_height.enabled and problem.constraints.com_height.D_free
    reach_slack = (problem.objective.stability_margin > 0.0
                   and problem.constraints.stability_circle.enabled)
    return Layout.create(n, zmp_slack=with_slack, d_free=d_free,
                         footholds=free_count(problem), reach_slack=reach_slack,
                         phases=3 * problem.gait.n_steps + 2 if timing_free(problem) else 0)


def families_of(problem: GaitProblem) -> list[ConstraintFamily]:
    """The constraint families switched on in ``problem``, in a fixed order."""
    cons = problem.constraints
    out: list[ConstraintFamily] = [Integrator()]
    if cons.dynamics.enabled:
        out.append(Dynamics())
    if cons.zmp.enabled:
        out.append(ZmpPolygon(with_slack=problem.objective.zmp_margin > 0.0))
    if cons.stability_circle.enabled:
        out += [StabilityCircle(side, cons.stability_circle.hip_angle) for side in Side]
    if cons.swing_reach.enabled:
        out += [SwingReach(side, cons.swing_reach.hip_angle) for side in Side]
    if cons.friction.enabled:
        out.append(FrictionCone())
    if cons.com_height.enabled:
        out.append(ComHeight())
    if cons.boundary.enabled:
        out.append(Boundary())
    return out


def build_nlp(problem: GaitProblem, warm: Array | None = None) -> Nlp:
    """Build the gait NLP of ``problem``.

    Args:
        problem: A validated problem.
        warm: Optional initial guess (a decision vector of the same layout, e.g. a previous
            solution's ``w``); default: the closed-form pattern named by ``solver.warm_start``.

    """
    start = time.perf_counter()
    schedule = build_schedule(problem)
    layout = layout_for(problem, schedule.n)
    with_slack = "zmp_slack" in layout.stage

    families = families_of(problem)
    plan = plan_for(problem, schedule) if is_free(problem) else None
    if plan is not None:  # the families that read an ankle follow the footholds
        families = on_footholds(families, problem, schedule, layout, plan)
        families.append(FootstepBounds(plan))
    grid = phase_grid(problem) if timing_free(problem) else None
    if grid is not None:  # the families that read a time step follow the durations
        families = on_phases(families, problem, schedule, layout, grid)
        families.append(StepPeriods())
    lbg: list[Array] = []
    ubg: list[Array] = []
    fam_names: list[str] = []
    label_names: list[str] = []
    row_family: list[Array] = []
    row_label: list[Array] = []
    row_node: list[Array] = []
    blocks: list[Block] = []
    n_rows = 0
    # free footholds and timing give families with numbers of their own (runs, bounds)
    keep = plan is None and grid is None
    for fam in families:
        nodes = fam.nodes(problem, schedule)
        if len(nodes) == 0:
            continue
        partners = fam.partners(problem, schedule)
        fun, rows = _family_function(fam, problem, layout, keep)
        m = len(rows.labels)
        blocks.append(Block(fam.name, fun, nodes, partners, n_rows, m))
        n_rows += m * len(nodes)
        lbg.append(np.tile(rows.lb, len(nodes)))
        ubg.append(np.tile(rows.ub, len(nodes)))
        if fam.name not in fam_names:
            fam_names.append(fam.name)
        label_ids = []
        for label in rows.labels:
            if label not in label_names:
                label_names.append(label)
            label_ids.append(label_names.index(label))
        row_family.append(np.full(m * len(nodes), fam_names.index(fam.name)))
        row_label.append(np.tile(label_ids, len(nodes)))
        row_node.append(np.repeat(nodes, m))

    runs = [(np.arange(layout.n), None)] if plan is None else node_runs(plan)
    timed_runs = [(part, moves, terms) for nodes, moves in runs
                  for part, terms in ([(nodes, None)] if grid is None
                                      else split_nodes(nodes, grid))]
    for nodes, moves, terms in timed_runs:
        cost = _cost_function(layout, with_slack) if keep \
            else _new_cost_function(Symbols.create(layout, moves, terms), with_slack)
        blocks.append(Block("cost", cost, nodes, nodes, None, 1))
    if plan is not None:
        sym = Symbols.create(layout)
        cost = ca.Function("steps", [sym.x, sym.q, sym.z, sym.x_partner, sym.q_partner],
                           [regularity_cost(sym, plan)])
        blocks.append(Block("cost", cost, np.array([0]), np.array([0]), None, 1))
    if grid is not None:
        sym = Symbols.create(layout)
        cost_terms = [total_time_cost(sym), timing_regularity_cost(sym, problem)]
        if problem.gait.speed is not None:
            cost_terms.append(timed_speed_cost(sym, problem, plan))
        cost = ca.Function("timing", [sym.x, sym.q, sym.z, sym.x_partner, sym.q_partner],
                           [sum(cost_terms, ca.SX(0))])
        blocks.append(Block("cost", cost, np.array([0]), np.array([0]), None, 1))
    if plan is not None and problem.gait.speed is not None and grid is None:
        sym = Symbols.create(layout)
        cost = ca.Function("speed", [sym.x, sym.q, sym.z, sym.x_partner, sym.q_partner],
                           [speed_cost(sym, plan)])
        blocks.append(Block("cost", cost, np.array([0]), np.array([0]), None, 1))

    zmp_ref = zmp_reference(problem, schedule)
    node_values = _node_params(problem, schedule, layout, zmp_ref)
    glob_values = _global_params(problem, schedule)
    if "w_reach" in layout.global_params:
        glob_values["w_reach"] = problem.objective.stability_margin
    if plan is not None:
        _foothold_params(problem, layout, plan, node_values, glob_values)
    if grid is not None:
        _timing_params(problem, schedule, layout, grid, node_values, glob_values)
    p_value = layout.pack_params(node_values, glob_values)
    if grid is not None:  # the vertical spline linearised at the nominal durations
        p_value = linearisation(layout, grid, problem, p_value, nominal_durations(problem))
    lbw, ubw = _variable_bounds(problem, layout)
    warm_started = warm is not None
    if warm is None:
        warm = initial_guess(problem, schedule, layout, zmp_ref)
    rows_info = RowInfo(tuple(fam_names), tuple(label_names),
                        np.concatenate(row_family).astype(np.int16),
                        np.concatenate(row_label).astype(np.int16),
                        np.concatenate(row_node).astype(np.int32))
    return Nlp(problem=problem, schedule=schedule, layout=layout, lbw=lbw, ubw=ubw,
               lbg=np.concatenate(lbg),
               ubg=np.concatenate(ubg), p_value=p_value, w0=np.clip(warm, lbw, ubw),
               zmp_ref=zmp_ref, rows=rows_info, blocks=tuple(blocks),
               build_s=time.perf_counter() - start, warm_started=warm_started,
               footholds=plan, timing=grid, structure_extra=_structure_extra(
                   problem, families, plan, grid))


_KEPT = threading.local()
"""This thread's node functions by what fixes their expressions (:func:`_family_function`).

Per thread: CasADi promises thread-safe evaluation, not thread-safe symbolics, and a kept
function is used symbolically by every NLP built from it."""
KEPT_FUNCTIONS = 64
"""Node functions kept per thread (the oldest dropped first)."""


def _kept() -> OrderedDict[tuple[object, ...], Any]:
    if not hasattr(_KEPT, "functions"):
        _KEPT.functions = OrderedDict()
    functions: OrderedDict[tuple[object, ...], Any] = _KEPT.functions
    return functions


def _remember(key: tuple[object, ...], make: Callable[[], Any]) -> Any:
    functions = _kept()
    if key in functions:
        functions.move_to_end(key)
        return functions[key]
    value = functions[key] = make()
    while len(functions) > KEPT_FUNCTIONS:
        functions.popitem(last=False)
    return value


def _layout_key(layout: Layout) -> tuple[object, ...]:
    """The layout's blocks and sizes, not its node count (a node function reads one node)."""
    return tuple(tuple((name, stack.blocks[name].size) for name in stack.names())
                 for stack in (layout.stage, layout.globals, layout.node_params,
                               layout.global_params))


def _family_function(fam: ConstraintFamily, problem: GaitProblem, layout: Layout,
                     keep: bool) -> tuple[ca.Function, NodeRows]:
    """A family's node function and its rows, built, or kept from an NLP of the same form.

    Building the expressions is most of a small NLP's build (8 ms of the seed 002 walk's
    22 at 10 ms), and a sweep or the correction loop builds one structure many times. The
    rows read the problem's numbers only through the parameters (as the banded backend's
    kept forms assume, ``banded.form_key``), so the family's own settings, the layout and
    :func:`structure_settings` fix them; ``keep`` False (a family with numbers of its own)
    builds afresh.
    """
    def make() -> tuple[ca.Function, NodeRows]:
        sym = Symbols.create(layout)
        rows = fam.rows(sym, problem)
        return ca.Function(fam.name, [sym.x, sym.q, sym.z, sym.x_partner, sym.q_partner],
                           [rows.residual]), rows
    if not keep:
        return make()
    key = ("family", type(fam), tuple(sorted(vars(fam).items())), _layout_key(layout),
           structure_settings(problem))
    fun, rows = _remember(key, make)
    return fun, rows


def _new_cost_function(sym: Symbols, with_slack: bool) -> ca.Function:
    return ca.Function("cost", [sym.x, sym.q, sym.z, sym.x_partner, sym.q_partner],
                       [objective.node_cost(sym, with_slack)])


def _cost_function(layout: Layout, with_slack: bool) -> ca.Function:
    """The node cost, kept as :func:`_family_function` keeps the families'."""
    function: ca.Function = _remember(
        ("cost", with_slack, _layout_key(layout)),
        lambda: _new_cost_function(Symbols.create(layout), with_slack))
    return function


def _structure_extra(problem: GaitProblem, families: list[ConstraintFamily],
                     plan: FootholdPlan | None, grid: PhaseGrid | None) -> tuple[object, ...]:
    """What free footholds and timing add to the structure key (empty without either)."""
    out: tuple[object, ...] = ()
    if plan is not None:
        out = (*structure(families), ("speed", problem.gait.speed is not None))
    if grid is not None:
        out = (*out, ("timing", tuple(grid.counts.tolist()), problem.gait.speed is not None))
    return out


def _node_params(problem: GaitProblem, schedule: Schedule, layout: Layout,
                 zmp_ref: Array) -> Array:
    n = schedule.n
    out = np.zeros((layout.node_params.size, n))
    np_ = layout.node_params
    out[np_["polygon_a"]] = schedule.polygon_a.transpose(0, 2, 1).reshape(n, -1).T
    out[np_["polygon_b"]] = schedule.polygon_b.T
    out[np_["ankle_left"]] = schedule.ankle_left.T
    out[np_["ankle_right"]] = schedule.ankle_right.T
    out[np_["zmp_ref"]] = zmp_ref.T
    out[np_["load_left"]] = schedule.load_left
    shape = height_shape(schedule.tau, problem.gait.step_period, schedule.step_index >= 0)
    out[np_["height_shape"]] = shape
    if timing_free(problem):  # _timing_params and the linearisation set them
        return out
    out[np_["height_shape_vel"]], out[np_["height_shape_acc"]] = shape_states(
        shape, schedule.h, vertical_ends(problem))
    return out


def _timing_params(problem: GaitProblem, schedule: Schedule, layout: Layout, grid: PhaseGrid,
                   node: Array, glob: dict[str, float]) -> None:
    """The parameters free timing adds, into ``node`` and ``glob``."""
    np_ = layout.node_params
    node[np_["phase_fraction"]] = grid.fraction
    node[np_["height_shape"]] = shape_at(problem, schedule.t, nominal_durations(problem))
    x = np.array([fh.position[0] for fh in schedule.footholds])
    glob.update({"w_total_time": problem.objective.total_time,
                 "w_timing_change": problem.objective.timing_regularity,
                 "speed_advance": float(x[-2:].mean() - x[:2].mean()),
                 "speed_target": problem.gait.speed or 0.0, "w_speed": problem.objective.speed})


def _foothold_params(problem: GaitProblem, layout: Layout, plan: FootholdPlan, node: Array,
                     glob: dict[str, float]) -> None:
    """The parameters free footholds add (``layout.FOOTHOLD_*_PARAMS``), into ``node``."""
    np_ = layout.node_params
    node[np_["foothold_weight_left"]] = plan.weights[:, 0].T
    node[np_["foothold_weight_right"]] = plan.weights[:, 1].T
    gait = problem.gait
    walking = gait.n_steps * gait.step_period
    glob.update({"speed_target": gait.speed or 0.0, "walking_time": walking,
                 "speed_nominal": nominal_speed(plan, walking), "w_speed": problem.objective.speed,
                 "w_step_change": problem.objective.step_regularity})


def _global_params(problem: GaitProblem, schedule: Schedule) -> dict[str, float]:
    robot, cons, obj = problem.robot, problem.constraints, problem.objective
    r_min, r_max = annulus(robot)
    margin = cons.stability_circle.margin
    swing_margin = cons.swing_reach.margin
    return {
        "h": schedule.h, "gravity": problem.environment.gravity, "mass": robot.mass,
        "com_height": robot.com_height, "D": problem.gait.D,
        "mu": cons.friction.mu - cons.friction.margin,
        "min_normal_force": cons.friction.min_normal_force,
        "advance": problem.gait.n_steps * problem.gait.step_length,
        "r_min": r_min + margin, "r_max": r_max - margin,
        "swing_r_min": r_min + swing_margin, "swing_r_max": r_max - swing_margin,
        "hip_offset": robot.hip_offset, "hip_half_width": 0.5 * robot.hip_width,
        "thigh": robot.thigh_length, "shank": robot.shank_length,
        "hip_min": math.radians(robot.hip_flexion_min),
        "hip_max": math.radians(robot.hip_flexion_max),
        "zmp_margin": cons.zmp.margin, "w_zmp": obj.zmp_tracking, "w_jerk": obj.jerk,
        "w_ankle": obj.ankle_torque, "w_margin": obj.zmp_margin,
    }


def _variable_bounds(problem: GaitProblem, layout: Layout) -> tuple[Array, Array]:
    lo = np.full((layout.stage.size, layout.n), -np.inf)
    hi = np.full((layout.stage.size, layout.n), np.inf)
    lo[layout.stage["jerk"], -1] = 0.0  # the last node starts no interval
    hi[layout.stage["jerk"], -1] = 0.0
    if "zmp_slack" in layout.stage:
        lo[layout.stage["zmp_slack"]] = 0.0
    if "reach_slack" in layout.stage:
        lo[layout.stage["reach_slack"]] = 0.0
    glob_lo: dict[str, Any] = {}
    glob_hi: dict[str, Any] = {}
    if "D" in layout.globals:
        glob_lo["D"] = problem.constraints.com_height.D_min
        glob_hi["D"] = problem.constraints.com_height.D_max
    if "footholds" in layout.globals:  # the box around each nominal foothold
        box = problem.gait.footsteps.nominal_box
        size = layout.globals.blocks["footholds"].size
        glob_lo["footholds"] = np.full(size, -np.inf if box is None else -box)
        glob_hi["footholds"] = np.full(size, np.inf if box is None else box)
    if "durations" in layout.globals:
        glob_lo["durations"], glob_hi["durations"] = duration_bounds(problem)
    return layout.pack(lo, glob_lo), layout.pack(hi, glob_hi)


def initial_guess(problem: GaitProblem, schedule: Schedule, layout: Layout,
                  zmp_ref: Array) -> Array:
    """Closed-form initial guess: the bounded LIP solution over the ZMP reference."""
    n = schedule.n
    shape = height_shape(schedule.tau, problem.gait.step_period, schedule.step_index >= 0)
    cz = problem.robot.com_height + problem.gait.D * shape
    if problem.solver.warm_start is WarmStart.LIP:
        omega = math.sqrt(problem.environment.gravity / problem.robot.com_height)
        cxy = lip.bounded_solution(zmp_ref, schedule.h, omega)
    else:
        cxy = zmp_ref.copy()
    com = np.column_stack([cxy, cz])
    if "durations" in layout.globals:  # a grid uniform only within each phase
        vel = np.gradient(com, schedule.t, axis=0)
        acc = np.gradient(vel, schedule.t, axis=0)
        jerk = np.zeros_like(acc)
        jerk[:-1] = np.diff(acc, axis=0) / np.diff(schedule.t)[:, None]
    else:
        vel = np.gradient(com, schedule.h, axis=0)
        acc = np.gradient(vel, schedule.h, axis=0)
        jerk = np.zeros_like(acc)
        jerk[:-1] = np.diff(acc, axis=0) / schedule.h
    stage = np.zeros((layout.stage.size, n))
    stage[layout.stage["com"]] = com.T
    stage[layout.stage["com_vel"]] = vel.T
    stage[layout.stage["com_acc"]] = acc.T
    stage[layout.stage["zmp"]] = zmp_ref.T
    stage[layout.stage["jerk"]] = jerk.T
    glob: dict[str, Any] = {"D": problem.gait.D} if "D" in layout.globals else {}
    if "durations" in layout.globals:
        glob["durations"] = nominal_durations(problem)
    return layout.pack(stage, glob)


def guess_from_solution(problem: GaitProblem, solution: Solution) -> Array:
    """Initial guess from a previous solution, resampled onto ``problem``'s grid.

    The arrays are interpolated in normalised time, so a solution of a neighbouring problem
    (another step length, or another grid) also serves as a warm start.
    """
    schedule = build_schedule(problem)
    layout = layout_for(problem, schedule.n)
    s_old = solution.t / solution.t[-1]
    s_new = schedule.t / schedule.t[-1]
    if "durations" in layout.globals and len(solution.t) == layout.n:  # node by node
        s_old = s_new = np.arange(layout.n, dtype=float)
    stage = np.zeros((layout.stage.size, layout.n))
    for name, values in (("com", solution.com), ("com_vel", solution.com_vel),
                         ("com_acc", solution.com_acc), ("zmp", solution.zmp),
                         ("jerk", solution.com_jerk)):
        stage[layout.stage[name]] = np.array([np.interp(s_new, s_old, col) for col in values.T])
    glob: dict[str, Any] = {"D": solution.D} if "D" in layout.globals else {}
    if "footholds" in layout.globals and len(solution.footholds) == len(schedule.footholds):
        plan = plan_for(problem, schedule)  # the saved footholds as deviations
        chosen = np.asarray(solution.footholds, float) - plan.nominal
        glob["footholds"] = chosen[plan.free >= 0]  # free indices increase with j
    if "durations" in layout.globals:
        saved = np.asarray(solution.phase_durations, float)
        glob["durations"] = saved if len(saved) == layout.globals.blocks[
            "durations"].size else nominal_durations(problem)
    return layout.pack(stage, glob)
