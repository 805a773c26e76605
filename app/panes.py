"""The 2D panes: colour with overlays, depth with a scale in metres, foreground.

All three are pyqtgraph ``ViewBox``es in image coordinates (pixels, ``v`` down), so overlays are
placed in the same pixels the engine reports and the mirror toggle (``invertX``) flips image and
overlays together. Images are updated in place with ``setImage(..., autoLevels=False)``.
"""

from __future__ import annotations

from typing import Mapping

import cv2
import numpy as np
import pyqtgraph as pg
from PySide6 import QtCore, QtWidgets

from tracker.types import JOINTS, SKELETON_EDGES, Status, TrackResult

#: Colours of the overlays per target / joint side.
TARGET_COLORS: Mapping[str, tuple[int, int, int]] = {
    "head": (255, 220, 60), "left_hand": (255, 120, 40), "right_hand": (60, 220, 90),
    "torso": (90, 160, 255),
}
STATUS_COLORS: Mapping[str, tuple[int, int, int]] = {
    Status.NO_PERSON.value: (180, 180, 180), Status.INITIALISING.value: (255, 200, 0),
    Status.TRACKING.value: (60, 230, 90), Status.RECOVERING.value: (255, 90, 60),
}
#: Depth pane's colour scale, metres.
DEPTH_RANGE_M = (0.5, 4.5)
#: The depth and foreground panes show every n-th pixel (they are drawn small).
SMALL_PANE_STEP = 2
#: The particle cloud's weight colour map.
PARTICLE_CMAP = "viridis"


def _make_view(layout: pg.GraphicsLayoutWidget, title: str) -> pg.ViewBox:
    layout.ci.setContentsMargins(2, 2, 2, 2)
    label = layout.addLabel(title, row=0, col=0, colspan=2, size="9pt")
    label.setMaximumHeight(16)
    vb = layout.addViewBox(row=1, col=0, lockAspect=True, invertY=True, enableMenu=False)
    vb.setDefaultPadding(0.0)
    return vb


class _ImagePane(pg.GraphicsLayoutWidget):
    def __init__(self, title: str, parent: QtWidgets.QWidget | None = None) -> None:
        super().__init__(parent)
        self.setBackground((20, 20, 24))
        self.view = _make_view(self, title)
        self.image = pg.ImageItem(axisOrder="row-major")
        self.view.addItem(self.image)
        self.message = pg.TextItem("", color=(200, 200, 200), anchor=(0.5, 0.5))
        self.view.addItem(self.message)
        self._size: tuple[int, int] | None = None
        self.updates = 0  # number of times new content was drawn (for tests and fps)

    def set_mirror(self, on: bool) -> None:
        self.view.invertX(on)

    def _fit(self, w: int, h: int) -> None:
        if self._size != (w, h):
            self._size = (w, h)
            self.view.setRange(QtCore.QRectF(0, 0, w, h), padding=0.0)
            self.message.setPos(w / 2, h / 2)

    def show_image(self, rgb: np.ndarray, full_size: tuple[int, int] | None = None) -> None:
        """Show an RGB uint8 image; ``full_size`` (w, h) when ``rgb`` is a reduced copy of it."""
        w, h = full_size or (rgb.shape[1], rgb.shape[0])
        # uint8 with no levels: pyqtgraph hands the bytes to QImage without rescaling
        self.image.setImage(rgb, autoLevels=False, levels=None)
        if full_size is not None:
            self.image.setRect(QtCore.QRectF(0, 0, w, h))
        self._fit(w, h)
        self.updates += 1


class ColorPane(_ImagePane):
    """The colour image with boxes, the skeleton, particles, cluster centres and the state."""

    def __init__(self, parent: QtWidgets.QWidget | None = None) -> None:
        super().__init__("colour + tracking", parent)
        self.boxes: dict[str, QtWidgets.QGraphicsRectItem] = {}
        for name, rgb in TARGET_COLORS.items():
            item = QtWidgets.QGraphicsRectItem()
            pen = pg.mkPen(rgb, width=2)
            pen.setCosmetic(True)
            item.setPen(pen)
            item.setVisible(False)
            self.view.addItem(item)
            self.boxes[name] = item
        self.particles = pg.ScatterPlotItem(size=3, pen=None, pxMode=True)
        self.view.addItem(self.particles)
        self.skeleton = pg.PlotDataItem(connect="pairs", pen=pg.mkPen((255, 255, 255), width=2))
        self.view.addItem(self.skeleton)
        self.joints = pg.ScatterPlotItem(size=8, pen=pg.mkPen("k"), brush=pg.mkBrush(255, 255, 255))
        self.view.addItem(self.joints)
        self.clusters = pg.ScatterPlotItem(size=16, symbol="+", pen=pg.mkPen((255, 0, 255), width=3),
                                           brush=None)
        self.view.addItem(self.clusters)
        self.state = pg.TextItem("", anchor=(0, 0), fill=pg.mkBrush(0, 0, 0, 150))
        self.view.addItem(self.state)
        cmap = pg.colormap.get(PARTICLE_CMAP)
        self._lut = [pg.mkBrush(*c) for c in cmap.getLookupTable(0.0, 1.0, 16, alpha=False)]
        self._mirror = False
        self.drawn_boxes: dict[str, tuple[float, float, float, float]] = {}
        self.drawn_joints: dict[str, tuple[float, float]] = {}

    def set_mirror(self, on: bool) -> None:
        super().set_mirror(on)
        self._mirror = on

    def draw(self, color_bgr: np.ndarray, result: TrackResult | None) -> None:
        self.show_image(cv2.cvtColor(color_bgr, cv2.COLOR_BGR2RGB))
        self.draw_overlays(result)

    def draw_overlays(self, result: TrackResult | None) -> None:
        w = self._size[0] if self._size else 0
        self.drawn_boxes, self.drawn_joints = {}, {}
        for item in self.boxes.values():
            item.setVisible(False)
        if result is None:
            self.particles.setData([])
            self.skeleton.setData([], [])
            self.joints.setData([])
            self.clusters.setData([])
            self.state.setText("")
            return
        # boxes: the engine's targets; the torso from the shoulder and torso joints
        pos, brushes = [], []
        for t in result.targets:
            if t.name in self.boxes:
                x, y, bw, bh = (float(v) for v in t.box)
                self.boxes[t.name].setRect(x, y, bw, bh)
                self.boxes[t.name].setVisible(True)
                self.drawn_boxes[t.name] = (x, y, bw, bh)
            if t.particles is not None and len(t.particles):
                wts = t.weights if t.weights is not None else np.full(len(t.particles), 1.0)
                top = float(np.max(wts)) or 1.0
                idx = np.clip((np.asarray(wts) / top * 15).astype(int), 0, 15)
                order = np.argsort(idx)  # heavy particles on top
                pos.append(np.asarray(t.particles, dtype=np.float64)[order])
                brushes.extend(self._lut[i] for i in idx[order])
        self.particles.setData(pos=np.concatenate(pos) if pos else np.zeros((0, 2)),
                               brush=brushes if brushes else None)
        uv = {n: j.uv for n in JOINTS if (j := result.joints.get(n)) is not None}
        torso_pts = [uv[n] for n in ("left_shoulder", "right_shoulder", "torso") if n in uv]
        if len(torso_pts) == 3:
            xs = [p[0] for p in torso_pts]
            top = min(uv["left_shoulder"][1], uv["right_shoulder"][1])
            bottom = uv["torso"][1] + (uv["torso"][1] - top)
            x0, x1 = min(xs), max(xs)
            rect = (x0, top, x1 - x0, bottom - top)
            self.boxes["torso"].setRect(*rect)
            self.boxes["torso"].setVisible(True)
            self.drawn_boxes["torso"] = rect
        segs = [(uv[a], uv[b]) for a, b in SKELETON_EDGES if a in uv and b in uv]
        if segs:
            arr = np.array(segs, dtype=np.float64).reshape(-1, 2)
            self.skeleton.setData(arr[:, 0], arr[:, 1])
        else:
            self.skeleton.setData([], [])
        self.drawn_joints = {n: (float(p[0]), float(p[1])) for n, p in uv.items()}
        self.joints.setData(pos=np.array(list(uv.values()), dtype=np.float64).reshape(-1, 2))
        cc = result.cluster_centres
        self.clusters.setData(pos=np.asarray(cc, dtype=np.float64).reshape(-1, 2)
                              if cc is not None and len(cc) else np.zeros((0, 2)))
        status = getattr(result.status, "value", str(result.status))
        text = status.replace("_", " ")
        if result.message:
            text += f": {result.message}"
        self.state.setText(text, color=STATUS_COLORS.get(status, (255, 255, 255)))
        # keep the label in the screen's top-left corner: image x = w there when mirrored
        self.state.setPos(w if self._mirror else 0, 0)


def colorize_depth(depth_m: np.ndarray, lo: float, hi: float, lut: np.ndarray) -> np.ndarray:
    """HxW metres (NaN unknown) -> HxWx3 uint8 through ``lut`` (256x3).

    Known depth maps linearly onto ``lut[1:]`` (clamped to [lo, hi]); unknown depth (NaN, inf,
    <= 0) takes ``lut[0]``, which the depth pane makes black."""
    d = np.asarray(depth_m, dtype=np.float32)
    with np.errstate(invalid="ignore"):
        valid = np.isfinite(d) & (d > 0)
        idx = np.clip((d - lo) * (254.0 / (hi - lo)) + 1.0, 1.0, 255.0)
    idx = np.where(valid, idx, 0.0).astype(np.uint8)
    return cv2.LUT(cv2.merge([idx, idx, idx]), lut.reshape(256, 1, 3))


class DepthPane(_ImagePane):
    """Depth as a colour map with a colour bar in metres."""

    def __init__(self, parent: QtWidgets.QWidget | None = None) -> None:
        super().__init__("depth", parent)
        self.cmap = pg.colormap.get("turbo")
        self._lut = self.cmap.getLookupTable(0.0, 1.0, 256, alpha=False).astype(np.uint8)
        self._lut[0] = 0  # unknown depth is black
        self.bar = pg.ColorBarItem(values=DEPTH_RANGE_M, colorMap=self.cmap, interactive=False,
                                   label="metres", width=12)
        self.addItem(self.bar, row=1, col=1)

    def draw(self, depth_m: np.ndarray | None, shape: tuple[int, int]) -> None:
        if depth_m is None:
            self.show_image(np.zeros((2, 2, 3), np.uint8), full_size=(shape[1], shape[0]))
            self.message.setText("no depth for this source")
            return
        self.message.setText("")
        d = np.asarray(depth_m)
        step = SMALL_PANE_STEP
        self.show_image(colorize_depth(d[::step, ::step], *DEPTH_RANGE_M, self._lut),
                        full_size=(d.shape[1], d.shape[0]))


class ForegroundPane(_ImagePane):
    """The colour image where the engine's foreground mask is set, dark elsewhere."""

    def __init__(self, parent: QtWidgets.QWidget | None = None) -> None:
        super().__init__("foreground", parent)

    def draw(self, color_bgr: np.ndarray, mask: np.ndarray | None) -> None:
        if mask is None or mask.shape != color_bgr.shape[:2]:
            self.show_image(np.zeros((2, 2, 3), np.uint8), full_size=(color_bgr.shape[1],
                                                                      color_bgr.shape[0]))
            self.message.setText("no foreground yet")
            return
        self.message.setText("")
        step = SMALL_PANE_STEP
        rgb = cv2.cvtColor(color_bgr[::step, ::step], cv2.COLOR_BGR2RGB)
        out = rgb >> 2  # the background dimmed
        np.copyto(out, rgb, where=mask[::step, ::step, None])
        self.show_image(out, full_size=(color_bgr.shape[1], color_bgr.shape[0]))


class Banner(QtWidgets.QFrame):
    """A red strip with a fault's reason, where the details went, and a Retry button."""

    retry = QtCore.Signal()

    def __init__(self, parent: QtWidgets.QWidget | None = None) -> None:
        super().__init__(parent)
        self.setObjectName("faultBanner")
        self.reason = ""
        self.setStyleSheet("#faultBanner { background: #7a1f1f; } QLabel { color: white; }")
        lay = QtWidgets.QHBoxLayout(self)
        lay.setContentsMargins(8, 4, 8, 4)
        self.label = QtWidgets.QLabel()
        self.label.setWordWrap(True)
        self.label.setTextInteractionFlags(QtCore.Qt.TextInteractionFlag.TextSelectableByMouse)
        lay.addWidget(self.label, 1)
        self.retry_button = QtWidgets.QPushButton("Retry")
        self.retry_button.clicked.connect(self.retry)
        lay.addWidget(self.retry_button)
        close = QtWidgets.QToolButton()
        close.setText("✕")
        close.setToolTip("Hide this message")
        close.clicked.connect(self.hide)
        lay.addWidget(close)
        self.hide()

    def show_fault(self, reason: str, log_file: str) -> None:
        self.label.setText("<b>Problem:</b> "
                           f"{_esc(reason)}<br><small>details: {_esc(log_file)}</small>")
        self.reason = reason
        self.show()


def _esc(s: str) -> str:
    return s.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;")
