"""Problem files: loading, overrides, strict validation and its error messages."""

from __future__ import annotations

import copy
import dataclasses
import math
import typing
from pathlib import Path
from typing import Any

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from optgait.errors import ProblemError
from optgait.problem import (
    BoundaryKind,
    GaitProblem,
    Robot,
    Side,
    ZmpReference,
    annulus,
    load_problem,
    parse_override,
    problem_from_dict,
)

ROOT = Path(__file__).resolve().parent.parent
PROBLEMS = sorted((ROOT / "problems").glob("*.toml"))
SEED002 = ROOT / "problems" / "seed002_biped14_walk.toml"


def _flatten(tree: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    flat: dict[str, Any] = {}
    for key, value in tree.items():
        path = f"{prefix}.{key}" if prefix else key
        if isinstance(value, dict):
            flat.update(_flatten(value, path))
        else:
            flat[path] = value
    return flat


def _expect(fn: Any, field: str, *fragments: str) -> ProblemError:
    """Call ``fn``, require a ProblemError on ``field`` whose message has every fragment."""
    with pytest.raises(ProblemError) as info:
        fn()
    exc = info.value
    assert type(exc) is ProblemError
    assert exc.field == field, f"field {exc.field!r} != {field!r}: {exc}"
    for fragment in fragments:
        assert fragment in exc.message, f"{fragment!r} not in {exc.message!r}"
    # The string form names where the error is, for the one-line CLI message.
    assert field in str(exc)
    return exc


def _seed(overrides: dict[str, Any]) -> Any:
    return lambda: load_problem(SEED002, overrides)


def _write(tmp_path: Path, text: str, name: str = "p.toml") -> Path:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


# --------------------------------------------------------------------------------------
# Bundled files


def test_bundled_problems_exist() -> None:
    assert SEED002 in PROBLEMS


@pytest.mark.parametrize("path", PROBLEMS, ids=lambda p: p.name)
def test_bundled_problem_loads_and_round_trips(path: Path) -> None:
    problem = load_problem(path)
    assert isinstance(problem, GaitProblem)
    raw = problem.to_dict()
    again = problem_from_dict(raw)
    assert again == problem
    assert again.to_dict() == raw
    # to_dict() is plain data: no enums or dataclasses left.
    for key, value in _flatten(raw).items():
        if isinstance(value, list):  # foot.vertices: [[x, y], ...]
            assert all(type(c) is float for point in value for c in point), key
            continue
        assert type(value) in (str, int, float, bool), key


def test_seed002_values_are_read() -> None:
    problem = load_problem(SEED002)
    assert problem.name == "seed002_biped14_walk"
    assert problem.gait.step_length == pytest.approx(0.14)
    assert problem.gait.n_steps == 4
    assert isinstance(problem.gait.n_steps, int)
    assert problem.constraints.boundary.kind is BoundaryKind.REST_TO_REST
    assert problem.objective.zmp_reference is ZmpReference.SUPPORT_CENTRE
    with pytest.raises(dataclasses.FrozenInstanceError):
        problem.gait.step_length = 0.3  # type: ignore[misc]


def test_defaults_are_a_valid_problem() -> None:
    assert problem_from_dict({}) == GaitProblem()


# --------------------------------------------------------------------------------------
# Overrides


def _changed_paths(a: GaitProblem, b: GaitProblem) -> set[str]:
    before, after = _flatten(a.to_dict()), _flatten(b.to_dict())
    assert before.keys() == after.keys()
    return {k for k in before if before[k] != after[k]}


@pytest.mark.parametrize("length", [0.3, -0.1])
def test_override_changes_exactly_that_field(tmp_path: Path, length: float) -> None:
    # The default robot (0.8 m legs) reaches a 0.3 m step; seed002's 0.3 m legs do not.
    path = _write(tmp_path, 'name = "defaults"\n[gait]\nstep_length = 0.2\n')
    changed = load_problem(path, {"gait.step_length": length})
    assert changed.gait.step_length == length
    assert _changed_paths(load_problem(path), changed) == {"gait.step_length"}


def test_override_of_a_bundled_problem_changes_exactly_that_field() -> None:
    changed = load_problem(SEED002, {"gait.step_length": 0.2})
    assert changed.gait.step_length == 0.2
    assert _changed_paths(load_problem(SEED002), changed) == {"gait.step_length"}
    # 0.3 m puts seed002's hips out of its legs' reach in the staggered stance.
    _expect(_seed({"gait.step_length": 0.3}), "robot.com_height", "reach")


def test_replace_changes_exactly_that_field_and_validates() -> None:
    base = load_problem(SEED002)
    changed = base.replace({"gait.step_length": 0.2})
    assert changed == dataclasses.replace(
        base, gait=dataclasses.replace(base.gait, step_length=0.2))
    assert base.gait.step_length == pytest.approx(0.14)  # the original is untouched
    _expect(lambda: base.replace({"gait.takeoff": 1.5, "gait.landing": 1.5}), "gait.landing")
    exc = _expect(lambda: base.replace({"gait.step_lenght": 0.3}), "gait.step_lenght",
                  "did you mean 'step_length'")
    assert exc.source == "--set"


def test_override_adds_a_missing_section() -> None:
    # seed002 has no [constraints.dynamics] table.
    problem = load_problem(SEED002, {"constraints.dynamics.enabled": False})
    assert problem.constraints.dynamics.enabled is False


@pytest.mark.parametrize(("text", "key", "value"), [
    ("gait.step_length=0.3", "gait.step_length", 0.3),
    ("  gait.step_length =  0.3 ", "gait.step_length", 0.3),
    ("gait.n_steps=6", "gait.n_steps", 6),
    ("constraints.zmp.enabled=false", "constraints.zmp.enabled", False),
    ("objective.zmp_reference=human_like", "objective.zmp_reference", "human_like"),
    ('objective.zmp_reference="human_like"', "objective.zmp_reference", "human_like"),
    ("description=a=b", "description", "a=b"),
    ("gait.step_length=inf", "gait.step_length", math.inf),
])
def test_parse_override(text: str, key: str, value: Any) -> None:
    got = parse_override(text)
    assert got == (key, value)
    assert type(got[1]) is type(value)


def test_parse_override_bare_word_reaches_the_enum() -> None:
    problem = load_problem(SEED002, dict([parse_override("objective.zmp_reference=human_like")]))
    assert problem.objective.zmp_reference is ZmpReference.HUMAN_LIKE


def test_parse_override_without_equals() -> None:
    exc = _expect(lambda: parse_override("gait.step_length"), "gait.step_length", "KEY=VALUE")
    assert exc.source == "--set"


def test_parse_override_empty_key() -> None:
    _expect(lambda: parse_override(" =0.3"), " =0.3", "empty")


# --------------------------------------------------------------------------------------
# Single-field errors


def test_unknown_key_suggests_the_closest() -> None:
    exc = _expect(_seed({"gait.step_lenght": 0.3}), "gait.step_lenght",
                  "unknown key 'step_lenght'", "did you mean 'step_length'")
    assert exc.source == "--set"


def test_unknown_key_in_a_file_suggests_the_closest(tmp_path: Path) -> None:
    path = _write(tmp_path, "[gait]\nstep_lenght = 0.3\n")
    exc = _expect(lambda: load_problem(path), "gait.step_lenght", "did you mean 'step_length'")
    assert exc.source == str(path)


def test_unknown_key_without_a_close_match_lists_the_valid_keys() -> None:
    exc = _expect(_seed({"gait.zzqqxx": 1.0}), "gait.zzqqxx", "unknown key 'zzqqxx'")
    assert "did you mean" not in exc.message
    assert "step_length" in exc.message and "n_steps" in exc.message


def test_unknown_section() -> None:
    raw = load_problem(SEED002).to_dict()
    raw["gaitt"] = {"step_length": 0.3}
    _expect(lambda: problem_from_dict(raw, "x.toml"), "gaitt",
            "unknown key 'gaitt' at the top level", "did you mean 'gait'")


def test_unknown_section_via_override() -> None:
    with pytest.raises(ProblemError) as info:
        load_problem(SEED002, {"gaitt.step_length": 0.3})
    assert info.value.field.startswith("gaitt")
    assert "did you mean 'gait'" in info.value.message


def test_unknown_nested_section() -> None:
    _expect(_seed({"constraints.zmpp.margin": 0.0}), "constraints.zmpp.margin",
            "unknown key 'zmpp' in [constraints]", "did you mean 'zmp'")


def test_section_given_a_value() -> None:
    raw = load_problem(SEED002).to_dict()
    raw["gait"] = 3
    _expect(lambda: problem_from_dict(raw), "gait", "must be a table")
    _expect(_seed({"gait": 3}), "gait", "section")
    _expect(_seed({"gait.D.x": 3}), "gait.D.x", "not a section")


@pytest.mark.parametrize(("key", "value", "fragment"), [
    ("gait.step_length", "0.3", "must be a number, got a string"),
    ("robot.mass", True, "must be a number, got a boolean"),
    ("gait.n_steps", 4.0, "must be an integer, got a number"),
    ("solver.max_iter", "300", "must be an integer, got a string"),
    ("constraints.zmp.enabled", 1, "must be true or false, got an integer"),
    ("constraints.com_height.D_free", "true", "must be true or false, got a string"),
    ("name", 7, "must be a string, got an integer"),
    ("robot.urdf", ["a.urdf"], "must be a string, got an array"),
])
def test_wrong_type(key: str, value: Any, fragment: str) -> None:
    _expect(_seed({key: value}), key, fragment)


def test_wrong_type_in_a_file(tmp_path: Path) -> None:
    path = _write(tmp_path, "[gait]\nn_steps = 4.5\n")
    exc = _expect(lambda: load_problem(path), "gait.n_steps", "must be an integer")
    assert exc.source == str(path)


@pytest.mark.parametrize(("section", "key", "token"), [
    ("gait", "step_length", "nan"),
    ("robot", "mass", "inf"),
    ("robot", "com_height", "+inf"),
    ("foot", "heel", "-inf"),
    ("constraints.friction", "mu", "-nan"),
])
def test_non_finite_in_a_file(tmp_path: Path, section: str, key: str, token: str) -> None:
    path = _write(tmp_path, f"[{section}]\n{key} = {token}\n")
    _expect(lambda: load_problem(path), f"{section}.{key}", "must be finite")


@pytest.mark.parametrize("token", ["NaN", "Inf", "-Infinity", "+INF"])
def test_non_finite_spelled_otherwise_on_the_command_line(token: str) -> None:
    """Not TOML numbers (TOML spells them nan, inf), so read as strings: still non-finite."""
    key, value = parse_override(f"constraints.friction.mu={token}")
    with pytest.raises(ProblemError) as info:
        load_problem(ROOT / "problems" / "seed001_human_like.toml", {key: value})
    assert info.value.field == "constraints.friction.mu"
    assert f"must be finite, got {token}" in info.value.message


@pytest.mark.parametrize(("key", "value", "fragments"), [
    ("robot.mass", -1.0, ("must be > 0 kg", "got -1")),
    ("robot.mass", 0, ("must be > 0 kg",)),
    ("gait.step_period", 0.0, ("must be > 0 s", "got 0")),
    ("gait.takeoff", -0.1, ("must be >= 0 s",)),
    ("gait.n_steps", 0, ("must be >= 1",)),
    ("gait.n_steps", 1001, ("must be <= 1000",)),
    ("robot.knee_flexion_max", 181.0, ("must be <= 180 deg",)),
    ("robot.knee_flexion_min", 180.0, ("must be < 180 deg",)),
    ("solver.print_level", 13, ("must be <= 12",)),
    ("discretisation.dt", -0.01, ("must be > 0 s",)),
])
def test_out_of_range(key: str, value: Any, fragments: tuple[str, ...]) -> None:
    _expect(_seed({key: value}), key, *fragments)


@pytest.mark.parametrize(("key", "value"), [
    ("objective.zmp_reference", "humanlike"),
    ("objective.zmp_reference", "HUMAN_LIKE"),
    ("gait.first_swing", 1),
    ("constraints.boundary.kind", ["periodic"]),
])
def test_enum_invalid_choice_lists_the_allowed_values(key: str, value: Any) -> None:
    exc = _expect(_seed({key: value}), key, repr(value), "allowed")
    enum_type = {"objective.zmp_reference": ZmpReference, "gait.first_swing": Side,
                 "constraints.boundary.kind": BoundaryKind}[key]
    for member in enum_type:
        assert repr(member.value) in exc.message


# --------------------------------------------------------------------------------------
# Cross-field errors


def test_double_support_must_fit_in_the_step() -> None:
    _expect(_seed({"gait.takeoff": 1.5, "gait.landing": 1.5, "gait.step_period": 3.0}),
            "gait.landing", "= 3 s does not fit in gait.step_period = 3 s")
    _expect(_seed({"gait.takeoff": 2.0, "gait.landing": 1.5, "gait.step_period": 3.0}),
            "gait.landing", "3.5 s")
    # Just below the period is fine.
    ok = load_problem(SEED002, {"gait.takeoff": 1.4, "gait.landing": 1.5,
                                "gait.step_period": 3.0})
    assert ok.gait.takeoff == 1.4


def test_foot_without_area() -> None:
    _expect(_seed({"foot.heel": 0.0, "foot.toe": 0.0}), "foot.toe", "no length")
    _expect(_seed({"foot.inner": 0.0, "foot.outer": 0.0}), "foot.outer", "no width")
    # Zero on one side only still leaves a sole.
    assert load_problem(SEED002, {"foot.heel": 0.0}).foot.heel == 0.0


def test_zmp_margin_must_leave_sole_area() -> None:
    _expect(_seed({"constraints.zmp.margin": 0.04}), "constraints.zmp.margin", "no area")
    problem = load_problem(SEED002, {"constraints.zmp.margin": 0.04,
                                     "constraints.zmp.enabled": False})
    assert problem.constraints.zmp.margin == 0.04


def _standing_height_of_hips(problem: GaitProblem) -> float:
    return problem.robot.hip_offset + problem.foot.ankle_height


def test_com_height_beyond_the_legs_reach() -> None:
    problem = load_problem(SEED002)
    _, r_max = annulus(problem.robot)
    too_high = r_max + _standing_height_of_hips(problem) + 0.05
    _expect(_seed({"robot.com_height": too_high}), "robot.com_height", "outside the legs' reach",
            f"{r_max:.3f}")


def test_com_height_below_the_ankles() -> None:
    problem = load_problem(SEED002)
    too_low = 0.5 * _standing_height_of_hips(problem)
    _expect(_seed({"robot.com_height": too_low}), "robot.com_height", "above the ankles")


def test_com_height_inside_the_reach_is_accepted() -> None:
    problem = load_problem(SEED002)
    r_min, r_max = annulus(problem.robot)
    # Straight above the ankle in a parallel stance with the hips over the feet.
    height = 0.5 * (r_min + r_max) + _standing_height_of_hips(problem)
    ok = load_problem(SEED002, {"robot.com_height": height, "gait.initial_stance": "parallel",
                                "gait.step_width": problem.robot.hip_width})
    assert ok.robot.com_height == pytest.approx(height)


@pytest.mark.parametrize("D", [0.06, -0.01])
def test_free_amplitude_outside_its_bounds(D: float) -> None:
    bounds = {"constraints.com_height.D_min": 0.0, "constraints.com_height.D_max": 0.05}
    _expect(_seed({**bounds, "constraints.com_height.D_free": True, "gait.D": D}), "gait.D",
            "outside", "[0, 0.05]")
    # Not free (or the constraint off): D is not bounded by [D_min, D_max]. Seed 001's 1 m legs
    # reach a 0.935 m CoM raised by 2 x 0.06 m; seed 002's 0.3 m legs do not.
    seed001 = ROOT / "problems" / "seed001_human_like.toml"
    assert load_problem(seed001, {**bounds, "gait.D": D}).gait.D == D
    off = load_problem(SEED002, {**bounds, "gait.D": D, "constraints.com_height.D_free": True,
                                 "constraints.com_height.enabled": False})
    assert off.gait.D == D


def test_amplitude_beyond_the_legs_reach() -> None:
    # Seed 002: hips 0.2615 m above the ankles, outer radius 0.2997 m: 2 D > 0.038 m is too much.
    _expect(_seed({"gait.D": 0.03}), "gait.D", "beyond the legs' reach")


def test_overlapping_soles_and_coarse_grid_and_takeoff() -> None:
    _expect(_seed({"gait.step_width": 0.04}), "gait.step_width", "overlap")
    _expect(_seed({"discretisation.dt": 0.3}), "discretisation.dt", "two intervals")
    seed001 = ROOT / "problems" / "seed001_human_like.toml"
    with pytest.raises(ProblemError) as info:
        load_problem(seed001, {"gait.takeoff": 0.0})
    assert info.value.field == "gait.takeoff"
    assert "human_like" in info.value.message
    assert info.value.source.startswith("--set gait.takeoff")


def test_a_joint_check_names_the_override_that_failed_it() -> None:
    """A reach verdict read from several fields names the ``--set`` of any of them."""
    with pytest.raises(ProblemError) as info:
        load_problem(SEED002, {"gait.step_width": 0.6})  # fine alone, too wide for the legs
    assert info.value.field == "robot.com_height"  # the value reported
    assert info.value.source == "--set gait.step_width=0.6"
    assert "outside the legs' reach" in info.value.message
    with pytest.raises(ProblemError) as info:
        load_problem(SEED002, {"gait.step_width": 0.6, "robot.com_height": 0.5})
    assert info.value.source == "--set robot.com_height=0.5, --set gait.step_width=0.6"
    with pytest.raises(ProblemError) as info:  # an unrelated override is not blamed
        load_problem(SEED002, {"gait.step_width": 0.6, "objective.jerk": 0.1})
    assert info.value.source == "--set gait.step_width=0.6"


def test_amplitude_bounds_order() -> None:
    _expect(_seed({"constraints.com_height.D_min": 0.1, "constraints.com_height.D_max": 0.05}),
            "constraints.com_height.D_max", "D_min")


@pytest.mark.parametrize("key", ["gait.standing_start", "gait.standing_end"])
def test_periodic_boundary_with_standing_time(key: str) -> None:
    standing = {"gait.standing_start": 0.0, "gait.standing_end": 0.0}
    _expect(_seed({**standing, key: 1.0, "constraints.boundary.kind": "periodic"}),
            "constraints.boundary.kind", "periodic", "standing")
    ok = load_problem(SEED002, {**standing, "constraints.boundary.kind": "periodic"})
    assert ok.constraints.boundary.kind is BoundaryKind.PERIODIC


@pytest.mark.parametrize(("overrides", "field", "fragment"), [
    ({"robot.knee_flexion_min": 150.0}, "robot.knee_flexion_max", "knee_flexion_min"),
    ({"robot.hip_flexion_min": 90.0}, "robot.hip_flexion_max", "hip_flexion_min"),
    ({"constraints.friction.margin": 0.7}, "constraints.friction.margin", "mu"),
    ({"discretisation.dt": 5.0}, "discretisation.dt", "two intervals"),
    ({"discretisation.dt": 1e-5}, "discretisation.dt", "at most"),
])
def test_other_inconsistent_combinations(overrides: dict[str, Any], field: str,
                                         fragment: str) -> None:
    _expect(_seed(overrides), field, fragment)


def test_file_errors(tmp_path: Path) -> None:
    missing = tmp_path / "missing.toml"
    exc = _expect(lambda: load_problem(missing), "", "no such file")
    assert exc.source == str(missing)
    bad = _write(tmp_path, "[gait\nstep_length = 0.3\n", "bad.toml")
    exc = _expect(lambda: load_problem(bad), "", "not valid TOML")
    assert exc.source == str(bad)
    _expect(lambda: load_problem(tmp_path), "", "cannot read")


def test_annulus() -> None:
    robot = Robot(thigh_length=0.4, shank_length=0.3, knee_flexion_min=0.0,
                  knee_flexion_max=180.0)
    assert annulus(robot) == pytest.approx((0.1, 0.7))
    bent = Robot(thigh_length=0.4, shank_length=0.3, knee_flexion_min=90.0,
                 knee_flexion_max=179.0)
    r_min, r_max = annulus(bent)
    assert r_max == pytest.approx(0.5)
    assert 0.1 < r_min < r_max


# --------------------------------------------------------------------------------------
# Bugs found while writing these tests: huge values must be ProblemErrors too.


@pytest.mark.parametrize(("key", "value"), [
    ("gait.n_steps", 10**400),
    ("robot.mass", 10**400),
    ("robot.com_height", 1e200),
    ("gait.step_width", 1e200),
    ("gait.step_length", -1e200),
], ids=["n_steps-10**400", "mass-10**400", "com_height-1e200", "step_width-1e200",
        "step_length--1e200"])
def test_huge_values_are_problem_errors(key: str, value: Any) -> None:
    with pytest.raises(ProblemError) as info:
        load_problem(SEED002, {key: value})
    assert info.value.field


@pytest.mark.parametrize("value_text", ["1" * 5000, "[" * 5000, "[" * 3000 + "]" * 3000],
                         ids=["5000-digits", "5000-open-brackets", "3000-nested-arrays"])
def test_parse_override_pathological_values(value_text: str) -> None:
    try:
        key, _ = parse_override("gait.n_steps=" + value_text)
    except ProblemError as exc:
        assert exc.field
    else:
        assert key == "gait.n_steps"


@pytest.mark.parametrize("value_text", ["1" * 5000, "[" * 3000 + "]" * 3000],
                         ids=["5000-digits", "3000-nested-arrays"])
def test_pathological_toml_file_is_a_problem_error(tmp_path: Path, value_text: str) -> None:
    path = _write(tmp_path, f"[gait]\nn_steps = {value_text}\n")
    with pytest.raises(ProblemError) as info:
        load_problem(path)
    assert info.value.source == str(path)


# --------------------------------------------------------------------------------------
# Properties


def _field_paths(cls: Any = GaitProblem, prefix: str = "") -> list[str]:
    """Every dotted path of the schema, sections included."""
    paths = []
    hints = typing.get_type_hints(cls)
    for f in dataclasses.fields(cls):
        path = f"{prefix}.{f.name}" if prefix else f.name
        paths.append(path)
        if dataclasses.is_dataclass(hints[f.name]):
            paths.extend(_field_paths(hints[f.name], path))
    return paths


BASE = load_problem(SEED002).to_dict()
KNOWN_PATHS = sorted(set(_field_paths()) | set(_flatten(BASE)))
SECTIONS = ["", *sorted({p.rpartition(".")[0] for p in KNOWN_PATHS if "." in p})]

_scalars = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([math.nan, math.inf, -math.inf, 1e308, -1e308, 1e200, 1e-320, -0.0, -1.0,
                     0.5, 3.0]),
    st.integers(),
    st.sampled_from([0, 1, -1, 2**63, 10**400, -(10**400)]),
    st.booleans(),
    st.text(max_size=12),
    st.sampled_from(["left", "right", "periodic", "rest_to_rest", "human_like", "ipopt",
                     "mumps", "lip", "none", "parallel"]),
    st.none(),
)
_values = st.recursive(
    _scalars,
    lambda children: st.one_of(st.lists(children, max_size=3),
                               st.dictionaries(st.text(max_size=8), children, max_size=3)),
    max_leaves=6,
)
_new_key = st.builds(lambda section, name: f"{section}.{name}" if section else name,
                     st.sampled_from(SECTIONS), st.text(min_size=1, max_size=10))
_keys = st.one_of(st.sampled_from(KNOWN_PATHS), _new_key)
_NUMBERS = {k: v for k, v in _flatten(BASE).items() if type(v) in (int, float)}


def _scaled(key: str, factor: float) -> tuple[str, Any]:
    """A number field moved by ``factor``, keeping its type (valid more often than not)."""
    base = _NUMBERS[key]
    value = (base or 1.0) * factor
    return key, int(value) if type(base) is int else value


_mutation = st.one_of(
    st.tuples(_keys, _values),
    st.builds(_scaled, st.sampled_from(sorted(_NUMBERS)),
              st.one_of(st.floats(-3.0, 3.0),
                        st.sampled_from([0.0, -1.0, 1e-300, 1e10, 1e160, -1e160, 1e200,
                                         1e300]))),
)


def _put(tree: dict[str, Any], key: str, value: Any) -> None:
    *parents, last = key.split(".")
    node = tree
    for part in parents:
        child = node.get(part)
        if not isinstance(child, dict):
            child = {}
            node[part] = child
        node = child
    node[last] = value


@settings(max_examples=200, deadline=None, derandomize=True, database=None,
          suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(_mutation, min_size=1, max_size=3))
def test_mutated_problem_is_loaded_or_rejected_cleanly(mutations: list[tuple[str, Any]]) -> None:
    raw = copy.deepcopy(BASE)
    for key, value in mutations:
        _put(raw, key, value)
    try:
        problem = problem_from_dict(raw, "mutated.toml")
    except ProblemError as exc:
        assert exc.field or exc.message
        assert isinstance(exc.message, str) and exc.message
        assert exc.source == "mutated.toml"
    else:
        assert isinstance(problem, GaitProblem)
        assert problem_from_dict(problem.to_dict()) == problem


@settings(max_examples=200, deadline=None, derandomize=True, database=None)
@given(st.one_of(st.text(), st.builds(lambda k, v: f"{k}={v}", st.text(), st.text())))
def test_parse_override_on_arbitrary_text(text: str) -> None:
    try:
        key, _ = parse_override(text)
    except ProblemError as exc:
        assert exc.source == "--set"
        assert exc.message
        single_line = "\n" not in text and "\r" not in text
        assert "=" not in text or not text.partition("=")[0].strip() or not single_line
    else:
        assert "=" in text
        assert key == text.partition("=")[0].strip()
        assert key


@settings(max_examples=100, deadline=None, derandomize=True, database=None)
@given(st.one_of(st.floats(allow_nan=False), st.integers(-(2**63), 2**63 - 1)))
def test_parse_override_reads_numbers(number: float) -> None:
    key, value = parse_override(f"gait.step_length={number!r}")
    assert key == "gait.step_length"
    assert value == number
    assert type(value) is type(number)
