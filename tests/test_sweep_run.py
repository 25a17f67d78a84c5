"""Real sweeps of the seed 001 walk on coarse grids: local processes, Dask, failures, timeouts.

The oracle of every solved row is the same point solved in this process by
``optgait.pipeline.run``; Dask must give the rows the local processes give.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from optgait.pipeline import run
from optgait.problem import load_problem
from optgait.solution import Solution
from optgait.sweep import load_results, sweep
from optgait.sweep.allocator import fixed_thresholds
from optgait.sweep.run import DASK_BATCH_MAX, StartMethod, batch_size

ROOT = Path(__file__).resolve().parent.parent
PROBLEM = ROOT / "problems" / "seed001_human_like.toml"
COARSE = {"discretisation.dt": 0.1}
"""A 100 ms grid: a point solves in about 0.1 s."""
GRID = {"gait.step_length": [0.15, 0.3], "gait.D": [0.0, 0.03]}
BATCHED = {"gait.step_length": "0.15:0.3:8", "gait.D": "0:0.03:4"}
FIGURES = ["objective", "zmp_min_margin_m", "friction_max_usage", "stability_min_margin_m"]


@pytest.fixture(scope="module")
def local(tmp_path_factory: pytest.TempPathFactory) -> tuple[pd.DataFrame, Path]:
    """The 2 x 2 grid swept by two local worker processes, solutions kept."""
    tmp = tmp_path_factory.mktemp("local")
    frame = sweep(PROBLEM, GRID, overrides=COARSE, db=tmp / "sweep.sqlite", workers=2,
                  verify=False, keep_solutions=tmp / "solutions")
    return frame, tmp


def test_rows_match_solving_each_point_here(local: tuple[pd.DataFrame, Path]) -> None:
    frame, tmp = local
    assert list(frame["point"]) == [0, 1, 2, 3]
    assert list(zip(frame["gait.step_length"], frame["gait.D"], strict=True)) == [
        (0.15, 0.0), (0.15, 0.03), (0.3, 0.0), (0.3, 0.03)]
    assert (frame["status"] == "solved").all() and frame["feasible"].all()
    for rec in frame.itertuples(index=False):
        values = {"gait.step_length": rec[1], "gait.D": rec[2]}
        outcome = run(load_problem(PROBLEM, {**COARSE, **values}))
        assert outcome.status == "solved"
        row = rec._asdict()
        # Same NLP, same start, same Ipopt: the optimum agrees far below the tolerance 1e-7.
        assert row["objective"] == pytest.approx(outcome.result.objective, rel=1e-6)
        assert row["iterations"] == outcome.result.iterations
        assert row["zmp_min_margin_m"] == pytest.approx(outcome.check.zmp_min_margin, abs=1e-7)
        assert row["friction_max_usage"] == pytest.approx(outcome.check.friction_max_usage,
                                                          abs=1e-7)
        assert row["stability_min_margin_m"] == pytest.approx(
            outcome.check.stability_min_margin, abs=1e-7)
        saved = Solution.load(tmp / "solutions" / f"point-{row['point']:05d}" / "solution.npz")
        np.testing.assert_allclose(saved.com, outcome.solution.com, atol=1e-6)
        assert row["solve_s"] > 0 and row["point_s"] >= row["solve_s"]


def test_each_worker_builds_its_solver_once(local: tuple[pd.DataFrame, Path]) -> None:
    frame, _ = local
    # Four points of one NLP structure on two workers: one solver creation per worker,
    # every other point re-solves the cached solver (setup 0 s).
    built = frame[frame["setup_s"] > 0]
    assert len(built) == frame["worker"].nunique()
    assert built["worker"].is_unique
    assert len(frame) - len(built) >= 2  # at least two points re-solved a cached solver


def test_dask_local_cluster_gives_the_local_rows(local: tuple[pd.DataFrame, Path],
                                                 tmp_path: Path) -> None:
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:
        frame = sweep(PROBLEM, GRID, overrides=COARSE, db=tmp_path / "dask.sqlite",
                      scheduler=cluster.scheduler_address, verify=False)
        workers = set(cluster.scheduler_info["workers"])
        with distributed.Client(cluster) as client:
            thresholds = client.run(fixed_thresholds)
            # 32 points on 2 worker threads travel in batches of 2: 16 Dask tasks.
            with distributed.get_task_stream(client) as stream:
                batched = sweep(PROBLEM, BATCHED, overrides=COARSE, scheduler=client,
                                db=tmp_path / "batched.sqlite", verify=False)
    assert batch_size(32, 2) == 2 and len(stream.data) == 16
    assert sorted(batched["point"]) == list(range(32)) and (batched["status"] == "solved").all()
    for _, row in batched.iloc[[0, 13, 31]].iterrows():  # rows are their own points' results
        alone = run(load_problem(PROBLEM, {**COARSE, "gait.step_length": row["gait.step_length"],
                                           "gait.D": row["gait.D"]}))
        assert row["objective"] == pytest.approx(alone.result.objective, rel=1e-6)
    expected, _ = local
    assert list(frame["status"]) == list(expected["status"])
    keys = ["gait.step_length", "gait.D", "iterations"]
    pd.testing.assert_frame_equal(frame[keys], expected[keys])
    np.testing.assert_allclose(frame[FIGURES].to_numpy(float), expected[FIGURES].to_numpy(float),
                               rtol=1e-6, atol=1e-9)
    assert len(workers) == 2
    # Dask's nanny fixes glibc's trim threshold, which optgait.sweep.allocator lifts per point.
    assert set(thresholds) == workers and all(t is not None for t in thresholds.values())


def test_dask_batches_cover_every_point_and_balance_the_threads() -> None:
    for points in range(0, 300):
        for threads in (0, 1, 2, 7):
            size = batch_size(points, threads)
            assert 1 <= size <= DASK_BATCH_MAX
            # at least 8 tasks per thread before any batching
            assert size == 1 or points // size >= 8 * max(1, threads)
    assert batch_size(200, 2) == DASK_BATCH_MAX and batch_size(4, 2) == 1


@pytest.mark.parametrize("method", list(StartMethod))
def test_failures_are_rows_and_the_sweep_goes_on(tmp_path: Path, method: StartMethod) -> None:
    # max_iter 2 stops Ipopt early (a solver failure); takeoff 1.7 s with a 0.4 s landing
    # exceeds the 2 s step (a point that fails validation, never sent to a worker).
    frame = sweep(PROBLEM, {"solver.max_iter": [2, 300], "gait.takeoff": [0.5, 1.7]},
                  overrides=COARSE, db=tmp_path / "f.sqlite", workers=1, verify=False,
                  start_method=method)
    status = dict(zip(zip(frame["solver.max_iter"], frame["gait.takeoff"], strict=True),
                      frame["status"], strict=True))
    assert status == {(2, 0.5): "failed", (2, 1.7): "failed", (300, 0.5): "solved",
                      (300, 1.7): "failed"}
    errors = dict(zip(frame["point"], frame["error"], strict=True))
    assert "Maximum_Iterations_Exceeded" in errors[0]
    assert "takeoff" in errors[1] and "takeoff" in errors[3]
    assert frame.loc[frame["point"] == 1, "iterations"].isna().all()


def test_timeouts_by_ipopt_and_by_the_hard_limit(tmp_path: Path) -> None:
    # Limit 0.5 s, hard stop at 2 s. At 1 ms, creating the solver alone takes about 4 s, so
    # the worker is killed at 2 s; a fresh worker takes the next point. At mu = 0.01 the walk
    # is infeasible and Ipopt would iterate for about 5 s on the 100 ms grid: its own limit
    # stops it.
    # Ipopt named: the subject is the sweep's two limits, not the default backend's speed.
    frame = sweep(PROBLEM, {"discretisation.dt": [0.001, 0.1]},
                  overrides={"constraints.friction.mu": 0.01, "solver.name": "ipopt"},
                  db=tmp_path / "t.sqlite",
                  workers=1, verify=False, point_timeout=0.5, timeout_grace=1.5)
    assert list(frame["status"]) == ["timeout", "timeout"]
    assert "hard limit of 2 s" in frame.loc[0, "error"]
    assert pd.isna(frame.loc[0, "return_status"])
    assert frame.loc[1, "return_status"] == "Maximum_WallTime_Exceeded"
    assert frame.loc[1, "solve_s"] < 1.0
    assert frame.loc[0, "worker"] != frame.loc[1, "worker"]


def test_warm_start_from_the_nearest_solved_point(local: tuple[pd.DataFrame, Path],
                                                  tmp_path: Path) -> None:
    warm = sweep(PROBLEM, GRID, overrides=COARSE, db=tmp_path / "w.sqlite", workers=1,
                 verify=False, warm_start=True)
    cold, _ = local
    assert (warm["status"] == "solved").all()
    # Distances in units of each axis' span: point 2 (0.3, 0) is 1 from point 0 and sqrt 2
    # from point 1; point 3 (0.3, 0.03) is 1 from points 1 and 2 (the first is kept).
    assert list(warm["warm_from"].astype("Int64").fillna(-1)) == [-1, 0, 0, 1]
    assert cold["warm_from"].isna().all()
    np.testing.assert_allclose(warm["objective"].astype(float), cold["objective"].astype(float),
                               rtol=1e-5)


def test_solved_points_are_verified(tmp_path: Path) -> None:
    """Each solved point goes through the whole-body correction loop, as ``optgait solve``."""
    frame = sweep(PROBLEM, {"gait.D": [0.0, 0.02]}, overrides=COARSE, db=tmp_path / "v.sqlite",
                  workers=1, verify=True)
    for rec in frame.itertuples(index=False):
        problem = load_problem(PROBLEM, {**COARSE, "gait.D": rec[1]})
        outcome = run(problem, verify=True)
        checked, corr = outcome.verification, outcome.correction
        assert checked is not None and corr is not None
        assert rec.verdict == checked.verdict
        assert rec.correction_resolves == corr.resolves
        assert rec.torque_max_Nm == pytest.approx(checked.to_dict()["checks"]["torque_max_Nm"],
                                                  rel=1e-4)
        assert rec.wholebody_zmp_margin_m == pytest.approx(
            checked.checks["zmp_margin_min_m"], abs=1e-6)
    assert set(load_results(tmp_path / "v.sqlite")["verdict"]) <= {"verified", "not verified"}
