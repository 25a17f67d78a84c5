"""Every notebook in notebooks/ runs top to bottom without an error (and is committed clean).

Each notebook is executed once per session (:func:`executed`); the tests of what a notebook
computes read its results from that run.
"""

from __future__ import annotations

import importlib.util
import json
import os
import shutil
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest

if not (importlib.util.find_spec("nbformat") and importlib.util.find_spec("nbclient")):
    pytest.skip("nbformat and nbclient are not installed", allow_module_level=True)
# Imported by the tests that use them (nbformat brings jsonschema, whose import takes 1-2 s),
# and all of this module's tests on one xdist worker (tests/conftest.py), so that only that
# worker pays for it.
pytestmark = pytest.mark.xdist_group("tests/test_notebooks.py")  # the group conftest gives it

ROOT = Path(__file__).resolve().parent.parent
NOTEBOOKS = sorted((ROOT / "notebooks").glob("*.ipynb"))
CELL_TIMEOUT = 120  # [s] per cell
SWEEP = "03_parameter_sweep.ipynb"
PROBES = {SWEEP: (
    'import json\n'
    'json.dump({"rows": rows[["gait.step_length", "gait.D", "status", "return_status"]]'
    '.to_dict("records"), "coarse": COARSE}, open("probe.json", "w"))')}
"""A cell appended to a notebook's copy: what it computed, as JSON, for the tests to read."""

STATUSES = {"solved", "infeasible", "failed"}
"""What notebook 03 may call a point: the solver's and the check's answer, never a time."""


def _execute(path: Path, work: Path) -> tuple[Any, Path]:
    """Run a copy of ``path`` (its folder copied to ``work``); the notebook and ``work``."""
    import nbclient
    import nbformat

    shutil.copytree(path.parent, work)
    nb = nbformat.read(work / path.name, as_version=4)
    if path.name in PROBES:
        nb.cells.append(nbformat.v4.new_code_cell(PROBES[path.name]))
    client = nbclient.NotebookClient(nb, timeout=CELL_TIMEOUT, kernel_name="python3",
                                     resources={"metadata": {"path": str(work)}},
                                     allow_errors=False)
    # this checkout's optgait, not whichever one the kernel's interpreter has installed
    path = os.pathsep.join(p for p in (str(ROOT), os.environ.get("PYTHONPATH", "")) if p)
    client.execute(env={**os.environ, "MPLBACKEND": "Agg", "PYTHONPATH": path},
                   cwd=str(work))
    return nb, work


@pytest.fixture(scope="session")
def executed(tmp_path_factory: pytest.TempPathFactory) -> Callable[[Path], tuple[Any, Path]]:
    """``executed(path)``: the notebook run once per session, and its working folder."""
    done: dict[Path, tuple[Any, Path]] = {}

    def get(path: Path) -> tuple[Any, Path]:
        if path not in done:
            done[path] = _execute(path, tmp_path_factory.mktemp(path.stem) / "notebooks")
        return done[path]

    return get


def test_there_are_notebooks() -> None:
    assert NOTEBOOKS, "notebooks/ has no notebook"


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.name for p in NOTEBOOKS])
def test_outputs_are_cleared(path: Path) -> None:
    import nbformat

    nb = nbformat.read(path, as_version=4)
    for cell in nb.cells:
        if cell.cell_type == "code":
            assert cell.outputs == [] and cell.execution_count is None, \
                f"{path.name}: clear the outputs before committing"


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.name for p in NOTEBOOKS])
def test_notebook_runs(path: Path, executed: Callable[[Path], tuple[Any, Path]]) -> None:
    nb, _ = executed(path)
    errors = [out for cell in nb.cells if cell.cell_type == "code"
              for out in cell.get("outputs", []) if out.get("output_type") == "error"]
    assert not errors, errors


def test_sweep_notebook_classifies_by_solver_status(
        executed: Callable[[Path], tuple[Any, Path]]) -> None:
    _, work = executed(ROOT / "notebooks" / SWEEP)
    probe = json.loads((work / "probe.json").read_text(encoding="utf-8"))
    rows = {(r["gait.step_length"], r["gait.D"]): r for r in probe["rows"]}
    assert {r["status"] for r in rows.values()} <= STATUSES
    assert "solver.max_iter" in probe["coarse"]  # an iteration budget, not a time limit
    for row in rows.values():  # each status follows from the return status
        infeasible = row["return_status"] == "Infeasible_Problem_Detected"
        assert (row["status"] == "infeasible") == infeasible, row
        if row["status"] == "solved":
            assert row["return_status"] in ("Solve_Succeeded", "Solved_To_Acceptable_Level")
    # Known points of the 100 ms seed 001 walk: a short flat step is feasible; bobbing by
    # 6 cm is not, which Ipopt (asked by auto, with its infeasibility heuristics) proves in
    # 33-77 of its 150 iterations.
    assert rows[(0.3, 0.0)]["status"] == "solved"
    assert rows[(0.3, 0.06)]["status"] == "infeasible"
    assert rows[(0.5, 0.06)]["status"] == "infeasible"
