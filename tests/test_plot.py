"""Figures: written from a synthetic Solution, without a solver and without mocks."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from optgait.plot import FIGURES, footholds, footprints_figure, gait_figures
from optgait.solution import Solution

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"

N = 200
ANKLE_HEIGHT = 0.08
# Half-open node ranges of the footholds: two per foot, double support 0-39, 70-89, 120-199,
# left single support 40-69 (right swings), right single support 90-119 (left swings).
LEFT_HOLDS = [(0, 90), (120, 200)]
RIGHT_HOLDS = [(0, 40), (70, 200)]
LEFT_XY = [(0.0, 0.1), (0.6, 0.1)]
RIGHT_XY = [(0.0, -0.1), (0.3, -0.1)]


def _sole(inner: float, outer: float, left: bool) -> np.ndarray:
    y_lo, y_hi = (-inner, outer) if left else (-outer, inner)
    return np.array([(-0.05, y_lo), (0.15, y_lo), (0.15, y_hi), (-0.05, y_hi)])


def _foot(holds: list[tuple[int, int]], xy: list[tuple[float, float]]
          ) -> tuple[np.ndarray, np.ndarray]:
    """Contact flags and ankle path: fixed on footholds, a raised arc in between."""
    contact = np.zeros(N, dtype=bool)
    ankle = np.zeros((N, 3))
    for (start, stop), (x, y) in zip(holds, xy, strict=True):
        contact[start:stop] = True
        ankle[start:stop] = (x, y, ANKLE_HEIGHT)
    gaps = zip(holds[:-1], holds[1:], xy[:-1], xy[1:], strict=True)
    for (_, stop), (start, _), a, b in gaps:
        s = np.linspace(0.0, 1.0, start - stop + 2)[1:-1]
        ankle[stop:start, 0] = a[0] + s * (b[0] - a[0])
        ankle[stop:start, 1] = a[1] + s * (b[1] - a[1])
        ankle[stop:start, 2] = ANKLE_HEIGHT + 0.05 * np.sin(np.pi * s)
    return contact, ankle


def synthetic_solution() -> Solution:
    t = np.linspace(0.0, 4.0, N)
    contact_left, ankle_left = _foot(LEFT_HOLDS, LEFT_XY)
    contact_right, ankle_right = _foot(RIGHT_HOLDS, RIGHT_XY)
    sole_left, sole_right = _sole(0.04, 0.05, True), _sole(0.04, 0.05, False)

    # ZMP reference: centre of the feet in contact; ZMP and CoM smooth it.
    foot_centre = np.array([0.05, 0.0])
    centre = np.zeros((N, 2))
    for i in range(N):
        feet = [a[i, :2] + foot_centre for a, c in ((ankle_left, contact_left),
                                                    (ankle_right, contact_right)) if c[i]]
        centre[i] = np.mean(feet, axis=0)
    kernel = np.hanning(31) / np.hanning(31).sum()

    def smooth(x: np.ndarray) -> np.ndarray:
        padded = np.pad(x, (15, 15), mode="edge")
        return np.convolve(padded, kernel, mode="valid")

    zmp_ref = centre
    zmp = np.column_stack([smooth(zmp_ref[:, 0]), smooth(zmp_ref[:, 1])])
    # Vertical sinusoid while walking (nodes 40-119: two steps, one period each).
    tau = np.clip(t - t[40], 0.0, t[120] - t[40])
    height_shape = 1.0 - np.cos(2.0 * np.pi * tau / (0.5 * (t[120] - t[40])))
    com = np.column_stack([smooth(zmp[:, 0]), 0.6 * smooth(zmp[:, 1]),
                           0.80 + 0.005 * height_shape])
    h = t[1] - t[0]
    com_vel = np.gradient(com, h, axis=0)
    com_acc = np.gradient(com_vel, h, axis=0)
    com_jerk = np.gradient(com_acc, h, axis=0)
    shift = np.array([0.0, 0.08, -0.1])
    touchdown_left = np.zeros(N, dtype=bool)
    touchdown_right = np.zeros(N, dtype=bool)
    touchdown_left[LEFT_HOLDS[1][0]] = True
    touchdown_right[RIGHT_HOLDS[1][0]] = True
    load_left = np.where(contact_left & ~contact_right, 1.0,
                         np.where(contact_right & ~contact_left, 0.0, 0.5))
    return Solution(
        t=t, com=com, com_vel=com_vel, com_acc=com_acc, com_jerk=com_jerk, zmp=zmp,
        zmp_ref=zmp_ref, ankle_left=ankle_left, ankle_right=ankle_right,
        contact_left=contact_left, contact_right=contact_right,
        hip_left=com + shift, hip_right=com + shift * np.array([1.0, -1.0, 1.0]),
        sole_left=sole_left, sole_right=sole_right, annulus=np.array([0.45, 0.80]),
        hip_range=np.radians([-20.0, 110.0]), leg_lengths=np.array([0.4, 0.4]),
        load_left=load_left, touchdown_left=touchdown_left, touchdown_right=touchdown_right,
        height_shape=height_shape, mass=30.0, gravity=9.81, mu=0.6,
        com_height=0.80, D=0.005)


@pytest.fixture(scope="module")
def solution() -> Solution:
    return synthetic_solution()


def test_footholds_hand_made() -> None:
    contact = np.array([1, 1, 0, 0, 1, 1, 1, 0, 1], dtype=bool)
    ankle = np.zeros((len(contact), 3))
    ankle[4:7, 0] = 0.3
    ankle[8, 0] = 0.6
    assert footholds(contact, ankle) == [(0, 2), (4, 7), (8, 9)]
    assert footholds(np.zeros(5, dtype=bool), np.zeros((5, 3))) == []
    assert footholds(np.ones(3, dtype=bool), np.zeros((3, 2))) == [(0, 3)]


def test_footholds_split_where_the_ankle_moves() -> None:
    contact = np.ones(6, dtype=bool)
    ankle = np.zeros((6, 2))
    ankle[3:, 0] = 0.25
    assert footholds(contact, ankle) == [(0, 3), (3, 6)]


def test_footholds_of_the_synthetic_solution(solution: Solution) -> None:
    assert footholds(solution.contact_left, solution.ankle_left) == LEFT_HOLDS
    assert footholds(solution.contact_right, solution.ankle_right) == RIGHT_HOLDS


def test_gait_figures_writes_pngs(solution: Solution, tmp_path: Path) -> None:
    out_dir = tmp_path / "run" / "figures"
    written = gait_figures(solution, out_dir)
    assert set(written) == set(FIGURES) == {"footprints", "time_series", "stability_circle"}
    for name, rel in written.items():
        assert rel == f"figures/{name}.png"
        path = out_dir.parent / rel
        assert path.is_file()
        assert path.read_bytes()[:8] == PNG_MAGIC
        assert path.stat().st_size > 5_000


def test_footprints_draws_every_sole(solution: Solution) -> None:
    fig = footprints_figure(solution)
    (ax,) = fig.axes
    gids = [patch.get_gid() or "" for patch in ax.patches]
    n_left = sum(gid == "sole-left" for gid in gids)
    n_right = sum(gid == "sole-right" for gid in gids)
    assert n_left >= len(LEFT_HOLDS)
    assert n_right >= len(RIGHT_HOLDS)
    labels = set(ax.get_legend_handles_labels()[1]) | {
        text.get_text() for legend in fig.legends for text in legend.get_texts()}
    assert {"left sole", "right sole", "ZMP", "ZMP reference", "CoM ground path",
            "double-support polygon"} <= labels


def test_figures_never_import_pyplot(tmp_path: Path) -> None:
    code = (
        "import sys\n"
        f"sys.path.insert(0, {str(Path(__file__).parent)!r})\n"
        "from pathlib import Path\n"
        "from test_plot import synthetic_solution\n"
        "from optgait.plot import gait_figures\n"
        f"gait_figures(synthetic_solution(), Path({str(tmp_path / 'figures')!r}))\n"
        "assert 'matplotlib.pyplot' not in sys.modules\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True, timeout=120)
