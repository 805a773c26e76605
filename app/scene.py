"""The 3D pane behind a small interface: :class:`SceneView`.

The avatar (head, torso, upper arms, forearms, hands) is built from open3d meshes made once
(``TriangleMesh.create_sphere`` / ``create_cylinder``) and moved every frame by a 4x4 transform
computed from the eight control points (:func:`avatar_transforms`, pure numpy). The person's
coloured depth point cloud (:func:`person_cloud`) and a floor grid complete the scene.

:class:`GLSceneView` draws it with pyqtgraph's ``GLViewWidget`` (OpenGL; renders under Xvfb and
on a desktop, not with ``QT_QPA_PLATFORM=offscreen``), with orbit (left drag), pan (middle drag or
ctrl+left) and zoom (wheel). It was chosen over open3d's off-screen ``Visualizer`` drawn into an
image pane because it renders at well over the display rate here (about 190 frames/s for a shaded
mesh under Xvfb) and needs no copy of the image per frame. :class:`NullSceneView` stands in when
OpenGL is not available and says why.

World axes of the view: camera metres mapped to ``(x, z, -y)`` so that "up" is up, the camera
sits at the origin looking along +y, and the floor grid lies :data:`FLOOR_BELOW_CAMERA_M` below it.
"""

from __future__ import annotations

from pathlib import Path
from typing import Mapping, Sequence

import numpy as np
from PySide6 import QtCore, QtGui, QtWidgets

from tracker.calib import Calibration
from tracker.types import JointEstimate, TrackResult

#: The floor grid's height below the camera, metres (a camera on a desk or monitor).
FLOOR_BELOW_CAMERA_M = 1.0
#: Radius and length proportions of the avatar's parts, metres (a typical adult).
PART_RADII: Mapping[str, float] = {
    "head": 0.10, "hand": 0.045, "upper_arm": 0.045, "forearm": 0.038, "torso": 0.14,
}
#: The avatar's parts: name -> (kind, joints it spans).
PARTS: tuple[tuple[str, str, tuple[str, ...]], ...] = (
    ("head", "sphere", ("head",)),
    ("torso", "torso", ("left_shoulder", "right_shoulder", "torso")),
    ("left_upper_arm", "limb", ("left_shoulder", "left_elbow")),
    ("left_forearm", "limb", ("left_elbow", "left_hand")),
    ("right_upper_arm", "limb", ("right_shoulder", "right_elbow")),
    ("right_forearm", "limb", ("right_elbow", "right_hand")),
    ("left_hand", "sphere", ("left_hand",)),
    ("right_hand", "sphere", ("right_hand",)),
)
PART_COLORS: Mapping[str, tuple[float, float, float]] = {
    "head": (0.95, 0.75, 0.55), "torso": (0.35, 0.55, 0.85),
    "left_upper_arm": (0.95, 0.55, 0.25), "left_forearm": (0.95, 0.65, 0.35),
    "right_upper_arm": (0.30, 0.80, 0.45), "right_forearm": (0.40, 0.85, 0.55),
    "left_hand": (1.0, 0.45, 0.20), "right_hand": (0.25, 0.85, 0.35),
}


def to_world(xyz: np.ndarray) -> np.ndarray:
    """Camera-frame metres (x right, y down, z forward) to the view's (x, depth, up)."""
    xyz = np.asarray(xyz, dtype=np.float64)
    return np.stack([xyz[..., 0], xyz[..., 2], -xyz[..., 1]], axis=-1)


def _part_radius(name: str) -> float:
    if name == "head":
        return PART_RADII["head"]
    if name.endswith("_hand"):
        return PART_RADII["hand"]
    if name.endswith("upper_arm"):
        return PART_RADII["upper_arm"]
    if name.endswith("forearm"):
        return PART_RADII["forearm"]
    return PART_RADII["torso"]


def _rotation_z_to(d: np.ndarray) -> np.ndarray:
    """A rotation taking +z onto the unit vector ``d`` (Rodrigues)."""
    z = np.array([0.0, 0.0, 1.0])
    v = np.cross(z, d)
    c = float(np.dot(z, d))
    s = float(np.linalg.norm(v))
    if s < 1e-9:
        return np.eye(3) if c > 0 else np.diag([1.0, -1.0, -1.0])
    vx = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])
    return np.eye(3) + vx + vx @ vx * ((1 - c) / (s * s))


def _segment_transform(a: np.ndarray, b: np.ndarray, radius: float) -> np.ndarray:
    """Map the unit template cylinder (radius 1, z in [-0.5, 0.5]) onto the segment a-b."""
    d = b - a
    length = float(np.linalg.norm(d))
    T = np.eye(4)
    if length < 1e-6:
        T[:3, :3] *= 1e-6
        T[:3, 3] = a
        return T
    R = _rotation_z_to(d / length)
    T[:3, :3] = R @ np.diag([radius, radius, length])
    T[:3, 3] = (a + b) / 2.0
    return T


def joint_positions(joints: Mapping[str, JointEstimate | None]) -> dict[str, np.ndarray]:
    """World-frame positions of the joints that have a 3D estimate."""
    out = {}
    for name, j in joints.items():
        if j is not None and j.xyz is not None and np.all(np.isfinite(j.xyz)):
            out[name] = to_world(np.array(j.xyz, dtype=np.float64))
    return out


def avatar_transforms(joints: Mapping[str, JointEstimate | None]) -> dict[str, np.ndarray | None]:
    """Part name -> 4x4 world transform of its unit template mesh, ``None`` when not visible.

    Spheres: the unit sphere scaled by the part's radius at the joint. Limbs: the unit cylinder
    spanning the two joints. Torso: a cylinder from the shoulders' midpoint through the torso point
    to as far below it, as wide as the shoulders.
    """
    P = joint_positions(joints)
    out: dict[str, np.ndarray | None] = {}
    for name, kind, needs in PARTS:
        if not all(n in P for n in needs):
            out[name] = None
            continue
        r = _part_radius(name)
        if kind == "sphere":
            T = np.eye(4)
            T[:3, :3] *= r
            T[:3, 3] = P[needs[0]]
        elif kind == "limb":
            T = _segment_transform(P[needs[0]], P[needs[1]], r)
        else:
            top = (P["left_shoulder"] + P["right_shoulder"]) / 2.0
            centre = P["torso"]
            bottom = centre + (centre - top)
            width = float(np.linalg.norm(P["left_shoulder"] - P["right_shoulder"]))
            T = _segment_transform(top, bottom, max(r, 0.45 * width))
        out[name] = T
    return out


def person_cloud(result: TrackResult, color_bgr: np.ndarray, calibration: Calibration,
                 step: int = 3, max_depth_m: float = 6.0) -> tuple[np.ndarray, np.ndarray]:
    """The person's coloured depth points: (N,3) world positions and (N,4) RGBA in [0, 1].

    Pixels on a ``step`` grid where depth is known and (when the engine gave one) the foreground
    mask is set; back-projected with the calibrated intrinsics.
    """
    depth = result.depth_m
    if depth is None:
        return np.zeros((0, 3)), np.zeros((0, 4))
    d = depth[::step, ::step]
    ok = np.isfinite(d) & (d > 0) & (d < max_depth_m)
    if result.foreground is not None and result.foreground.shape == depth.shape:
        ok &= result.foreground[::step, ::step]
    vv, uu = np.nonzero(ok)
    uv = np.stack([uu * step, vv * step], axis=1).astype(np.float64)
    cal = calibration
    if (cal.width, cal.height) != (depth.shape[1], depth.shape[0]):
        cal = cal.scaled(depth.shape[1], depth.shape[0])
    xyz = cal.backproject(uv, d[vv, uu])
    col = np.empty((len(uu), 4), dtype=np.float32)
    if color_bgr.shape[:2] == depth.shape:
        bgr = color_bgr[::step, ::step][vv, uu].astype(np.float32) / 255.0
        col[:, :3] = bgr[:, ::-1]
    else:
        col[:, :3] = 0.8
    col[:, 3] = 1.0
    return to_world(xyz), col


class SceneView:
    """What the window needs from a 3D pane."""

    widget: QtWidgets.QWidget
    available: bool = False
    reason: str = ""

    def update_scene(self, result: TrackResult | None, color_bgr: np.ndarray | None,
                     calibration: Calibration | None) -> None:
        raise NotImplementedError

    def part_transforms(self) -> dict[str, np.ndarray | None]:
        """The transform each avatar part was last drawn with (for tests and export)."""
        raise NotImplementedError

    def export(self, folder: str | Path) -> list[Path]:
        """Write the current avatar (``avatar.ply``, ``avatar.obj``) and ``cloud.ply``
        (each when there is something to write); InputError when there is nothing."""
        return self.snapshot().export(folder)

    def snapshot(self):
        """The current geometry, copied: ``snapshot().export(folder)`` may run on any thread."""
        return self._state.snapshot()


def _template_meshes():
    import open3d as o3d

    sphere = o3d.geometry.TriangleMesh.create_sphere(radius=1.0, resolution=16)
    cyl = o3d.geometry.TriangleMesh.create_cylinder(radius=1.0, height=1.0, resolution=20, split=1)
    out = {}
    for kind, mesh in (("sphere", sphere), ("limb", cyl), ("torso", cyl)):
        mesh.compute_vertex_normals()
        out[kind] = mesh
    return out


class _SceneState:
    """The scene's current geometry, shared by the GL view and the export (GUI thread only)."""

    def __init__(self) -> None:
        self.templates = _template_meshes()
        self.transforms: dict[str, np.ndarray | None] = {name: None for name, _, _ in PARTS}
        self.cloud_xyz = np.zeros((0, 3))
        self.cloud_rgba = np.zeros((0, 4), dtype=np.float32)

    def update(self, result: TrackResult | None, color_bgr, calibration) -> None:
        if result is None:
            self.transforms = {name: None for name, _, _ in PARTS}
            self.cloud_xyz = np.zeros((0, 3))
            self.cloud_rgba = np.zeros((0, 4), dtype=np.float32)
            return
        self.transforms = avatar_transforms(result.joints)
        if color_bgr is not None and calibration is not None:
            self.cloud_xyz, self.cloud_rgba = person_cloud(result, color_bgr, calibration)

    def snapshot(self) -> "_SceneState":
        """A copy of the current geometry (for writing it on another thread)."""
        snap = _SceneState.__new__(_SceneState)
        snap.templates = self.templates  # never modified
        snap.transforms = {k: (None if v is None else v.copy()) for k, v in self.transforms.items()}
        snap.cloud_xyz, snap.cloud_rgba = self.cloud_xyz.copy(), self.cloud_rgba.copy()
        return snap

    def export(self, folder: str | Path) -> list[Path]:
        import open3d as o3d

        folder = Path(folder)
        folder.mkdir(parents=True, exist_ok=True)
        avatar = o3d.geometry.TriangleMesh()
        for name, kind, _ in PARTS:
            T = self.transforms.get(name)
            if T is None:
                continue
            m = o3d.geometry.TriangleMesh(self.templates[kind])
            m.transform(T)
            m.paint_uniform_color(PART_COLORS[name])
            avatar += m
        avatar.compute_vertex_normals()
        cloud = o3d.geometry.PointCloud()
        cloud.points = o3d.utility.Vector3dVector(self.cloud_xyz.astype(np.float64))
        cloud.colors = o3d.utility.Vector3dVector(self.cloud_rgba[:, :3].astype(np.float64))
        jobs = []
        if len(avatar.triangles):
            jobs += [(folder / "avatar.ply", o3d.io.write_triangle_mesh, avatar),
                     (folder / "avatar.obj", o3d.io.write_triangle_mesh, avatar)]
        if len(cloud.points):
            jobs.append((folder / "cloud.ply", o3d.io.write_point_cloud, cloud))
        from tracker.errors import InputError

        if not jobs:
            raise InputError("nothing to export yet: no body has been tracked in 3D")
        paths = []
        for path, write, geometry in jobs:
            if not write(str(path), geometry):
                raise InputError(f"{path}: could not write the 3D export "
                                 "(is the folder writable?)")
            paths.append(path)
        return paths


class NullSceneView(SceneView):
    """A label saying why there is no 3D view; keeps the geometry so export still works."""

    def __init__(self, reason: str, parent: QtWidgets.QWidget | None = None) -> None:
        self.reason = reason
        self.available = False
        self.widget = QtWidgets.QLabel(f"3D view unavailable: {reason}", parent)
        self.widget.setAlignment(QtCore.Qt.AlignmentFlag.AlignCenter)
        self.widget.setWordWrap(True)
        self._state = _SceneState()

    def update_scene(self, result, color_bgr, calibration) -> None:
        self._state.update(result, color_bgr, calibration)

    def part_transforms(self):
        return dict(self._state.transforms)


def _gl_window_class():
    """pyqtgraph's GL view as a ``QOpenGLWindow`` (its own native surface; see GLSceneView)."""
    from PySide6 import QtOpenGL
    from pyqtgraph.opengl.GLViewWidget import GLViewMixin

    class GLViewWindow(GLViewMixin, QtOpenGL.QOpenGLWindow):
        def __init__(self) -> None:
            # pyqtgraph caches compiled shader programs per process: every view must share one
            # context group (Qt's global share context, see enable_shared_gl_contexts)
            share = QtGui.QOpenGLContext.globalShareContext()
            if share is not None:
                super().__init__(share)
            else:
                super().__init__()

        def devicePixelRatioF(self) -> float:  # noqa: N802 - the mixin's name
            return float(self.devicePixelRatio())

    return GLViewWindow


_AVATAR_SHADER = None


def avatar_shader():
    """A two-sided head-light shader: faces towards the viewer lit, whatever their winding.

    pyqtgraph's ``shaded`` lights from one fixed direction behind the viewer's left shoulder, which
    leaves the avatar's front dark; here the light comes from the viewer plus a soft key light.
    """
    global _AVATAR_SHADER
    if _AVATAR_SHADER is None:
        from pyqtgraph.opengl import shaders

        _AVATAR_SHADER = shaders.ShaderProgram("bodydesk_avatar", [
            shaders.VertexShader("""
                uniform mat4 u_mvp;
                uniform mat3 u_normal;
                attribute vec4 a_position;
                attribute vec3 a_normal;
                attribute vec4 a_color;
                varying vec4 v_color;
                varying vec3 v_normal;
                void main() {
                    v_normal = normalize(u_normal * a_normal);
                    v_color = a_color;
                    gl_Position = u_mvp * a_position;
                }
            """),
            shaders.FragmentShader("""
                #ifdef GL_ES
                precision mediump float;
                #endif
                varying vec4 v_color;
                varying vec3 v_normal;
                void main() {
                    vec3 n = normalize(v_normal);
                    float head = abs(n.z);
                    float key = abs(dot(n, normalize(vec3(0.5, 0.7, 0.5))));
                    float light = min(1.15, 0.28 + 0.6 * head + 0.3 * key);
                    gl_FragColor = vec4(min(v_color.rgb * light, vec3(1.0)), v_color.a);
                }
            """),
        ])
    return _AVATAR_SHADER


class GLSceneView(SceneView):
    """pyqtgraph's GL view with the avatar, the point cloud and a floor grid.

    ``native=True`` (the default) puts the view in a ``QOpenGLWindow`` embedded with
    ``QWidget.createWindowContainer``: a ``QOpenGLWidget`` would switch the whole top-level
    window to OpenGL composition, which with a software renderer (Xvfb, remote desktops) cost a
    full-window texture upload per frame and held the display to about 12 frames/s here, against
    30 with the native surface. ``native=False`` uses the plain ``GLViewWidget``.
    """

    def __init__(self, parent: QtWidgets.QWidget | None = None, native: bool = True) -> None:
        import pyqtgraph.opengl as gl

        self.available = True
        self._state = _SceneState()
        if native:
            view = _gl_window_class()()
            self.widget = QtWidgets.QWidget.createWindowContainer(view, parent)
            self.widget.setFocusPolicy(QtCore.Qt.FocusPolicy.ClickFocus)
        else:
            view = gl.GLViewWidget(parent)
            self.widget = view
        self.view = view
        self.widget.setMinimumSize(200, 150)
        view.setBackgroundColor((24, 26, 30))
        # looking at the person ~2 m in front of the camera, from above and to the side
        view.opts["center"] = QtGui.QVector3D(0.0, 2.0, -0.1)
        view.setCameraPosition(distance=3.2, elevation=15, azimuth=-115)
        grid = gl.GLGridItem()
        grid.setSize(6, 8)
        grid.setSpacing(0.5, 0.5)
        grid.translate(0, 2.5, -FLOOR_BELOW_CAMERA_M)
        view.addItem(grid)
        axis = gl.GLAxisItem()
        axis.setSize(0.3, 0.3, 0.3)
        view.addItem(axis)  # the camera at the origin
        self._cloud = gl.GLScatterPlotItem(pos=np.zeros((1, 3)), size=2.5, pxMode=True,
                                           color=(1, 1, 1, 0))
        self._cloud.setGLOptions("opaque")
        view.addItem(self._cloud)
        self._items = {}
        for name, kind, _ in PARTS:
            m = self._state.templates[kind]
            md = gl.MeshData(vertexes=np.asarray(m.vertices),
                             faces=np.asarray(m.triangles)[:, ::-1].copy())
            item = gl.GLMeshItem(meshdata=md, smooth=True, shader=avatar_shader(),
                                 color=(*PART_COLORS[name], 1.0), glOptions="opaque")
            item.setVisible(False)
            view.addItem(item)
            self._items[name] = item

    def grab_image(self) -> QtGui.QImage:
        """The 3D view's current picture."""
        return self.view.grabFramebuffer()

    def update_scene(self, result, color_bgr, calibration) -> None:
        self._state.update(result, color_bgr, calibration)
        for name, item in self._items.items():
            T = self._state.transforms.get(name)
            if T is None:
                item.setVisible(False)
                continue
            item.setTransform(QtGui.QMatrix4x4(*T.astype(np.float32).ravel().tolist()))
            item.setVisible(True)
        if len(self._state.cloud_xyz):
            self._cloud.setData(pos=self._state.cloud_xyz.astype(np.float32),
                                color=self._state.cloud_rgba)
            self._cloud.setVisible(True)
        else:
            self._cloud.setVisible(False)

    def item_transform(self, name: str) -> np.ndarray:
        """The 4x4 transform the GL item currently has (for tests)."""
        m = self._items[name].transform()
        return np.array(m.data(), dtype=np.float64).reshape(4, 4).T

    def item_visible(self, name: str) -> bool:
        return bool(self._items[name].visible())

    def part_transforms(self):
        return dict(self._state.transforms)


def enable_shared_gl_contexts() -> None:
    """Call before the QApplication exists: GL views then share shaders and buffers."""
    QtCore.QCoreApplication.setAttribute(QtCore.Qt.ApplicationAttribute.AA_ShareOpenGLContexts)


def make_scene_view(parent: QtWidgets.QWidget | None = None) -> SceneView:
    """A GL view when the platform can draw OpenGL, else a :class:`NullSceneView` saying why."""
    platform = QtGui.QGuiApplication.platformName()
    if platform in ("offscreen", "minimal"):
        return NullSceneView(f"the Qt platform '{platform}' has no OpenGL; run on a desktop "
                             "or under Xvfb (QT_QPA_PLATFORM=xcb)", parent)
    try:
        import OpenGL  # noqa: F401
        import pyqtgraph.opengl  # noqa: F401
    except ImportError as exc:
        return NullSceneView(f"{exc.name or 'PyOpenGL'} is not installed (pip install PyOpenGL)",
                             parent)
    return GLSceneView(parent)


def open_in_open3d_viewer(paths: Sequence[str | Path]):
    """Open exported files in open3d's own viewer, in a separate process (the GUI stays live)."""
    import subprocess
    import sys

    code = ("import sys, open3d as o3d\n"
            "g=[]\n"
            "for p in sys.argv[1:]:\n"
            "    if p.endswith('cloud.ply'): g.append(o3d.io.read_point_cloud(p))\n"
            "    elif p.endswith('.ply'):\n"
            "        m=o3d.io.read_triangle_mesh(p); m.compute_vertex_normals(); g.append(m)\n"
            "o3d.visualization.draw_geometries(g, window_name='bodydesk avatar')\n")
    return subprocess.Popen([sys.executable, "-c", code, *map(str, paths)])
