"""Free footholds (``[gait.footsteps]``): the NLP's footholds, ankles, polygons and steps.

Oracles: the steps recomputed from the saved footholds by plain NumPy (the latest foothold
of the other foot before each one), the schedule rebuilt on the chosen footholds, Qhull's
hull of the chosen soles' corners (``tests/oracles.py``), the fixed-foothold optimum (a
relaxation can only be as good or better), and the independent check.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import casadi as ca
import numpy as np
import pytest
from oracles import hull_halfplanes

from optgait.check import check
from optgait.errors import ProblemError
from optgait.footholds import SIDES, plan_for
from optgait.nlp.build import build_nlp, guess_from_solution
from optgait.nlp.layout import NODE_PARAMS
from optgait.pipeline import Outcome, run
from optgait.problem import GaitProblem, Side, SolverName, load_problem
from optgait.schedule import build_schedule
from optgait.solution import Solution

ROOT = Path(__file__).resolve().parent.parent
FREE = ROOT / "problems" / "seed000_wap2_free_steps.toml"
COARSE = {"discretisation.dt": 0.05, "gait.timing.optimise": False}
"""The coarse grid, the footholds alone free (free timing: ``tests/test_timing.py``)."""
BUNDLED = ("seed000_wap2_exo", "seed001_human_like", "seed001_human_like_sec4",
           "seed002_biped14_walk")

IPOPT_TOL = 1e-7
"""Ipopt's ``tol`` in the bundled problems: objectives agree to about this, relative."""
RELAX_TOL = 1e-5
"""Relative slack of the relaxation test: two orders above Ipopt's tolerance (a converged
objective can differ by that much between two starts) and far below the 1e-3 relative
gains the footholds give."""


def _free_around_nominal(problem: GaitProblem, reach: float = 0.05) -> dict[str, Any]:
    """Overrides freeing the footholds with bounds containing the nominal steps."""
    gait = problem.gait
    return {"gait.footsteps.optimise": True,
            "gait.footsteps.step_length_min": gait.step_length - reach,
            "gait.footsteps.step_length_max": gait.step_length + reach,
            "gait.footsteps.step_width_min": max(2.0 * problem.foot.inner,
                                                 gait.step_width - reach),
            "gait.footsteps.step_width_max": gait.step_width + reach}


@pytest.fixture(scope="module")
def free_solved(tmp_path_factory: pytest.TempPathFactory) -> tuple[GaitProblem, Outcome,
                                                                    Solution]:
    """The bundled free-step WAP-2 walk on the coarse grid, solved, saved and reloaded."""
    problem = load_problem(FREE, COARSE)
    outcome = run(problem)
    path = tmp_path_factory.mktemp("free") / "solution.npz"
    outcome.solution.save(path)
    return problem, outcome, Solution.load(path)


def _steps_oracle(footholds: np.ndarray, sides: np.ndarray) -> list[tuple[int, int]]:
    """(landed, from) pairs: each foothold after both feet's first, from the other foot's
    latest foothold before it (the footholds are in time order)."""
    pairs = []
    for j in range(len(sides)):
        earlier = [i for i in range(j) if sides[i] != sides[j]]
        own_earlier = [i for i in range(j) if sides[i] == sides[j]]
        if earlier and own_earlier:
            pairs.append((j, max(earlier)))
    return pairs


def test_free_steps_solve_by_ipopt_with_the_reason_recorded(free_solved: Any) -> None:
    problem, outcome, _ = free_solved
    assert problem.solver.name is SolverName.AUTO
    assert outcome.status == "solved"
    assert outcome.result.solver == "ipopt"
    assert outcome.result.fallback is not None
    assert "gait.footsteps.optimise" in outcome.result.fallback


def test_every_chosen_step_is_within_its_bounds(free_solved: Any) -> None:
    problem, _, sol = free_solved
    steps = problem.gait.footsteps
    pairs = _steps_oracle(sol.footholds, sol.foothold_side)
    assert len(pairs) == problem.gait.n_steps
    tol = 1e-7  # Ipopt's constraint tolerance on linear rows, in metres
    moved = 0.0
    for j, p in pairs:
        length = sol.footholds[j, 0] - sol.footholds[p, 0]
        sign = 1.0 if sol.foothold_side[j] == "left" else -1.0
        width = sign * (sol.footholds[j, 1] - sol.footholds[p, 1])
        assert steps.step_length_min - tol <= length <= steps.step_length_max + tol
        assert steps.step_width_min - tol <= width <= steps.step_width_max + tol
        assert steps.nominal_box is not None
        assert np.all(np.abs(sol.footholds[j] - sol.footholds_nominal[j])
                      <= steps.nominal_box + tol)
        moved = max(moved, float(np.linalg.norm(sol.footholds[j] - sol.footholds_nominal[j])))
    assert moved > 0.01  # the NLP did choose other footholds (the test can fail)
    # the first stance of each foot stays where the problem puts it
    first = [int(np.flatnonzero(sol.foothold_side == side.value)[0]) for side in SIDES]
    np.testing.assert_array_equal(sol.footholds[first], sol.footholds_nominal[first])


def test_saved_ankles_contacts_and_reference_follow_the_chosen_footholds(
        free_solved: Any) -> None:
    problem, _, sol = free_solved
    chosen = build_schedule(problem, sol.footholds)
    np.testing.assert_allclose(sol.ankle_left, chosen.ankle_left, atol=1e-12)
    np.testing.assert_allclose(sol.ankle_right, chosen.ankle_right, atol=1e-12)
    # every ankle in contact stands on one of its foot's chosen footholds
    for side, ankle, contact in ((Side.LEFT, sol.ankle_left, sol.contact_left),
                                 (Side.RIGHT, sol.ankle_right, sol.contact_right)):
        own = sol.footholds[sol.foothold_side == side.value]
        gap = np.min(np.linalg.norm(ankle[contact, None, :2] - own[None], axis=2), axis=1)
        assert np.max(gap) < 1e-12
    # the support-centre reference: each sole's centre, blended by the load share
    centre = {}
    for side, sole in ((Side.LEFT, sol.sole_left), (Side.RIGHT, sol.sole_right)):
        ankle = (sol.ankle_left if side is Side.LEFT else sol.ankle_right)[:, :2].copy()
        on = sol.contact_left if side is Side.LEFT else sol.contact_right
        held = np.array([ankle[max(np.flatnonzero(on[:k + 1]), default=np.flatnonzero(on)[0])]
                         for k in range(len(on))])
        centre[side] = held + sole.mean(axis=0)
    w = sol.load_left[:, None]
    np.testing.assert_allclose(sol.zmp_ref, w * centre[Side.LEFT] + (1 - w) * centre[Side.RIGHT],
                               atol=1e-12)
    np.testing.assert_allclose(sol.phase_durations, [1.0] + [0.21, 0.58, 0.21] * 4 + [1.0],
                               rtol=0, atol=1e-15)


def test_independent_check_passes_with_the_footsteps_family(free_solved: Any) -> None:
    problem, outcome, sol = free_solved
    report = check(sol, problem)
    assert report.ok, report.doubt()
    assert "footsteps" in report.families
    assert report.families["footsteps"].margin >= -1e-7
    section = outcome.report()["footsteps"]
    assert section["optimised"] is True
    assert len(section["step_lengths_m"]) == problem.gait.n_steps
    assert section["step_periods_s"] == [1.0] * 4
    # the problem's own numbers as written, not the rounding residue of foothold differences
    assert section["nominal_step_lengths_m"] == [problem.gait.step_length] * 4


def test_the_nlp_ankles_are_the_schedule_of_any_footholds() -> None:
    """The NLP's stability-circle rows at random footholds against the rebuilt schedule."""
    problem = load_problem(FREE, COARSE)
    nlp = build_nlp(problem)
    plan = nlp.footholds
    assert plan is not None
    rng = np.random.default_rng(3)
    deviation = rng.uniform(-0.08, 0.08, (plan.n_free, 2))
    w = nlp.w0.copy()
    layout = nlp.layout
    start = layout.stage.size * layout.n + layout.globals.blocks["footholds"].start
    w[start:start + deviation.size] = deviation.ravel()
    g = np.asarray(ca.Function("g", [nlp.w, nlp.p], [nlp.g])(w, nlp.p_value)).ravel()
    chosen = build_schedule(problem, plan.positions(deviation))
    com = layout.stage_matrix(w)[layout.stage["com"]].T
    r_min = float(layout.global_param(nlp.p_value, "r_min"))
    families = {"stability_circle": chosen.contact_left, "swing_reach": ~chosen.contact_left}
    for family, nodes_mask in families.items():
        rows = nlp.rows.rows_of(family)
        inner = rows[np.array([nlp.rows.labels[i] for i in nlp.rows.label[rows]])
                     == "left_inner"]
        nodes = nlp.rows.node[inner]
        np.testing.assert_array_equal(np.sort(nodes), np.flatnonzero(nodes_mask))
        hip = com[nodes] + np.array([0.0, 0.5 * problem.robot.hip_width,
                                     -problem.robot.hip_offset])
        r = r_min if family == "stability_circle" else float(
            layout.global_param(nlp.p_value, "swing_r_min"))
        expected = np.linalg.norm(chosen.ankle_left[nodes] - hip, axis=1) - r
        np.testing.assert_allclose(g[inner], expected, atol=1e-9)


@pytest.mark.parametrize("name", ["seed000_wap2_free_steps", "seed002_biped14_walk"])
def test_the_support_polygon_rows_are_the_exact_hull_of_the_moved_soles(name: str) -> None:
    """Each run's ZMP rows against Qhull's hull of the chosen soles, margin included.

    The deviations (up to 3 cm) keep each step's sign, so the hull keeps the nominal
    corner order: the rows must be the hull's half-planes exactly, inside and outside.
    """
    path = FREE if name.endswith("free_steps") else ROOT / "problems" / f"{name}.toml"
    problem = load_problem(path, COARSE)
    if not problem.gait.footsteps.optimise:
        problem = problem.replace(_free_around_nominal(problem))
    nlp = build_nlp(problem)
    plan = nlp.footholds
    assert plan is not None
    rng = np.random.default_rng(7)
    deviation = rng.uniform(-0.03, 0.03, (plan.n_free, 2))
    chosen = build_schedule(problem, plan.positions(deviation))
    layout = nlp.layout
    z_par = nlp.p_value[layout.node_params.size * layout.n:]
    z = np.r_[z_par, 0.0 * nlp.w0[layout.stage.size * layout.n:]]
    z[len(z_par) + layout.globals.blocks["footholds"].start:][:deviation.size] = deviation.ravel()
    node_par = layout.node_param_matrix(nlp.p_value)
    margin = problem.constraints.zmp.margin
    checked = 0
    for block in nlp.blocks:
        if block.name != "zmp":
            continue
        k = int(block.nodes[len(block.nodes) // 2])
        corners = []
        for contact, ankle, sole in ((chosen.contact_left, chosen.ankle_left, chosen.sole_left),
                                     (chosen.contact_right, chosen.ankle_right,
                                      chosen.sole_right)):
            if contact[k]:
                corners.append(ankle[k, :2] + sole)
        _, a, b = hull_halfplanes(np.vstack(corners))
        for q in rng.uniform(-0.4, 0.4, (20, 2)) + np.mean(np.vstack(corners), axis=0):
            x = np.zeros(layout.stage.size)
            x[layout.stage["zmp"]] = q
            rows = np.asarray(block.fun(x, node_par[:, k], z, x, node_par[:, k])).ravel()
            np.testing.assert_allclose(np.max(rows) - margin, np.max(a @ q - b), atol=1e-12)
        checked += 1
    assert checked == 2 * problem.gait.n_steps + 1  # double, single, ..., double support


@pytest.mark.parametrize("name", BUNDLED)
def test_freeing_the_footholds_never_makes_the_optimum_worse(name: str) -> None:
    """Relaxation: bounds containing the nominal footholds; from the default guess and from
    the fixed-foothold solution."""
    fixed_problem = load_problem(ROOT / "problems" / f"{name}.toml",
                                 {**COARSE, "solver.name": "ipopt"})
    fixed = run(fixed_problem)
    assert fixed.status == "solved"
    problem = fixed_problem.replace(_free_around_nominal(fixed_problem))
    free = run(problem)
    warm = run(problem, warm=guess_from_solution(problem, fixed.solution))
    bound = fixed.result.objective * (1.0 + RELAX_TOL)
    for outcome in (free, warm):
        assert outcome.status == "solved", outcome.message()
        assert outcome.result.objective <= bound
        assert check(outcome.solution, problem).ok


def test_fixed_footholds_build_the_same_nlp_as_before() -> None:
    """No foothold variables, parameters or runs unless ``optimise``."""
    problem = load_problem(ROOT / "problems" / "seed000_wap2_exo.toml", COARSE)
    nlp = build_nlp(problem)
    assert nlp.footholds is None and nlp.structure_extra == ()
    assert "footholds" not in nlp.layout.globals
    assert nlp.layout.node_params.names() == [name for name, _ in NODE_PARAMS]
    assert [b.name for b in nlp.blocks].count("cost") == 1
    assert "footsteps" not in nlp.rows.families
    sol = run(problem).solution
    np.testing.assert_array_equal(sol.footholds, sol.footholds_nominal)


def test_a_periodic_walk_keeps_its_last_footholds() -> None:
    problem = load_problem(ROOT / "problems" / "seed001_human_like.toml", COARSE)
    problem = problem.replace(_free_around_nominal(problem))
    plan = plan_for(problem, build_schedule(problem))
    last = [max(j for j, s in enumerate(plan.sides) if s is side) for side in SIDES]
    assert all(plan.free[j] < 0 for j in last)
    assert plan.n_free == problem.gait.n_steps - 2


def test_solution_round_trip_keeps_the_foothold_arrays(free_solved: Any,
                                                        tmp_path: Path) -> None:
    _, outcome, sol = free_solved
    np.testing.assert_array_equal(sol.footholds, outcome.solution.footholds)
    assert sol.foothold_side.dtype.kind == "U"
    assert list(sol.foothold_side) == list(outcome.solution.foothold_side)
    path = tmp_path / "solution.npz"
    outcome.solution.save(path)
    with np.load(path, allow_pickle=False) as data:
        assert data["footholds"].shape == (len(sol.foothold_side), 2)
        assert data["phase_durations"].shape == (3 * 4 + 2,)


@pytest.mark.parametrize(("overrides", "field", "fragment"), [
    ({"gait.footsteps.step_length_min": 0.4}, "gait.footsteps.step_length_max",
     "must be >= gait.footsteps.step_length_min"),
    ({"gait.footsteps.step_width_max": 0.15}, "gait.footsteps.step_width_max",
     "must be >= gait.footsteps.step_width_min"),
    ({"gait.footsteps.step_width_min": 0.05}, "gait.footsteps.step_width_min",
     "soles overlap"),
    ({"gait.footsteps.nominal_box": -0.1}, "gait.footsteps.nominal_box", ">= 0"),
    ({"gait.footsteps.optimise": "yes"}, "gait.footsteps.optimise", "true or false"),
    ({"gait.footsteps.optimise": False, "gait.timing.optimise": False, "gait.speed": 0.2},
     "gait.speed", "needs gait.footsteps.optimise"),
    ({"gait.speed": -1.0}, "gait.speed", "> 0"),
    ({"solver.name": "banded"}, "gait.footsteps.optimise", "solver.name = 'banded'"),
    ({"solver.name": "fatrop"}, "gait.footsteps.optimise", "solver.name = 'fatrop'"),
    ({"gait.footsteps.step_lenght_max": 0.3}, "gait.footsteps.step_lenght_max",
     "did you mean 'step_length_max'"),
    ({"gait.heel_toe.enabled": True, "gait.swing_height": 0.06}, "gait.footsteps.optimise",
     "gait.heel_toe.enabled"),
    # the combination is named even where rolling feet alone would be refused for another
    # reason (the bundled walk's 4 cm swing is below the rolls' rise)
    ({"gait.heel_toe.enabled": True}, "gait.footsteps.optimise", "gait.heel_toe.enabled"),
])
def test_bad_footstep_input_names_the_field(overrides: dict[str, Any], field: str,
                                            fragment: str) -> None:
    with pytest.raises(ProblemError) as info:
        load_problem(FREE, overrides)
    assert info.value.field == field, str(info.value)
    assert fragment in info.value.message
    assert field in str(info.value)


def test_a_periodic_walk_of_two_steps_has_no_free_foothold() -> None:
    with pytest.raises(ProblemError) as info:
        load_problem(ROOT / "problems" / "seed001_human_like.toml",
                     {"gait.n_steps": 2, "gait.footsteps.optimise": True})
    assert info.value.field == "gait.footsteps.optimise"
    assert "no free foothold" in info.value.message


def test_a_periodic_walk_refuses_a_target_speed() -> None:
    """Its last footholds repeat the first shifted by the walk: the speed is fixed."""
    with pytest.raises(ProblemError) as info:
        load_problem(ROOT / "problems" / "seed001_human_like.toml",
                     {"gait.footsteps.optimise": True, "gait.speed": 0.15})
    assert info.value.field == "gait.speed"
    assert "fixed at 0.1 m/s" in info.value.message


def _average_speed(sol: Solution, problem: GaitProblem) -> float:
    """Mean of the last two footholds' x less the first two's, over the walking time."""
    x = sol.footholds[:, 0]
    return float((x[-2:].mean() - x[:2].mean())
                 / (problem.gait.n_steps * problem.gait.step_period))


@pytest.mark.parametrize("target", [0.15, 0.25])
def test_the_target_speed_term_sets_the_walking_speed(target: float) -> None:
    problem = load_problem(FREE, {**COARSE, "gait.speed": target,
                                  "gait.footsteps.nominal_box": 0.3})
    outcome = run(problem)
    assert outcome.status == "solved", outcome.message()
    # the quadratic penalty leaves v - target = (gradient of the other terms) / (2 w_speed),
    # about 1e-6 m/s here; 1e-3 m/s is a tenth of a centimetre per second
    assert abs(_average_speed(outcome.solution, problem) - target) < 1e-3
    assert outcome.report()["footsteps"]["average_speed_m_s"] == pytest.approx(
        _average_speed(outcome.solution, problem), abs=1e-12)
    assert check(outcome.solution, problem).ok


def test_an_unreachable_target_speed_takes_the_longest_steps_allowed() -> None:
    problem = load_problem(FREE, {**COARSE, "gait.speed": 1.0,
                                  "gait.footsteps.nominal_box": 0.5})
    outcome = run(problem)
    assert outcome.status == "solved", outcome.message()
    nominal = problem.replace({"gait.speed": 0.25})
    assert _average_speed(outcome.solution, problem) > _average_speed(run(nominal).solution,
                                                                      nominal)
    pairs = _steps_oracle(outcome.solution.footholds, outcome.solution.foothold_side)
    lengths = [outcome.solution.footholds[j, 0] - outcome.solution.footholds[p, 0]
               for j, p in pairs]
    assert max(lengths) > problem.gait.footsteps.step_length_max - 1e-6


def test_the_stability_margin_weight_keeps_the_hips_inside_the_reach() -> None:
    base = load_problem(ROOT / "problems" / "seed000_wap2_exo.toml", COARSE)
    plain = run(base)
    rewarded_problem = base.replace({"objective.stability_margin": 1.0})
    rewarded = run(rewarded_problem)
    assert rewarded.status == "solved"
    assert rewarded.result.solver == "ipopt"
    assert rewarded.result.fallback is not None
    assert "objective.stability_margin" in rewarded.result.fallback
    # the stance hips move towards the middle of the annulus: by 2 cm here (39 -> 61 mm)
    assert rewarded.check.stability_min_margin > plain.check.stability_min_margin + 0.01
    assert check(rewarded.solution, rewarded_problem).ok
    with pytest.raises(ProblemError) as info:
        base.replace({"objective.stability_margin": 1.0, "solver.name": "banded"})
    assert info.value.field == "objective.stability_margin"


def test_free_steps_verify_whole_body_through_the_correction_loop() -> None:
    """The chosen footholds go through IK, inverse dynamics and the correction loop."""
    problem = load_problem(FREE, COARSE)
    outcome = run(problem, verify=True)
    assert outcome.status == "solved"
    assert outcome.verification is not None and outcome.verification.ok, \
        outcome.verification.reasons if outcome.verification else None
    assert outcome.correction is not None and outcome.correction.converged
    sol = outcome.solution
    # the corrected plan held the polygons for the whole-body ZMP (tens of mm from the
    # point mass's here), and its ankles are those of its own chosen footholds
    assert np.max(np.abs(sol.zmp_correction)) > 0.01
    assert check(sol, problem).ok
    chosen = build_schedule(problem, sol.footholds)
    np.testing.assert_allclose(outcome.verification.ankle_left_planned, chosen.ankle_left,
                               atol=1e-12)
    assert np.max(np.linalg.norm(sol.footholds - sol.footholds_nominal, axis=1)) > 0.01


def test_step_regularity_evens_out_the_steps() -> None:
    """With a speed to reach, the regularity weight trades uneven steps for even ones."""
    overrides = {**COARSE, "gait.speed": 0.3, "gait.footsteps.nominal_box": 0.5,
                 "gait.footsteps.step_length_max": 0.5}
    spread = {}
    for weight in (0.0, 10.0):
        problem = load_problem(FREE, {**overrides, "objective.step_regularity": weight})
        sol = run(problem).solution
        pairs = _steps_oracle(sol.footholds, sol.foothold_side)
        lengths = np.array([sol.footholds[j, 0] - sol.footholds[p, 0] for j, p in pairs])
        spread[weight] = float(np.ptp(lengths[1:]))  # the first step starts the stagger
    assert spread[10.0] < 0.5 * spread[0.0]


def test_banded_forced_past_validation_is_a_one_line_solve_error() -> None:
    """A problem whose solver was switched to banded without validation: a SolveError
    naming the field (the command line prints it on one line), never a traceback."""
    import dataclasses

    from optgait.errors import SolveError
    from optgait.nlp.solve import solve

    problem = load_problem(FREE, COARSE)
    forced = dataclasses.replace(problem, solver=dataclasses.replace(
        problem.solver, name=SolverName.BANDED))
    with pytest.raises(SolveError) as info:
        solve(build_nlp(forced))
    assert "gait.footsteps.optimise" in str(info.value)
    assert "\n" not in str(info.value)


def test_refining_a_free_solution_keeps_its_chosen_footholds(free_solved: Any) -> None:
    from optgait.wholebody.verify import refine

    problem, _, sol = free_solved
    fine_problem, fine = refine(problem, sol, 0.01)
    chosen = build_schedule(fine_problem, sol.footholds)
    np.testing.assert_allclose(fine.ankle_left, chosen.ankle_left, atol=1e-12)
    assert np.max(np.abs(fine.ankle_left[:, :2] - build_schedule(fine_problem).ankle_left[:, :2])
                  ) > 0.01


def test_the_footprints_figure_shows_nominal_and_chosen_footholds(free_solved: Any) -> None:
    from optgait.plot.gait import NOMINAL_LABEL, footprints_figure

    _, _, sol = free_solved
    fig = footprints_figure(sol)
    ax = fig.axes[0]
    nominal = [line for line in ax.lines if line.get_gid() == "sole-nominal"]
    moved = np.linalg.norm(sol.footholds - sol.footholds_nominal, axis=1) > 1e-6
    assert len(nominal) == int(moved.sum()) > 0
    for line, j in zip(nominal, np.flatnonzero(moved), strict=True):  # drawn where nominal
        xy = np.asarray(line.get_xydata())
        np.testing.assert_allclose(xy[:-1].mean(axis=0), sol.footholds_nominal[j]
                                   + sol.sole_left.mean(axis=0) * (sol.foothold_side[j] == "left")
                                   + sol.sole_right.mean(axis=0) * (sol.foothold_side[j] != "left"),
                                   atol=1e-12)
    labels = fig.legends[0].get_texts() if fig.legends else []
    assert NOMINAL_LABEL in [t.get_text() for t in labels]
    fixed = load_problem(ROOT / "problems" / "seed000_wap2_exo.toml", COARSE)
    fixed_fig = footprints_figure(run(fixed).solution)
    assert not [line for line in fixed_fig.axes[0].lines if line.get_gid() == "sole-nominal"]


def test_the_report_says_whether_the_support_rows_were_the_exact_hull(
        free_solved: Any) -> None:
    from optgait.footholds import hull_order_kept

    _, outcome, sol = free_solved
    assert outcome.report()["footsteps"]["support_polygon_exact"] is True
    assert hull_order_kept(sol)
    # the left foot's second foothold moved 1 m back, behind the right one: another
    # corner pair bridges the soles, so the nominal rows were not that hull
    j = int(np.flatnonzero(sol.foothold_side == "left")[1])
    moved = sol.footholds.copy()
    moved[j, 0] -= 1.0
    ankle = sol.ankle_left.copy()
    on = np.linalg.norm(ankle[:, :2] - sol.footholds[j], axis=1) < 1e-9
    ankle[on, 0] -= 1.0
    import dataclasses

    assert not hull_order_kept(dataclasses.replace(sol, footholds=moved, ankle_left=ankle))


def _lp_feasible(problem: GaitProblem) -> bool:
    """Whether some footholds meet the step bounds: a linear programme (SciPy's HiGHS)."""
    from scipy.optimize import linprog

    schedule = build_schedule(problem)
    holds = schedule.footholds
    steps = problem.gait.footsteps
    free = [j for j, fh in enumerate(holds) if _is_free_index(problem, holds, j)]
    col = {j: i for i, j in enumerate(free)}
    n = 2 * len(free)

    def position(j: int, axis: int) -> tuple[np.ndarray, float]:
        row = np.zeros(n)
        if j in col:
            row[2 * col[j] + axis] = 1.0
            return row, 0.0
        return row, float(holds[j].position[axis])

    a_ub: list[np.ndarray] = []
    b_ub: list[float] = []
    width_min = (steps.step_width_min if steps.step_width_min is not None
                 else 2.0 * problem.foot.inner)
    for j, fh in enumerate(holds):
        before = [i for i, o in enumerate(holds) if o.side is not fh.side
                  and o.t_on <= fh.t_on + 1e-9 and o.t_off >= fh.t_on - 1e-9]
        if fh.t_on <= 1e-9 or not before:
            continue
        p = max(before, key=lambda i: holds[i].t_on)
        sign = 1.0 if fh.side is Side.LEFT else -1.0
        for axis, lo, hi, s in ((0, steps.step_length_min, steps.step_length_max, 1.0),
                                (1, width_min, steps.step_width_max, sign)):
            (rj, cj), (rp, cp) = position(j, axis), position(p, axis)
            diff_row, diff_const = s * (rj - rp), s * (cj - cp)
            a_ub += [diff_row, -diff_row]
            b_ub += [hi - diff_const, diff_const - lo]
    bounds = [(None, None)] * n
    if steps.nominal_box is not None:
        bounds = [(float(holds[j].position[a]) - steps.nominal_box,
                   float(holds[j].position[a]) + steps.nominal_box)
                  for j in free for a in (0, 1)]
    if not a_ub:
        return True
    res = linprog(np.zeros(n), A_ub=np.array(a_ub), b_ub=np.array(b_ub), bounds=bounds,
                  method="highs")
    return bool(res.status == 0)


def _is_free_index(problem: GaitProblem, holds: Any, j: int) -> bool:
    """Every landed foothold, less the last of each foot on a periodic walk (module rule)."""
    if holds[j].t_on <= 1e-9:
        return False
    if problem.constraints.boundary.kind.value == "periodic":
        last = max(i for i, o in enumerate(holds) if o.side is holds[j].side)
        return j != last
    return True


def test_unreachable_step_bounds_are_refused_exactly_when_no_footholds_meet_them() -> None:
    """Random bounds on a rest-to-rest and a periodic walk: the interval pass of
    ``check_reachable`` against a linear programme over the same footholds."""
    rng = np.random.default_rng(15)
    cases = [(FREE, {}), (ROOT / "problems" / "seed001_human_like.toml",
                          {"gait.footsteps.optimise": True})]
    seen = {True: 0, False: 0}
    for path, base in cases:
        nominal = load_problem(path, base)
        inner, gait = nominal.foot.inner, nominal.gait
        for _ in range(40):
            lo = float(rng.uniform(0.0, 2.0 * gait.step_length))
            w_lo = float(rng.uniform(2.0 * inner, max(2.0 * gait.step_width, 3.0 * inner)))
            overrides = {**base,
                         "gait.footsteps.step_length_min": lo,
                         "gait.footsteps.step_length_max":
                             lo + float(rng.uniform(0.0, gait.step_length)),
                         "gait.footsteps.step_width_min": w_lo,
                         "gait.footsteps.step_width_max": w_lo + float(rng.uniform(0.0, 0.1)),
                         "gait.footsteps.nominal_box": float(rng.choice([0.01, 0.05, 0.3]))}
            problem = load_problem(path, overrides)
            expected = _lp_feasible(problem)
            try:
                plan_for(problem, build_schedule(problem))
                refused = None
            except ProblemError as exc:
                refused = exc
            assert (refused is None) == expected, (overrides, refused)
            if refused is not None:
                assert refused.field.startswith("gait.footsteps.")
                assert "widen" in refused.message
            seen[expected] += 1
    assert min(seen.values()) >= 10, seen  # both verdicts exercised


def test_unreachable_step_bounds_fail_the_command_before_any_solve(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from optgait.cli import main

    code = main(["solve", str(FREE), "--out", str(tmp_path / "out"), "--no-figures",
                 "--set", "gait.footsteps.nominal_box=0.01",
                 "--set", "gait.footsteps.step_length_min=0.25"])
    assert code == 2  # bad input, as every refused field
    assert "gait.footsteps.nominal_box" in capsys.readouterr().err
    assert not (tmp_path / "out" / "solution.npz").exists()
