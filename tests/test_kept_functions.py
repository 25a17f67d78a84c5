"""The node functions ``build_nlp`` keeps per thread give the NLP a fresh build would.

``build_nlp`` keeps each family's node function by its settings, the layout and
``structure_settings``, on the premise that the rows read the problem's numbers only through
the parameters. Oracle: the same problem built in a new thread (nothing kept there), after
other numbers filled this thread's store; the node functions are compared by value at random
inputs, and the bounds and row labels as arrays.
"""

from __future__ import annotations

import threading
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from optgait.nlp.build import Nlp, build_nlp
from optgait.problem import load_problem

ROOT = Path(__file__).resolve().parent.parent
FIXED = ["seed000_wap2_exo.toml", "seed001_human_like.toml", "seed001_human_like_sec4.toml",
         "seed002_biped14_walk.toml"]
COARSE = {"discretisation.dt": 0.05}
OTHER_NUMBERS = {"constraints.friction.mu": 0.31, "constraints.friction.min_normal_force": 7.0,
                 "constraints.zmp.margin": 0.004, "objective.jerk": 3e-4,
                 "objective.zmp_tracking": 2.5, "gait.step_period": 1.1, "gait.D": 0.0025,
                 "constraints.stability_circle.margin": 0.003}


def _in_new_thread(path: Path, overrides: dict[str, object]) -> Nlp:
    out: list[Nlp] = []
    worker = threading.Thread(target=lambda: out.append(build_nlp(load_problem(path,
                                                                               overrides))))
    worker.start()
    worker.join()
    return out[0]


def _same_values(kept: ca.Function, fresh: ca.Function, rng: np.random.Generator) -> None:
    args = [rng.uniform(-1.0, 1.0, kept.size1_in(i)) for i in range(kept.n_in())]
    for _ in range(3):
        np.testing.assert_array_equal(np.asarray(kept(*args)), np.asarray(fresh(*args)))
        args = [rng.uniform(-2.0, 2.0, a.shape) for a in args]


@pytest.mark.parametrize("name", FIXED)
def test_kept_functions_are_those_a_fresh_build_makes(name: str) -> None:
    path = ROOT / "problems" / name
    overrides: dict[str, object] = dict(COARSE)
    build_nlp(load_problem(path, overrides))  # this thread keeps the bundled numbers' blocks
    other = {**overrides, **{k: v for k, v in OTHER_NUMBERS.items()
                             if not (name.startswith("seed001_human_like.") and k == "gait.D")}}
    kept = build_nlp(load_problem(path, other))
    fresh = _in_new_thread(path, other)
    assert [(b.name, b.m) for b in kept.blocks] == [(b.name, b.m) for b in fresh.blocks]
    np.testing.assert_array_equal(kept.lbg, fresh.lbg)
    np.testing.assert_array_equal(kept.ubg, fresh.ubg)
    np.testing.assert_array_equal(kept.p_value, fresh.p_value)
    assert kept.rows.labels == fresh.rows.labels
    rng = np.random.default_rng(7)
    for a, b in zip(kept.blocks, fresh.blocks, strict=True):
        assert a.fun is not b.fun  # the other thread built its own
        _same_values(a.fun, b.fun, rng)


def test_one_structure_is_built_once_per_thread() -> None:
    path = ROOT / "problems" / "seed002_biped14_walk.toml"
    first = build_nlp(load_problem(path, COARSE))
    second = build_nlp(load_problem(path, {**COARSE, "constraints.friction.mu": 0.2}))
    assert all(a.fun is b.fun for a, b in zip(first.blocks, second.blocks, strict=True))
    # a switch that changes the expressions is another structure
    other = build_nlp(load_problem(path, {**COARSE, "constraints.stability_circle.hip_angle":
                                          False}))
    circle = [b for b in other.blocks if b.name == "stability_circle"]
    assert circle and all(b.fun is not a.fun for b in circle for a in first.blocks)


def test_free_footholds_are_built_afresh() -> None:
    path = ROOT / "problems" / "seed000_wap2_free_steps.toml"
    overrides = {**COARSE, "gait.timing.optimise": False}
    first = build_nlp(load_problem(path, overrides))
    second = build_nlp(load_problem(path, overrides))
    assert not any(a.fun is b.fun for a, b in zip(first.blocks, second.blocks, strict=True))
