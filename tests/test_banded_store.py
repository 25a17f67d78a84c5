"""The banded form kept on disk (``banded._StoredForm``): a later process loads it.

Oracles: the form made from the NLP's symbolic functions, evaluated at scattered inputs, and a
solve in a real second process, whose solution must equal this process's to the bit.
"""

from __future__ import annotations

import hashlib
import json
import os
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from optgait.nlp import banded, compiled
from optgait.nlp.build import Nlp, build_nlp
from optgait.nlp.solve import SolverCache, solve
from optgait.problem import load_problem

ROOT = Path(__file__).resolve().parent.parent
WALK = ROOT / "problems" / "seed002_biped14_walk.toml"
COARSE = {"discretisation.dt": 0.05}


@pytest.fixture(scope="module")
def _cache_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """This module's cache: its libraries are compiled once for its tests."""
    return tmp_path_factory.mktemp("store_cache")


@pytest.fixture(autouse=True)
def _cache(_cache_dir: Path, monkeypatch: pytest.MonkeyPatch) -> Iterator[None]:
    """No stored form at the start of a test, none made by another test or process."""
    if compiled.compiler() is None:
        pytest.skip("no C compiler: forms are not compiled, so none is stored")
    monkeypatch.setenv("OPTGAIT_CACHE_DIR", str(_cache_dir))
    for path in _cache_dir.rglob("*_form_*.json"):
        path.unlink()
    banded.forget_forms()
    yield
    banded.forget_forms()  # the forms of this cache are not left to other tests


def _nlp(**overrides: object) -> Nlp:
    return build_nlp(load_problem(WALK, {**COARSE, **overrides}))


def _digest(w: np.ndarray) -> str:
    return hashlib.sha256(np.ascontiguousarray(w, dtype=np.float64).tobytes()).hexdigest()


def test_the_stored_form_evaluates_as_the_made_one() -> None:
    nlp = _nlp()
    store = banded._StoredForm.of(nlp)
    assert store is not None and not store.path.exists()
    made = banded.BandedForm.create(nlp)
    assert made.compiled and made.loops is not None and store.path.exists()
    loaded = store.load()
    assert loaded is not None and loaded.compiled and loaded.loops is not None
    assert (loaded.nb, loaded.slack, loaded.columns, loaded.n_rows) == (
        made.nb, made.slack, made.columns, made.n_rows)
    rng = np.random.default_rng(7)
    for fun_made, fun_loaded in ((made.values, loaded.values),
                                 (made.derivatives, loaded.derivatives)):
        args = [rng.uniform(0.5, 1.5, fun_made.size1_in(i)) for i in range(fun_made.n_in())]
        for a, b in zip(fun_made(*args), fun_loaded(*args), strict=True):
            assert np.asarray(a).tobytes() == np.asarray(b).tobytes()  # one library: the bit
    assert made.boundary is not None and loaded.boundary is not None
    args = [rng.uniform(0.5, 1.5, made.boundary.size1_in(i))
            for i in range(made.boundary.n_in())]
    assert np.asarray(made.boundary(*args)).tobytes() == np.asarray(
        loaded.boundary(*args)).tobytes()


def test_a_new_process_loads_the_stored_form_and_solves_to_the_bit() -> None:
    result = solve(_nlp(), SolverCache())
    assert result.success and result.solver == "banded"
    store = banded._StoredForm.of(_nlp())
    assert store is not None and store.path.exists()
    made = store.path.stat().st_mtime_ns
    script = (
        "import hashlib, sys\n"
        "import numpy as np\n"
        "from optgait.nlp import banded\n"
        "from optgait.nlp.build import build_nlp\n"
        "from optgait.nlp.solve import SolverCache, solve\n"
        "from optgait.problem import load_problem\n"
        f"nlp = build_nlp(load_problem({str(WALK)!r}, {COARSE!r}))\n"
        "assert banded._StoredForm.of(nlp).load() is not None\n"
        "r = solve(nlp, SolverCache())\n"
        "print(r.success, r.iterations, hashlib.sha256(r.w.tobytes()).hexdigest())\n")
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                         env=env, check=True, timeout=120)
    assert out.stdout.split() == ["True", str(result.iterations), _digest(result.w)]
    assert store.path.stat().st_mtime_ns == made  # loaded, not made and stored again


def test_another_structure_or_format_is_another_file(monkeypatch: pytest.MonkeyPatch) -> None:
    plain = banded._StoredForm.of(_nlp())
    no_friction = banded._StoredForm.of(_nlp(**{"constraints.friction.enabled": False}))
    other_numbers = banded._StoredForm.of(_nlp(**{"constraints.friction.mu": 0.31}))
    assert plain is not None and no_friction is not None and other_numbers is not None
    assert plain.path != no_friction.path
    assert plain.path == other_numbers.path  # numbers are parameters: one form
    monkeypatch.setattr(banded, "STORE_FORMAT", banded.STORE_FORMAT + 1)
    again = banded._StoredForm.of(_nlp())
    assert again is not None and again.path != plain.path


def test_a_damaged_or_orphaned_stored_form_is_made_again() -> None:
    nlp = _nlp()
    store = banded._StoredForm.of(nlp)
    assert store is not None
    made = banded.BandedForm.create(nlp)
    good = json.loads(store.path.read_text())
    store.path.write_text('{"library": ')  # cut short
    assert store.load() is None
    remade = banded.BandedForm.create(nlp)  # made again and stored again
    assert remade.compiled and remade.columns == made.columns
    assert json.loads(store.path.read_text()) == good
    store.path.write_text(json.dumps({**good, "library": "optgait_banded_gone.so"}))
    assert store.load() is None  # its library is gone: not loaded
