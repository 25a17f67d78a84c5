"""The swing-leg reach family against NumPy: its rows, the check's recomputation, and the
solved plans of both backends.

The oracle computes the hip by forward kinematics of the point-mass model (CoM shifted by
half the hip width and the hip offset), the annulus by forward kinematics of the two-link
leg at the knee limits (``oracles.leg_reach``) and the thigh angle by intersecting the
thigh and shank circles (``oracles.hip_flexion``); the library's rows share none of that
code.
"""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
import oracles
import pytest
from conftest import coarse_problem

from optgait.check import check
from optgait.nlp import banded
from optgait.nlp.build import Nlp, build_nlp, families_of
from optgait.nlp.constraints.base import Symbols
from optgait.nlp.constraints.swing_reach import SwingReach
from optgait.pipeline import run
from optgait.problem import GaitProblem, Side

ON = {"constraints.swing_reach.enabled": True}
"""The family is on by default (optgait.problem.SwingReachConstraint); said where it matters."""

SEED001 = "seed001_human_like"
SEED002 = "seed002_biped14_walk"


def _family(nlp: Nlp, side: Side) -> SwingReach:
    return next(f for f in families_of(nlp.problem)
                if isinstance(f, SwingReach) and f.side is side)


def _reach(problem: GaitProblem) -> tuple[float, float]:
    robot = problem.robot
    margin = problem.constraints.swing_reach.margin
    r_min = oracles.leg_reach(robot.thigh_length, robot.shank_length, robot.knee_flexion_max)
    r_max = oracles.leg_reach(robot.thigh_length, robot.shank_length, robot.knee_flexion_min)
    return r_min + margin, r_max - margin


def _hip(problem: GaitProblem, com: np.ndarray, side: Side) -> np.ndarray:
    robot = problem.robot
    lateral = 0.5 * robot.hip_width * (1.0 if side is Side.LEFT else -1.0)
    return com + np.array([0.0, lateral, -robot.hip_offset])


@pytest.mark.parametrize("name", [SEED001, SEED002])
@pytest.mark.parametrize("side", list(Side))
def test_rows_are_the_annulus_and_hip_range_along_the_swing_path(name: str,
                                                                 side: Side) -> None:
    problem = coarse_problem(name, {**ON, "constraints.swing_reach.margin": 0.007})
    nlp = build_nlp(problem)
    fam = _family(nlp, side)
    nodes = fam.nodes(problem, nlp.schedule)
    np.testing.assert_array_equal(nodes, np.flatnonzero(~nlp.schedule.contact(side)))
    sym = Symbols.create(nlp.layout)
    rows = fam.rows(sym, problem)
    assert rows.labels == (f"{side.value}_inner", f"{side.value}_outer",
                           f"{side.value}_hip_extension", f"{side.value}_hip_flexion")
    fun = ca.Function("f", [sym.x, sym.q, sym.z], [rows.residual])
    lay = nlp.layout
    z = nlp.p_value[lay.node_params.size * lay.n:]
    r_min, r_max = _reach(problem)
    robot = problem.robot
    hip_min, hip_max = math.radians(robot.hip_flexion_min), math.radians(robot.hip_flexion_max)
    rng = np.random.default_rng(13)
    lifted = 0
    for k in rng.choice(nodes, 15):
        ankle = nlp.schedule.ankle(side)[k]
        lifted += ankle[2] > problem.foot.ankle_height + 1e-6  # the swing path, in the air
        # a hip in the sagittal plane of the ankle, 2 cm inside the annulus
        d = rng.uniform(r_min + 0.02, r_max - 0.02)
        psi = rng.uniform(-0.5, 0.5)
        hip = ankle - d * np.array([math.sin(psi), 0.0, -math.cos(psi)])
        com = hip - _hip(problem, np.zeros(3), side)
        x = np.zeros(lay.stage.size)
        x[lay.stage["com"]] = com
        q = np.asarray(lay.node_param_matrix(nlp.p_value)[:, k]).ravel()
        got = np.asarray(fun(x, q, z)).ravel()
        theta = oracles.hip_flexion(hip, ankle, robot.thigh_length, robot.shank_length)
        # sqrt(|v|^2 + 1e-12) moves d by < 2e-12 m, beta by < 1e-10 rad (cf. test_constraints)
        np.testing.assert_allclose(got, [d - r_min, r_max - d, theta - hip_min,
                                         hip_max - theta], rtol=0, atol=1e-9)
    assert lifted > 0


@pytest.mark.parametrize("solver", ["ipopt", "banded"])
def test_solved_plans_keep_the_swing_legs_in_reach(solver: str) -> None:
    """Seed 002 (the trailing swing leg at its reach after lift-off), both backends."""
    problem = coarse_problem(SEED002, {**ON, "solver.name": solver})
    outcome = run(problem)
    assert outcome.status == "solved", outcome.message()
    sol = outcome.solution
    r_min, r_max = _reach(problem)
    slack = []
    for side, ankle, contact in ((Side.LEFT, sol.ankle_left, sol.contact_left),
                                 (Side.RIGHT, sol.ankle_right, sol.contact_right)):
        d = np.linalg.norm(ankle - _hip(problem, sol.com, side), axis=1)[~contact]
        slack.append(np.minimum(d - r_min, r_max - d))
    worst = float(np.concatenate(slack).min())
    # the solvers' constraint tolerance (1e-7 to 1e-9) on a row that is active here
    assert worst >= -1e-6
    assert worst <= 1e-4  # active: the family constrains this walk
    fc = outcome.check.families["swing_reach"]
    assert fc.ok and fc.margin == pytest.approx(worst, abs=1e-9)
    if solver == "banded":  # composed into the spline form like every other family
        nlp = outcome.nlp
        form = banded._form(nlp)
        names = {nlp.blocks[i].name for i, _, _ in form.columns if i >= 0}
        assert "swing_reach" in names


def test_switched_off_the_check_reports_but_does_not_fail_it() -> None:
    problem = coarse_problem(SEED002, {"constraints.swing_reach.enabled": False})
    nlp = build_nlp(problem)
    assert "swing_reach" not in nlp.rows.families
    outcome = run(problem)
    fc = outcome.check.families["swing_reach"]
    assert not fc.enabled and fc.ok
    # without the family the trailing leg overreaches (the reason it exists)
    assert fc.margin < -1e-4
    # and the check of the same arrays with the family switched on names it
    on = check(outcome.solution, coarse_problem(SEED002, ON))
    assert "swing_reach" in [f.name for f in on.violated()]
