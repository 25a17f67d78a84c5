"""Shared fixtures: the bundled problems on a coarse grid, each solved once per session."""

from __future__ import annotations

import fcntl
import json
import os
import subprocess
import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest

from optgait.pipeline import Outcome, run
from optgait.problem import GaitProblem, load_problem

ROOT = Path(__file__).resolve().parent.parent
PROBLEM_DIR = ROOT / "problems"
BUNDLED = ("seed000_wap2_exo", "seed001_human_like", "seed001_human_like_sec4",
           "seed002_biped14_walk")
COARSE: dict[str, Any] = {"discretisation.dt": 0.05}
"""A 50 ms grid: every bundled problem solves in about a second."""


GROUPED_FIXTURES = ("nlp_scaling_smoke",)
"""Session fixtures of this file whose tests are in several modules: one xdist worker runs
them all, so none waits on another worker's run (:func:`shared_benchmark_smoke`)."""


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    """Keep the tests of a module that defines a wider-scoped fixture on one xdist worker.

    With ``--dist loadgroup`` (``make test``) the fixture (a module's solve, a
    notebook's execution) is then made once per run instead of once on each worker that runs
    one of its tests; the other tests are still handed out one by one.
    """
    for item in items:
        module = item.nodeid.split("::")[0]
        info = getattr(item, "_fixtureinfo", None)
        if info is None:
            continue
        if any(d.scope != "function" and d.baseid == module
               for defs in info.name2fixturedefs.values() for d in defs):
            item.add_marker(pytest.mark.xdist_group(module))
        for name in GROUPED_FIXTURES:  # shared across modules: one worker runs their tests
            if name in item.fixturenames:
                item.add_marker(pytest.mark.xdist_group(name))


def run_benchmark_smoke(script: str, out: Path, *args: str) -> tuple[str, Any]:
    """Run ``benchmarks/SCRIPT --smoke --out OUT`` in a fresh interpreter.

    Returns its standard output and the JSON it wrote; a non-zero exit fails the test with the
    script's standard error.
    """
    # this checkout's optgait, not whichever one the interpreter has installed
    path = os.pathsep.join(p for p in (str(ROOT), os.environ.get("PYTHONPATH", "")) if p)
    proc = subprocess.run([sys.executable, str(ROOT / "benchmarks" / script), "--smoke",
                           "--out", str(out), *args], capture_output=True, text=True,
                          timeout=300, check=False, env={**os.environ, "PYTHONPATH": path})
    assert proc.returncode == 0, proc.stderr
    return proc.stdout, json.loads(out.read_text())


def shared_benchmark_smoke(factory: pytest.TempPathFactory, script: str,
                           *args: str) -> tuple[str, Any, Path]:
    """:func:`run_benchmark_smoke` once per test run, whichever tests and workers ask for it.

    The first to ask runs it under a lock in pytest-xdist's workers' common temporary folder
    (the session's own without xdist); the others read what it wrote. Returns the standard
    output, the JSON and the JSON's path (its folder holds whatever else the script wrote).
    """
    base = factory.getbasetemp()
    if os.environ.get("PYTEST_XDIST_WORKER"):
        base = base.parent  # the workers' common folder
    stem = "_".join([Path(script).stem, *(a.strip("-") for a in args)])
    folder = base / f"smoke_{stem}"
    out = folder / f"{Path(script).stem}.json"
    with open(base / f"smoke_{stem}.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        stdout_file = folder / "stdout.txt"
        if not stdout_file.is_file():  # a failed run leaves none: the next asker retries
            folder.mkdir(exist_ok=True)
            stdout, _ = run_benchmark_smoke(script, out, *args)
            stdout_file.write_text(stdout, encoding="utf-8")
    return stdout_file.read_text(encoding="utf-8"), json.loads(out.read_text()), out


def coarse_problem(name: str, overrides: dict[str, Any] | None = None) -> GaitProblem:
    """A bundled problem on the coarse grid, with extra dotted overrides."""
    return load_problem(PROBLEM_DIR / f"{name}.toml", {**COARSE, **(overrides or {})})


@dataclass(frozen=True)
class Solved:
    """A bundled problem, its outcome and the ``solution.npz`` it saved."""

    name: str
    problem: GaitProblem
    outcome: Outcome
    npz: Path


NLP_SCALING_FLAGS = ("--fatrop-max-nodes", "200", "--jit-max-nodes", "200")
"""``nlp_scaling.py --smoke`` with fatrop and compiled rows on its 161-node grid as well."""


@pytest.fixture(scope="session")
def nlp_scaling_smoke(tmp_path_factory: pytest.TempPathFactory) -> tuple[str, Any]:
    """``benchmarks/nlp_scaling.py --smoke`` with :data:`NLP_SCALING_FLAGS`, run once.

    Its rows are the plain smoke run's (prescribed height, not compiled) and the fatrop,
    free-height Ipopt and compiled rows beside them; the tests of either read this one run.
    """
    stdout, data, _ = shared_benchmark_smoke(tmp_path_factory, "nlp_scaling.py",
                                             *NLP_SCALING_FLAGS)
    return stdout, data


@pytest.fixture(scope="session")
def coarse() -> Callable[..., GaitProblem]:
    """:func:`coarse_problem`, for tests that need another variant."""
    return coarse_problem


@pytest.fixture(scope="session")
def bundled(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Solved]:
    """Every bundled problem solved once on the coarse grid, its solution saved to disk.

    ``run`` is bound at import, so a test module that monkeypatches
    ``optgait.pipeline.run`` cannot break this fixture.
    """
    out = tmp_path_factory.mktemp("bundled")
    solved = {}
    for name in BUNDLED:
        problem = coarse_problem(name)
        outcome = run(problem)
        npz = out / f"{name}.npz"
        outcome.solution.save(npz)
        solved[name] = Solved(name, problem, outcome, npz)
    return solved
