"""The walk in 3-D as one self-contained HTML page: meshcat's three.js viewer, offline.

:func:`animation_html` puts a :class:`~optgait.viz.motion.Motion` into a meshcat scene (links
as cylinders between their joints, the soles, the footholds, the support polygon of the
moment, the planned and the whole-body ZMP, the CoM and its ground path), records the motion
as a meshcat animation and exports it with :meth:`meshcat.Visualizer.static_html`, which
inlines the viewer's JavaScript (shipped in the meshcat wheel): the page needs no network.
Exporting goes through meshcat's scene server, a subprocess on the loopback interface that is
stopped before the function returns.

The page adds a legend, the time and the support phase of the moment, and reads its address:
``#t=SECONDS`` pauses the walk there (``animation.html#t=7.5`` shows it at 7.5 s) and
``clean`` (``#t=7.5&clean``) shows the scene alone, without legend and controls, for a still.
Play, pause and the time slider are meshcat's (Controls, Animations).
"""

from __future__ import annotations

import contextlib
import html
import io
import json
import warnings
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from optgait.viz.colours import (
    BODY_COLOUR,
    COM_COLOUR,
    LEGEND,
    SIDE_COLOURS,
    SUPPORT_COLOUR,
    WHOLEBODY_COLOUR,
    ZMP_COLOUR,
)
from optgait.viz.motion import Motion, Side

Array = NDArray[np.float64]

ROOT = "optgait"
"""meshcat path of everything drawn (links under ``optgait/robot/<link>``)."""


@dataclass(frozen=True)
class SceneSettings:
    """Sizes and sampling of the 3-D replay."""

    keyframe_dt: float = 0.02
    """Closest spacing of the animation's keyframes [s]: a finer grid is thinned to every
    k-th sample (the viewer interpolates between keyframes); a coarser one is kept whole."""
    bone_radius: float = 0.008
    """Radius of the link cylinders [m]."""
    joint_radius: float = 0.012
    """Radius of the balls at the joints [m]."""
    mass_radius: float = 0.03
    """Radius of the ball at a heavy link's CoM (a balance weight) [m]."""
    com_radius: float = 0.02
    """Radius of the CoM ball [m]."""
    marker_radius: float = 0.014
    """Radius of the discs on the ground (ZMPs, CoM projection) [m]."""
    camera_fov: float = 40.0
    """Vertical field of view of the camera [deg]."""


def _hex(colour: str) -> int:
    return int(colour.lstrip("#"), 16)


def _along(start: Array, end: Array) -> Array:
    """Pose (4, 4) of a three.js cylinder (axis y, centred) from ``start`` to ``end``."""
    axis = end - start
    length = float(np.linalg.norm(axis))
    y = axis / length
    helper = np.array([1.0, 0.0, 0.0]) if abs(y[0]) < 0.9 else np.array([0.0, 0.0, 1.0])
    x = np.cross(y, helper)
    x /= np.linalg.norm(x)
    z = np.cross(x, y)
    pose = np.eye(4)
    pose[:3, :3] = np.column_stack([x, y, z])
    pose[:3, 3] = 0.5 * (start + end)
    return pose


def _translation(p: Array) -> Array:
    pose = np.eye(4)
    pose[:3, 3] = p
    return pose


def _flat_polygon(g: Any, vertices: Array, z: float) -> Any:
    """A convex polygon (K, 2) or (K, 3) as a triangle fan at height ``z`` (or its own)."""
    v = np.asarray(vertices, dtype=float)
    points = v if v.shape[1] == 3 else np.column_stack([v, np.full(len(v), z)])
    faces = np.array([[0, i, i + 1] for i in range(1, len(points) - 1)], dtype=np.uint32)
    return g.TriangularMeshGeometry(points, faces)


def _line(g: Any, points: Array, colour: str, loop: bool = False) -> Any:
    geometry = g.PointsGeometry(np.asarray(points, dtype=np.float32).T)
    material = g.LineBasicMaterial(color=_hex(colour))
    return g.LineLoop(geometry, material) if loop else g.Line(geometry, material)


def _disc(g: Any, radius: float) -> Any:
    return g.Cylinder(0.003, radius)  # a three.js cylinder stands on y: turned onto z below


_DISC_UP = np.array([[1.0, 0, 0, 0], [0, 0, -1.0, 0], [0, 1.0, 0, 0], [0, 0, 0, 1.0]])
"""Rotation by 90 deg about x: the disc's axis (y) onto z."""


@contextlib.contextmanager
def _visualizer() -> Iterator[Any]:
    """A meshcat Visualizer whose scene server is stopped on exit (by its process)."""
    with warnings.catch_warnings():  # its server module uses a deprecated pyzmq loop
        warnings.simplefilter("ignore", DeprecationWarning)
        import meshcat

    with contextlib.redirect_stdout(io.StringIO()):  # it prints the viewer's URL
        vis = meshcat.Visualizer()
    try:
        yield vis
    finally:
        window = vis.window
        window.zmq_socket.close(linger=0)
        if window.server_proc is not None:
            window.server_proc.kill()
            window.server_proc.wait()


def _phases(motion: Motion) -> list[tuple[float, str]]:
    """(start time, label) of each support phase of the replay."""
    out: list[tuple[float, str]] = []
    for k in range(motion.n):
        label = motion.phase(k)
        if not out or out[-1][1] != label:
            out.append((float(motion.t[k] - motion.t[0]), label))
    return out


def _draw(vis: Any, motion: Motion, settings: SceneSettings) -> None:
    """The scene's objects, in their poses at rest (the animation moves them)."""
    import meshcat.geometry as g

    def material(colour: str, opacity: float = 1.0) -> Any:
        return g.MeshLambertMaterial(color=_hex(colour), opacity=opacity)

    root = vis[ROOT]
    robot = root["robot"]
    joints: set[tuple[int, tuple[float, ...]]] = set()
    for b in motion.bones:
        node = robot[motion.links[b.link]]
        colour = SIDE_COLOURS[b.side]
        bone = node[f"bone_{b.name}"]
        bone.set_object(g.Cylinder(float(np.linalg.norm(b.end - b.start)),
                                   settings.bone_radius), material(colour))
        bone.set_transform(_along(b.start, b.end))
        key = (b.link, tuple(np.round(b.start, 5)))
        if key not in joints:
            joints.add(key)
            ball = node[f"joint_{len(joints)}"]
            ball.set_object(g.Sphere(settings.joint_radius), material(BODY_COLOUR))
            ball.set_transform(_translation(b.start))
    for i, heavy in enumerate(motion.masses):
        ball = robot[motion.links[heavy.link]][f"mass_{i}"]
        ball.set_object(g.Sphere(settings.mass_radius), material(BODY_COLOUR))
        ball.set_transform(_translation(heavy.centre))
    for side, foot in ((Side.LEFT, motion.left), (Side.RIGHT, motion.right)):
        colour = SIDE_COLOURS[side]
        robot[motion.links[foot.link]]["sole"].set_object(
            _flat_polygon(g, foot.sole, 0.0), material(colour, 0.85))
        for k, outline in enumerate(foot.footholds):
            root["footholds"][f"{side.value}_{k}"].set_object(
                _line(g, np.column_stack([outline, np.full(len(outline), 5e-4)]), colour,
                      loop=True))
    for i, polygon in enumerate(motion.supports):
        root["support"][f"{i:02d}"].set_object(_flat_polygon(g, polygon, 1e-3),
                                               material(SUPPORT_COLOUR, 0.45))
    paths = root["paths"]
    ground = np.zeros((motion.n, 1))
    paths["zmp_planned"].set_object(_line(g, np.hstack([motion.zmp_planned, ground + 2e-3]),
                                          ZMP_COLOUR))
    paths["zmp_wholebody"].set_object(_line(g, np.hstack([motion.zmp_wholebody,
                                                          ground + 2.5e-3]), WHOLEBODY_COLOUR))
    paths["com_ground"].set_object(_line(g, np.hstack([motion.com[:, :2], ground + 2e-3]),
                                         COM_COLOUR))
    root["com"].set_object(g.Sphere(settings.com_radius), material(COM_COLOUR))
    for name, colour, z in (("zmp_planned", ZMP_COLOUR, 3e-3),
                            ("zmp_wholebody", WHOLEBODY_COLOUR, 6e-3),
                            ("com_ground", COM_COLOUR, 4.5e-3)):
        root[name]["disc"].set_object(_disc(g, settings.marker_radius), material(colour))
        root[name]["disc"].set_transform(_translation(np.array([0.0, 0.0, z])) @ _DISC_UP)


def _three(p: Array) -> list[float]:
    """A world point (z up) in three.js's world coordinates (y up): (x, z, -y)."""
    return [float(p[0]), float(p[2]), float(-p[1])]


def camera_target(motion: Motion) -> Array:
    """The point the camera looks at: the middle of the walk, at mid height [m]."""
    ends = motion.bone_ends().reshape(-1, 3)
    low, high = ends.min(axis=0), ends.max(axis=0)
    return np.array([0.5 * (low[0] + high[0]), 0.5 * (low[1] + high[1]), 0.45 * high[2]])


def camera_position(motion: Motion, settings: SceneSettings) -> Array:
    """Where the camera stands: front right of the target, far enough to see the walk [m]."""
    ends = motion.bone_ends().reshape(-1, 3)
    low, high = ends.min(axis=0), ends.max(axis=0)
    size = max(high[0] - low[0] + 0.3, 1.3 * high[2], 0.6)  # what must fit in view [m]
    distance = 0.55 * size / np.tan(np.radians(settings.camera_fov) / 2)
    direction = np.array([0.3, -0.9, 0.3])
    return camera_target(motion) + distance * direction / np.linalg.norm(direction)


def _camera(vis: Any, motion: Motion, settings: SceneSettings) -> None:
    """Look at the middle of the walk from the front right (x to the right), all in view.

    meshcat's orbit controls look at the world origin; the page turns them to
    :func:`camera_target` once loaded.
    """
    position = camera_position(motion, settings)
    camera = vis["/Cameras/default/rotated/<object>"]  # the viewer's own camera
    camera.set_property("fov", settings.camera_fov)
    # The "rotated" node undoes the scene's turn to z up: the camera is placed in three.js's
    # world coordinates.
    camera.set_property("position", _three(position))
    vis["/Background"].set_property("top_color", [1.0, 1.0, 1.0])
    vis["/Background"].set_property("bottom_color", [0.80, 0.84, 0.90])
    vis["/Axes"].set_property("visible", False)


def _animate(vis: Any, motion: Motion) -> None:
    """One keyframe per sample: the links' poses, the CoM, the ZMPs, the support polygon."""
    from meshcat.animation import Animation

    anim = Animation(default_framerate=1)  # keyframes are given in seconds
    start = float(motion.t[0])
    com_ground = np.column_stack([motion.com[:, :2], np.zeros(motion.n)])
    zmp_planned = np.column_stack([motion.zmp_planned, np.zeros(motion.n)])
    zmp_whole = np.column_stack([motion.zmp_wholebody, np.zeros(motion.n)])
    for k in range(motion.n):
        with anim.at_frame(vis, float(motion.t[k]) - start) as frame:
            scene = frame[ROOT]
            for i, link in enumerate(motion.links):
                scene["robot"][link].set_transform(motion.placements[k, i])
            scene["com"].set_transform(_translation(motion.com[k]))
            scene["com_ground"].set_transform(_translation(com_ground[k]))
            scene["zmp_planned"].set_transform(_translation(zmp_planned[k]))
            scene["zmp_wholebody"].set_transform(_translation(zmp_whole[k]))
            for i in range(len(motion.supports)):
                now = motion.support_index[k] == i
                before = k > 0 and motion.support_index[k - 1] == i
                # Discrete track: a key where it changes, and at the end, since each clip
                # loops over its own last key (a shorter clip would replay on its own).
                if k in (0, motion.n - 1) or now != before:
                    scene["support"][f"{i:02d}"].set_property("visible", "boolean",
                                                              bool(now))
    vis.set_animation(anim, play=True, repetitions=float("inf"))


def keyframe_stride(motion: Motion, settings: SceneSettings) -> int:
    """Every how many samples a keyframe is recorded (see ``SceneSettings.keyframe_dt``)."""
    if motion.n < 2:
        return 1
    dt = float(np.median(np.diff(motion.t)))
    return max(1, int(np.floor(settings.keyframe_dt / dt + 1e-9)))


_PAGE_SCRIPT = """
(function () {
  var info = JSON.parse(document.getElementById("optgait-info").textContent);
  var status = document.getElementById("optgait-status");
  function phase(t) {
    var label = info.phases.length ? info.phases[0][1] : "";
    for (var i = 0; i < info.phases.length; i++) {
      if (info.phases[i][0] <= t + 1e-9) { label = info.phases[i][1]; }
    }
    return label;
  }
  function tick() {
    var t = viewer.animator.time;
    status.textContent = "t = " + (info.start + t).toFixed(2) + " s of " +
      (info.start + info.duration).toFixed(2) + " s \\u00b7 " + phase(t);
    requestAnimationFrame(tick);
  }
  function ready() {
    // The embedded commands arrive one by one: wait for the animation and the camera's
    // place, then turn the orbit controls to the target (they look at the origin).
    var c = viewer.camera, p = info.camera;
    var placed = c.fov === info.fov && Math.abs(c.position.x - p[0]) < 1e-6 &&
      Math.abs(c.position.y - p[1]) < 1e-6 && Math.abs(c.position.z - p[2]) < 1e-6;
    if (!viewer.animator.actions.length || !placed) { setTimeout(ready, 20); return; }
    var clean = /(^#|&)clean(&|$)/.test(location.hash);
    if (clean) {
      document.getElementById("optgait-legend").style.display = "none";
      viewer.gui.domElement.style.display = "none";
    } else {
      viewer.gui.open();
    }
    viewer.controls.target.set(info.target[0], info.target[1], info.target[2]);
    viewer.controls.update();
    viewer.set_dirty();
    var m = /t=([0-9.eE+-]+)/.exec(location.hash);
    if (m) {
      var t = Math.max(0, Math.min(info.duration, parseFloat(m[1]) - info.start));
      viewer.animator.pause();
      viewer.animator.seek(t);
      viewer.animator.display_progress(t);
    }
    document.body.setAttribute("data-optgait-ready", "1");
    tick();
  }
  ready();
})();
"""


def _page_extras(motion: Motion, settings: SceneSettings) -> str:
    """Legend, status line and the script that reads ``#t=``."""
    rows = "".join(f'<div><span style="background:{c}"></span>{html.escape(label)}</div>'
                   for c, label in LEGEND)
    verdict = f", whole body {motion.verdict}" if motion.verdict else ""
    info = {"start": float(motion.t[0]), "duration": float(motion.t[-1] - motion.t[0]),
            "phases": _phases(motion), "samples": motion.n, "links": list(motion.links),
            "target": _three(camera_target(motion)),
            "camera": _three(camera_position(motion, settings)), "fov": settings.camera_fov}
    data = json.dumps(info).replace("</", "<\\/")  # nothing in it may close the script
    return f"""
<style>
#optgait-legend {{position: absolute; left: 12px; bottom: 12px; padding: 8px 12px;
  background: rgba(255,255,255,0.85); font: 13px sans-serif; color: #222;
  border-radius: 4px; pointer-events: none;}}
#optgait-legend span {{display: inline-block; width: 22px; height: 5px; margin-right: 8px;
  vertical-align: middle;}}
#optgait-legend .title {{font-weight: bold; margin-bottom: 4px;}}
#optgait-legend .hint {{color: #555; margin-top: 4px;}}
</style>
<div id="optgait-legend">
<div class="title">{html.escape(motion.name)} ({html.escape(motion.model)}{verdict})</div>
<div id="optgait-status">t = 0.00 s</div>
{rows}
<div class="hint">drag: orbit, scroll: zoom; Controls, Animations: play, pause, time</div>
</div>
<script type="application/json" id="optgait-info">{data}</script>
<script>{_PAGE_SCRIPT}</script>
"""


def animation_html(motion: Motion, settings: SceneSettings | None = None) -> str:
    """The self-contained HTML page of the walk's 3-D replay."""
    settings = settings or SceneSettings()
    motion = motion.sampled(keyframe_stride(motion, settings))
    with _visualizer() as vis:
        _draw(vis, motion, settings)
        _camera(vis, motion, settings)
        _animate(vis, motion)
        page = str(vis.static_html())
    title = f"<title>optgait: {html.escape(motion.name)}</title>"
    page = page.replace("<title>MeshCat</title>", title, 1)
    cut = page.rfind("</body>")
    return page[:cut] + _page_extras(motion, settings) + page[cut:]
