"""Numbers printed beside a limit read on the same side of it as the value (optgait.fmt)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from optgait.fmt import number


@pytest.mark.parametrize(("value", "args", "kwargs", "text"), [
    (1.0004, (3, "g"), {"most": 1.0}, "1.0004"),        # was "1 > 1"
    (1.004, (0, "f"), {}, "1"),                          # no limit: rounded as asked
    (100.4, (0, "f"), {"most": 100.0}, "100.4"),         # 100.4 %, not 100 %
    (-0.04, (1, "f"), {"least": -1e-6}, "-0.04"),        # a pulling force stays negative
    (-1e-9, (1, "f"), {"least": -1e-6}, "0.0"),          # within the tolerance: no "-0.0"
    (-0.0, (1, "f"), {}, "0.0"),
    (-1e-7, (1, "f"), {"least": 0.0, "tol": 1e-5}, "0.0"),  # on the limit within tol
    (-2e-5, (1, "f"), {"least": 0.0, "tol": 1e-5}, "-0.00002"),
    (0.99996, (3, "g"), {"most": 1.0}, "1"),             # below the limit: may round to it
    (12.34, (1, "f"), {"most": 100.0}, "12.3"),
    (float("nan"), (1, "f"), {}, "nan"),
    (float("inf"), (3, "g"), {"most": 1.0}, "inf"),
])
def test_cases(value: float, args: tuple[int, str], kwargs: dict[str, float],
               text: str) -> None:
    assert number(value, *args, **kwargs) == text


def test_beyond_a_limit_reads_beyond_it() -> None:
    """Brute force: values just beyond a limit, printed, compare with it as the value does."""
    rng = np.random.default_rng(7)
    for _ in range(2000):
        limit = float(rng.choice([0.0, 1.0, 100.0, -1e-6, 0.05]))
        gap = float(10.0 ** rng.uniform(-12, -1))
        for value, key in ((limit + gap, "most"), (limit - gap, "least")):
            for style, precision in (("f", 0), ("f", 1), ("g", 2), ("g", 3)):
                text = number(value, precision, style, **{key: limit})
                shown = float(text)
                assert (shown > limit) if key == "most" else (shown < limit), \
                    (value, limit, style, precision, text)
                assert not (text.startswith("-") and shown == 0.0), text


def test_within_limits_is_plain_rounding() -> None:
    rng = np.random.default_rng(8)
    for value in rng.uniform(-5, 5, 500):
        assert number(float(value), 2, least=-10.0, most=10.0) == \
            f"{value:.2f}".replace("-0.00", "0.00")
        assert math.isclose(float(number(float(value), 4, "g")), value, rel_tol=1e-3)


def test_unknown_style_is_refused() -> None:
    with pytest.raises(ValueError, match="'f' or 'g'"):
        number(1.0, 2, "e")
