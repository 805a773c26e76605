"""Time plots: the hands' x/y/z over the last seconds, processing fps and latency."""

from __future__ import annotations

from collections import deque

import numpy as np
import pyqtgraph as pg
from PySide6 import QtWidgets

#: How many seconds the plots show.
HISTORY_S = 10.0


class _Series:
    def __init__(self, maxlen: int = 2000) -> None:
        self.t: deque = deque(maxlen=maxlen)
        self.v: deque = deque(maxlen=maxlen)

    def add(self, t: float, v: float) -> None:
        self.t.append(t)
        self.v.append(v)

    def arrays(self, now: float) -> tuple[np.ndarray, np.ndarray]:
        while self.t and self.t[0] < now - HISTORY_S:
            self.t.popleft()
            self.v.popleft()
        return np.fromiter(self.t, float) - now, np.fromiter(self.v, float)


class PlotsPanel(QtWidgets.QWidget):
    """Plots side by side over the same time axis (seconds before now): the hands' position,
    frames per second (engine and display) and latency."""

    AXES = ("x", "y", "z")
    HAND_PENS = {
        ("left_hand", "x"): (255, 120, 40), ("left_hand", "y"): (255, 190, 60),
        ("left_hand", "z"): (255, 80, 120),
        ("right_hand", "x"): (60, 220, 90), ("right_hand", "y"): (60, 200, 220),
        ("right_hand", "z"): (120, 120, 255),
    }

    def __init__(self, parent: QtWidgets.QWidget | None = None) -> None:
        super().__init__(parent)
        lay = QtWidgets.QHBoxLayout(self)
        lay.setContentsMargins(0, 0, 0, 0)
        self.hands = pg.PlotWidget(title="hands (m, camera frame)")
        self.hands.addLegend(offset=(4, 4), labelTextSize="7pt", colCount=2)
        self.hands.setLabel("bottom", "s")
        self.hands.showGrid(x=True, y=True, alpha=0.2)
        self.perf = pg.PlotWidget(title="frames per second")
        self.perf.addLegend(offset=(4, 4), labelTextSize="7pt")
        self.perf.setLabel("bottom", "s")
        self.perf.showGrid(x=True, y=True, alpha=0.2)
        self.perf.setYRange(0, 35)
        self.perf.enableAutoRange(axis="y", enable=True)
        self.latency = pg.PlotWidget(title="latency (ms, capture to result)")
        self.latency.setLabel("bottom", "s")
        self.latency.showGrid(x=True, y=True, alpha=0.2)
        for w in (self.hands, self.perf, self.latency):
            w.setXRange(-HISTORY_S, 0, padding=0)
            w.setMinimumHeight(110)
            w.setMinimumWidth(220)
            lay.addWidget(w)
        self.curves: dict = {}
        self.series: dict = {}
        for (hand, ax), rgb in self.HAND_PENS.items():
            side = "L" if hand == "left_hand" else "R"
            style = pg.mkPen(rgb, width=1.5)
            self.curves[(hand, ax)] = self.hands.plot(name=f"{side} {ax}", pen=style,
                                                      antialias=True)
            self.series[(hand, ax)] = _Series()
        for key, rgb, name, plot in (("engine_fps", (80, 200, 255), "engine", self.perf),
                                     ("display_fps", (255, 255, 255), "display", self.perf),
                                     ("latency_ms", (255, 140, 0), "latency", self.latency)):
            self.curves[key] = plot.plot(name=name, pen=pg.mkPen(rgb, width=1.5), antialias=True)
            self.series[key] = _Series()
        self.updates = 0

    def add(self, now: float, joints, engine_fps: float, display_fps: float,
            latency_ms: float) -> None:
        for hand in ("left_hand", "right_hand"):
            j = joints.get(hand) if joints else None
            if j is not None and j.xyz is not None:
                for i, ax in enumerate(self.AXES):
                    self.series[(hand, ax)].add(now, float(j.xyz[i]))
        self.series["engine_fps"].add(now, engine_fps)
        self.series["display_fps"].add(now, display_fps)
        self.series["latency_ms"].add(now, latency_ms)

    def redraw(self, now: float) -> None:
        for key, curve in self.curves.items():
            t, v = self.series[key].arrays(now)
            curve.setData(t, v)
        self.updates += 1
