"""The interactive stereo calibration wizard (PySide6 + pyqtgraph).

Capture page: the live left and right views with the detected corners and the outlines of the
views captured so far, coverage bars for X, Y, size and skew, the verdict on the current frame
(captured, or why not: blurred, partial, moving, near-duplicate, sharp angle...), a hint of
where to move or tilt the board next, and Calibrate (enabled once coverage is enough).

Results page: the RMS errors, a per-view error bar plot (click a bar to see that view and drop
it), the rectified pair of the live frame with horizontal epipolar lines, a live depth check
(distance to the board from its known size vs from stereo), and Save (to the rig's config,
:func:`tracker.config.rig_calibration_path`) or Discard.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pyqtgraph as pg
from PySide6 import QtCore, QtGui, QtWidgets

from tracker.calibration import BoardSpec, SessionOptions
from tracker.calibration.board import CHARUCO_DICTS
from tracker.calibration.coverage import PARAM_NAMES, outer_corners
from tracker.calibration.session import Reason
from tracker.calibration.solve import hfov_deg
from tracker.config import rig_calibration_path
from tracker.errors import BodydeskError

from .worker import CalibrationWorker, LiveUpdate, SolveOutcome

DEFAULT_BOARD = BoardSpec(9, 6, 0.025)

_VERDICT_COLOURS = {
    Reason.CAPTURED: "#2e7d32", Reason.MOVING: "#8d6e00", Reason.NO_BOARD: "#555555",
    Reason.DUPLICATE: "#1565c0", Reason.FULL: "#2e7d32",
}
_BAD = "#c62828"


def _rgb(img: np.ndarray) -> np.ndarray:
    """BGR -> RGB for display (grey passes through)."""
    return img[:, :, ::-1] if img.ndim == 3 and img.shape[2] == 3 else img


class _ImagePane(pg.GraphicsLayoutWidget):
    """One or two images with corner markers and outlines drawn over them."""

    def __init__(self, titles: tuple[str, ...], parent=None) -> None:
        super().__init__(parent)
        self.setBackground("#202020")
        self.boxes, self.images, self.points, self.outlines, self.history = [], [], [], [], []
        self._labels: list[pg.TextItem] = []
        self.targets: list[pg.PlotCurveItem] = []
        for i, t in enumerate(titles):
            vb = self.addViewBox(row=0, col=i)
            vb.setAspectLocked(True)
            vb.invertY(True)
            vb.setMouseEnabled(False, False)
            vb.setMenuEnabled(False)
            img = pg.ImageItem()
            vb.addItem(img)
            hist = pg.PlotCurveItem(pen=pg.mkPen((90, 170, 255, 150), width=1), connect="finite")
            vb.addItem(hist)
            target = pg.PlotCurveItem(pen=pg.mkPen((255, 214, 0), width=3,
                                                   style=QtCore.Qt.PenStyle.DashLine))
            vb.addItem(target)
            outline = pg.PlotCurveItem(pen=pg.mkPen((0, 230, 0), width=2))
            vb.addItem(outline)
            pts = pg.ScatterPlotItem(size=6, pen=pg.mkPen(None), brush=pg.mkBrush(0, 230, 0))
            vb.addItem(pts)
            label = pg.TextItem(t, color=(230, 230, 230), anchor=(0, 0))
            vb.addItem(label)
            self.boxes.append(vb)
            self.images.append(img)
            self.points.append(pts)
            self.outlines.append(outline)
            self.history.append(hist)
            self.targets.append(target)
            self._labels.append(label)
        self._shape: list[tuple[int, int] | None] = [None] * len(titles)

    def show_image(self, i: int, img: np.ndarray) -> None:
        self.images[i].setImage(_rgb(np.asarray(img)), autoLevels=False, levels=(0, 255))
        shape = img.shape[:2]
        if self._shape[i] != shape:
            self._shape[i] = shape
            self.boxes[i].setRange(xRange=(0, shape[1]), yRange=(0, shape[0]), padding=0.01)
            self._labels[i].setPos(4, 4)

    def show_corners(self, i: int, corners: np.ndarray | None, colour, outline=None) -> None:
        if corners is None or len(corners) == 0:
            self.points[i].setData([], [])
            self.outlines[i].setData([], [])
            return
        c = np.asarray(corners) + 0.5  # pixel centres: ImageItem pixel (0, 0) spans [0, 1]
        self.points[i].setData(c[:, 0], c[:, 1], brush=pg.mkBrush(colour))
        if outline is not None:
            o = np.vstack([outline, outline[:1]]) + 0.5
            self.outlines[i].setData(o[:, 0], o[:, 1], connect="all", pen=pg.mkPen(colour, width=2))
        else:
            self.outlines[i].setData([], [])

    def show_hlines(self, i: int, step: int, colour=(0, 230, 0, 200)) -> None:
        """Horizontal lines every ``step`` image rows over image ``i`` (epipolar lines)."""
        if self._shape[i] is None:
            return
        h, w = self._shape[i]
        ys = np.arange(step / 2.0, h, step)
        x = np.tile([0.0, float(w)], len(ys))
        y = np.repeat(ys, 2)
        self.outlines[i].setData(x, y, connect="pairs", pen=pg.mkPen(colour, width=1))

    def show_target(self, i: int, region) -> None:
        """A dashed box where the board should go next (fractions of the image), or none."""
        if region is None or self._shape[i] is None:
            self.targets[i].setData([], [])
            return
        h, w = self._shape[i]
        x0, y0, x1, y1 = region
        m = 3.0  # keep the box inside the image so that it stays visible
        xs = np.array([x0, x1, x1, x0, x0]) * w
        ys = np.array([y0, y0, y1, y1, y0]) * h
        self.targets[i].setData(np.clip(xs, m, w - m), np.clip(ys, m, h - m))

    def show_history(self, i: int, outlines) -> None:
        xs, ys = [], []
        for o in outlines:
            q = np.vstack([o, o[:1], [[np.nan, np.nan]]]) + 0.5
            xs.append(q[:, 0])
            ys.append(q[:, 1])
        if xs:
            self.history[i].setData(np.concatenate(xs), np.concatenate(ys))
        else:
            self.history[i].setData([], [])


class _CoverageBars(QtWidgets.QGroupBox):
    def __init__(self, parent=None) -> None:
        super().__init__("Coverage (left / right camera)", parent)
        grid = QtWidgets.QGridLayout(self)
        self.bars: dict[str, tuple[QtWidgets.QProgressBar, QtWidgets.QProgressBar]] = {}
        tips = {"X": "spread of the board's position across the image",
                "Y": "spread of the board's position up and down the image",
                "size": "how close the board has come (bigger = closer)",
                "skew": "how far the board has been tilted"}
        for r, name in enumerate(PARAM_NAMES):
            lab = QtWidgets.QLabel(name)
            lab.setToolTip(tips[name])
            grid.addWidget(lab, r, 0)
            pair = []
            for c in (1, 2):
                b = QtWidgets.QProgressBar()
                b.setRange(0, 100)
                b.setTextVisible(True)
                b.setFormat("%p%")
                b.setFixedHeight(18)
                b.setToolTip(tips[name])
                grid.addWidget(b, r, c)
                pair.append(b)
            self.bars[name] = (pair[0], pair[1])
        self.note = QtWidgets.QLabel("")
        self.note.setStyleSheet("color: #666;")
        grid.addWidget(self.note, len(PARAM_NAMES), 0, 1, 3)

    def set_coverage(self, left, right, required) -> None:
        for k, name in enumerate(PARAM_NAMES):
            for b, cov in zip(self.bars[name], (left, right)):
                v = int(round(100 * cov.progress[k]))
                b.setValue(v)
                ok = cov.progress[k] >= required[k] - 1e-9
                b.setStyleSheet("QProgressBar::chunk { background: %s; }"
                                % ("#43a047" if ok else "#fb8c00"))
        self.note.setText(f"need {', '.join(f'{n} {r:.0%}' for n, r in zip(PARAM_NAMES, required))}")


class CapturePage(QtWidgets.QWidget):
    calibrate_clicked = QtCore.Signal()
    reset_clicked = QtCore.Signal()

    def __init__(self, parent=None) -> None:
        super().__init__(parent)
        self.board = DEFAULT_BOARD  # for drawing the detected board's outline
        lay = QtWidgets.QHBoxLayout(self)
        self.views = _ImagePane(("left", "right"))
        lay.addWidget(self.views, 1)
        side = QtWidgets.QVBoxLayout()
        side_w = QtWidgets.QWidget()
        side_w.setLayout(side)
        side_w.setFixedWidth(330)
        lay.addWidget(side_w)
        self.coverage = _CoverageBars()
        side.addWidget(self.coverage)
        self.count = QtWidgets.QLabel("Views: 0")
        f = self.count.font()
        f.setPointSizeF(f.pointSizeF() * 1.15)
        f.setBold(True)
        self.count.setFont(f)
        side.addWidget(self.count)
        self.verdict = QtWidgets.QLabel("Waiting for frames...")
        self.verdict.setWordWrap(True)
        self.verdict.setMinimumHeight(48)
        self.verdict.setStyleSheet("padding: 6px; border-radius: 4px; color: white; "
                                   "background: #555;")
        side.addWidget(self.verdict)
        side.addWidget(QtWidgets.QLabel("<b>Next:</b>"))
        self.hint = QtWidgets.QLabel("")
        self.hint.setWordWrap(True)
        self.hint.setMinimumHeight(40)
        side.addWidget(self.hint)
        self.missing = QtWidgets.QLabel("")
        self.missing.setWordWrap(True)
        self.missing.setStyleSheet("color: #8d4b00;")
        side.addWidget(self.missing)
        side.addStretch(1)
        self.progress = QtWidgets.QProgressBar()
        self.progress.setRange(0, 100)
        self.progress.setVisible(False)
        side.addWidget(self.progress)
        self.progress_label = QtWidgets.QLabel("")
        self.progress_label.setVisible(False)
        side.addWidget(self.progress_label)
        row = QtWidgets.QHBoxLayout()
        self.reset_button = QtWidgets.QPushButton("Start over")
        self.reset_button.clicked.connect(self.reset_clicked)
        row.addWidget(self.reset_button)
        self.calibrate_button = QtWidgets.QPushButton("Calibrate")
        self.calibrate_button.setEnabled(False)
        self.calibrate_button.setDefault(True)
        self.calibrate_button.clicked.connect(self.calibrate_clicked)
        row.addWidget(self.calibrate_button)
        side.addLayout(row)

    def show_update(self, u: LiveUpdate, required) -> None:
        v = u.verdict
        self.views.show_image(0, u.left)
        self.views.show_image(1, u.right)
        if v is not None:
            colour = _VERDICT_COLOURS.get(v.reason, _BAD)
            for i, d in enumerate((v.left, v.right)):
                outline = None
                if d.found:
                    try:
                        outline = outer_corners(d.corners, d.ids, u.board or self.board)
                    except ValueError:
                        outline = None
                self.views.show_corners(i, d.corners if d.found else None, colour, outline)
            self.views.show_target(0, v.target)
            self.verdict.setText(v.message)
            self.verdict.setStyleSheet("padding: 6px; border-radius: 4px; color: white; "
                                       f"background: {colour};")
        self.views.show_history(0, u.outlines)
        self.coverage.set_coverage(u.coverage_left, u.coverage_right, required)
        self.count.setText(f"Views: {u.n_views}")
        self.hint.setText(u.hint)
        self.missing.setText("" if u.ready else "Before calibrating: " + "; ".join(u.problems))
        self.calibrate_button.setEnabled(bool(u.ready) and not self.progress.isVisible())


class ResultsPage(QtWidgets.QWidget):
    save_clicked = QtCore.Signal()
    discard_clicked = QtCore.Signal()
    back_clicked = QtCore.Signal()
    drop_clicked = QtCore.Signal(str)
    epipolar_step = 32  # rows between the drawn epipolar lines

    def __init__(self, parent=None) -> None:
        super().__init__(parent)
        self.outcome: SolveOutcome | None = None
        self.selected: int | None = None
        lay = QtWidgets.QVBoxLayout(self)
        self.summary = QtWidgets.QLabel("")
        self.summary.setTextFormat(QtCore.Qt.TextFormat.RichText)
        self.summary.setWordWrap(True)
        lay.addWidget(self.summary)
        self.problems = QtWidgets.QLabel("")
        self.problems.setWordWrap(True)
        self.problems.setStyleSheet(f"color: {_BAD};")
        lay.addWidget(self.problems)
        split = QtWidgets.QSplitter(QtCore.Qt.Orientation.Horizontal)
        lay.addWidget(split, 1)
        left = QtWidgets.QWidget()
        ll = QtWidgets.QVBoxLayout(left)
        ll.setContentsMargins(0, 0, 0, 0)
        self.plot = pg.PlotWidget()
        self.plot.setBackground("w")
        self.plot.setLabel("left", "RMS reprojection error (px)")
        self.plot.setLabel("bottom", "view (click a bar to inspect it; dashed: stereo RMS)")
        self.plot.getAxis("left").enableAutoSIPrefix(False)
        self.plot.setMouseEnabled(False, False)
        self.plot.setMenuEnabled(False)
        self.plot.showGrid(y=True, alpha=0.3)
        self.bars = pg.BarGraphItem(x=[], height=[], width=0.8)
        self.plot.addItem(self.bars)
        self.rms_line = pg.InfiniteLine(angle=0, pen=pg.mkPen((0, 0, 0), style=QtCore.Qt.PenStyle.DashLine))
        self.plot.addItem(self.rms_line)
        self.plot.scene().sigMouseClicked.connect(self._plot_clicked)
        ll.addWidget(self.plot, 2)
        self.view_pane = _ImagePane(("selected view: left", "right"))
        ll.addWidget(self.view_pane, 2)
        row = QtWidgets.QHBoxLayout()
        self.view_label = QtWidgets.QLabel("Click a bar to see that view.")
        row.addWidget(self.view_label, 1)
        self.drop_button = QtWidgets.QPushButton("Drop this view and recalibrate")
        self.drop_button.setEnabled(False)
        self.drop_button.clicked.connect(self._drop)
        row.addWidget(self.drop_button)
        ll.addLayout(row)
        split.addWidget(left)
        right = QtWidgets.QWidget()
        rl = QtWidgets.QVBoxLayout(right)
        rl.setContentsMargins(0, 0, 0, 0)
        rl.addWidget(QtWidgets.QLabel("<b>Rectified pair</b> (live): matching points must lie on "
                                      "the same green line"))
        self.rectified = _ImagePane(("rectified left | right",))
        rl.addWidget(self.rectified, 3)
        self.depth = QtWidgets.QLabel("Depth check: show the board to both cameras.")
        self.depth.setWordWrap(True)
        f = self.depth.font()
        f.setPointSizeF(f.pointSizeF() * 1.15)
        self.depth.setFont(f)
        rl.addWidget(self.depth)
        split.addWidget(right)
        split.setSizes([520, 700])
        buttons = QtWidgets.QHBoxLayout()
        self.back_button = QtWidgets.QPushButton("Back to capture (add views)")
        self.back_button.clicked.connect(self.back_clicked)
        buttons.addWidget(self.back_button)
        self.discard_button = QtWidgets.QPushButton("Discard")
        self.discard_button.clicked.connect(self.discard_clicked)
        buttons.addWidget(self.discard_button)
        buttons.addStretch(1)
        self.force = QtWidgets.QCheckBox("Save despite the problems above")
        self.force.setVisible(False)
        self.force.toggled.connect(self._update_save)
        buttons.addWidget(self.force)
        self.saved = QtWidgets.QLabel("")
        buttons.addWidget(self.saved)
        self.save_button = QtWidgets.QPushButton("Save to the rig")
        self.save_button.setToolTip(str(rig_calibration_path()))
        self.save_button.clicked.connect(self.save_clicked)
        buttons.addWidget(self.save_button)
        lay.addLayout(buttons)

    # ------------------------------------------------------------------ content
    def set_outcome(self, outcome: SolveOutcome) -> None:
        self.outcome = outcome
        sol = outcome.solution
        cal = sol.calibration
        fl, fr = sol.left, sol.right
        dropped = f"; dropped {', '.join(sol.dropped)}" if sol.dropped else ""
        self.summary.setText(
            f"<span style='font-size:15pt'><b>Stereo RMS {sol.rms:.3f} px</b></span> over "
            f"{len(sol.view_names)} views{dropped} &nbsp;·&nbsp; left {fl.rms:.3f} px, right "
            f"{fr.rms:.3f} px &nbsp;·&nbsp; epipolar error after rectification "
            f"{sol.epipolar.rms:.3f} px RMS (max {sol.epipolar.max:.2f})<br>"
            f"left fx {fl.K[0, 0]:.1f}±{fl.std[0]:.1f} px ({hfov_deg(fl.K, cal.width):.0f}° wide), "
            f"right fx {fr.K[0, 0]:.1f}±{fr.std[0]:.1f} px &nbsp;·&nbsp; baseline "
            f"{cal.baseline * 1000:.1f} mm")
        if outcome.problems:
            self.problems.setText("This calibration is not trustworthy: " + "; ".join(outcome.problems))
        else:
            self.problems.setText("")
        self.force.setVisible(bool(outcome.problems))
        self.force.setChecked(False)
        self.saved.setText("")
        e = sol.view_rms
        n = len(e)
        brushes = [pg.mkBrush("#e53935" if i in sol.outliers else "#1e88e5") for i in range(n)]
        self.bars.setOpts(x=np.arange(n) + 1, height=e, width=0.8, brushes=brushes)
        self.rms_line.setValue(sol.rms)
        self.plot.setXRange(0.4, n + 0.6, padding=0)
        self.plot.setYRange(0, max(float(e.max()) * 1.1, 1e-3), padding=0)
        self.selected = None
        self.drop_button.setEnabled(False)
        self.view_label.setText("Click a bar to see that view (red bars are outliers).")
        self.view_pane.show_corners(0, None, "g")
        self.view_pane.show_corners(1, None, "g")
        self._update_save()
        if sol.outliers:
            self.select_view(int(sol.outliers[0]))

    def _update_save(self) -> None:
        ok = self.outcome is not None and (not self.outcome.problems or self.force.isChecked())
        self.save_button.setEnabled(ok)

    def bar_scene_pos(self, i: int) -> QtCore.QPointF:
        """Where bar ``i`` is in the plot's scene (used by tests to click it)."""
        e = self.outcome.solution.view_rms
        return self.plot.getPlotItem().vb.mapViewToScene(QtCore.QPointF(float(i + 1), float(e[i]) / 2))

    def _plot_clicked(self, ev) -> None:
        if self.outcome is None:
            return
        vb = self.plot.getPlotItem().vb
        pos = ev.scenePos()
        if not vb.sceneBoundingRect().contains(pos):
            return
        p = vb.mapSceneToView(pos)
        i = int(round(p.x())) - 1  # bar i is drawn at x = i + 1
        e = self.outcome.solution.view_rms
        if 0 <= i < len(e) and abs(p.x() - (i + 1)) <= 0.45 and p.y() >= 0:
            self.select_view(i)

    def select_view(self, i: int) -> None:
        sol = self.outcome.solution
        name = sol.view_names[i]
        cap = next((c for c in self.outcome.captured if c.view.name == name), None)
        self.selected = i
        el, er = sol.view_errors[i]
        flag = " (outlier)" if i in sol.outliers else ""
        self.view_label.setText(f"View {i + 1}: {name}{flag}: {el:.3f} px left, {er:.3f} px right")
        if cap is not None:
            self.view_pane.show_image(0, cap.left_image)
            self.view_pane.show_image(1, cap.right_image)
            colour = "#e53935" if i in sol.outliers else "#00c853"
            self.view_pane.show_corners(0, cap.view.left.corners, colour)
            self.view_pane.show_corners(1, cap.view.right.corners, colour)
        self.drop_button.setEnabled(len(sol.view_names) > 3)

    def _drop(self) -> None:
        if self.outcome is None or self.selected is None:
            return
        self.drop_button.setEnabled(False)
        self.drop_clicked.emit(self.outcome.solution.view_names[self.selected])

    def show_update(self, u: LiveUpdate) -> None:
        if u.rectified is not None:
            self.rectified.show_image(0, u.rectified)
            self.rectified.show_hlines(0, self.epipolar_step)
        if u.depth is not None:
            d = u.depth
            rel = d.difference / max(d.from_size, 1e-9)
            self.depth.setText(f"Depth check ({u.name}): board at <b>{d.from_size:.3f} m</b> from "
                               f"its size, <b>{d.from_stereo:.3f} m</b> from stereo "
                               f"({d.difference * 100:+.1f} cm, {rel:+.1%})")
        elif u.depth_note:
            self.depth.setText(f"Depth check: {u.depth_note}")


class CalibrationWizard(QtWidgets.QWidget):
    """Stereo rig calibration, from capture to a saved ``calib.yaml``.

    ``source_spec``: ``stereo:L,R``, ``sbs:N``, a stereo recording, or a folder of
    ``left*``/``right*`` images (held still for a few frames each); ``None`` lets the user type one.
    """

    saved = QtCore.Signal(str)  # path written

    def __init__(self, source_spec: str | None = None, parent: QtWidgets.QWidget | None = None, *,
                 board: BoardSpec | None = None, options: SessionOptions | None = None,
                 feed_factory=None, output_path: str | os.PathLike | None = None) -> None:
        super().__init__(parent)
        pg.setConfigOptions(imageAxisOrder="row-major")
        self.setWindowTitle("bodydesk: calibrate the stereo rig")
        self.options = options or SessionOptions()
        self._feed_factory = feed_factory
        self._output_path = Path(output_path) if output_path else None
        self.worker: CalibrationWorker | None = None
        self.outcome: SolveOutcome | None = None
        self._last_seq = -1
        self._saved_path: Path | None = None
        board = board or DEFAULT_BOARD

        lay = QtWidgets.QVBoxLayout(self)
        top = QtWidgets.QHBoxLayout()
        top.addWidget(QtWidgets.QLabel("Source:"))
        self.source_edit = QtWidgets.QLineEdit(source_spec or "")
        self.source_edit.setPlaceholderText("stereo:0,1, sbs:0, or a folder of left*/right* images")
        self.source_edit.returnPressed.connect(self.open_source)
        top.addWidget(self.source_edit, 2)
        self.open_button = QtWidgets.QPushButton("Open")
        self.open_button.clicked.connect(self.open_source)
        top.addWidget(self.open_button)
        top.addSpacing(16)
        top.addWidget(QtWidgets.QLabel("Board (inner corners):"))
        self.cols = QtWidgets.QSpinBox()
        self.cols.setRange(2, 40)
        self.cols.setValue(board.cols)
        self.rows = QtWidgets.QSpinBox()
        self.rows.setRange(2, 40)
        self.rows.setValue(board.rows)
        top.addWidget(self.cols)
        top.addWidget(QtWidgets.QLabel("x"))
        top.addWidget(self.rows)
        top.addWidget(QtWidgets.QLabel("square:"))
        self.square = QtWidgets.QDoubleSpinBox()
        self.square.setRange(1.0, 500.0)
        self.square.setDecimals(1)
        self.square.setSuffix(" mm")
        self.square.setValue(board.square * 1000.0)
        top.addWidget(self.square)
        self.kind = QtWidgets.QComboBox()
        self.kind.addItem("chessboard")
        for d in CHARUCO_DICTS:
            self.kind.addItem(f"ChArUco {d}")
        if board.charuco:
            self.kind.setCurrentText(f"ChArUco {board.charuco}")
        top.addWidget(self.kind)
        for w in (self.cols, self.rows, self.square):
            w.editingFinished.connect(self._board_changed)
        self.kind.currentIndexChanged.connect(self._board_changed)
        lay.addLayout(top)
        self.status = QtWidgets.QLabel("")
        self.status.setWordWrap(True)
        lay.addWidget(self.status)

        self.stack = QtWidgets.QStackedWidget()
        self.capture = CapturePage()
        self.capture.board = board
        self.results = ResultsPage()
        self.stack.addWidget(self.capture)
        self.stack.addWidget(self.results)
        lay.addWidget(self.stack, 1)
        self._board = board

        self.capture.calibrate_clicked.connect(self.calibrate)
        self.capture.reset_clicked.connect(self._reset)
        self.results.save_clicked.connect(self.save)
        self.results.discard_clicked.connect(self.discard)
        self.results.back_clicked.connect(self._back)
        self.results.drop_clicked.connect(self._drop)

        self._timer = QtCore.QTimer(self)
        self._timer.setInterval(33)
        self._timer.timeout.connect(self._repaint)
        self._timer.start()
        self.resize(1280, 760)
        self._owner = parent.window() if parent is not None else None
        if self._owner is not None:  # opened from the main window: close (and stop) with it
            self._owner.installEventFilter(self)
        if source_spec:
            self.open_source()

    # ------------------------------------------------------------------ board / source
    def board(self) -> BoardSpec:
        kind = self.kind.currentText()
        charuco = kind.split(" ", 1)[1] if kind.startswith("ChArUco") else None
        return BoardSpec(self.cols.value(), self.rows.value(), self.square.value() / 1000.0, charuco)

    def _board_changed(self) -> None:
        try:
            b = self.board()
        except BodydeskError as exc:
            self._set_status(exc.message, error=True)
            return
        if b == self._board:
            return
        self._board = b
        self.capture.board = b
        if self.worker is not None:
            self.worker.set_board(b)
        self.stack.setCurrentWidget(self.capture)
        self._set_status(f"Board: {b.label}. Captured views were cleared.")

    def open_source(self) -> None:
        spec = self.source_edit.text().strip()
        if not spec:
            self._set_status("Type a source: stereo:0,1 (two cameras), sbs:0 (side-by-side camera) "
                             "or a folder of left*/right* images.", error=True)
            return
        try:
            board = self.board()
        except BodydeskError as exc:
            self._set_status(exc.message, error=True)
            return
        self._board = board
        self.capture.board = board
        self.shutdown()
        self.stack.setCurrentWidget(self.capture)
        self.worker = CalibrationWorker(spec, board, self.options, feed_factory=self._feed_factory,
                                        parent=self)
        self.worker.progress.connect(self._progress)
        self.worker.solved.connect(self._solved)
        self.worker.faulted.connect(self._faulted)
        self.worker.opened.connect(lambda d: self._set_status(f"Source: {d}. Board: {board.label}."))
        self._set_status(f"Opening {spec}...")
        self._last_seq = -1
        self.worker.start()

    def _set_status(self, text: str, error: bool = False) -> None:
        self.status.setText(text)
        self.status.setStyleSheet(f"color: {_BAD};" if error else "color: #444;")

    def _faulted(self, message: str) -> None:
        self.capture.progress.setVisible(False)
        self.capture.progress_label.setVisible(False)
        self._set_status(message, error=True)

    # ------------------------------------------------------------------ flow
    def calibrate(self) -> None:
        if self.worker is None:
            return
        self.capture.calibrate_button.setEnabled(False)
        self.capture.progress.setValue(0)
        self.capture.progress.setVisible(True)
        self.capture.progress_label.setText("Calibrating...")
        self.capture.progress_label.setVisible(True)
        self.worker.calibrate()

    def _progress(self, fraction: float, message: str) -> None:
        self.capture.progress.setValue(int(round(100 * fraction)))
        self.capture.progress_label.setText(message)

    def _solved(self, outcome: SolveOutcome) -> None:
        self.outcome = outcome
        self.capture.progress.setVisible(False)
        self.capture.progress_label.setVisible(False)
        self.results.set_outcome(outcome)
        self.stack.setCurrentWidget(self.results)

    def _drop(self, name: str) -> None:
        if self.worker is not None:
            self._set_status(f"Dropped {name}; calibrating again...")
            self.worker.drop(name)

    def _back(self) -> None:
        self.stack.setCurrentWidget(self.capture)
        if self.worker is not None:
            self.worker.back_to_capture()

    def _reset(self) -> None:
        if self.worker is not None:
            self.worker.reset()
        self.outcome = None

    def discard(self) -> None:
        """Throw the calibration and the captured views away; start capturing again."""
        self._reset()
        self.stack.setCurrentWidget(self.capture)
        if self._saved_path is None:
            self._set_status("Calibration discarded; nothing was saved.")
        else:
            self._set_status(f"Views discarded; the calibration saved earlier stays in {self._saved_path}.")

    def output_path(self) -> Path:
        return self._output_path or rig_calibration_path()

    def save(self) -> Path | None:
        """Write the calibration to the rig's config (the stereo source uses it from then on)."""
        if self.outcome is None:
            return None
        path = self.output_path()
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            cal = self.outcome.solution.calibration
            if self.outcome.problems:
                from dataclasses import replace

                cal = replace(cal, meta={**cal.meta, "forced": "; ".join(self.outcome.problems)})
            cal.save(path)
        except (OSError, BodydeskError) as exc:
            self._set_status(f"{path}: could not save the calibration ({exc})", error=True)
            return None
        self._saved_path = path
        self.results.saved.setText(f"Saved to {path}")
        self._set_status(f"Saved the rig calibration to {path}; the stereo source uses it from now on.")
        self.saved.emit(str(path))
        return path

    # ------------------------------------------------------------------ painting
    def _repaint(self) -> None:
        if self.worker is None:
            return
        u = self.worker.latest()
        if u is None or u.seq == self._last_seq:
            return
        self._last_seq = u.seq
        if u.verdict is not None:
            self.capture.show_update(u, self.options.accept.coverage.required)
        else:
            self.results.show_update(u)

    def shutdown(self) -> None:
        """Stop the worker thread (called on close)."""
        if self.worker is not None:
            self.worker.stop()
            self.worker.deleteLater()
            self.worker = None

    def eventFilter(self, obj: QtCore.QObject, event: QtCore.QEvent) -> bool:  # noqa: N802
        if self._owner is not None and obj is self._owner \
                and event.type() == QtCore.QEvent.Type.Close:
            self.close()
        return False

    def closeEvent(self, event: QtGui.QCloseEvent) -> None:  # noqa: N802 - Qt API
        if self._owner is not None:
            self._owner.removeEventFilter(self)
            self._owner = None
        self.shutdown()
        self._timer.stop()
        super().closeEvent(event)
