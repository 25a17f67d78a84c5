"""Sweep plans: which parameter values each point of a sweep gets.

An axis is one dotted problem key and the values it may take, written as on the command line:

- ``KEY=START:STOP:COUNT``: ``COUNT`` evenly spaced values from ``START`` to ``STOP``
  inclusive (like ``numpy.linspace``);
- ``KEY=a,b,c``: exactly these values (each read as a TOML value, else as a bare string, as
  ``--set`` does), e.g. ``constraints.boundary.kind=periodic,rest_to_rest``;
- ``KEY=LOW:HIGH``: the continuous interval, for random and Latin-hypercube plans only.

A full grid is the Cartesian product of the axes (the last axis varies fastest). A random plan
draws ``N`` points uniformly (discrete axes pick one of their values); a Latin-hypercube plan
draws ``N`` points with exactly one point in each of ``N`` equal strata of every axis. Both are
reproducible from ``seed``. Points are numbered from 0 in plan order; the number is the
point's identity in the database.
"""

from __future__ import annotations

import dataclasses
import enum
import hashlib
import itertools
import json
import math
import types
import typing
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from optgait.errors import ProblemError
from optgait.problem import GaitProblem, parse_override
from optgait.sweep.errors import SweepError

Value = float | int | str | bool
SIGNIFICANT = 12
"""Significant digits kept of a computed float value, so that 0.1 + 0.2 is stored as 0.3."""
MAX_POINTS = 100_000
"""Largest plan accepted unless the caller raises the limit (``--max-points N``): at a
tenth of a second per point on a coarse grid this is hours of work, and far more on a fine
one."""


class Mode(str, enum.Enum):
    """How the points of a plan are chosen."""

    GRID = "grid"
    """Every combination of the axes' values."""
    RANDOM = "random"
    """Independent uniform draws."""
    LHS = "lhs"
    """Latin hypercube: one point per stratum of every axis."""


@dataclass(frozen=True)
class Axis:
    """One swept key: a finite list of values, or a continuous interval ``[low, high]``."""

    key: str
    """Dotted problem key, e.g. ``gait.step_length``."""
    values: tuple[Value, ...] = ()
    """The values of a discrete axis (empty for an interval)."""
    low: float | None = None
    """Lower end of a continuous interval (in the key's unit)."""
    high: float | None = None
    """Upper end of a continuous interval (in the key's unit)."""

    @property
    def continuous(self) -> bool:
        """The axis is an interval (sampled), not a list of values."""
        return not self.values

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form."""
        if self.continuous:
            return {"key": self.key, "low": self.low, "high": self.high}
        return {"key": self.key, "values": list(self.values)}


@dataclass(frozen=True)
class Plan:
    """The axes, how points are drawn from them, and the resulting points."""

    axes: tuple[Axis, ...]
    mode: Mode
    points: tuple[dict[str, Value], ...]
    """One mapping key -> value per point, in plan order."""
    seed: int | None = None
    """Seed of a random or Latin-hypercube plan."""

    @property
    def keys(self) -> tuple[str, ...]:
        """The swept keys, in the order given."""
        return tuple(axis.key for axis in self.axes)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form: the specification and every point."""
        return {"mode": self.mode.value, "seed": self.seed,
                "axes": [axis.to_dict() for axis in self.axes],
                "points": [dict(p) for p in self.points]}

    def digest(self) -> str:
        """SHA-256 of the canonical JSON of :meth:`to_dict` (identifies the plan)."""
        return digest(self.to_dict())


def digest(data: Any) -> str:
    """SHA-256 hex digest of ``data`` as canonical JSON (sorted keys, no spaces)."""
    text = json.dumps(data, sort_keys=True, separators=(",", ":"), allow_nan=False)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def _clean(value: float) -> float:
    """``value`` rounded to :data:`SIGNIFICANT` digits (exact decimals print as typed)."""
    return float(f"{value:.{SIGNIFICANT}g}")


def _number(text: str, spec: str, what: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise SweepError(f"--grid {spec}: {what} must be a number, got {text!r}") from None
    if not math.isfinite(value):
        raise SweepError(f"--grid {spec}: {what} must be finite, got {text!r}")
    return value


def _too_many(count: int, max_points: int) -> SweepError:
    return SweepError(f"--grid: the plan has {count:,} points, above the limit of "
                      f"{max_points:,} (pass --max-points N, or max_points=N, to allow more)")


def parse_axis(spec: str, max_points: int = MAX_POINTS) -> Axis:
    """Parse one ``--grid`` specification (see the module docstring for the forms).

    A ``COUNT`` above ``max_points`` is refused before any value is computed.
    """
    if "=" not in spec:
        raise SweepError(f"--grid {spec}: expected KEY=START:STOP:COUNT, KEY=a,b,c or "
                         "KEY=LOW:HIGH")
    key, _, body = spec.partition("=")
    key, body = key.strip(), body.strip()
    if not key:
        raise SweepError(f"--grid {spec}: the key before '=' is empty")
    if not body:
        raise SweepError(f"--grid {spec}: no values after '='")
    if ":" in body:
        parts = [part.strip() for part in body.split(":")]
        if len(parts) == 2:
            low, high = (_number(parts[0], spec, "LOW"), _number(parts[1], spec, "HIGH"))
            if not low < high:
                raise SweepError(f"--grid {spec}: LOW must be below HIGH, got {low:g} and "
                                 f"{high:g}")
            return Axis(key, low=low, high=high)
        if len(parts) != 3:
            raise SweepError(f"--grid {spec}: a range is START:STOP:COUNT or LOW:HIGH, got "
                             f"{len(parts)} fields")
        start, stop = _number(parts[0], spec, "START"), _number(parts[1], spec, "STOP")
        try:
            count = int(parts[2])
        except ValueError:
            raise SweepError(f"--grid {spec}: COUNT must be a whole number, got "
                             f"{parts[2]!r}") from None
        if count < 1:
            raise SweepError(f"--grid {spec}: COUNT must be at least 1, got {count}")
        if count > max_points:
            raise _too_many(count, max_points)
        if count == 1 and start != stop:
            raise SweepError(f"--grid {spec}: COUNT 1 needs START == STOP (or give the value "
                             "alone)")
        values = tuple(dict.fromkeys(_clean(v) for v in np.linspace(start, stop, count)))
        if len(values) != count:
            raise SweepError(f"--grid {spec}: the {count} values are not distinct at "
                             f"{SIGNIFICANT} significant digits")
        return Axis(key, values=values)
    items = [item.strip() for item in body.split(",")]
    if any(not item for item in items):
        raise SweepError(f"--grid {spec}: an empty value in the list")
    values_list = [parse_override(f"{key}={item}")[1] for item in items]
    for value in values_list:
        if not isinstance(value, (int, float, str, bool)):
            raise SweepError(f"--grid {spec}: {value!r} is not a single value")
    if len(set(map(repr, values_list))) != len(values_list):
        raise SweepError(f"--grid {spec}: a value is listed twice")
    return Axis(key, values=tuple(values_list))


def axes_from(grid: Mapping[str, Any] | Sequence[str],
              max_points: int = MAX_POINTS) -> tuple[Axis, ...]:
    """Axes from ``--grid`` strings or from a mapping key -> spec string or sequence of values.

    ``{"gait.D": "0:0.05:11", "gait.step_length": [0.2, 0.3]}`` and
    ``["gait.D=0:0.05:11", "gait.step_length=0.2,0.3"]`` give the same axes.
    """
    if isinstance(grid, Mapping):
        axes = []
        for key, spec in grid.items():
            if isinstance(spec, str):
                axes.append(parse_axis(f"{key}={spec}", max_points))
            elif isinstance(spec, (tuple, list, np.ndarray)):
                values = tuple(v.item() if isinstance(v, np.generic) else v for v in spec)
                if not values:
                    raise SweepError(f"grid {key}: no values")
                axes.append(parse_axis(f"{key}=" + ",".join(map(_toml, values))))
            else:
                raise SweepError(f"grid {key}: give a spec string ('0.2:0.5:4') or a list of "
                                 f"values, got {type(spec).__name__}")
    else:
        axes = [parse_axis(spec, max_points) for spec in grid]
    keys = [axis.key for axis in axes]
    for key in keys:
        if keys.count(key) > 1:
            raise SweepError(f"--grid {key}: the key is swept twice")
    return tuple(axes)


def _toml(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return json.dumps(value)
    return repr(value)


def make_plan(axes: Sequence[Axis], mode: Mode = Mode.GRID, n: int | None = None,
              seed: int = 0, max_points: int = MAX_POINTS) -> Plan:
    """The points of ``axes`` drawn as ``mode`` asks (``n`` points for random and LHS).

    Raises:
        SweepError: No axis, a bad point count, or more than ``max_points`` points (refused
            before any point is made).

    """
    axes = tuple(axes)
    if not axes:
        raise SweepError("--grid: give at least one axis, e.g. --grid gait.D=0:0.05:11")
    if max_points < 1:
        raise SweepError(f"--max-points must be at least 1, got {max_points}")
    size = math.prod(len(a.values) for a in axes) if mode is Mode.GRID else (n or 0)
    if size > max_points:
        raise _too_many(size, max_points)
    if mode is Mode.GRID:
        if n is not None:
            raise SweepError("a full grid takes no point count (that is --random N or --lhs N)")
        for axis in axes:
            if axis.continuous:
                raise SweepError(f"--grid {axis.key}={axis.low:g}:{axis.high:g}: a full grid "
                                 "needs a COUNT (START:STOP:COUNT) or a list; an interval is "
                                 "for --random N or --lhs N")
        points = tuple(dict(zip([a.key for a in axes], combo, strict=True))
                       for combo in itertools.product(*(a.values for a in axes)))
        return Plan(axes, mode, points)
    if n is None or n < 1:
        raise SweepError(f"--{mode.value}: the number of points must be at least 1, got {n}")
    rng = np.random.default_rng(seed)
    if mode is Mode.RANDOM:
        unit = rng.random((n, len(axes)))
    else:  # one draw inside each of the n strata of every axis, strata shuffled per axis
        strata = np.column_stack([rng.permutation(n) for _ in axes])
        unit = (strata + rng.random((n, len(axes)))) / n
    points = tuple({axis.key: _from_unit(axis, float(u)) for axis, u in zip(axes, row,
                                                                             strict=True)}
                   for row in unit)
    return Plan(axes, mode, points, seed=seed)


def _from_unit(axis: Axis, u: float) -> Value:
    """The value of ``axis`` at ``u`` in [0, 1): a point of the interval or a list index."""
    if axis.continuous:
        assert axis.low is not None and axis.high is not None
        return _clean(axis.low + u * (axis.high - axis.low))
    return axis.values[min(int(u * len(axis.values)), len(axis.values) - 1)]


@dataclass(frozen=True)
class Resolved:
    """A point with its validated problem, or the reason its problem is invalid."""

    index: int
    values: dict[str, Value]
    problem: GaitProblem | None
    error: str | None
    """The validation message when ``problem`` is None."""


def check_keys(problem: GaitProblem, plan: Plan) -> None:
    """Refuse a swept key that is not a field of the problem, with the field suggestion."""
    raw = problem.to_dict()
    for axis in plan.axes:
        node: Any = raw
        for part in axis.key.split("."):
            node = node.get(part, KeyError) if isinstance(node, dict) else KeyError
        if node is KeyError or isinstance(node, dict):
            try:
                problem.replace({axis.key: 0}, source="--grid")
            except ProblemError as exc:
                raise SweepError(str(exc)) from None
            raise SweepError(f"--grid {axis.key}: not a field of the problem")


def field_of(key: str) -> tuple[Any, Mapping[str, Any]]:
    """The type (``None`` of an optional field removed) and metadata of a problem field.

    Raises:
        SweepError: ``key`` is not a value field of :class:`~optgait.problem.GaitProblem`.

    """
    cls: Any = GaitProblem
    parts = key.split(".")
    for i, part in enumerate(parts):
        fields = {f.name: f for f in dataclasses.fields(cls)}
        if part not in fields:
            raise SweepError(f"--grid {key}: not a field of the problem")
        hint = typing.get_type_hints(cls)[part]
        if typing.get_origin(hint) in (typing.Union, types.UnionType):
            hint = next(a for a in typing.get_args(hint) if a is not type(None))
        if i == len(parts) - 1:
            if dataclasses.is_dataclass(hint):
                raise SweepError(f"--grid {key}: is a section; sweep one of its fields")
            return hint, fields[part].metadata
        if not dataclasses.is_dataclass(hint):
            raise SweepError(f"--grid {key}: {'.'.join(parts[:i + 1])} is a value, not a "
                             "section")
        cls = hint
    raise SweepError(f"--grid {key}: not a field of the problem")  # pragma: no cover


def unit_of(key: str) -> str:
    """The unit of a problem field (``""`` when it has none or is not a field)."""
    try:
        unit = str(field_of(key)[1].get("unit", ""))
    except SweepError:
        return ""
    return "" if unit == "1" else unit


def _typed_value(key: str, hint: Any, meta: Mapping[str, Any], value: Value) -> Value:
    """``value`` as the field ``key`` takes it, or a :class:`SweepError` saying why not."""
    where = f"--grid {key}={value}"
    if isinstance(hint, type) and issubclass(hint, enum.Enum):
        allowed = [m.value for m in hint]
        if value not in allowed:
            raise SweepError(f"{where}: not an allowed value (allowed: "
                             + ", ".join(map(str, allowed)) + ")")
        return value
    if hint is bool:
        if not isinstance(value, bool):
            raise SweepError(f"{where}: {key} is true or false")
        return value
    if hint is str:
        if not isinstance(value, str):
            raise SweepError(f"{where}: {key} is a string")
        return value
    if hint not in (int, float):
        raise SweepError(f"--grid {key}: a field of this kind cannot be swept")
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        hint_range = " (a range is START:STOP:COUNT, e.g. 0:0.03:4)" \
            if isinstance(value, str) and ".." in value else ""
        raise SweepError(f"{where}: {key} must be a number, got {value!r}{hint_range}")
    if hint is int:
        if isinstance(value, float):
            if not value.is_integer():
                raise SweepError(f"{where}: {key} must be an integer (give whole values, "
                                 "e.g. 1:4:4 or 1,2,3,4)")
            value = int(value)
    unit = meta.get("unit", "")
    unit_text = f" {unit}" if unit and unit != "1" else ""
    for bound, ok, symbol in (("gt", float.__gt__, ">"), ("ge", float.__ge__, ">="),
                              ("lt", float.__lt__, "<"), ("le", float.__le__, "<=")):
        if bound in meta and not ok(float(value), float(meta[bound])):
            raise SweepError(f"{where}: {key} must be {symbol} {meta[bound]:g}{unit_text}")
    return value


def typed(plan: Plan) -> Plan:
    """``plan`` with every value checked against its problem field's type and bounds.

    Exactly integral floats of an integer field become integers (``gait.n_steps=1:4:4``
    gives 1, 2, 3, 4); every other mismatch (a string for a number, ``0..0.03``, 1.5 for an
    integer, a value outside the field's fixed bounds, an interval over an integer field) is
    refused before any point runs. Checks that involve several fields stay per point
    (:func:`resolve`).

    Raises:
        SweepError: The first value the field cannot take.

    """
    axes = []
    maps: dict[str, dict[str, Value]] = {}
    for axis in plan.axes:
        hint, meta = field_of(axis.key)
        if axis.continuous:
            if hint is not float:
                raise SweepError(f"--grid {axis.key}={axis.low:g}:{axis.high:g}: an interval "
                                 f"needs a number field; give {axis.key} a list of values")
            assert axis.low is not None and axis.high is not None
            _typed_value(axis.key, hint, meta, axis.low)
            _typed_value(axis.key, hint, meta, axis.high)
            axes.append(axis)
            continue
        values = tuple(_typed_value(axis.key, hint, meta, v) for v in axis.values)
        if len(set(values)) != len(values):
            raise SweepError(f"--grid {axis.key}: a value is listed twice")
        maps[axis.key] = {repr(old): new for old, new in zip(axis.values, values, strict=True)}
        axes.append(dataclasses.replace(axis, values=values))
    points = tuple({k: maps[k][repr(v)] if k in maps else v for k, v in point.items()}
                   for point in plan.points)
    return dataclasses.replace(plan, axes=tuple(axes), points=points)


def refuse_overlap(overrides: Mapping[str, Any], plan: Plan) -> None:
    """Refuse a key both fixed (``--set``) and swept (``--grid``): the grid would win."""
    both = [key for key in plan.keys if key in overrides]
    if both:
        raise SweepError(f"--set {both[0]} and --grid {both[0]}: a key is either fixed or "
                         "swept; drop one of them")


def resolve(problem: GaitProblem, plan: Plan) -> list[Resolved]:
    """Every point's problem, validated up front; an invalid point carries its message."""
    check_keys(problem, plan)
    out = []
    for index, values in enumerate(plan.points):
        try:
            out.append(Resolved(index, dict(values), problem.replace(dict(values), "--grid"),
                                None))
        except ProblemError as exc:
            out.append(Resolved(index, dict(values), None, str(exc)))
    return out
