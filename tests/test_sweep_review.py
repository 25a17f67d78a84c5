"""Findings of the fresh-clone review (issue 5) on sweeps, each reproduced and now refused or
reported: verification counts and reasons, grid values checked against the field types before
any point, no database left by a sweep that cannot start, oversized plans, sweep-report options
and destinations, and what the line plot shows."""

from __future__ import annotations

import contextlib
import io
import json
import sqlite3
from pathlib import Path

import numpy as np
import pytest

from optgait.cli import main
from optgait.pipeline import run
from optgait.plot.sweep import REGION_GID, sweep_figure
from optgait.problem import load_problem
from optgait.sweep import load_results, sweep
from optgait.sweep import run as sweep_run
from optgait.sweep.api import execute, plan_from
from optgait.sweep.errors import SweepError
from optgait.sweep.plan import typed, unit_of
from optgait.sweep.store import Identity, Store

ROOT = Path(__file__).resolve().parent.parent
PROBLEM = ROOT / "problems" / "seed001_human_like.toml"
COARSE = {"discretisation.dt": 0.1, "wholebody.correction_iterations": 0}
GRID = ["gait.step_length=0.1,0.25", "gait.D=0,0.03"]
"""At dt = 0.1 s, verified once (no whole-body correction), the point (0.25 m, 3 cm) solves
but is not verified (its whole-body IK does not reach the planned CoM); the other three are
verified. (The correction loop verifies all four.)"""


def sweep_args(db: Path, *extra: str, grid: list[str] = GRID,
               problem: Path = PROBLEM) -> list[str]:
    args = ["sweep", str(problem), "--set", "discretisation.dt=0.1", "--set",
            "wholebody.correction_iterations=0", "--db", str(db), "--quiet", "--workers", "1"]
    for spec in grid:
        args += ["--grid", spec]
    return args + list(extra)


@pytest.fixture(scope="module")
def verified(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, str]:
    """The 2 x 2 grid swept with verification by the command; its database and stderr.

    A point not verified makes the command exit 1, as ``optgait solve`` does for it.
    """
    db = tmp_path_factory.mktemp("review") / "verified.sqlite"
    err = io.StringIO()
    with contextlib.redirect_stderr(err):
        assert main(sweep_args(db)) == 1
    return db, err.getvalue()


# ------------------------------------------------------------------------------------------
# 2. verification: counted in both summaries, its reasons stored


def test_the_summaries_count_verified_and_not_verified_points(verified: tuple[Path, str],
                                                              capsys) -> None:
    db, err = verified
    frame = load_results(db)
    n_ok = int((frame["verdict"] == "verified").sum())
    n_bad = int((frame["verdict"] == "not verified").sum())
    assert n_ok + n_bad == 4 and n_bad >= 1, frame[["verdict", "reasons"]]
    assert f"4 solved ({n_ok} verified, {n_bad} not verified)" in err
    assert main(["sweep-report", str(db), "--no-figures"]) == 0
    out = capsys.readouterr().out
    assert f"4 solved ({n_ok} verified, {n_bad} not verified)" in out
    assert f"; {n_ok} feasible" in out
    assert int(frame["feasible"].sum()) == n_ok


def test_the_reasons_of_a_failed_verification_are_stored_in_the_row(
        verified: tuple[Path, str]) -> None:
    frame = load_results(verified[0])
    assert frame.loc[frame["verdict"] == "verified", "reasons"].isna().all()
    assert frame["error"].isna().all()
    for _, row in frame[frame["verdict"] == "not verified"].iterrows():
        # The oracle: the same point solved and verified directly, outside the sweep.
        problem = load_problem(PROBLEM, {**COARSE, "gait.step_length": row["gait.step_length"],
                                         "gait.D": row["gait.D"]})
        direct = run(problem, verify=True).verification
        assert direct is not None and not direct.ok
        stored = json.loads(row["reasons"])
        assert len(stored) == len(direct.reasons)
        for mine, theirs in zip(stored, direct.reasons, strict=True):
            # the wording up to the first number (numbers may differ in the last digit)
            head = next(i for i, c in enumerate(theirs) if c.isdigit() or c == "-")
            assert mine[:head] == theirs[:head]


def test_a_database_without_the_reasons_column_is_read_and_resumed(tmp_path: Path) -> None:
    problem = load_problem(PROBLEM, COARSE)
    plan = plan_from(["gait.D=0,0.01"])
    identity = Identity(problem.to_dict(), plan.to_dict(), {"verify": False})
    db = tmp_path / "old.sqlite"
    with Store(db, identity) as store:
        store.write({"point": 0, "params": plan.points[0], "status": "failed", "error": "x"})
    with sqlite3.connect(db) as conn:  # the schema of the first release
        conn.execute("ALTER TABLE points DROP COLUMN reasons")
    assert load_results(db)["reasons"].isna().all()
    with Store(db, identity) as store:
        assert store.done() == {0}
        store.write({"point": 1, "params": plan.points[1], "status": "failed",
                     "reasons": '["r"]'})
    assert list(load_results(db)["reasons"].fillna("")) == ["", '["r"]']


# ------------------------------------------------------------------------------------------
# 6. grid values checked against the field types; the whole-body model loaded up front


@pytest.mark.parametrize(("spec", "message"), [
    ("gait.D=a,b", "--grid gait.D=a: gait.D must be a number, got 'a'"),
    ("gait.D=0..0.03", "a range is START:STOP:COUNT"),
    ("gait.n_steps=1.5,2", "gait.n_steps must be an integer"),
    ("gait.n_steps=1:4", "an interval needs a number field"),
    ("robot.mass=-1,48", "robot.mass must be > 0 kg"),
    ("constraints.boundary.kind=periodic,sideways", "not an allowed value"),
])
def test_bad_grid_values_are_refused_before_the_database(tmp_path: Path, capsys, spec: str,
                                                         message: str) -> None:
    db = tmp_path / "s.sqlite"
    extra = ["--lhs", "3"] if spec.count(":") == 1 else []
    assert main(sweep_args(db, "--no-verify", *extra, grid=[spec])) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1, err
    assert not db.exists()


def test_integral_floats_of_an_integer_field_become_integers(tmp_path: Path) -> None:
    plan = typed(plan_from(["gait.n_steps=2:3:2"]))
    assert [p["gait.n_steps"] for p in plan.points] == [2, 3]
    assert all(type(p["gait.n_steps"]) is int for p in plan.points)
    rows = sweep(PROBLEM, ["gait.n_steps=2:3:2"], overrides=COARSE, verify=False, workers=1)
    assert list(rows["status"]) == ["solved", "solved"]
    assert list(rows["gait.n_steps"]) == [2, 3]
    # the problem with 3 steps is longer: the stored points really got those integers
    assert rows["iterations"].notna().all()


def test_a_whole_body_model_that_cannot_load_is_refused_up_front(tmp_path: Path,
                                                                 capsys) -> None:
    text = PROBLEM.read_text(encoding="utf-8").replace(
        "[robot]\n", '[robot]\nurdf = "missing.urdf"\n', 1)
    text = text.replace('model = "seed001_biped12"', 'model = "urdf"', 1)
    problem = tmp_path / "u.toml"
    problem.write_text(text, encoding="utf-8")
    assert load_problem(problem).robot.model.value == "urdf"
    db = tmp_path / "s.sqlite"
    assert main(sweep_args(db, problem=problem)) == 2
    err = capsys.readouterr().err
    assert "robot.urdf: no such file" in err and err.count("\n") == 1
    assert not db.exists()


# ------------------------------------------------------------------------------------------
# 7, 10, 18: nothing is stored by a sweep that cannot start


def test_an_unreachable_scheduler_leaves_no_database(tmp_path: Path, capsys,
                                                     monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(sweep_run, "CONNECT_TIMEOUT", 0.5)  # the real connection attempt
    db = tmp_path / "s.sqlite"
    assert main(sweep_args(db, "--no-verify", "--scheduler", "tcp://127.0.0.1:1")) == 2
    assert "cannot reach the Dask scheduler" in capsys.readouterr().err
    assert not db.exists()
    # so the corrected command is not refused as "another plan"
    assert main(sweep_args(db, "--no-verify", grid=["gait.D=0,0.01"])) == 0
    assert len(load_results(db)) == 2


def test_a_key_both_set_and_swept_is_refused(tmp_path: Path, capsys) -> None:
    db = tmp_path / "s.sqlite"
    assert main(sweep_args(db, "--no-verify", "--set", "gait.D=0.01")) == 2
    assert "--set gait.D and --grid gait.D" in capsys.readouterr().err
    assert not db.exists()
    with pytest.raises(SweepError, match="either fixed or swept"):
        sweep(PROBLEM, GRID, overrides={**COARSE, "gait.D": 0.01}, verify=False)


def test_plans_above_the_limit_are_refused_unless_raised(tmp_path: Path, capsys) -> None:
    db = tmp_path / "s.sqlite"
    assert main(sweep_args(db, "--no-verify", grid=["gait.D=0:0.03:1000000"])) == 2
    err = capsys.readouterr().err
    assert "1,000,000 points, above the limit of 100,000" in err and "--max-points" in err
    assert not db.exists()
    with pytest.raises(SweepError, match="12 points, above the limit of 11"):
        plan_from(["gait.D=0:0.03:3", "gait.step_length=0.1:0.4:4"], max_points=11)
    assert len(plan_from(["gait.D=0:0.03:3", "gait.step_length=0.1:0.4:4"],
                         max_points=12).points) == 12
    with pytest.raises(SweepError, match="the limit of 5"):
        plan_from(["gait.D=0:0.03"], lhs=6, max_points=5)
    assert main(sweep_args(db, "--no-verify", "--max-points", "1")) == 2
    assert "4 points, above the limit of 1" in capsys.readouterr().err
    assert main(sweep_args(db, "--no-verify", "--max-points", "0")) == 2
    assert "--max-points must be at least 1, got 0" in capsys.readouterr().err
    assert not db.exists()


# ------------------------------------------------------------------------------------------
# 5. unwritable destinations: one line, exit 2, nothing written


def test_a_database_that_cannot_be_created_is_one_line(tmp_path: Path, capsys) -> None:
    blocker = tmp_path / "a-file"
    blocker.write_text("not a directory")
    assert main(sweep_args(blocker / "s.sqlite", "--no-verify")) == 2
    err = capsys.readouterr().err
    assert "cannot be created" in err and "not a directory" in err and err.count("\n") == 1
    if Path("/proc/self").is_dir():  # a directory SQLite cannot create files in
        assert main(sweep_args(Path("/proc/optgait-sweep.sqlite"), "--no-verify")) == 2
        err = capsys.readouterr().err
        assert "cannot create the database" in err or "cannot be created" in err
        assert "not a sweep database" not in err


def test_sweep_report_refuses_unwritable_destinations_before_writing(
        verified: tuple[Path, str], tmp_path: Path, capsys) -> None:
    db = verified[0]
    blocker = tmp_path / "a-file"
    blocker.write_text("x")
    csv, out = tmp_path / "rows.csv", tmp_path / "figures"
    for args in (["--csv", str(csv), "--out", str(blocker / "figs")],
                 ["--csv", str(blocker / "a.csv"), "--out", str(out)],
                 ["--csv", str(csv), "--out", str(blocker)]):
        assert main(["sweep-report", str(db), *args]) == 2, args
        err = capsys.readouterr().err
        assert err.startswith("optgait: error: --") and err.count("\n") == 1, err
        assert not csv.exists() and not out.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a-file"]


# ------------------------------------------------------------------------------------------
# 9, 10: sweep-report checks every option, with or without figures


@pytest.mark.parametrize("name", ["verdict", "worker", "error", "reasons", "gait.D"])
def test_figure_names_outside_the_key_figures_are_refused(verified: tuple[Path, str],
                                                          tmp_path: Path, capsys,
                                                          name: str) -> None:
    out = tmp_path / "figs"
    assert main(["sweep-report", str(verified[0]), "--figure", name, "--out", str(out)]) == 2
    assert f"--figure {name}: not a key figure" in capsys.readouterr().err
    assert not out.exists()


def test_a_key_figure_without_values_is_refused(tmp_path: Path, capsys) -> None:
    db = tmp_path / "s.sqlite"
    assert main(sweep_args(db, "--no-verify", grid=["gait.D=0,0.01"])) == 0
    assert main(["sweep-report", str(db), "--figure", "torque_max_Nm"]) == 2
    assert "torque_max_Nm: no point" in capsys.readouterr().err


def test_an_unknown_axis_is_refused_also_without_figures(verified: tuple[Path, str],
                                                         capsys) -> None:
    for extra in ([], ["--no-figures"]):
        assert main(["sweep-report", str(verified[0]), "--x", "gait.Dx", *extra]) == 2
        assert "--x gait.Dx: not a swept key" in capsys.readouterr().err


# ------------------------------------------------------------------------------------------
# 13. the line plot: crosses apart from the data, shading only where all is feasible, units


def test_line_plot_keeps_not_feasible_points_apart_and_labels_units(
        verified: tuple[Path, str]) -> None:
    frame = load_results(verified[0])
    assert frame.attrs["units"] == {"gait.step_length": "m", "gait.D": "m"}
    fig = sweep_figure(frame, "gait.step_length", None, "objective")
    main_ax, strip = fig.axes[0], fig.axes[1]
    # every point drawn in the main axes is a feasible point, at its own value
    feasible = frame[frame["feasible"]]
    drawn = np.concatenate([np.column_stack(line.get_data()) for line in main_ax.get_lines()])
    drawn = drawn[np.isfinite(drawn[:, 1])]
    expected = feasible[["gait.step_length", "objective"]].to_numpy(float)
    assert sorted(map(tuple, drawn)) == sorted(map(tuple, expected))
    # the crosses sit in the strip, one per point that is not feasible
    crosses = np.concatenate([np.asarray(line.get_xdata(), float)
                              for line in strip.get_lines()])
    assert sorted(crosses) == sorted(frame.loc[~frame["feasible"], "gait.step_length"])
    # shaded: exactly the x values whose points are all feasible
    all_ok = frame.groupby("gait.step_length")["feasible"].all()
    spans = [a for a in main_ax.get_children() if a.get_gid() == REGION_GID]
    # axvspan draws a Rectangle in data x (axes y) coordinates
    centres = sorted(float(np.mean(s.get_bbox().intervalx))  # type: ignore[attr-defined]
                     for s in spans)
    np.testing.assert_allclose(centres, sorted(all_ok[all_ok].index), atol=1e-9)
    assert strip.get_xlabel() == "gait.step_length [m]"
    heat = sweep_figure(frame, "gait.step_length", "gait.D", "objective")
    assert heat.axes[0].get_xlabel() == "gait.step_length [m]"
    assert heat.axes[0].get_ylabel() == "gait.D [m]"


def test_units_come_from_the_problem_fields() -> None:
    assert unit_of("gait.D") == "m"
    assert unit_of("discretisation.dt") == "s"
    assert unit_of("gait.n_steps") == ""
    assert unit_of("no.such") == ""


def test_execute_types_the_plan_it_stores(tmp_path: Path) -> None:
    problem = load_problem(PROBLEM, COARSE)
    summary = execute(problem, plan_from(["gait.n_steps=2.0,3.0"]), tmp_path / "s.sqlite",
                      verify=False, workers=1)
    assert summary.counts["solved"] == 2
    rows = load_results(tmp_path / "s.sqlite")
    assert [type(v) for v in rows["gait.n_steps"].tolist()] == [int, int]
