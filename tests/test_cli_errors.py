"""Bad input on the command line: exit code 2, one line on stderr, nothing written."""

from __future__ import annotations

import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

import pytest

import optgait.pipeline
from optgait.cli import main

ROOT = Path(__file__).resolve().parent.parent
SEED002 = str(ROOT / "problems" / "seed002_biped14_walk.toml")


@pytest.fixture(autouse=True)
def _no_solve(monkeypatch: pytest.MonkeyPatch) -> None:
    """Every case here must fail before solving: a solve is a test failure (and slow)."""

    def refuse(*args: object, **kwargs: object) -> None:
        raise AssertionError("the CLI started a solve on bad input")

    monkeypatch.setattr(optgait.pipeline, "run", refuse)
    monkeypatch.setattr(optgait.pipeline, "write_outcome", refuse)


def _check_one_line_error(capsys: pytest.CaptureFixture[str], code: int) -> str:
    out, err = capsys.readouterr()
    assert code == 2, (out, err)
    assert "Traceback" not in out + err
    assert out == ""
    lines = err.splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("optgait: error: ")
    return lines[0]


def _missing(tmp_path: Path) -> list[str]:
    return [str(tmp_path / "missing.toml")]


def _invalid_toml(tmp_path: Path) -> list[str]:
    path = tmp_path / "broken.toml"
    path.write_text("[gait\nstep_length = 0.3\n", encoding="utf-8")
    return [str(path)]


def _bad_type_in_file(tmp_path: Path) -> list[str]:
    path = tmp_path / "typed.toml"
    path.write_text("[gait]\nn_steps = 4.5\n", encoding="utf-8")
    return [str(path)]


CASES: dict[str, tuple[Callable[[Path], list[str]], str]] = {
    "missing-file": (_missing, "missing.toml: no such file"),
    "invalid-toml": (_invalid_toml, "not valid TOML"),
    "wrong-type-in-file": (_bad_type_in_file, "gait.n_steps: must be an integer"),
    "unknown-key": (lambda _: [SEED002, "--set", "gait.step_lenght=0.3"],
                    "did you mean 'step_length'"),
    "unknown-section": (lambda _: [SEED002, "--set", "gaitt.step_length=0.3"],
                        "did you mean 'gait'"),
    "set-without-equals": (lambda _: [SEED002, "--set", "gait.step_length"],
                           "expected KEY=VALUE"),
    "set-empty-key": (lambda _: [SEED002, "--set", "=0.3"], "empty"),
    "out-of-range": (lambda _: [SEED002, "--set", "robot.mass=-1"],
                     "robot.mass: must be > 0 kg"),
    "zero-step-period": (lambda _: [SEED002, "--set", "gait.step_period=0"],
                         "gait.step_period"),
    "bad-enum": (lambda _: [SEED002, "--set", "objective.zmp_reference=humanlike"],
                 "'human_like'"),
    "double-support": (lambda _: [SEED002, "--set", "gait.takeoff=2", "--set", "gait.landing=2"],
                       "gait.landing"),
    "second-set-bad": (lambda _: [SEED002, "--set", "gait.step_length=0.2", "--set", "nope"],
                       "expected KEY=VALUE"),
    # Found while writing these tests: an OverflowError escapes as a traceback (exit 1).
    "huge-value": (lambda _: [SEED002, "--set", "robot.com_height=1e200"], "robot.com_height"),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_bad_input_exits_2_with_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                         case: str) -> None:
    make_args, fragment = CASES[case]
    args = make_args(tmp_path)
    out_dir = tmp_path / "results" / "run"
    code = main(["solve", *args, "--out", str(out_dir)])
    line = _check_one_line_error(capsys, code)
    assert fragment in line
    assert not out_dir.exists()
    assert not out_dir.parent.exists()


def test_existing_output_directory_is_refused(tmp_path: Path,
                                              capsys: pytest.CaptureFixture[str]) -> None:
    out_dir = tmp_path / "existing"
    out_dir.mkdir()
    marker = out_dir / "marker.txt"
    marker.write_text("keep me\n", encoding="utf-8")
    code = main(["solve", SEED002, "--out", str(out_dir)])
    line = _check_one_line_error(capsys, code)
    assert "already exists" in line and "--force" in line
    assert marker.read_text(encoding="utf-8") == "keep me\n"
    assert sorted(p.name for p in out_dir.iterdir()) == ["marker.txt"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["existing"]  # no temporary left


@pytest.mark.parametrize("force", [False, True])
def test_output_path_that_is_a_file_is_refused(tmp_path: Path,
                                               capsys: pytest.CaptureFixture[str],
                                               force: bool) -> None:
    out_file = tmp_path / "results"
    out_file.write_text("not a directory\n", encoding="utf-8")
    code = main(["solve", SEED002, "--out", str(out_file), *(["--force"] if force else [])])
    line = _check_one_line_error(capsys, code)
    assert "not a directory" in line
    assert out_file.read_text(encoding="utf-8") == "not a directory\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["results"]


def test_bad_input_with_force_keeps_the_existing_directory(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out_dir = tmp_path / "existing"
    out_dir.mkdir()
    marker = out_dir / "marker.txt"
    marker.write_text("keep me\n", encoding="utf-8")
    code = main(["solve", SEED002, "--set", "robot.mass=-1", "--out", str(out_dir), "--force"])
    _check_one_line_error(capsys, code)
    assert marker.read_text(encoding="utf-8") == "keep me\n"


def test_subprocess_missing_file(tmp_path: Path) -> None:
    result = subprocess.run(
        [sys.executable, "-m", "optgait.cli", "solve", "missing.toml"],
        cwd=tmp_path, capture_output=True, text=True, timeout=120, check=False)
    assert result.returncode == 2, result.stderr
    assert "Traceback" not in result.stderr + result.stdout
    lines = result.stderr.splitlines()
    assert len(lines) == 1, result.stderr
    assert lines[0].startswith("optgait: error: missing.toml")
    assert list(tmp_path.iterdir()) == []  # not even out/


EMPTY_FILES = {"zero-bytes": "", "whitespace": " \n\t\n", "comments": "# name = \"walk\"\n\n#\n"}
"""Problem files without a single key: truncated or unsaved, not a request for defaults."""


def _empty_file_args(command: str, problem: Path, tmp_path: Path) -> tuple[list[str], Path]:
    """The command line of ``command`` on ``problem``, and the output it would write."""
    out = tmp_path / "results" / "out"
    args = {"solve": ["solve", str(problem), "--out", str(out)],
            "precheck": ["precheck", str(problem), "--hip-height", "0.5", "--hip-x", "-0.1"],
            "export-urdf": ["export-urdf", str(problem), "--out", str(out)],
            "sweep": ["sweep", str(problem), "--grid", "gait.D=0:0.02:2", "--db", str(out),
                      "--workers", "1"]}[command]
    return args, out


@pytest.mark.parametrize("content", sorted(EMPTY_FILES))
@pytest.mark.parametrize("command", ["solve", "precheck", "export-urdf", "sweep"])
def test_empty_problem_file_is_bad_input(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                         command: str, content: str) -> None:
    problem = tmp_path / "walk.toml"
    problem.write_text(EMPTY_FILES[content], encoding="utf-8")
    args, out = _empty_file_args(command, problem, tmp_path)
    line = _check_one_line_error(capsys, main(args))
    assert line.startswith(f"optgait: error: {problem}: empty problem file"), line
    assert not out.parent.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["walk.toml"]


def test_a_file_with_one_key_is_not_empty(tmp_path: Path) -> None:
    """The other side of the test above: one key is a problem, every other value defaulted."""
    from optgait.problem import load_problem

    path = tmp_path / "walk.toml"
    path.write_text("# a comment\nname = \"walk\"\n", encoding="utf-8")
    assert load_problem(path).name == "walk"
