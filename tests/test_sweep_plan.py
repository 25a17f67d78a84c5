"""Sweep plans: parsing, the full grid, random and Latin-hypercube points, up-front validation."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from optgait.sweep.api import plan_from
from optgait.sweep.errors import SweepError
from optgait.sweep.plan import Mode, axes_from, make_plan, parse_axis, resolve


def test_range_is_inclusive_like_linspace() -> None:
    axis = parse_axis("gait.step_length=0.20:0.50:16")
    np.testing.assert_allclose(axis.values, np.linspace(0.2, 0.5, 16), rtol=0, atol=1e-12)
    assert axis.values[0] == 0.2 and axis.values[-1] == 0.5
    # Values are stored as the decimals they stand for, not as 0.30000000000000004.
    assert parse_axis("gait.D=0.1:0.3:3").values == (0.1, 0.2, 0.3)
    assert parse_axis("gait.D=0:0:1").values == (0.0,)


def test_lists_read_toml_values_and_bare_strings() -> None:
    assert parse_axis("gait.n_steps=2,4,6").values == (2, 4, 6)
    assert parse_axis("gait.D=0.01, 0.02").values == (0.01, 0.02)
    assert parse_axis("constraints.boundary.kind=periodic,rest_to_rest").values == (
        "periodic", "rest_to_rest")
    axis = parse_axis("gait.D=0.01:0.04")
    assert axis.continuous and (axis.low, axis.high) == (0.01, 0.04)


@pytest.mark.parametrize(("spec", "message"), [
    ("gait.D", "expected KEY=START:STOP:COUNT"),
    ("=0:1:2", "key before '=' is empty"),
    ("gait.D=", "no values"),
    ("gait.D=0:1:x", "COUNT must be a whole number"),
    ("gait.D=0:1:0", "COUNT must be at least 1"),
    ("gait.D=0:1:1", "COUNT 1 needs START == STOP"),
    ("gait.D=a:1:3", "START must be a number"),
    ("gait.D=0:nan:3", "STOP must be finite"),
    ("gait.D=1:0", "LOW must be below HIGH"),
    ("gait.D=0:1:2:3", "got 4 fields"),
    ("gait.D=0.1,,0.2", "an empty value"),
    ("gait.D=0.1,0.1", "listed twice"),
    ("gait.D=1:1.0000000000001:3", "not distinct"),
])
def test_bad_specs_are_refused_with_the_reason(spec: str, message: str) -> None:
    with pytest.raises(SweepError, match=message):
        parse_axis(spec)


def test_full_grid_is_the_product_with_the_last_axis_fastest() -> None:
    plan = plan_from(["gait.step_length=0.2:0.4:3", "gait.D=0,0.01"])
    expected = [{"gait.step_length": a, "gait.D": b}
                for a, b in itertools.product([0.2, 0.3, 0.4], [0.0, 0.01])]
    assert list(plan.points) == expected
    assert plan.mode is Mode.GRID and plan.keys == ("gait.step_length", "gait.D")


def test_mapping_and_strings_give_the_same_plan() -> None:
    a = plan_from({"gait.step_length": "0.2:0.4:3", "gait.D": [0.0, 0.01]})
    b = plan_from(["gait.step_length=0.2:0.4:3", "gait.D=0.0,0.01"])
    assert a.digest() == b.digest()
    assert plan_from(["gait.D=0.0,0.02"]).digest() != plan_from(["gait.D=0.0,0.01"]).digest()


def test_plan_errors() -> None:
    with pytest.raises(SweepError, match="swept twice"):
        axes_from(["gait.D=0,1", "gait.D=2,3"])
    with pytest.raises(SweepError, match="at least one axis"):
        make_plan([])
    with pytest.raises(SweepError, match="needs a COUNT"):
        plan_from(["gait.D=0:0.05"])
    with pytest.raises(SweepError, match="at least 1"):
        plan_from(["gait.D=0:0.05"], random=0)
    with pytest.raises(SweepError, match="exclude each other"):
        plan_from(["gait.D=0:0.05"], random=3, lhs=3)


def test_random_points_are_reproducible_and_inside_the_axes() -> None:
    grid = ["gait.D=0:0.05", "gait.n_steps=2,4,6"]
    a = plan_from(grid, random=50, seed=7)
    assert a.points == plan_from(grid, random=50, seed=7).points
    assert a.points != plan_from(grid, random=50, seed=8).points
    d = np.array([p["gait.D"] for p in a.points])
    assert d.min() >= 0.0 and d.max() <= 0.05
    assert {p["gait.n_steps"] for p in a.points} == {2, 4, 6}


@pytest.mark.parametrize("n", [1, 7, 40])
def test_latin_hypercube_has_one_point_per_stratum_of_every_axis(n: int) -> None:
    plan = plan_from(["gait.D=0:0.05", "gait.step_length=0.1:0.5", "robot.mass=20:60"],
                     lhs=n, seed=3)
    for key, (low, high) in {"gait.D": (0, 0.05), "gait.step_length": (0.1, 0.5),
                             "robot.mass": (20, 60)}.items():
        u = (np.array([p[key] for p in plan.points]) - low) / (high - low)
        strata = np.clip(np.floor(u * n).astype(int), 0, n - 1)
        assert sorted(strata) == list(range(n)), key


def test_a_discrete_axis_in_a_latin_hypercube_is_balanced() -> None:
    plan = plan_from(["gait.n_steps=2,4", "gait.D=0:0.05"], lhs=10, seed=0)
    counts = [sum(p["gait.n_steps"] == v for p in plan.points) for v in (2, 4)]
    assert counts == [5, 5]


def test_invalid_points_are_recorded_not_raised(coarse) -> None:
    problem = coarse("seed001_human_like")
    # takeoff + landing must stay below the step period (2 s): 1.7 + 0.4 is not.
    plan = plan_from(["gait.takeoff=0.5,1.7"])
    points = resolve(problem, plan)
    assert points[0].problem is not None and points[0].error is None
    assert points[0].problem.gait.takeoff == 0.5
    assert points[1].problem is None
    assert "gait" in (points[1].error or "") and "takeoff" in (points[1].error or "")


def test_an_unknown_key_stops_the_plan_with_a_suggestion(coarse) -> None:
    problem = coarse("seed001_human_like")
    with pytest.raises(SweepError, match="step_length"):
        resolve(problem, plan_from(["gait.step_lenght=0.2,0.3"]))
    with pytest.raises(SweepError, match="section"):
        resolve(problem, plan_from(["gait=1,2"]))
