"""Meshcat scenes of runs, built on any Meshcat visualizer: the scene tree, the floor, the
runs' robots, paths, frames and swept volumes, a scenario's obstacles and waypoints, the
animation, and the static self-contained ``scene.html`` (:class:`RecordingWindow`,
:func:`write_scene_html`). The overview and the scene tree: :mod:`dq_taskspace.viz.meshcat`.

Poses are unit dual quaternions (DESIGN.md §3), ``T_base_ee``; lengths in metres.
"""

from __future__ import annotations

import base64
import contextlib
import io
import itertools
import math
import os
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType
from typing import Any

import numpy as np

from dq_taskspace.errors import InvalidInput
from dq_taskspace.laws.registry import LAW_REGISTRY, law_color

__all__ = [
    "CAMERA_POSITION",
    "CAMERA_TARGET",
    "FLOOR_GRID",
    "LAW_COLORS",
    "MAX_FRAMES",
    "RecordingWindow",
    "build_scene",
    "color_of",
    "frame_count",
    "polyline",
    "recording_visualizer",
    "robot_parts",
    "scene_html",
    "set_camera",
    "stage",
    "write_scene_html",
]

#: one colour per registered law (RGB 0..1), from the law registry; read-only
LAW_COLORS: Mapping[str, tuple[float, float, float]] = MappingProxyType(
    {name: entry.color for name, entry in LAW_REGISTRY.items()}
)


def color_of(name: str, index: int, given: Any = None) -> tuple[float, float, float]:
    if given is not None:
        c = tuple(float(v) for v in given)[:3]
        if len(c) != 3 or not all(0.0 <= v <= 1.0 for v in c):
            raise InvalidInput(f"run {name!r}: color must be 3 numbers in [0, 1], got {given!r}")
        return c  # type: ignore[return-value]
    return law_color(name, index)


def _hex(c: Sequence[float]) -> int:
    return int(c[0] * 255) * 65536 + int(c[1] * 255) * 256 + int(c[2] * 255)


# --------------------------------------------------------------------------------------------
# In-memory Meshcat "window": the scene tree without a server, for static HTML
# --------------------------------------------------------------------------------------------


class RecordingWindow:
    """Stands in for ``meshcat.visualizer.ViewerWindow``: keeps the scene tree the way the
    Meshcat server does (last object, transform and animation per path; properties appended)
    and renders it as a self-contained HTML page. Use :func:`recording_visualizer`."""

    def __init__(self) -> None:
        import warnings

        with warnings.catch_warnings():  # meshcat.servers imports a deprecated pyzmq module
            warnings.simplefilter("ignore", DeprecationWarning)
            from meshcat.servers.tree import SceneTree

        self._tree = SceneTree()
        self._new_tree = SceneTree
        self.web_url = None
        self.zmq_url = None

    def send(self, command: Any) -> None:
        import umsgpack
        from meshcat.servers.tree import find_node

        data = command.lower()
        kind = data["type"]
        if kind == "set_object":
            _compact_meshes(data)
        path = [p for p in data["path"].split("/") if p]
        blob = umsgpack.packb(data)
        if kind == "delete":
            if path:
                parent = find_node(self._tree, path[:-1])
                parent.pop(path[-1], None)
            else:
                self._tree = self._new_tree()
            return
        node = find_node(self._tree, path)
        if kind == "set_object":
            node.object = blob
            node.properties = []
        elif kind == "set_transform":
            node.transform = blob
        elif kind == "set_property":
            node.properties.append(blob)
        elif kind == "set_animation":
            node.animation = blob

    def commands(self) -> list[bytes]:
        """The msgpack commands that rebuild the scene, in tree order."""
        from meshcat.servers.tree import walk

        out: list[bytes] = []
        for node in walk(self._tree):
            if node.object is not None:
                out.append(node.object)
            out.extend(node.properties)
            if node.transform is not None:
                out.append(node.transform)
        for node in walk(self._tree):  # animations last: they refer to the objects above
            if node.animation is not None:
                out.append(node.animation)
        return out

    def static_html(self, title: str = "dq-taskspace") -> str:
        return scene_html(self.commands(), title=title)

    # the ViewerWindow methods a Visualizer may call
    def open(self) -> RecordingWindow:
        return self

    def wait(self) -> str:
        return "ok"

    def get_scene(self) -> str:
        return self.static_html()


_FLOAT_ARRAY = re.compile(r"(<float_array[^>]*>)([^<]*)(</float_array>)")


def _short(number: str) -> str:
    """A Collada coordinate to 0.1 mm (normals to 1e-4): ``0.004431009`` -> ``0.0044``."""
    text = f"{float(number):.4f}".rstrip("0").rstrip(".")
    return "0" if text in ("-0", "") else text


def _compact_meshes(data: dict[str, Any]) -> None:
    """Collada mesh text of a ``set_object`` command with its numbers to 4 decimals (0.1 mm
    and 1e-4 on the normals: nothing a viewer sees), which is most of a static scene's size
    (the Panda's visual meshes: 16 -> 11 MB for a 5 s run's page). In place."""
    obj = data.get("object")
    if not isinstance(obj, dict):
        return
    parts = [obj.get("object"), *obj.get("geometries", ())]  # a _meshfile_object, geometries
    for part in parts:
        if (
            isinstance(part, dict)
            and part.get("format") == "dae"
            and isinstance(part.get("data"), str)
        ):
            part["data"] = _FLOAT_ARRAY.sub(
                lambda m: m[1] + " ".join(_short(x) for x in m[2].split()) + m[3], part["data"]
            )


def recording_visualizer() -> Any:
    """A ``meshcat.Visualizer`` that records into a :class:`RecordingWindow` (no server)."""
    import meshcat

    return meshcat.Visualizer(window=RecordingWindow())


def _viewer_js() -> str:
    import meshcat

    path = Path(meshcat.__file__).parent / "viewer" / "dist" / "main.min.js"
    return path.read_text(encoding="utf-8")


def scene_html(commands: Sequence[bytes], *, title: str = "dq-taskspace") -> str:
    """A standalone HTML page: Meshcat's viewer script inlined, then the scene commands
    (msgpack, base64) applied synchronously in order. Opens from disk, no network; with
    ``#screenshot`` at the end of its URL, without Meshcat's control panel."""
    blobs = ",\n".join(f'"{base64.b64encode(c).decode("ascii")}"' for c in commands)
    js = _viewer_js().replace("</script", "<\\/script")
    safe_title = "".join(ch for ch in title if ch.isalnum() or ch in " -_.,:()") or "scene"
    return f"""<!DOCTYPE html>
<html>
<head><meta charset="utf-8"><title>{safe_title}</title>
<style>body {{ margin: 0; }} #meshcat-pane {{ width: 100vw; height: 100vh; overflow: hidden; }}
</style></head>
<body>
<div id="meshcat-pane"></div>
<script>{js}</script>
<script>
if (location.hash === "#screenshot") {{  // the README's pictures: no control panel
  var dqStyle = document.createElement("style");
  dqStyle.textContent = ".dg {{ display: none !important; }}";
  document.head.appendChild(dqStyle);
}}
var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
var dqCommands = [
{blobs}
];
function dqDecode(b64) {{
  var s = atob(b64), a = new Uint8Array(s.length);
  for (var i = 0; i < s.length; i++) a[i] = s.charCodeAt(i);
  return a;
}}
for (var i = 0; i < dqCommands.length; i++) {{
  viewer.handle_command_bytearray(dqDecode(dqCommands[i]));
}}
dqCommands = null;
document.title = "{safe_title}";
</script>
</body>
</html>
"""


# --------------------------------------------------------------------------------------------
# Scene content
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class _Run:
    name: str
    t: np.ndarray
    q: np.ndarray
    x: np.ndarray | None
    x_ref: np.ndarray | None
    swept: tuple[np.ndarray, np.ndarray] | None
    color: tuple[float, float, float]
    target: np.ndarray | None


def _as_runs(runs: Sequence[dict[str, Any]], nq: int) -> list[_Run]:
    out = []
    seen = set()
    for i, r in enumerate(runs):
        if not isinstance(r, dict):
            raise InvalidInput(f"runs[{i}]: expected a dict, got {type(r).__name__}")
        name = str(r.get("name", f"run{i}"))
        clean = "".join(ch if ch.isalnum() or ch in "-_." else "_" for ch in name) or f"run{i}"
        if clean in seen:
            clean = f"{clean}_{i}"
        seen.add(clean)
        q = np.asarray(r.get("q"), dtype=float)
        if q.ndim != 2 or q.shape[1] != nq or len(q) == 0 or not np.all(np.isfinite(q)):
            raise InvalidInput(
                f"run {name!r}: q must be a finite (N, {nq}) array, got shape {q.shape}",
                name="q",
            )
        n = len(q)
        t = r.get("t")
        t = np.arange(n) * 1e-3 if t is None else np.asarray(t, dtype=float).reshape(-1)
        if t.shape != (n,) or not np.all(np.isfinite(t)) or np.any(np.diff(t) < 0):
            raise InvalidInput(
                f"run {name!r}: t must be {n} non-decreasing times, got shape {t.shape}",
                name="t",
            )
        xs = {}
        for key in ("x", "x_ref"):
            v = r.get(key)
            if v is None:
                xs[key] = None
                continue
            v = np.asarray(v, dtype=float)
            if v.ndim != 2 or v.shape[1] != 8 or not np.all(np.isfinite(v)):
                raise InvalidInput(
                    f"run {name!r}: {key} must be a finite (N, 8) array, got shape {v.shape}",
                    name=key,
                )
            xs[key] = v
        swept = r.get("swept_mesh")
        if swept is not None:
            if hasattr(swept, "mesh"):
                swept = swept.mesh()
            sv, sf = (np.asarray(a) for a in swept)
            if sv.ndim != 2 or sv.shape[1] != 3 or sf.ndim != 2 or sf.shape[1] != 3:
                raise InvalidInput(
                    f"run {name!r}: swept_mesh must be (vertices (V,3), faces (F,3))",
                    name="swept_mesh",
                )
            swept = (sv, sf) if len(sf) else None
        target = r.get("target")
        if target is None and xs["x_ref"] is not None:
            target = xs["x_ref"][-1]
        out.append(
            _Run(
                clean,
                t,
                q,
                xs["x"],
                xs["x_ref"],
                swept,
                color_of(name, i, r.get("color")),
                None if target is None else np.asarray(target, dtype=float).reshape(8),
            )
        )
    return out


def robot_parts(robot: Any) -> tuple[Any, Any, Any, int | None]:
    """(model, visual_model, collision_model, ee frame id) from a dq_taskspace Robot, an
    example-robot-data RobotWrapper, or a (model, visual_model[, collision_model]) tuple."""
    if isinstance(robot, tuple):
        model, visual = robot[0], robot[1]
        collision = robot[2] if len(robot) > 2 else None
        return model, visual, collision, None
    model = getattr(robot, "model", None)
    visual = getattr(robot, "visual_model", None)
    if model is None or visual is None:
        raise InvalidInput(
            f"robot: expected a Robot (with .model and .visual_model), got {type(robot).__name__}",
            name="robot",
        )
    return model, visual, getattr(robot, "collision_model", None), getattr(robot, "frame_id", None)


def _ee_points(run: _Run, model: Any, frame_id: int | None) -> np.ndarray | None:
    from dq_taskspace.geometry.dualquat import dq_translation

    if run.x is not None:
        return dq_translation(run.x)
    if frame_id is None:
        return None
    import pinocchio as pin

    data = model.createData()
    out = np.empty((len(run.q), 3))
    for i, q in enumerate(run.q):
        pin.framesForwardKinematics(model, data, q)
        out[i] = data.oMf[frame_id].translation
    return out


def polyline(points: np.ndarray, color: Sequence[float], linewidth: float = 2.0) -> Any:
    import meshcat.geometry as g

    pts = np.asarray(points, dtype=np.float32)
    if len(pts) > 20000:  # a line in the browser does not need 1 kHz
        pts = pts[np.linspace(0, len(pts) - 1, 20000).astype(int)]
    return g.Line(
        g.PointsGeometry(pts.T), g.LineBasicMaterial(color=_hex(color), linewidth=linewidth)
    )


#: most animation frames of one run in a scene (55 min of playback at 30 fps; each frame is a
#: forward-kinematics pass and a set of transforms in the HTML)
MAX_FRAMES = 100_000


def frame_count(t: np.ndarray, fps: float) -> int:
    """Frames of a run logged at times ``t`` [s] played at ``fps`` in real time;
    InvalidInput when ``t`` is not finite and non-decreasing or the count exceeds
    :data:`MAX_FRAMES` (a corrupt ``t`` spanning 1e12 s asked for 218 TiB)."""
    from dq_taskspace.errors import InvalidInput

    t = np.asarray(t, dtype=float)
    if t.ndim != 1 or len(t) == 0 or not np.all(np.isfinite(t)) or np.any(np.diff(t) < 0):
        raise InvalidInput("t: the sample times must be finite and non-decreasing", name="t")
    span = float(t[-1] - t[0])
    n = span * float(fps)
    if not n <= MAX_FRAMES:
        raise InvalidInput(f"t: {span:.4g} s at {fps:g} fps is {n:.3g} frames, more than "
                           f"{MAX_FRAMES}; lower --fps", name="t", value=span)  # fmt: skip
    return max(math.floor(n + 1e-9) + 1, 1)


def _frame_indices(t: np.ndarray, fps: float) -> np.ndarray:
    """Indices of the samples nearest to the frame times 0, 1/fps, ... (playback at real
    time; at most :data:`MAX_FRAMES`, :func:`frame_count`)."""
    t0 = float(t[0])
    n = frame_count(t, fps)
    ft = t0 + np.arange(n) / fps
    idx = np.searchsorted(t, ft, side="left")
    return np.clip(idx, 0, len(t) - 1)


#: The default view [m, base frame]: the point the camera looks at (the middle of an arm's
#: workspace in front of its base) and the camera's position, above and to the side.
CAMERA_TARGET: tuple[float, float, float] = (0.2, 0.0, 0.45)
CAMERA_POSITION: tuple[float, float, float] = (0.66, 0.4, 0.79)
#: The floor grid under the arm [m, base frame]: x range, y range, spacing.
FLOOR_GRID: tuple[tuple[float, float], tuple[float, float], float] = ((-0.4, 1.0), (-0.7, 0.7), 0.1)


def set_camera(
    vis: Any,
    target: Sequence[float] = CAMERA_TARGET,
    position: Sequence[float] = CAMERA_POSITION,
) -> None:
    """Point Meshcat's default camera from ``position`` at ``target`` (base frame, z up) [m].

    Meshcat's orbit controls always look at the viewer's world origin (this Meshcat has no
    command to move their target), so the scene (``/meshcat``) is translated by ``−target``
    and the camera sits at ``position − target``: the view is the same as looking at
    ``target``, and orbiting with the mouse turns about it. The camera position is stored in
    three.js's y-up frame under ``/Cameras/default/rotated/<object>``: (x, y, z)_base ->
    (x, z, −y)."""
    import meshcat.transformations as tf

    t = np.asarray(target, dtype=float)
    d = np.asarray(position, dtype=float) - t
    vis["/meshcat"].set_transform(tf.translation_matrix(-t))
    vis["/Cameras/default"].set_transform(np.eye(4))
    vis["/Cameras/default/rotated/<object>"].set_property(
        "position", [float(d[0]), float(d[2]), float(-d[1])]
    )


def _floor_grid(vis: Any) -> None:
    """A floor grid of :data:`FLOOR_GRID` at z = 0 under the arm (``/meshcat/floor``),
    instead of Meshcat's 20 m grid (hidden): its lines are split into cells so that every
    segment lies in front of the camera (headless Chromium's software renderer drops a line
    whose end lies behind the camera, which left only the far half of the big grid, drawn
    above the arm)."""
    import meshcat.geometry as g

    (x0, x1), (y0, y1), step = FLOOR_GRID
    xs = np.arange(x0, x1 + 1e-9, step)
    ys = np.arange(y0, y1 + 1e-9, step)
    seg = []
    for x in xs:
        for a, b in itertools.pairwise(ys):
            seg += [(x, a, 0.0), (x, b, 0.0)]
    for y in ys:
        for a, b in itertools.pairwise(xs):
            seg += [(a, y, 0.0), (b, y, 0.0)]
    pts = np.asarray(seg, dtype=np.float32).T
    vis["/Grid"].set_property("visible", False)
    vis["/Axes"].set_property("visible", False)  # at the viewer's origin, not the base's
    vis["floor/grid"].set_object(
        g.LineSegments(g.PointsGeometry(pts), g.LineBasicMaterial(color=0x8A8F99))
    )
    floor = g.Box([x1 - x0, y1 - y0, 0.002])
    vis["floor/plate"].set_object(
        floor, g.MeshLambertMaterial(color=0xE4E7EC, opacity=0.6, transparent=True)
    )
    vis["floor/plate"].set_transform(_translation((0.5 * (x0 + x1), 0.5 * (y0 + y1), -0.0015)))


def _translation(p: Sequence[float]) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = p
    return T


def stage(vis: Any, background: str = "white") -> None:
    """Background, floor grid and default camera: the same for scene.html and the live view."""
    if background == "white":
        vis["/Background"].set_property("top_color", [1.0, 1.0, 1.0])
        vis["/Background"].set_property("bottom_color", [0.85, 0.87, 0.9])
    _floor_grid(vis)
    set_camera(vis)


def build_scene(
    vis: Any,
    robot: Any,
    runs: Sequence[dict[str, Any]],
    *,
    fps: float = 30.0,
    animate: bool = True,
    background: str = "white",
    obstacles: Sequence[Any] = (),
    waypoints: Sequence[Any] = (),
) -> None:
    """Fill a ``meshcat.Visualizer`` (live or :func:`recording_visualizer`) with the robot and
    the runs (tree in the module doc) and set one playback animation.

    Args:
        vis: meshcat.Visualizer.
        robot: dq_taskspace Robot, example-robot-data RobotWrapper, or (model, visual_model
            [, collision_model]).
        runs: dicts with ``name`` (str; the law's name picks its colour), ``q`` (N, nq) [rad],
            optional ``t`` (N,) [s] (default 1 kHz), ``x`` (N, 8) executed EE poses, ``x_ref``
            (N, 8) reference poses, ``swept_mesh`` ((V,3) vertices, (F,3) faces) or a
            SweptVolume, ``color`` (3 floats), ``target`` (8,) pose (default: last x_ref).
            An empty list shows the robot at its home posture (or neutral).
        fps: animation frame rate (frames are the samples nearest to k / fps).
        obstacles: :class:`~dq_taskspace.qp.constraints.Obstacle` s (or shapes) to draw.
        waypoints: (8,) poses to mark (a scenario's segment ends).
    """
    import meshcat.animation as anim
    import meshcat.geometry as g
    import pinocchio as pin
    from pinocchio.visualize import MeshcatVisualizer

    from dq_taskspace.geometry.dualquat import dq_to_matrix

    fps = float(fps)
    if not (math.isfinite(fps) and 1.0 <= fps <= 240.0):
        raise InvalidInput(f"fps: must be in [1, 240], got {fps!r}", name="fps", value=fps)
    model, visual, collision, frame_id = robot_parts(robot)
    rs = _as_runs(runs, model.nq)
    stage(vis, background)
    _draw_scenario(vis, obstacles, waypoints)
    if not rs:
        q_home = getattr(robot, "q_home", None)
        q0 = np.asarray(q_home if q_home is not None else pin.neutral(model), dtype=float)
        rs = _as_runs([{"name": "robot", "q": q0[None], "t": [0.0]}], model.nq)
        animate = False
    single = len(rs) == 1
    animation = anim.Animation(default_framerate=fps)
    any_frames = False
    for run in rs:
        root = f"runs/{run.name}"
        if single or collision is None:
            viz = MeshcatVisualizer(model, None, visual)
            viz.initViewer(viewer=vis)
            viz.loadViewerModel(rootNodeName=f"{root}/robot")
        else:
            viz = MeshcatVisualizer(model, None, collision)
            viz.initViewer(viewer=vis)
            viz.loadViewerModel(rootNodeName=f"{root}/robot", visual_color=[*run.color, 0.55])
        viz.display(run.q[0])
        pts = _ee_points(run, model, frame_id)
        if pts is not None and len(pts) > 1:
            vis[f"{root}/path"].set_object(polyline(pts, run.color, 3.0))
        if run.x_ref is not None and len(run.x_ref) > 1:
            from dq_taskspace.geometry.dualquat import dq_translation

            vis[f"{root}/reference"].set_object(polyline(dq_translation(run.x_ref), (0.35,) * 3))
        if run.target is not None:
            vis[f"{root}/target"].set_object(g.triad(0.08))
            vis[f"{root}/target"].set_transform(dq_to_matrix(run.target))
        if run.x is not None:
            vis[f"{root}/ee"].set_object(g.triad(0.05))
            vis[f"{root}/ee"].set_transform(dq_to_matrix(run.x[0]))
        if run.swept is not None:
            v, f = run.swept
            vis[f"{root}/swept_volume"].set_object(
                g.TriangularMeshGeometry(v, f),
                g.MeshLambertMaterial(
                    color=_hex(run.color), opacity=0.3, transparent=True, depthWrite=False
                ),
            )
        if not animate or len(run.q) < 2:
            continue
        idx = _frame_indices(run.t, fps)
        if len(idx) < 2:
            continue
        any_frames = True
        gm, gd = viz.visual_model, viz.visual_data
        names = [f"{root}/robot/visuals/{o.name}" for o in gm.geometryObjects]
        data = viz.data
        for k, i in enumerate(idx):
            pin.forwardKinematics(model, data, run.q[i])
            pin.updateGeometryPlacements(model, data, gm, gd)
            with animation.at_frame(vis, k) as frame:
                for j, name in enumerate(names):
                    frame[name].set_transform(gd.oMg[j].homogeneous)
                if run.x is not None:
                    frame[f"{root}/ee"].set_transform(dq_to_matrix(run.x[i]))
    if any_frames:
        vis.set_animation(animation, play=True, repetitions=1)


def _draw_scenario(vis: Any, obstacles: Sequence[Any], waypoints: Sequence[Any]) -> None:
    """Obstacles (translucent red) and waypoints (orange dots with triads) of a scenario."""
    import meshcat.geometry as g

    from dq_taskspace.geometry.dualquat import dq_to_matrix

    red = g.MeshLambertMaterial(color=0xD43A2F, opacity=0.45, transparent=True)
    for i, ob in enumerate(obstacles):
        shape = getattr(ob, "shape", ob)
        node = vis[f"scenario/obstacles/{i}"]
        T = np.eye(4)
        if shape.kind == "plane":
            n = np.asarray(shape.normal)
            # slab centre: the point of the plane nearest to (0.4, 0, z0), 5 mm below it
            c0 = np.array([0.4, 0.0, float(shape.point[2])])
            c = c0 - float(n @ (c0 - shape.point)) * n - 0.005 * n
            a = np.cross([0.0, 0.0, 1.0], n)
            s_, cth = float(np.linalg.norm(a)), float(n[2])
            if s_ > 1e-9:
                k = a / s_
                K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
                T[:3, :3] = np.eye(3) + s_ * K + (1 - cth) * K @ K
            elif cth < 0:
                T[:3, :3] = np.diag([1.0, -1.0, -1.0])
            T[:3, 3] = c
            node.set_object(g.Box([1.2, 1.2, 0.01]), red)
        elif shape.kind == "sphere":
            T[:3, 3] = shape.center
            node.set_object(g.Sphere(float(shape.radius)), red)
        else:
            T[:3, 3] = shape.center
            node.set_object(g.Box([float(v) for v in shape.size]), red)
        node.set_transform(T)
    orange = g.MeshLambertMaterial(color=0xF28E2B)
    for i, x in enumerate(waypoints):
        node = vis[f"scenario/waypoints/{i}"]
        node["dot"].set_object(g.Sphere(0.01), orange)
        node["frame"].set_object(g.triad(0.04))
        node.set_transform(dq_to_matrix(np.asarray(x, dtype=float)))


def write_scene_html(
    path: str | os.PathLike[str],
    robot: Any,
    runs: Sequence[dict[str, Any]] = (),
    *,
    fps: float = 30.0,
    title: str = "dq-taskspace",
    obstacles: Sequence[Any] = (),
    waypoints: Sequence[Any] = (),
) -> Path:
    """Write a self-contained ``scene.html`` (no server needed; see :func:`build_scene` for
    ``robot``, ``runs``, ``obstacles`` and ``waypoints``). Returns the path written."""
    vis = recording_visualizer()
    with contextlib.redirect_stdout(io.StringIO()):
        build_scene(vis, robot, runs, fps=fps, obstacles=obstacles, waypoints=waypoints)
    from dq_taskspace.report.jsonio import write_text_atomic

    out = Path(path)
    write_text_atomic(out, vis.window.static_html(title=title))  # whole or not at all
    return out


# --------------------------------------------------------------------------------------------
