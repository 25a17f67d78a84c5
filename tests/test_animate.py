"""optgait animate and solve --animate: the self-contained 3-D page, the GIF, bad input.

One session fixture solves the seed 002 walk on a 50 ms grid (banded backend), verifies it
and writes the animations with the default settings through ``optgait solve --animate``, the
path a user takes; the tests read its files.  The browser check (``make test-browser``,
tests/browser/check_animation.py) renders the page itself; here the page is decoded as data.
"""

from __future__ import annotations

import base64
import fcntl
import os
import re
import shutil
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import umsgpack
from PIL import Image

from optgait.cli import main
from optgait.plot.style import LEFT_COLOUR, RIGHT_COLOUR

ROOT = Path(__file__).resolve().parent.parent
SEED002 = str(ROOT / "problems" / "seed002_biped14_walk.toml")
COARSE = ["--set", "solver.name=banded", "--set", "discretisation.dt=0.05"]
SCENE = "/meshcat/optgait"
"""meshcat path of the drawn scene."""
GIF_BOUND = 2 * 1024 * 1024
"""A README image stays below 2 MB [bytes]."""


@pytest.fixture(scope="session")
def animated(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """``optgait solve seed002 --animate`` on the coarse grid: a verified, animated dir.

    Made once per run: pytest-xdist's workers share it through their common temporary
    folder, the first one writing it under a lock (the GIF alone takes seconds).
    """
    base = tmp_path_factory.getbasetemp()
    if os.environ.get("PYTEST_XDIST_WORKER"):
        base = base.parent  # the workers' common folder
    out = base / "animated_seed002"
    with open(base / "animated_seed002.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if not (out / "animation.gif").is_file():
            code = main(["solve", SEED002, *COARSE, "--out", str(out), "--no-figures",
                         "--animate", "--quiet", "--force"])
            assert code == 0
    return out


def _commands(page: str) -> list[dict[str, Any]]:
    """The meshcat commands embedded in the page (base64 msgpack, as the viewer reads them)."""
    blobs = re.findall(r'fetch\("data:application/octet-binary;base64,([A-Za-z0-9+/=]+)"\)',
                       page)
    return [umsgpack.unpackb(base64.b64decode(blob)) for blob in blobs]


def _animation(page: str) -> dict[str, dict[str, Any]]:
    """Tracks of the page's animation by object path: {path: {".position": keys, ...}}."""
    (command,) = [c for c in _commands(page) if c["type"] == "set_animation"]
    return {a["path"]: {t["name"]: t["keys"] for t in a["clip"]["tracks"]}
            for a in command["animations"]}


def _moving_links(urdf: Path) -> set[str]:
    """Links a moving joint carries, and the root link, read from the URDF's XML."""
    tree = ET.parse(urdf).getroot()
    children = {j.find("child").get("link"): j.get("type")  # type: ignore[union-attr]
                for j in tree.iter("joint")}
    links = {link.get("name") for link in tree.iter("link")}
    root = links - set(children)
    return {str(x) for x in root} | {name for name, kind in children.items() if kind != "fixed"}


def _quat_matrix(q: list[float]) -> np.ndarray:
    """Rotation matrix of a three.js quaternion (x, y, z, w)."""
    x, y, z, w = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def test_page_is_self_contained(animated: Path) -> None:
    page = (animated / "animation.html").read_text(encoding="utf-8")
    assert not re.search(r"<script[^>]*\bsrc\s*=", page, re.I), "a script loaded from a file"
    assert not re.search(r"""(src|href)\s*=\s*["']?\s*(https?:)?//""", page, re.I)
    assert not re.search(r"""fetch\(\s*["'`]https?:""", page)
    assert "MeshCat.Viewer" in page and len(page) > 500_000  # the viewer inlined (~850 kB)


def test_page_replays_every_sample_of_every_link(animated: Path) -> None:
    page = (animated / "animation.html").read_text(encoding="utf-8")
    with np.load(animated / "wholebody.npz") as data:
        t = data["t"]
        urdf = animated / str(data["urdf"])
    tracks = _animation(page)
    links = {path.rsplit("/", 1)[-1]: keys for path, keys in tracks.items()
             if path.startswith(f"{SCENE}/robot/")}
    assert set(links) == _moving_links(urdf)
    for name, keys in links.items():
        times = [k["time"] for k in keys[".position"]]
        assert len(times) == len(t) == 321, name  # 16 s on a 50 ms grid: no sample thinned
        np.testing.assert_allclose(times, t - t[0], atol=1e-12)
        assert len(keys[".quaternion"]) == len(t)
    for name in ("com", "zmp_planned", "zmp_wholebody", "com_ground"):
        assert len(tracks[f"{SCENE}/{name}"][".position"]) == len(t)
    # Each object's clip loops over its own last key: all must last the whole walk.
    for path, keys in tracks.items():
        for track in keys.values():
            assert track[-1]["time"] == pytest.approx(t[-1] - t[0], abs=1e-12), path


def test_page_puts_the_soles_on_the_ground(animated: Path) -> None:
    """The recorded foot poses carry the planned sole flat onto z = 0 while in contact."""
    page = (animated / "animation.html").read_text(encoding="utf-8")
    tracks = _animation(page)
    with np.load(animated / "solution.npz") as sol, np.load(animated / "wholebody.npz") as wb:
        for side in ("left", "right"):
            keys = tracks[f"{SCENE}/robot/{side}_foot"]
            height = float(wb[f"sole_points_{side}"][:, 2].mean())
            sole = np.column_stack([sol[f"sole_{side}"], np.full(len(sol[f"sole_{side}"]),
                                                                 height)])
            contact = sol[f"contact_{side}"]
            for k in np.flatnonzero(contact)[::7]:
                p = np.asarray(keys[".position"][k]["value"])
                r = _quat_matrix(keys[".quaternion"][k]["value"])
                world = sole @ r.T + p
                # The IK reaches the planned ankle to 1e-6 m (its tolerance): so must the soles.
                np.testing.assert_allclose(world[:, 2], 0.0, atol=1e-6)
                np.testing.assert_allclose(world[:, :2], sol[f"ankle_{side}"][k, :2]
                                           + sol[f"sole_{side}"], atol=1e-6)


def test_page_shows_one_support_polygon_at_a_time(animated: Path) -> None:
    page = (animated / "animation.html").read_text(encoding="utf-8")
    tracks = _animation(page)
    supports = {p: keys[".visible"] for p, keys in tracks.items() if "/support/" in p}
    assert len(supports) >= 2 * 4 + 1  # 4 steps: single supports and double supports
    with np.load(animated / "solution.npz") as sol:
        t = sol["t"]
        down = sol["contact_left"] | sol["contact_right"]
    for time in t[::5] - t[0]:
        shown = 0
        for keys in supports.values():
            before = [k["value"] for k in keys if k["time"] <= time + 1e-9]
            shown += bool(before and before[-1])
        assert shown == int(down[np.searchsorted(t - t[0], time)]), time


def test_gif_is_small_and_moves_in_the_soles_colours(animated: Path) -> None:
    path = animated / "animation.gif"
    assert 0 < path.stat().st_size < GIF_BOUND
    with Image.open(path) as gif:
        frames = gif.n_frames
        assert frames == len(np.arange(0.0, 16.0, 2.0 / 12.0)) + 1  # 2x speed, 12 fps
        gif.seek(0)
        first = np.asarray(gif.convert("RGB"), dtype=int)
        gif.seek(frames // 2)
        middle = np.asarray(gif.convert("RGB"), dtype=int)
    assert np.count_nonzero(np.any(first != middle, axis=-1)) > 500  # the body moved
    for colour in (LEFT_COLOUR, RIGHT_COLOUR):
        rgb = np.array([int(colour[i:i + 2], 16) for i in (1, 3, 5)])
        near = np.all(np.abs(middle - rgb) <= 24, axis=-1)  # GIF palette rounding
        assert np.count_nonzero(near) > 100, colour


def test_animate_command_rewrites_from_the_directory_alone(
        animated: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    copy = tmp_path / "copy"
    shutil.copytree(animated, copy)
    for name in ("animation.html", "animation.gif"):
        (copy / name).unlink()
    assert main(["animate", str(copy), "--no-gif"]) == 0
    assert "animation.html" in capsys.readouterr().out
    assert not (copy / "animation.gif").exists()
    again = _animation((copy / "animation.html").read_text(encoding="utf-8"))
    first = _animation((animated / "animation.html").read_text(encoding="utf-8"))
    assert again.keys() == first.keys()
    assert (copy / "animation.html").stat().st_mode & 0o777 == \
        (copy / "solution.npz").stat().st_mode & 0o777
    assert not [p for p in copy.iterdir() if p.name.startswith(".")]  # no temporary left


def test_verify_drops_the_replay_of_the_old_verification(animated: Path,
                                                         tmp_path: Path) -> None:
    copy = tmp_path / "copy"
    shutil.copytree(animated, copy)
    assert main(["verify", str(copy), "--no-figures", "--quiet"]) == 0
    assert (copy / "wholebody.npz").is_file()
    assert not (copy / "animation.html").exists() and not (copy / "animation.gif").exists()


def _one_line_error(capsys: pytest.CaptureFixture[str]) -> str:
    out, err = capsys.readouterr()
    assert out == "" and "Traceback" not in err
    lines = err.splitlines()
    assert len(lines) == 1, err
    return lines[0]


def test_animate_refuses_a_missing_directory(tmp_path: Path,
                                             capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["animate", str(tmp_path / "nothing")]) == 2
    assert "no such directory" in _one_line_error(capsys)
    assert not (tmp_path / "nothing").exists()


def test_animate_refuses_an_unverified_directory(
        animated: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    copy = tmp_path / "unverified"
    shutil.copytree(animated, copy)
    for name in ("animation.html", "animation.gif", "wholebody.npz"):
        (copy / name).unlink()
    before = sorted(p.name for p in copy.iterdir())
    assert main(["animate", str(copy)]) == 2
    assert "not verified" in _one_line_error(capsys)
    assert sorted(p.name for p in copy.iterdir()) == before


@pytest.mark.parametrize("flag", ["--gif-fps", "--gif-speed"])
def test_animate_refuses_a_bad_gif_setting(animated: Path, flag: str,
                                           capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["animate", str(animated), flag, "0"]) == 2
    assert flag in _one_line_error(capsys)


@pytest.mark.parametrize("extra", [["--no-verify"], ["--set", "robot.model=none"]])
def test_solve_animate_needs_the_verification(tmp_path: Path, extra: list[str],
                                              capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "out"
    assert main(["solve", SEED002, *COARSE, "--out", str(out), "--animate", *extra]) == 2
    assert "--animate" in _one_line_error(capsys)
    assert not out.exists()


def test_motion_matches_the_verification_snapshots(animated: Path) -> None:
    """load_motion's links, run through Pinocchio again, land on the joints and sole points
    that the verification itself stored for its stick diagram (its own kinematics)."""
    from optgait.viz.motion import load_motion

    motion = load_motion(animated)
    with np.load(animated / "wholebody.npz") as data:
        index, points = data["stick_index"], data["stick_points"]  # (S,), (S, P, 3)
    ends = motion.bone_ends()[index].reshape(len(index), -1, 3)
    soles = np.concatenate([motion.sole(motion.left), motion.sole(motion.right)], axis=1)
    drawn = np.concatenate([ends, soles[index]], axis=1)
    for snapshot, ours in zip(points, drawn, strict=True):
        # every stored point is drawn (stacked joints appear once among the bone ends) ...
        gap = np.min(np.linalg.norm(snapshot[:, None] - ours[None], axis=-1), axis=1)
        assert gap.max() < 1e-9
        # ... and every drawn point is a stored one, or the sole centre and the balance mass
        extra = np.min(np.linalg.norm(ours[:, None] - snapshot[None], axis=-1), axis=1)
        assert np.count_nonzero(extra > 1e-9) <= 3
