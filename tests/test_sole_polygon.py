"""Explicit sole polygons (``foot.vertices``): validation, mirroring, support polygons, NLP.

Inside-ness is decided here by barycentric coordinates (a triangle) and by Qhull (the hull of
both soles), independently of ``optgait.geometry``'s half-planes.
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import PROBLEM_DIR
from scipy.spatial import Delaunay

from optgait.errors import ProblemError
from optgait.pipeline import run
from optgait.problem import Side, load_problem, sole_polygon
from optgait.schedule import build_schedule

SEED002 = PROBLEM_DIR / "seed002_biped14_walk.toml"
TRIANGLE = [[-0.0575, 0.0175], [0.1025, -0.0225], [0.1025, 0.0575]]


def _barycentric_inside(tri: np.ndarray, p: np.ndarray, margin: float = 0.0) -> np.ndarray:
    """Points (M, 2) at least ``margin`` inside a triangle (3, 2), by barycentric weights."""
    a, b, c = tri
    m = np.column_stack([b - a, c - a])
    lam = np.linalg.solve(m, (p - a).T).T
    w = np.column_stack([1.0 - lam.sum(axis=1), lam])
    # distance from each edge = weight of the opposite vertex x its height
    area2 = abs(np.linalg.det(m))
    heights = np.array([area2 / np.linalg.norm(c - b), area2 / np.linalg.norm(c - a),
                        area2 / np.linalg.norm(b - a)])
    return np.all(w * heights >= margin - 1e-12, axis=1)


@pytest.mark.parametrize(("vertices", "words"), [
    ([[0.1, 0.0], [-0.05, 0.03]], "3 to 4 vertices"),
    ([[0.0, 0.0], [0.1, 0.0], [0.2, 0.0]], "no area"),
    ([[-0.05, 0.0], [0.1, 0.05], [0.1, -0.05]], "clockwise"),
    ([[-0.05, -0.04], [0.1, -0.04], [0.0, -0.03], [-0.05, 0.04]], "convex"),
    ([[-0.05, -0.04], [0.1, -0.04], [0.1, 0.04], [0.02, 0.0], [-0.05, 0.04]], "3 to 4"),
    ([[-0.05, "a"], [0.1, -0.04], [0.1, 0.04]], "number"),
    ([0.1, 0.2, 0.3], "[x, y]"),
])
def test_bad_vertices_are_refused_naming_the_field(vertices: list, words: str) -> None:
    with pytest.raises(ProblemError) as info:
        load_problem(SEED002, {"foot.vertices": vertices})
    assert "foot.vertices" in str(info.value) and words in str(info.value)


def test_margin_must_leave_an_area_of_the_polygon() -> None:
    with pytest.raises(ProblemError) as info:
        load_problem(SEED002, {"constraints.zmp.margin": 0.04})
    assert "constraints.zmp.margin" in str(info.value)


def test_rectangle_stays_the_default_and_the_right_sole_is_mirrored() -> None:
    rect = load_problem(PROBLEM_DIR / "seed001_human_like.toml")
    assert rect.foot.vertices is None
    f = rect.foot
    assert sole_polygon(f, Side.LEFT) == [(-f.heel, -f.inner), (f.toe, -f.inner),
                                         (f.toe, f.outer), (-f.heel, f.outer)]
    tri = load_problem(SEED002).foot
    left = np.array(sole_polygon(tri, Side.LEFT))
    right = np.array(sole_polygon(tri, Side.RIGHT))
    np.testing.assert_allclose(left, TRIANGLE)
    # the mirror image, still counter-clockwise (positive shoelace area)
    assert {(x, -y) for x, y in left.tolist()} == {tuple(p) for p in right.tolist()}
    x, y = right[:, 0], right[:, 1]
    assert 0.5 * np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y) == pytest.approx(0.0064)


def test_the_seed002_triangle_is_the_models_sole_points() -> None:
    from optgait.wholebody.models import model_for

    problem = load_problem(SEED002)
    wb = model_for(problem)
    np.testing.assert_allclose(wb.sole_left[:, :2], sole_polygon(problem.foot, Side.LEFT))
    right = np.array(sole_polygon(problem.foot, Side.RIGHT))
    assert {tuple(np.round(p, 12)) for p in wb.sole_right[:, :2]} == \
        {tuple(np.round(p, 12)) for p in right}


def test_support_polygons_are_the_triangles_and_their_hull() -> None:
    problem = load_problem(SEED002, {"discretisation.dt": 0.05})
    s = build_schedule(problem)
    rng = np.random.default_rng(7)
    for k in range(s.n):
        sides = [side for side in Side if s.contact(side)[k]]
        soles = [s.ankle(side)[k, :2] + (s.sole_left if side is Side.LEFT else s.sole_right)
                 for side in sides]
        pts = np.vstack(soles)
        probe = pts.mean(axis=0) + rng.uniform(-0.2, 0.2, size=(200, 2))
        inside = np.min(s.polygon_b[k] - probe @ s.polygon_a[k].T, axis=1) >= 0.0
        if len(sides) == 1:
            oracle = _barycentric_inside(soles[0], probe)
        else:
            oracle = Delaunay(pts).find_simplex(probe) >= 0
        assert np.array_equal(inside, oracle), f"node {k}"


def test_nlp_keeps_the_zmp_in_the_triangle() -> None:
    problem = load_problem(SEED002, {"discretisation.dt": 0.05})
    outcome = run(problem, verify=False)
    assert outcome.status == "solved"
    sol = outcome.solution
    margin = problem.constraints.zmp.margin
    single = sol.contact_left ^ sol.contact_right
    for side, sole in ((Side.LEFT, sol.sole_left), (Side.RIGHT, sol.sole_right)):
        stance = single & (sol.contact_left if side is Side.LEFT else sol.contact_right)
        ankle = (sol.ankle_left if side is Side.LEFT else sol.ankle_right)[stance, :2]
        rel = sol.zmp[stance] - ankle
        assert _barycentric_inside(np.asarray(sole), rel, margin - 1e-6).all()
