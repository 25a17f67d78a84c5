"""Figures: written from a synthetic Solution, without a solver and without mocks."""

from __future__ import annotations

import dataclasses
import io
import itertools
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import Collection, LineCollection
from matplotlib.colors import to_rgb
from matplotlib.figure import Figure
from matplotlib.legend import Legend
from matplotlib.lines import Line2D
from matplotlib.patches import Circle, Patch
from matplotlib.path import Path as MplPath
from matplotlib.text import Text
from matplotlib.transforms import Bbox
from PIL import Image
from scipy.spatial import ConvexHull

from optgait.plot import (
    FIGURES,
    agg,
    footholds,
    footprints_figure,
    gait_figures,
    png,
    stability_circle_figure,
    style,
    time_series_figure,
)
from optgait.plot import wholebody as wb
from optgait.plot.canvas import (
    DPI,
    TICK_LABEL_SIZE,
    grid,
    learn_texts,
    new_figure,
    panel,
    save,
    tick_labels,
)
from optgait.plot.gait import BAND_LABEL, circle_in_view
from optgait.plot.support import SUPPORT_LABEL, support_track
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
        "from test_plot import synthetic_solution, synthetic_wholebody\n"
        "from optgait.plot import gait_figures\n"
        "from optgait.plot.wholebody import wholebody_figures\n"
        "sol = synthetic_solution()\n"
        f"gait_figures(sol, Path({str(tmp_path / 'figures')!r}))\n"
        "wholebody_figures(synthetic_wholebody(sol),"
        f" Path({str(tmp_path / 'figures' / 'wholebody')!r}))\n"
        "assert 'matplotlib.pyplot' not in sys.modules\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True, timeout=120)


# --------------------------------------------------------------------------------------
# Synthetic whole-body arrays (the keys of wholebody.npz the figures read)
# --------------------------------------------------------------------------------------

JOINTS = ["left_hip", "left_knee", "left_ankle", "right_hip", "right_knee", "right_ankle",
          "weight_slide"]
STRONG_JOINT = "left_knee"
"""The one joint whose torque exceeds half of its effort limit (so its limit is drawn)."""


def synthetic_wholebody(sol: Solution) -> dict[str, np.ndarray]:
    """Arrays shaped as ``Verification.arrays()``, built from the synthetic gait.

    Stick points: base (CoM), per leg hip, knee, ankle, a balance weight, then the four sole
    corners of the left and of the right foot on the ground.
    """
    t = sol.t
    n = len(t)
    amplitude = np.array([10.0, 80.0, 10.0, 10.0, 20.0, 10.0, 5.0])
    tau = np.zeros((n, 6 + len(JOINTS)))
    tau[:, 6:] = amplitude * np.sin(2.0 * np.pi * t[:, None] / t[-1]
                                    + np.arange(len(JOINTS)))
    effort = np.concatenate([np.full(6, np.inf), np.full(len(JOINTS), 100.0)])
    arrays: dict[str, np.ndarray] = {
        "t": t, "tau": tau, "joint_names": np.array(JOINTS),
        "balance_joints": np.array(["weight_slide"]), "effort_limit": effort,
        "mu": np.array(0.6), "sole_point_names": np.array(["heel_in", "toe_in", "toe_out",
                                                           "heel_out"]),
        "com_planned": sol.com, "zmp_planned": sol.zmp,
        "ankle_left_planned": sol.ankle_left, "ankle_right_planned": sol.ankle_right,
        "zmp_wholebody": sol.zmp + np.array([0.004, -0.003]),
    }
    index = np.unique(np.linspace(0, n - 1, 21).round().astype(np.int64))
    rows = [sol.com]
    for side in ("left", "right"):
        contact = np.asarray(getattr(sol, f"contact_{side}"), dtype=bool)
        ankle = getattr(sol, f"ankle_{side}")
        hip = getattr(sol, f"hip_{side}")
        sole = getattr(sol, f"sole_{side}")
        rows += [hip, 0.5 * (hip + ankle) + np.array([0.05, 0.0, 0.0]), ankle]
        forces = np.where(contact[:, None], 40.0 + 10.0 * np.arange(4), 0.0)
        arrays[f"contact_{side}"] = contact
        arrays[f"sole_forces_{side}"] = forces
        fz = forces.sum(axis=1)
        arrays[f"wrench_{side}"] = np.column_stack([0.1 * fz, 0.05 * fz, fz,
                                                    np.zeros((n, 3))])
        arrays[f"sole_points_{side}"] = np.column_stack([sole, np.full(4, -ANKLE_HEIGHT)])
    rows.append(sol.com + np.array([-0.1, 0.0, 0.2]))
    points = np.stack(rows, axis=1)[index]  # (S, 8, 3)
    soles = []
    for side in ("left", "right"):
        ankle = getattr(sol, f"ankle_{side}")[index]
        corners = np.column_stack([getattr(sol, f"sole_{side}"), np.zeros(4)])
        soles.append(ankle[:, None, :] * np.array([1.0, 1.0, 0.0]) + corners[None])
    arrays["stick_points"] = np.concatenate([points, *soles], axis=1)
    arrays["stick_parents"] = np.array([-1, 0, 1, 2, 0, 4, 5, 0] + [3] * 4 + [6] * 4)
    arrays["stick_index"] = index
    return arrays


@pytest.fixture(scope="module")
def wholebody_data(solution: Solution) -> dict[str, np.ndarray]:
    return synthetic_wholebody(solution)


def _all_figures(sol: Solution, data: dict[str, np.ndarray]) -> Iterator[tuple[str, Figure]]:
    yield "footprints", footprints_figure(sol)
    yield "time_series", time_series_figure(sol)
    yield "stability_circle", stability_circle_figure(sol)
    near_r_min = dataclasses.replace(sol, annulus=np.array([0.60, 0.80]))
    yield "stability_circle r_min in view", stability_circle_figure(near_r_min)
    for name, build in wb.FIGURES.items():
        yield name, build(data)
    from optgait.plot import seed002

    yield "seed002 Fig. 10 comparison", seed002.torques_comparison_figure({"a": data, "b": data})
    yield "seed002 Fig. 11 comparison", seed002.sole_forces_comparison_figure({"a": data,
                                                                               "b": data})


def _legends(fig: Figure) -> list[Legend]:
    """The figure's legends and those of its axes."""
    axes_legends = [ax.get_legend() for ax in fig.axes]
    return list(fig.legends) + [legend for legend in axes_legends if legend is not None]


def _legend_labels(fig: Figure) -> set[str]:
    return {text.get_text() for legend in _legends(fig) for text in legend.get_texts()}


def _shown_texts(fig: Figure) -> list[Text]:
    """Texts drawn on the rendered canvas: titles, axis and tick labels, legend entries.

    Tick labels count only for ticks inside the view (matplotlib keeps others around).
    """
    fig.canvas.draw()
    tick_labels: set[int] = set()
    texts: list[Text] = []
    for ax in fig.axes:
        for axis, (lo, hi) in ((ax.xaxis, ax.get_xlim()), (ax.yaxis, ax.get_ylim())):
            lo, hi = min(lo, hi), max(lo, hi)
            for tick in [*axis.get_major_ticks(), *axis.get_minor_ticks()]:
                tick_labels |= {id(tick.label1), id(tick.label2)}
                if lo - 1e-12 <= tick.get_loc() <= hi + 1e-12:
                    texts += [tick.label1, tick.label2]
    texts += [t for t in fig.findobj(Text) if id(t) not in tick_labels]
    return [t for t in texts if t.get_visible() and t.get_text().strip()]


def _overlap(a: Bbox, b: Bbox) -> float:
    """Area [px^2] shared by two boxes."""
    w = min(a.x1, b.x1) - max(a.x0, b.x0)
    h = min(a.y1, b.y1) - max(a.y0, b.y0)
    return max(w, 0.0) * max(h, 0.0)


def test_circle_in_view_closed_form() -> None:
    window = (-0.1, 0.1, 0.8, 1.0)  # nearest point (0, 0.8), farthest corner hypot(0.1, 1)
    assert not circle_in_view(0.79, window)
    assert circle_in_view(0.8, window)
    assert circle_in_view(0.9, window)
    assert circle_in_view(float(np.hypot(0.1, 1.0)), window)
    assert not circle_in_view(1.01, window)
    assert circle_in_view(0.05, (-0.1, 0.1, -0.1, 0.1))  # view around the origin
    assert not circle_in_view(0.0, (-0.1, 0.1, -0.1, 0.1))


def test_every_drawn_line_has_a_legend_entry(solution: Solution,
                                             wholebody_data: dict[str, np.ndarray]) -> None:
    for name, fig in _all_figures(solution, wholebody_data):
        labels = _legend_labels(fig)
        for ax in fig.axes:
            for artist in [*ax.lines, *ax.collections, *ax.patches]:
                if artist.get_gid() in ("zero", wb.GUIDE_GID):
                    continue  # axis marks: the 0 N line, the front views' ground and slots
                label = str(artist.get_label()).lstrip("_")
                assert label in labels, f"{name}: {type(artist).__name__} {label!r} " \
                    f"not among the legend entries {sorted(labels)}"


def test_no_texts_overlap_and_all_inside(solution: Solution,
                                         wholebody_data: dict[str, np.ndarray]) -> None:
    for name, fig in _all_figures(solution, wholebody_data):
        texts = _shown_texts(fig)
        renderer = fig.canvas.get_renderer()  # type: ignore[attr-defined]
        canvas = Bbox.from_bounds(0, 0, *fig.canvas.get_width_height())
        boxes = [(t.get_text(), t.get_window_extent(renderer)) for t in texts]
        for text, box in boxes:
            assert canvas.padded(1.0).containsx(box.x0) and \
                canvas.padded(1.0).containsx(box.x1) and \
                canvas.padded(1.0).containsy(box.y0) and \
                canvas.padded(1.0).containsy(box.y1), f"{name}: {text!r} leaves the canvas"
        for (ta, a), (tb, b) in itertools.combinations(boxes, 2):
            assert _overlap(a, b) <= 1.0, f"{name}: {ta!r} overlaps {tb!r}"


def test_legends_sit_outside_the_data(solution: Solution,
                                      wholebody_data: dict[str, np.ndarray]) -> None:
    for name, fig in _all_figures(solution, wholebody_data):
        fig.canvas.draw()
        renderer = fig.canvas.get_renderer()  # type: ignore[attr-defined]
        legends = _legends(fig)
        assert legends, name
        for legend in legends:
            box = legend.get_window_extent(renderer)
            for ax in fig.axes:
                assert _overlap(box, ax.get_window_extent(renderer)) <= 1.0, \
                    f"{name}: a legend covers the panel {ax.get_title()!r}"


def test_stability_legend_names_only_circles_in_view(solution: Solution) -> None:
    fig = stability_circle_figure(solution)  # path ~0.64 m: r_max 0.80 nearer than 0.45
    labels = _legend_labels(fig)
    assert "r_max = 0.800 m" in labels
    assert not any(lab.startswith("r_min") for lab in labels)
    assert "r_min = 0.450 m: outside the view" in fig.get_suptitle()
    assert BAND_LABEL in labels
    for ax in fig.axes:  # the r_max circle is drawn in both panels, r_min in neither
        radii = [p.get_radius() for p in ax.patches if isinstance(p, Circle)]
        assert radii == [pytest.approx(0.80)]

    near = stability_circle_figure(dataclasses.replace(solution, annulus=np.array([0.6, 0.8])))
    assert {"r_min = 0.600 m", "r_max = 0.800 m"} <= _legend_labels(near)
    assert "outside the view" not in near.get_suptitle()


def test_wholebody_figures_write_pngs(wholebody_data: dict[str, np.ndarray],
                                      tmp_path: Path) -> None:
    written = wb.wholebody_figures(wholebody_data, tmp_path / "figures" / "wholebody")
    assert set(written) == set(wb.FIGURES)
    for name, rel in written.items():
        assert rel == f"wholebody/{name}.png"
        path = tmp_path / "figures" / rel
        assert path.read_bytes()[:8] == PNG_MAGIC
        assert path.stat().st_size > 5_000


def test_torque_limits_drawn_and_named_only_when_approached(
        wholebody_data: dict[str, np.ndarray]) -> None:
    fig = wb.torques_figure(wholebody_data)
    titles = [ax.get_title() for ax in fig.axes]
    assert titles == ["left leg", "right leg", "balance weight"]
    for ax in fig.axes:
        limits = [c for c in ax.collections
                  if isinstance(c, LineCollection) and c.get_label() == wb.LIMIT_LABEL]
        own = ax.get_legend()
        assert own is not None, ax.get_title()
        legend = {t.get_text() for t in own.get_texts()}
        if ax.get_title() == "left leg":  # left_knee peaks at 80 of 100 N m
            (lines,) = limits
            ys = sorted(seg[0, 1] for seg in lines.get_segments())
            assert ys == pytest.approx([-100.0, 100.0])
            assert wb.LIMIT_LABEL in legend
        else:
            assert limits == [] and wb.LIMIT_LABEL not in legend


def test_stick_top_view_shows_footholds_and_paths_not_sticks(
        solution: Solution, wholebody_data: dict[str, np.ndarray]) -> None:
    prints = wb.sole_prints(wholebody_data)
    # Oracle: every foothold of the synthetic walk is sampled by at least one snapshot, and
    # its outline is the ankle xy plus the sole corners.
    for side, holds, xys in (("left", LEFT_HOLDS, LEFT_XY), ("right", RIGHT_HOLDS, RIGHT_XY)):
        sole = getattr(solution, f"sole_{side}")
        assert len(prints[side]) == len(holds)
        for outline, xy in zip(prints[side], xys, strict=True):
            expected = sole + np.array(xy)
            assert sorted(map(tuple, np.round(outline, 9))) == \
                sorted(map(tuple, np.round(expected, 9)))
    for data in (wholebody_data, {k: v for k, v in wholebody_data.items()
                                  if not k.startswith("ankle_")}):  # planned ankles or not
        fig = wb.stick_figure(data)
        above = _panel(fig, "above")
        assert not [c for c in above.collections if isinstance(c, LineCollection)]
        assert {line.get_label() for line in above.lines} == {
            wb.COM_LABEL, "ZMP planned", "ZMP whole body"}
        assert len(above.patches) == len(LEFT_HOLDS) + len(RIGHT_HOLDS)


def _panel(fig: Figure, start: str) -> Axes:
    """The one panel of ``fig`` whose title starts with ``start``."""
    (ax,) = [ax for ax in fig.axes if ax.get_title().startswith(start)]
    return ax


def _rgb(colour: object) -> tuple[float, ...]:
    return tuple(np.round(to_rgb(colour), 3))  # type: ignore[arg-type]


def test_stick_snapshots_bounded_and_legs_in_their_colours(
        wholebody_data: dict[str, np.ndarray]) -> None:
    data = dict(wholebody_data)
    n = len(data["t"])
    index = np.arange(0, n, 4)  # 50 stored snapshots: more than the figure may draw
    data["stick_index"] = index
    data["stick_points"] = np.repeat(wholebody_data["stick_points"][:1], len(index), axis=0)
    fig = wb.stick_figure(data)
    sides = wb.stick_sides(data)
    # Synthetic points: base, left hip/knee/ankle, right hip/knee/ankle, weight, soles.
    assert list(sides[:8]) == ["trunk", "left", "left", "left", "right", "right", "right",
                               "trunk"]
    assert set(sides[8:12]) == {"left"} and set(sides[12:]) == {"right"}
    parents = data["stick_parents"]
    bones = {part: int(np.count_nonzero((parents >= 0) & (sides == part)))
             for part in ("left", "right", "trunk")}
    for name in ("side", "front"):
        ax = _panel(fig, name)
        sticks = {str(c.get_label()): c for c in ax.collections
                  if isinstance(c, LineCollection) and c.get_gid() != wb.GUIDE_GID}
        assert set(sticks) == set(wb.STICK_LABELS.values())
        for part, label in wb.STICK_LABELS.items():
            segments = sticks[label].get_segments()
            assert len(segments) == bones[part] * wb.STICK_SNAPSHOTS
            colours = {_rgb(c) for c in sticks[label].get_colors()}
            base = np.array(to_rgb(wb.PART_COLOURS[part]))
            # every shade is the part's colour blended with white: same hue, one per snapshot
            for c in colours:
                w = (1.0 - np.array(c)) / np.maximum(1.0 - base, 1e-9)
                assert np.ptp(w[base < 0.95]) < 0.02, (part, c)
            assert len(colours) == (wb.STICK_SNAPSHOTS if name == "side" else 1)
    front = _panel(fig, "front")
    chosen = np.unique(np.linspace(0, len(index) - 1, wb.STICK_SNAPSHOTS).round().astype(int))
    expected = [f"{t:.1f} s" for t in data["t"][index[chosen]]]
    assert [t.get_text() for t in front.get_xticklabels()] == expected
    proxies = {t.get_text(): h for t, h in zip(fig.legends[0].get_texts(),
                                               fig.legends[0].legend_handles, strict=True)}
    assert _rgb(proxies["left leg"].get_color()) == _rgb(style.LEFT_COLOUR)
    assert _rgb(proxies["right leg"].get_color()) == _rgb(style.RIGHT_COLOUR)


def _artist_colours(artist: object) -> set[tuple[float, ...]]:
    """The RGB colours an artist draws with (lines, edges, faces; alpha left out)."""
    colours: set[tuple[float, ...]] = set()
    if isinstance(artist, Line2D):
        colours.add(_rgb(artist.get_color()))
        if artist.get_marker() not in (None, "None", "none", ""):
            colours.add(_rgb(artist.get_markerfacecolor()))
    elif isinstance(artist, Patch):
        colours |= {_rgb(artist.get_edgecolor()), _rgb(artist.get_facecolor())}
    elif isinstance(artist, Collection):
        colours |= {_rgb(c) for c in artist.get_edgecolor()}
        colours |= {_rgb(c) for c in artist.get_facecolor()}
    return colours


def test_left_and_right_take_the_same_colours_in_every_figure(
        solution: Solution, wholebody_data: dict[str, np.ndarray]) -> None:
    left = {_rgb(style.LEFT_COLOUR), _rgb(style.LEFT_SHADE)}
    right = {_rgb(style.RIGHT_COLOUR), _rgb(style.RIGHT_SHADE)}
    seen = {"left": 0, "right": 0}
    for name, fig in _all_figures(solution, wholebody_data):
        for ax in fig.axes:
            for artist in [*ax.lines, *ax.patches, *ax.collections]:
                label = str(artist.get_label()).lstrip("_")
                words = label.replace(":", " ").split()
                if name == "wholebody_stick" and isinstance(artist, LineCollection):
                    continue  # faded per snapshot: checked in the stick test
                for side, allowed in (("left", left), ("right", right)):
                    if side in words:  # "left sole", "right hip (foot in contact)", ...
                        drawn = _artist_colours(artist) - {_rgb("white"), _rgb("black")}
                        assert drawn and drawn <= allowed, (name, label, drawn)
                        seen[side] += 1
    assert seen["left"] >= 10 and seen["right"] >= 10, seen


def _outside_brute_force(sol: Solution, points: np.ndarray) -> np.ndarray:
    """Nodes where ``points`` lie outside the hull of the soles in contact (scipy, matplotlib
    paths: independent of optgait.geometry)."""
    out = np.zeros(len(points), dtype=bool)
    for k in range(len(points)):
        corners = [getattr(sol, f"ankle_{s}")[k, :2] + getattr(sol, f"sole_{s}")
                   for s in ("left", "right") if getattr(sol, f"contact_{s}")[k]]
        pts = np.vstack(corners)
        hull = MplPath(pts[ConvexHull(pts).vertices])
        out[k] = not hull.contains_point(points[k], radius=-2e-6) and \
            not hull.contains_point(points[k], radius=2e-6)
    return out


def test_support_track_matches_a_brute_force_hull(solution: Solution) -> None:
    track = support_track(solution.contact_left, solution.contact_right,
                          solution.ankle_left, solution.ankle_right, solution.sole_left,
                          solution.sole_right)
    for k in range(N):
        corners = np.vstack([getattr(solution, f"ankle_{s}")[k, :2]
                             + getattr(solution, f"sole_{s}") for s in ("left", "right")
                             if getattr(solution, f"contact_{s}")[k]])
        assert track.lower[k] == pytest.approx(corners.min(axis=0), abs=1e-12)
        assert track.upper[k] == pytest.approx(corners.max(axis=0), abs=1e-12)
    # Two footholds per foot: 3 double-support phases and 2 single-support phases.
    assert len(track.polygons) == 5
    rng = np.random.default_rng(7)
    points = solution.zmp + rng.normal(0.0, 0.08, size=(N, 2))
    expected = _outside_brute_force(solution, points)
    assert 20 < expected.sum() < N - 20  # both outcomes well represented
    assert np.array_equal(track.outside(points), expected)


def _with_zmp(data: dict[str, np.ndarray], zmp: np.ndarray) -> dict[str, np.ndarray]:
    return {**data, "zmp_wholebody": np.array(zmp, dtype=float)}


def _exit_marks(fig: Figure, label: str) -> dict[str, np.ndarray]:
    """Panel x label -> x data of the markers named ``label`` (empty when none drawn)."""
    marks: dict[str, np.ndarray] = {}
    for ax in fig.axes:
        lines = [line for line in ax.lines if line.get_label() == label]
        assert len(lines) <= 1
        marks[ax.get_ylabel()] = np.asarray(lines[0].get_xdata()) if lines else np.zeros(0)
    return marks


def test_zmp_figure_draws_the_support_and_marks_exits(
        solution: Solution, wholebody_data: dict[str, np.ndarray]) -> None:
    label = "whole-body ZMP outside the support"
    t = wholebody_data["t"]
    # The centre of the soles in contact is inside at every node: nothing to mark.
    fig = wb.zmp_figure(_with_zmp(wholebody_data, solution.zmp_ref))
    ground = _panel_by_ylabel(fig, "y [m]")
    gids = [p.get_gid() for p in ground.patches]
    assert gids.count("sole-left") == len(LEFT_HOLDS)
    assert gids.count("sole-right") == len(RIGHT_HOLDS)
    # the three double-support phases stand on three distinct pairs of footholds
    assert sum(str(p.get_label()).lstrip("_") == "double-support polygon"
               for p in ground.patches) == 3
    assert all(len(x) == 0 for x in _exit_marks(fig, label).values())
    assert "whole-body ZMP inside the support throughout" in fig.get_suptitle()

    # The synthetic whole-body ZMP lags at the phase changes, and 0.3 m further left at
    # nodes 50-55 (left single support at y = 0.1) it is outside: every node the brute-force
    # hull finds outside is marked in all three panels, and no other.
    zmp = np.array(wholebody_data["zmp_wholebody"])
    zmp[50:56, 1] += 0.3
    expected = np.flatnonzero(_outside_brute_force(solution, zmp))
    assert set(range(50, 56)) <= set(expected.tolist()) and len(expected) > 6
    fig = wb.zmp_figure(_with_zmp(wholebody_data, zmp))
    marks = _exit_marks(fig, label)
    assert marks["ZMP x [m]"] == pytest.approx(t[expected])
    assert marks["ZMP y [m]"] == pytest.approx(t[expected])
    assert marks["y [m]"] == pytest.approx(zmp[expected, 0])
    assert label in _legend_labels(fig)
    assert f"outside the support at {len(expected)} nodes, first t = {t[expected[0]]:.2f} s" \
        in fig.get_suptitle()
    # without the planned ankles (older files) the figure says so and draws no support
    old = {k: v for k, v in wholebody_data.items() if not k.startswith("ankle_")}
    fig = wb.zmp_figure(old)
    assert "support polygon not recorded" in fig.get_suptitle()
    assert not [c for ax in fig.axes for c in ax.collections]


def _panel_by_ylabel(fig: Figure, ylabel: str) -> Axes:
    (ax,) = [ax for ax in fig.axes if ax.get_ylabel() == ylabel]
    return ax


def test_time_series_shades_the_support_bounds(solution: Solution) -> None:
    fig = time_series_figure(solution)
    track = support_track(solution.contact_left, solution.contact_right,
                          solution.ankle_left, solution.ankle_right, solution.sole_left,
                          solution.sole_right)
    for axis, ax in enumerate(fig.axes[:2]):
        (band,) = [c for c in ax.collections
                   if str(c.get_label()).lstrip("_") == SUPPORT_LABEL]
        vertices = np.vstack([path.vertices for path in band.get_paths()])
        for k in (0, 45, 100, 150, 199):  # double, left single, double, ... support
            for bound in (track.lower[k, axis], track.upper[k, axis]):
                hits = np.isclose(vertices[:, 0], solution.t[k]) & \
                    np.isclose(vertices[:, 1], bound)
                assert hits.any(), (axis, k, bound)
    assert SUPPORT_LABEL in _legend_labels(fig)
    # the smoothed synthetic ZMP lags behind the support at the phase changes
    outside = np.flatnonzero(_outside_brute_force(solution, solution.zmp))
    assert len(outside) > 0
    assert f"ZMP outside the support at {len(outside)} nodes, first t = " \
        f"{solution.t[outside[0]]:.2f} s" in fig.axes[0].get_title()
    for ax in fig.axes[:2]:
        (marks,) = [line for line in ax.lines if line.get_label() == "ZMP outside the support"]
        assert np.asarray(marks.get_xdata()) == pytest.approx(solution.t[outside])


def test_sole_forces_legend_writes_the_friction_bound_in_symbols(
        wholebody_data: dict[str, np.ndarray]) -> None:
    """mu F_n and |F_t| in Greek letters and subscripts, as plain text (not mathtext, whose
    parser a figure process would have to build), every character a glyph of the font."""
    from matplotlib.font_manager import FontProperties, findfont
    from matplotlib.ft2font import FT2Font

    fig = wb.sole_forces_figure(wholebody_data)
    labels = _legend_labels(fig)
    assert ("\N{GREEK SMALL LETTER MU}F\N{LATIN SUBSCRIPT SMALL LETTER N} "
            "(\N{GREEK SMALL LETTER MU} = 0.6)") in labels
    assert "|F\N{LATIN SUBSCRIPT SMALL LETTER T}| left" in labels
    assert not any(lab.startswith("mu ") for lab in labels)
    (legend,) = fig.legends
    font = FT2Font(findfont(FontProperties()))
    for text in legend.get_texts():
        assert text._preprocess_math(text.get_text())[1] is False, text.get_text()
        assert all(font.get_char_index(ord(ch)) for ch in text.get_text()), text.get_text()


def test_stability_circle_leaves_no_empty_band(solution: Solution) -> None:
    for sol in (solution, dataclasses.replace(solution, annulus=np.array([0.6, 0.8]))):
        fig = stability_circle_figure(sol)
        fig.canvas.draw()
        renderer = fig.canvas.get_renderer()  # type: ignore[attr-defined]
        top = max(ax.get_tightbbox(renderer).y1 for ax in fig.axes)  # panel titles included
        bottom = min(ax.get_tightbbox(renderer).y0 for ax in fig.axes)
        title = fig._suptitle.get_window_extent(renderer)  # type: ignore[union-attr]
        legend = fig.legends[0].get_window_extent(renderer)
        dpi = fig.dpi
        assert 0.0 <= title.y0 - top < 0.35 * dpi  # under 0.35 in between title and panels
        assert 0.0 <= bottom - legend.y1 < 0.35 * dpi
        assert fig.get_size_inches()[1] * dpi - title.y1 < 0.3 * dpi


# --------------------------------------------------------------------------------------
# optgait's Agg canvas and PNG files: matplotlib's pixels, less work
# --------------------------------------------------------------------------------------


def _pixels(fig: Figure) -> np.ndarray:
    fig.canvas.draw()
    return np.asarray(fig.canvas.buffer_rgba()).copy()


def test_the_canvas_draws_matplotlibs_pixels(solution: Solution,
                                             wholebody_data: dict[str, np.ndarray]) -> None:
    """Oracle: the same figure on matplotlib's own FigureCanvasAgg. Drawn with nothing kept,
    then with its texts and the tick labels kept (learned ahead), the pixels are equal byte
    for byte; mathtext (the friction bound), rotated axis labels and legends included."""
    for build in (lambda: wb.sole_forces_figure(wholebody_data),):
        agg.forget_texts()
        fresh = build()
        assert isinstance(fresh.canvas, agg.Canvas)
        first = _pixels(fresh)
        assert agg.kept_texts()
        learn_texts([(label, TICK_LABEL_SIZE) for label in tick_labels()]
                    + wb.fixed_texts())
        again = _pixels(build())
        stock = build()
        FigureCanvasAgg(stock)
        assert np.array_equal(first, _pixels(stock))
        assert np.array_equal(again, first)


def test_saved_png_holds_the_pixels_of_savefig(wholebody_data: dict[str, np.ndarray],
                                               tmp_path: Path) -> None:
    """canvas.save's file decodes (Pillow) to the pixels of matplotlib's savefig, with the
    same resolution and software records."""
    path = save(wb.zmp_figure(wholebody_data), tmp_path / "zmp.png")
    reference = wb.zmp_figure(wholebody_data)
    FigureCanvasAgg(reference)
    reference.savefig(tmp_path / "reference.png", dpi=DPI, format="png")
    with Image.open(path) as ours, Image.open(tmp_path / "reference.png") as theirs:
        assert ours.mode == theirs.mode == "RGBA" and ours.size == theirs.size
        assert np.array_equal(np.asarray(ours), np.asarray(theirs))
        assert ours.info["dpi"] == pytest.approx(theirs.info["dpi"])
        assert ours.info["Software"] == theirs.info["Software"]


def test_png_encode_round_trips_and_rejects_other_images() -> None:
    rng = np.random.default_rng(3)
    image = rng.integers(0, 256, size=(7, 5, 4), dtype=np.uint8)  # alpha varies too
    for level in (0, png.LEVEL, 9):
        with Image.open(io.BytesIO(png.encode(image, 72.0, level))) as decoded:
            assert decoded.mode == "RGBA" and decoded.size == (5, 7)
            assert np.array_equal(np.asarray(decoded), image)
            # pHYs holds whole dots per metre: 2835 of them are 72.009 dpi
            assert decoded.info["dpi"] == pytest.approx((72.0, 72.0), rel=2e-4)
    with pytest.raises(ValueError, match="rgba"):
        png.encode(image[..., :3], 72.0)
    with pytest.raises(ValueError, match="rgba"):
        png.encode(image.astype(np.float64), 72.0)
    with pytest.raises(ValueError, match="level"):
        png.encode(image, 72.0, 10)


@pytest.mark.parametrize("low, high", [(0.0, 16.0), (-0.25, 0.6), (-0.12, 0.12),
                                       (-30.0, 30.0), (0.0, 350.0), (-1.5, 2.5),
                                       (0.3, 0.55), (-0.06, 0.04), (0.0, 0.9)])
def test_learned_tick_labels_are_those_matplotlib_writes(low: float, high: float) -> None:
    """Oracle: matplotlib's own locator and formatter on an axis of optgait's figures over
    ranges they show (seconds, metres, newtons): every label is among canvas.tick_labels."""
    fig = new_figure(6.0, 4.0)
    ax = panel(fig, grid(fig, 1, 1)[0])
    ax.set_ylim(low, high)
    locs = [loc for loc in ax.yaxis.get_majorticklocs() if low <= loc <= high]
    labels = ax.yaxis.major.formatter.format_ticks(locs)
    assert labels and set(labels) <= set(tick_labels()), labels
    agg.forget_texts()
    _pixels(fig)  # and they are drawn in the size they are learned in
    assert {(label, TICK_LABEL_SIZE) for label in labels} <= agg.kept_texts()


def test_the_fixed_texts_are_every_text_the_figures_draw_whatever_the_data(
        solution: Solution, wholebody_data: dict[str, np.ndarray]) -> None:
    """Oracle: the texts each figure draws on the synthetic data. Those without a digit
    (counts, times and values are the data's) and not named by the data (joints, sole
    points) are all among fixed_texts at their sizes, so the figure server lays them out
    ahead; and fixed_texts names no text at a size the figures do not draw it in."""
    from optgait.plot import gait

    learned = set(gait.fixed_texts()) | set(wb.fixed_texts())
    names = {str(n) for key in ("joint_names", "sole_point_names")
             for n in wholebody_data[key]}
    drawn: set[tuple[str, float]] = set()
    for build in (lambda: footprints_figure(solution), lambda: time_series_figure(solution),
                  lambda: stability_circle_figure(solution),
                  *(lambda build=build: build(wholebody_data) for build in wb.FIGURES.values())):
        agg.forget_texts()
        _pixels(build())
        drawn |= agg.kept_texts()
    fixed = {(text, size) for text, size in drawn
             if not any(c.isdigit() for c in text) and text not in names}
    assert fixed - learned == set()
    assert {size for _, size in learned} <= {size for _, size in drawn}
