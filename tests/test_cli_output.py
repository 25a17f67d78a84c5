"""Output locations, report.json and re-loading results: findings 3, 4, 5, 11, 12 and 16.

Every case runs the real command (``optgait.cli.main``) or the real writer; the solves are
real Ipopt solves on a 0.1 s grid.
"""

from __future__ import annotations

import json
import os
import shutil
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin
import pytest

import optgait.pipeline
from optgait.cli import main
from optgait.errors import OutputError
from optgait.io import atomic_directory, check_writable
from optgait.problem import load_problem
from optgait.solution import Solution
from optgait.wholebody.models import seed001_biped12

ROOT = Path(__file__).resolve().parent.parent
SEED001 = ROOT / "problems" / "seed001_human_like.toml"
COARSE = ["--set", "discretisation.dt=0.1"]
BAD_URDF = ('<robot name="x"><link name="a"/><joint name="j" type="revolute">'
            '<parent link="a"/><child link="missing"/></joint></robot>')
"""A joint whose child link does not exist: urdfdom prints its own lines and refuses it."""
UNWRITABLE = "/proc/optgait-test/out"
"""Under /proc nothing can be created, whatever the user's permissions (even root)."""


def _urdf_problem(folder: Path, urdf_name: str = "biped12.urdf", frames: str = "") -> Path:
    """A copy of seed 001 verified with a URDF file next to it, named relatively."""
    text = SEED001.read_text(encoding="utf-8")
    lines = []
    for line in text.splitlines():
        if line.startswith("model = "):
            lines += ['model = "urdf"', f'urdf = "{urdf_name}"']
        else:
            lines.append(line)
    if frames:
        lines += ["", "[robot.frames]", frames]
    path = folder / "u3.toml"
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


def _one_line(capfd: pytest.CaptureFixture[str], code: int) -> str:
    """The single error line of an exit-2 failure (fd level: C++ output counts too)."""
    out, err = capfd.readouterr()
    assert code == 2, (out, err)
    assert "Traceback" not in out + err
    lines = err.splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("optgait: error: ")
    return lines[0]


@pytest.fixture
def no_solve(monkeypatch: pytest.MonkeyPatch) -> None:
    """The case must fail before solving: a solve is a test failure."""

    def refuse(*args: object, **kwargs: object) -> None:
        raise AssertionError("the CLI started a solve on bad input")

    monkeypatch.setattr(optgait.pipeline, "run", refuse)
    monkeypatch.setattr(optgait.pipeline, "write_outcome", refuse)


@pytest.fixture(scope="module")
def urdf_run(tmp_path_factory: pytest.TempPathFactory) -> Iterator[tuple[Path, Path]]:
    """Seed 001 with ``robot.urdf = "biped12.urdf"`` solved from the problem's folder.

    Yields the problem's folder and the output directory (``--out res``, relative).
    """
    folder = tmp_path_factory.mktemp("urdf_problem")
    (folder / "biped12.urdf").write_text(seed001_biped12().urdf, encoding="utf-8")
    problem = _urdf_problem(folder)
    before = os.getcwd()
    os.chdir(folder)
    try:
        code = main(["solve", problem.name, *COARSE, "--out", "res", "--no-figures",
                     "--quiet"])
    finally:
        os.chdir(before)
    assert code == 0
    yield folder, folder / "res"


# --------------------------------------------------------------------------------------
# 4. atomic_directory resolves '.', relative paths and trailing slashes


@pytest.mark.parametrize("given", [".", "./", "sub/", "sub", "sub/../sub//"])
def test_atomic_directory_accepts_relative_targets(tmp_path: Path,
                                                   monkeypatch: pytest.MonkeyPatch,
                                                   given: str) -> None:
    target = tmp_path / ("sub" if given.startswith("sub") else "work")
    target.mkdir()
    (target / "old.txt").write_text("old\n", encoding="utf-8")
    monkeypatch.chdir(target if given.startswith(".") else tmp_path)
    with atomic_directory(given, overwrite=True) as tmp:
        assert tmp.parent == target.parent
        (tmp / "new.txt").write_text("new\n", encoding="utf-8")
    assert sorted(p.name for p in target.iterdir()) == ["new.txt"]
    assert sorted(p.name for p in target.parent.iterdir() if p.name.startswith(".")) == []
    assert os.path.samefile(os.getcwd(), target if given.startswith(".") else tmp_path)


def test_atomic_directory_turns_oserror_into_one_line_and_keeps_the_old(tmp_path: Path) -> None:
    target = tmp_path / "out"
    target.mkdir()
    (target / "keep.txt").write_text("keep\n", encoding="utf-8")
    with pytest.raises(OutputError, match=r"out: cannot write .*No such file or directory"):
        with atomic_directory(target, overwrite=True) as tmp:
            (tmp / "no_such_folder" / "x.txt").write_text("x", encoding="utf-8")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]
    assert (target / "keep.txt").read_text(encoding="utf-8") == "keep\n"


def test_check_writable(tmp_path: Path) -> None:
    assert check_writable(tmp_path / "a" / "b") == tmp_path / "a" / "b"
    assert list(tmp_path.iterdir()) == []  # the probe is gone, nothing was created
    (tmp_path / "file").write_text("x", encoding="utf-8")
    with pytest.raises(OutputError, match="is not a directory"):
        check_writable(tmp_path / "file" / "sub")
    with pytest.raises(OutputError, match="cannot write in /proc"):
        check_writable(UNWRITABLE)
    with pytest.raises(OutputError, match="is a directory"):
        check_writable(tmp_path, what="file")


def test_solve_and_verify_into_dot(urdf_run: tuple[Path, Path], tmp_path: Path,
                                   monkeypatch: pytest.MonkeyPatch) -> None:
    folder, res = urdf_run
    here = tmp_path / "here"
    shutil.copytree(res, here)
    monkeypatch.chdir(here)
    assert main(["verify", ".", "--no-figures", "--quiet"]) == 0
    problem = str(folder / "u3.toml")
    assert main(["solve", problem, *COARSE, "--out", ".", "--force", "--no-figures",
                 "--quiet"]) == 0
    assert os.path.samefile(os.getcwd(), here)
    assert sorted(p.name for p in Path(".").iterdir()) == [
        "biped12.urdf", "report.json", "solution.npz", "wholebody.npz"]
    assert [p.name for p in tmp_path.iterdir()] == ["here"]


# --------------------------------------------------------------------------------------
# 5. unwritable output locations are refused before the solve, in one line


@pytest.mark.usefixtures("no_solve")
@pytest.mark.parametrize("where", ["proc", "under-a-file"])
def test_solve_refuses_an_unwritable_out_before_solving(
        tmp_path: Path, capfd: pytest.CaptureFixture[str], where: str) -> None:
    blocker = tmp_path / "plain_file"
    blocker.write_text("x", encoding="utf-8")
    out = UNWRITABLE if where == "proc" else str(blocker / "sub")
    line = _one_line(capfd, main(["solve", str(SEED001), "--out", out]))
    assert out in line
    assert sorted(p.name for p in tmp_path.iterdir()) == ["plain_file"]


@pytest.mark.parametrize("where", ["proc", "under-a-file"])
def test_export_urdf_refuses_an_unwritable_out(tmp_path: Path,
                                               capfd: pytest.CaptureFixture[str],
                                               where: str) -> None:
    blocker = tmp_path / "plain_file"
    blocker.write_text("x", encoding="utf-8")
    out = UNWRITABLE + ".urdf" if where == "proc" else str(blocker / "a.urdf")
    line = _one_line(capfd, main(["export-urdf", "--model", "seed001_biped12", "--out", out]))
    assert out in line
    assert sorted(p.name for p in tmp_path.iterdir()) == ["plain_file"]


def test_verify_refuses_an_unwritable_directory_before_verifying(
        capfd: pytest.CaptureFixture[str],
        monkeypatch: pytest.MonkeyPatch) -> None:
    import optgait.wholebody.verify as verify_module

    def refuse(*args: object, **kwargs: object) -> None:
        raise AssertionError("verified although the directory cannot be rewritten")

    monkeypatch.setattr(verify_module, "verify", refuse)
    # /proc/self is a readable directory whose parent refuses new entries.
    line = _one_line(capfd, main(["verify", "/proc/self"]))
    assert "/proc/self" in line


# --------------------------------------------------------------------------------------
# 3. a URDF solution is re-loadable from its output directory, from anywhere


def test_verify_urdf_solution_from_another_directory(
        urdf_run: tuple[Path, Path], tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    folder, res = urdf_run
    moved = tmp_path / "moved"
    shutil.copytree(res, moved)
    (tmp_path / "elsewhere").mkdir()
    monkeypatch.chdir(tmp_path / "elsewhere")
    report = json.loads((moved / "report.json").read_text(encoding="utf-8"))
    assert report["problem"]["robot"]["urdf"] == str(folder / "biped12.urdf")
    # Without the original file the copy in the directory is used: it travels with it.
    original = folder / "biped12.urdf"
    saved = original.read_text(encoding="utf-8")
    original.unlink()
    try:
        assert main(["verify", str(moved), "--no-figures", "--quiet"]) == 0
    finally:
        original.write_text(saved, encoding="utf-8")
    after = json.loads((moved / "report.json").read_text(encoding="utf-8"))
    assert after["verified"] is True
    assert after["problem"] == report["problem"]  # the stored problem is left as solved


def test_unverified_urdf_solution_verifies_from_the_absolute_path(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    (tmp_path / "biped12.urdf").write_text(seed001_biped12().urdf, encoding="utf-8")
    problem = _urdf_problem(tmp_path)
    monkeypatch.chdir(tmp_path)
    assert main(["solve", problem.name, *COARSE, "--out", "res", "--no-verify",
                 "--no-figures", "--quiet"]) == 0
    assert not (tmp_path / "res" / "biped12.urdf").exists()
    report = json.loads((tmp_path / "res" / "report.json").read_text(encoding="utf-8"))
    assert report["verified"] is None
    monkeypatch.chdir("/")
    assert main(["verify", str(tmp_path / "res"), "--no-figures", "--quiet"]) == 0
    assert (tmp_path / "res" / "biped12.urdf").read_text(encoding="utf-8") == \
        (tmp_path / "biped12.urdf").read_text(encoding="utf-8")


# --------------------------------------------------------------------------------------
# 11. URDF parse errors: one line, naming the problem file; verify FILE


def test_urdfdom_prints_on_its_own(capfd: pytest.CaptureFixture[str]) -> None:
    """The oracle for the next test: without optgait, urdfdom writes to fd 2 itself."""
    with pytest.raises((RuntimeError, ValueError)):
        pin.buildModelFromXML(BAD_URDF, pin.JointModelFreeFlyer())
    assert capfd.readouterr().err.strip()


@pytest.mark.usefixtures("no_solve")
@pytest.mark.parametrize("command", ["solve", "export-urdf"])
def test_unparsable_urdf_is_one_line_naming_the_file(
        tmp_path: Path, capfd: pytest.CaptureFixture[str], command: str) -> None:
    (tmp_path / "bad.urdf").write_text(BAD_URDF, encoding="utf-8")
    problem = _urdf_problem(tmp_path, "bad.urdf")
    line = _one_line(capfd, main([command, str(problem)]))
    assert line.startswith(f"optgait: error: {problem}: robot.urdf: not a loadable URDF")
    assert "seed001_human_like" not in line


@pytest.mark.usefixtures("no_solve")
def test_missing_frame_names_the_file(tmp_path: Path,
                                      capfd: pytest.CaptureFixture[str]) -> None:
    (tmp_path / "biped12.urdf").write_text(seed001_biped12().urdf, encoding="utf-8")
    problem = _urdf_problem(tmp_path, frames='left_ankle = "no_such_frame"')
    line = _one_line(capfd, main(["solve", str(problem), "--out", str(tmp_path / "o")]))
    assert line.startswith(f"optgait: error: {problem}: ")
    assert "no_such_frame" in line
    assert not (tmp_path / "o").exists()


def test_verify_of_a_file_says_so(capfd: pytest.CaptureFixture[str]) -> None:
    line = _one_line(capfd, main(["verify", str(SEED001)]))
    assert line == (f"optgait: error: {SEED001}: expects the output directory of optgait "
                    "solve, got a file")


# --------------------------------------------------------------------------------------
# 12. report.json: an overall verdict, integer counts, one unit per check, named slacks


def test_report_json_fields(urdf_run: tuple[Path, Path]) -> None:
    _, res = urdf_run
    report: dict[str, Any] = json.loads((res / "report.json").read_text(encoding="utf-8"))
    assert report["status"] == "solved" and report["verified"] is True
    checks = report["verification"]["checks"]
    counts = {k: v for k, v in checks.items() if k.endswith("_samples")}
    assert counts and all(type(v) is int for v in counts.values()), counts
    units = {name: entry["unit"] for name, entry in report["violations"].items()}
    assert all(unit in ("m", "rad", "m/s", "m/s^2", "x weight") for unit in units.values()), \
        units
    for entry in report["violations"].values():
        assert entry["slack"] == entry["margin"]
        assert entry["violation"] == pytest.approx(max(0.0, -entry["slack"]), abs=0.0)
    assert set(report["glossary"]) >= {"verified", "violations.<family>.slack",
                                       "key_figures.*_margin_m"}
    # The two margins differ by the ZMP safety margin (the key figure is to the sole edge).
    problem = load_problem(str(SEED001))
    zmp = report["violations"]["zmp"]
    assert report["key_figures"]["zmp_min_margin_m"] == pytest.approx(
        zmp["slack"] + problem.constraints.zmp.margin, abs=1e-12)


def test_report_verified_is_null_without_verification() -> None:
    problem = load_problem(str(SEED001), {"discretisation.dt": 0.1})
    outcome = optgait.pipeline.run(problem, verify=False)
    report = outcome.report()
    assert report["verified"] is None
    assert report["verification"] == {"ran": False,
                                      "reason": "not requested (run(..., verify=False))"}


# --------------------------------------------------------------------------------------
# 16. --warm-start takes the directory or its solution.npz


def test_warm_start_from_file_or_directory(urdf_run: tuple[Path, Path],
                                           tmp_path: Path) -> None:
    folder, res = urdf_run
    problem = str(folder / "u3.toml")
    results = {}
    for name, given in (("dir", res), ("file", res / "solution.npz")):
        out = tmp_path / name
        assert main(["solve", problem, *COARSE, "--warm-start", str(given), "--out", str(out),
                     "--no-figures", "--no-verify", "--quiet"]) == 0
        results[name] = json.loads((out / "report.json").read_text(encoding="utf-8"))
    solvers = [{k: v for k, v in results[name]["solver"].items()
                if k not in ("attempts", "warm_start_from")} for name in ("dir", "file")]
    assert solvers[0] == solvers[1]
    # the report says where each started from, as given
    assert results["dir"]["solver"]["warm_start_from"] == str(res)
    assert results["file"]["solver"]["warm_start_from"] == str(res / "solution.npz")
    assert json.loads((res / "report.json").read_text(encoding="utf-8"))["solver"][
        "warm_start_from"] is None
    cold = json.loads((res / "report.json").read_text(encoding="utf-8"))
    # the cold run was corrected by the whole-body loop; its first solve is uncorrected
    uncorrected = cold["correction"]["iterations"][0]["objective"]
    assert results["file"]["objective"] == pytest.approx(uncorrected, rel=1e-6)
    a = Solution.load(tmp_path / "dir" / "solution.npz")
    b = Solution.load(tmp_path / "file" / "solution.npz")
    np.testing.assert_array_equal(a.com, b.com)


@pytest.mark.usefixtures("no_solve")
def test_warm_start_missing_is_one_line(tmp_path: Path,
                                        capfd: pytest.CaptureFixture[str]) -> None:
    line = _one_line(capfd, main(["solve", str(SEED001), "--warm-start",
                                  str(tmp_path / "nothing.npz"), "--out", str(tmp_path / "o")]))
    assert "--warm-start" in line and "nothing.npz: no such file" in line


@pytest.mark.usefixtures("no_solve")
def test_warm_start_reads_the_file_it_is_given(tmp_path: Path,
                                               capfd: pytest.CaptureFixture[str]) -> None:
    """A file that is not a solution is refused: the named file itself is read."""
    bogus = tmp_path / "report.json"
    bogus.write_text("{}", encoding="utf-8")
    line = _one_line(capfd, main(["solve", str(SEED001), "--warm-start", str(bogus),
                                  "--out", str(tmp_path / "o")]))
    assert f"--warm-start: {bogus}: cannot read a solution" in line


def test_report_json_writes_no_negative_zero(tmp_path: Path) -> None:
    """A zero slack computed as -0.0 (``0.0 - abs(0.0)``) reads 0.0 in report.json."""
    from optgait.io import write_json

    write_json(tmp_path / "r.json", {"margin": -0.0, "rows": [-0.0, 1.5, float("nan")],
                                     "nested": {"slack": np.float64(-0.0)}})
    text = (tmp_path / "r.json").read_text(encoding="utf-8")
    assert "-0.0" not in text
    assert json.loads(text) == {"margin": 0.0, "rows": [0.0, 1.5, None],
                                "nested": {"slack": 0.0}}
