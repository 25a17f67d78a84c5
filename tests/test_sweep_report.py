"""``optgait sweep-report`` and the sweep figures: files written, CSV equal to the database, the
feasible region outlined where the feasible and infeasible points meet."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from optgait.cli import main
from optgait.plot.sweep import REGION_GID, grid_of, region_segments, sweep_figure
from optgait.problem import load_problem
from optgait.sweep import load_results
from optgait.sweep.api import plan_from
from optgait.sweep.plan import resolve
from optgait.sweep.run import Options, Task, Workspace, evaluate
from optgait.sweep.store import Identity, Store

ROOT = Path(__file__).resolve().parent.parent
PROBLEM = ROOT / "problems" / "seed001_human_like.toml"


@pytest.fixture(scope="module")
def db(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A real 2 x 3 sweep evaluated in this process: takeoff 1.7 s is invalid (with the 0.4 s
    landing it exceeds the 2 s step), so the feasible region ends between 1.0 and 1.7 s."""
    path = tmp_path_factory.mktemp("report") / "sweep.sqlite"
    problem = load_problem(PROBLEM, {"discretisation.dt": 0.1})
    plan = plan_from(["gait.step_length=0.15,0.3", "gait.takeoff=0.5,1.0,1.7"])
    workspace, options = Workspace(), Options(verify=False)
    with Store(path, Identity(problem.to_dict(), plan.to_dict(), {"verify": False})) as store:
        for point in resolve(problem, plan):
            if point.problem is None:
                store.write({"point": point.index, "params": point.values, "status": "failed",
                             "error": point.error})
            else:
                store.write(evaluate(Task(point.index, point.values, point.problem), options,
                                     workspace))
    return path


def test_report_writes_figures_and_a_csv_equal_to_the_database(db: Path, tmp_path: Path,
                                                               capsys) -> None:
    csv, out = tmp_path / "rows.csv", tmp_path / "figures"
    assert main(["sweep-report", str(db), "--csv", str(csv), "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "6 points (4 solved, 0 infeasible, 2 failed, 0 timeout)" in text
    names = sorted(p.name for p in out.iterdir())
    assert "objective__gait.step_length_gait.takeoff.png" in names
    assert "zmp_min_margin_m__gait.step_length_gait.takeoff.png" in names
    assert "torque_max_Nm__gait.step_length_gait.takeoff.png" not in names  # never verified
    assert all((out / n).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" for n in names)
    frame, read = load_results(db), pd.read_csv(csv)
    assert list(read.columns) == list(frame.columns)
    for column in ("point", "gait.step_length", "gait.takeoff", "objective", "iterations",
                   "zmp_min_margin_m", "solve_s"):
        np.testing.assert_allclose(read[column].to_numpy(float), frame[column].to_numpy(float),
                                   rtol=1e-12, equal_nan=True)
    assert list(read["status"]) == list(frame["status"])


def test_report_options(db: Path, tmp_path: Path, capsys) -> None:
    out = tmp_path / "line"
    assert main(["sweep-report", str(db), "--x", "gait.takeoff", "--y", "none", "--figure",
                 "iterations", "--out", str(out)]) == 0
    assert sorted(p.name for p in out.iterdir()) == ["iterations__gait.takeoff.png"]
    assert main(["sweep-report", str(db), "--x", "gait.D"]) == 2
    assert "--x gait.D: not a swept key" in capsys.readouterr().err
    assert main(["sweep-report", str(db), "--figure", "colour", "--out", str(out)]) == 2
    assert "--figure colour: not a key figure" in capsys.readouterr().err
    code = main(["sweep-report", str(db), "--parquet", str(tmp_path / "rows.parquet"),
                 "--no-figures"])
    try:
        import pyarrow  # noqa: F401
    except ImportError:
        assert code == 2
        assert "--parquet needs pyarrow" in capsys.readouterr().err
    else:
        assert code == 0
        back = pd.read_parquet(tmp_path / "rows.parquet")
        assert list(back["point"]) == list(load_results(db)["point"])


def test_the_real_heatmap_outlines_the_region_between_valid_and_invalid_takeoff(
        db: Path) -> None:
    frame = load_results(db)
    assert list(frame["feasible"]) == [True, True, False, True, True, False]
    fig = sweep_figure(frame, "gait.step_length", "gait.takeoff", "objective")
    segments = region_segments(fig)
    assert segments
    y = np.concatenate([seg[:, 1] for seg in segments])
    np.testing.assert_allclose(y, 0.5 * (1.0 + 1.7), atol=1e-9)


def synthetic(xs: np.ndarray, ys: np.ndarray, limit: float) -> pd.DataFrame:
    gx, gy = np.meshgrid(xs, ys, indexing="ij")
    frame = pd.DataFrame({"a": gx.ravel(), "b": gy.ravel()})
    frame["objective"] = frame["a"] ** 2 + frame["b"]
    frame["feasible"] = frame["b"] <= limit
    frame.attrs["parameters"] = ["a", "b"]
    return frame


def test_heatmap_cells_and_outline_on_a_grid_with_known_boundary() -> None:
    xs, ys = np.array([0.1, 0.2, 0.4]), np.array([0.0, 0.01, 0.02, 0.03, 0.04])
    frame = synthetic(xs, ys, 0.02)
    gx, gy, values = grid_of(frame, "a", "b", "objective")
    np.testing.assert_array_equal(gx, xs)
    np.testing.assert_array_equal(gy, ys)
    np.testing.assert_allclose(values, xs[None, :] ** 2 + ys[:, None])
    # Feasible up to b = 0.02, not from 0.03: the 0.5 level of the indicator is at 0.025.
    segments = region_segments(sweep_figure(frame, "a", "b"))
    points = np.concatenate(segments)
    np.testing.assert_allclose(points[:, 1], 0.025, atol=1e-12)
    assert points[:, 0].min() < xs[0] and points[:, 0].max() > xs[-1]  # across the whole map
    # All feasible: no outline to draw.
    assert region_segments(sweep_figure(synthetic(xs, ys, 1.0), "a", "b")) == []


def test_scattered_points_are_outlined_over_their_triangulation() -> None:
    rng = np.random.default_rng(0)
    frame = pd.DataFrame({"a": rng.random(60), "b": rng.random(60)})
    frame["objective"] = frame["a"] + frame["b"]
    frame["feasible"] = frame["a"] < 0.5
    points = np.concatenate(region_segments(sweep_figure(frame, "a", "b")))
    left = frame.loc[frame["feasible"], "a"].max()
    right = frame.loc[~frame["feasible"], "a"].min()
    # Every outline point is interpolated between a feasible and an infeasible point, so it
    # lies within the band of the data's spacing around a = 0.5.
    assert (points[:, 0] > left - 0.3).all() and (points[:, 0] < right + 0.3).all()
    assert abs(np.median(points[:, 0]) - 0.5) < 0.1


def test_line_plot_shades_the_feasible_values() -> None:
    frame = synthetic(np.array([0.1]), np.array([0.0, 0.01, 0.02, 0.03]), 0.01)
    fig = sweep_figure(frame, "b", None, "objective")
    spans = [a for a in fig.axes[0].get_children() if a.get_gid() == REGION_GID]
    assert len(spans) == 2  # b = 0 and b = 0.01
    with pytest.raises(ValueError, match="colour: not a column"):
        sweep_figure(frame, "b", None, "colour")
