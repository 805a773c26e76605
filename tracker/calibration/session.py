"""A calibration session: the state the interactive wizard drives, one stereo frame at a time.

``CalibrationSession.add_view(left, right)`` detects the board in both images and returns a
:class:`Verdict`: whether the view was captured, the reason if not (no board, seen by one
camera only, partial, moving, blurred, too sharp an angle, near-duplicate), the coverage so far
and a hint of where to move or tilt the board next. A view is captured automatically when the
board has been held still for a few frames, is sharp, is not tilted too far and adds coverage.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum

import numpy as np

from ..calib import Calibration
from .board import BoardSpec
from .coverage import (Advice, Coverage, CoverageOptions, advice, coverage, param_distance,
                       view_parameters)
from .detect import Detection, DetectOptions, detect, to_gray
from .quality import edge_width, motion_px, tilt_deg
from .solve import (AcceptOptions, Progress, SolveOptions, StereoSolution, StereoView,
                    check_solution, solve)


class Reason(str, Enum):
    CAPTURED = "captured"
    NO_BOARD = "no board"
    ONE_CAMERA = "one camera only"
    PARTIAL = "partial"
    MOVING = "moving"
    BLURRED = "blurred"
    SHARP_ANGLE = "sharp angle"
    DUPLICATE = "near-duplicate"
    FULL = "enough views"


@dataclass(frozen=True)
class SessionOptions:
    """Thresholds of the automatic capture.

    ``still_px``/``still_frames``: the board counts as held still once no corner moved more than
    ``still_px`` between each of ``still_frames`` consecutive frame pairs. ``max_edge_width_px``:
    sharper than this (see :func:`~tracker.calibration.quality.edge_width`: the real XIMEA
    views measure 2.1 to 3.2 px, a Gaussian blur of sigma 2 px gives about 5 px).
    ``max_tilt_deg``: steeper views give badly localised corners (OpenCV's
    interactive calibration rejects them too); the tilt is measured with a provisional pinhole
    of ``guess_hfov_deg`` until the camera is calibrated. ``min_novelty``: ROS's L1 distance in
    (X, Y, size, skew) below which a view is a near-duplicate of one already captured.
    ``min_corner_fraction``: ChArUco views with fewer corners than this fraction are partial.
    """

    detect: DetectOptions = DetectOptions()
    accept: AcceptOptions = AcceptOptions()
    solve: SolveOptions = SolveOptions()
    still_px: float = 1.5
    still_frames: int = 2
    max_edge_width_px: float = 4.0
    max_tilt_deg: float = 60.0
    guess_hfov_deg: float = 60.0
    min_novelty: float = 0.2
    min_corner_fraction: float = 0.6
    max_views: int = 80

    def __post_init__(self) -> None:
        if self.still_px <= 0 or self.still_frames < 0:
            raise ValueError("still_px must be positive and still_frames >= 0")
        if self.max_edge_width_px <= 0 or not (0 < self.max_tilt_deg < 90):
            raise ValueError("max_edge_width_px > 0 and 0 < max_tilt_deg < 90 are required")
        if not (0 < self.guess_hfov_deg < 180) or self.min_novelty < 0:
            raise ValueError("0 < guess_hfov_deg < 180 and min_novelty >= 0 are required")
        if not (0 < self.min_corner_fraction <= 1) or self.max_views < self.accept.min_views:
            raise ValueError("0 < min_corner_fraction <= 1 and max_views >= accept.min_views")

    @property
    def coverage(self) -> CoverageOptions:
        return self.accept.coverage


@dataclass(frozen=True)
class Captured:
    """A captured view with its (grey, read-only) images and coverage parameters."""

    view: StereoView
    left_image: np.ndarray
    right_image: np.ndarray
    params_left: np.ndarray
    params_right: np.ndarray


@dataclass(frozen=True)
class Verdict:
    """What happened to one stereo frame."""

    reason: Reason
    message: str
    left: Detection
    right: Detection
    coverage: Coverage
    hint: str
    n_views: int
    ready: bool
    edge_width: float = float("nan")
    tilt_deg: float = float("nan")
    index: int | None = None  # of the captured view
    target: tuple[float, float, float, float] | None = None  # where to put the board next


    @property
    def accepted(self) -> bool:
        return self.reason is Reason.CAPTURED


@dataclass
class _Track:
    left: Detection | None = None
    right: Detection | None = None
    still: int = 0


class CalibrationSession:
    """Owns the captured views of one calibration; not thread-safe (one owner thread)."""

    def __init__(self, board: BoardSpec, options: SessionOptions = SessionOptions()) -> None:
        self.board = board
        self.options = options
        self.captured: list[Captured] = []
        self.solution: StereoSolution | None = None
        self._track = _Track()
        self._counter = 0

    # ------------------------------------------------------------------ state
    @property
    def n_views(self) -> int:
        return len(self.captured)

    def coverage(self) -> tuple[Coverage, Coverage]:
        o = self.options.coverage
        pl = np.array([c.params_left for c in self.captured]).reshape(-1, 4)
        pr = np.array([c.params_right for c in self.captured]).reshape(-1, 4)
        return coverage(pl, o), coverage(pr, o)

    def problems(self) -> list[str]:
        """What stops a calibration now (views and coverage); empty = Calibrate may be pressed."""
        from .solve import check_views

        cl, cr = self.coverage()
        return check_views(self.n_views, cl, self.options.accept, cr)

    @property
    def ready(self) -> bool:
        return not self.problems()

    def advice(self) -> Advice:
        """What to do next, judged on the camera with the poorer coverage."""
        cl, cr = self.coverage()
        worse = cl if np.sum(cl.progress) <= np.sum(cr.progress) else cr
        a = advice(worse, self.options.coverage)
        if worse.enough and self.n_views < self.options.accept.min_views:
            a = Advice(f"{self.options.accept.min_views - self.n_views} more view(s) needed: "
                       "keep moving and tilting the board.", a.region)
        return a

    def hint(self) -> str:
        return self.advice().text

    # ------------------------------------------------------------------ frames
    def add_view(self, left: np.ndarray, right: np.ndarray, name: str | None = None) -> Verdict:
        """Detect the board in a stereo frame; capture it when it is a good new view."""
        gl, gr = to_gray(left), to_gray(right)
        dl, dr = self.detect_pair(gl, gr)
        return self.judge(gl, gr, dl, dr, name)

    def detect_pair(self, left_gray: np.ndarray, right_gray: np.ndarray) -> tuple[Detection, Detection]:
        """The board in both (grey) images; reusable for repeated frames (see :meth:`judge`)."""
        o = self.options.detect
        return detect(left_gray, self.board, o), detect(right_gray, self.board, o)

    def judge(self, gl: np.ndarray, gr: np.ndarray, dl: Detection, dr: Detection,
              name: str | None = None) -> Verdict:
        """The capture decision for a frame whose board detections are already known."""
        o = self.options
        tr = self._track
        moved = max(motion_px(tr.left.corners if tr.left else None, tr.left.ids if tr.left else None,
                              dl.corners, dl.ids),
                    motion_px(tr.right.corners if tr.right else None,
                              tr.right.ids if tr.right else None, dr.corners, dr.ids))
        tr.still = tr.still + 1 if (dl.found and dr.found and moved <= o.still_px) else 0
        tr.left, tr.right = dl, dr

        def verdict(reason: Reason, message: str, **kw) -> Verdict:
            cl, _ = self.coverage()
            a = self.advice()
            return Verdict(reason=reason, message=message, left=dl, right=dr, coverage=cl,
                           hint=a.text, n_views=self.n_views, ready=self.ready, target=a.region,
                           **kw)

        if not dl.found and not dr.found:
            return verdict(Reason.NO_BOARD, "No board found: show the whole board to both cameras.")
        if not (dl.found and dr.found):
            side = "left" if not dl.found else "right"
            return verdict(Reason.ONE_CAMERA, f"The {side} camera does not see the whole board.")
        need = math.ceil(o.min_corner_fraction * self.board.n_corners)
        for side, d in (("left", dl), ("right", dr)):
            if d.touches_edge or len(d.ids) < need:
                what = "touches the image edge" if d.touches_edge else \
                    f"shows only {len(d.ids)} of {self.board.n_corners} corners"
                return verdict(Reason.PARTIAL, f"Partial view: the board {what} in the {side} "
                                               "image; move it inwards.")
        if self.n_views >= o.max_views:
            return verdict(Reason.FULL, f"{o.max_views} views captured: press Calibrate.")
        if tr.still < o.still_frames:
            return verdict(Reason.MOVING, "Hold the board still...")
        ew = max(edge_width(gl, dl.corners), edge_width(gr, dr.corners))
        if ew > o.max_edge_width_px:
            return verdict(Reason.BLURRED, f"Blurred (edges {ew:.1f} px wide, at most "
                                           f"{o.max_edge_width_px:.1f}): hold still or add light.",
                           edge_width=ew)
        tilt = max(self._tilt(dl, 0), self._tilt(dr, 1))
        if tilt > o.max_tilt_deg:
            return verdict(Reason.SHARP_ANGLE, f"Tilted too far ({tilt:.0f} degrees, at most "
                                               f"{o.max_tilt_deg:.0f}): turn the board back a little.",
                           edge_width=ew, tilt_deg=tilt)
        pl = view_parameters(dl.corners, dl.ids, self.board, dl.size)
        pr = view_parameters(dr.corners, dr.ids, self.board, dr.size)
        if self.captured:
            dbl = np.array([c.params_left for c in self.captured])
            dbr = np.array([c.params_right for c in self.captured])
            d = np.maximum(param_distance(pl, dbl), param_distance(pr, dbr))
            k = int(np.argmin(d))
            if d[k] <= o.min_novelty:
                return verdict(Reason.DUPLICATE, f"Near-duplicate of view {k + 1}: "
                                                 "move or tilt the board somewhere new.",
                               edge_width=ew, tilt_deg=tilt)
        self._counter += 1
        vname = name or f"view{self._counter:03d}"
        self.captured.append(Captured(StereoView(vname, dl, dr), _ro(gl), _ro(gr), pl, pr))
        self.solution = None
        return verdict(Reason.CAPTURED, f"Captured view {self.n_views}.", edge_width=ew,
                       tilt_deg=tilt, index=self.n_views - 1)

    def _tilt(self, d: Detection, camera: int) -> float:
        K = None
        if self.solution is not None:
            cal = self.solution.calibration
            K, D = (cal.K, cal.D) if camera == 0 else (cal.K2, cal.D2)
        if K is None:
            K = Calibration.from_fov("mono", d.size[0], d.size[1], self.options.guess_hfov_deg).K
            D = None
        return tilt_deg(d.corners, d.ids, self.board, K, D)

    def drop(self, index: int) -> Captured:
        """Remove a captured view (e.g. an outlier the user clicked)."""
        c = self.captured.pop(index)
        self.solution = None
        return c

    def index_of(self, name: str) -> int:
        for i, c in enumerate(self.captured):
            if c.view.name == name:
                return i
        raise KeyError(name)

    def reset(self) -> None:
        self.captured.clear()
        self.solution = None
        self._track = _Track()

    # ------------------------------------------------------------------ solve
    def calibrate(self, progress: Progress | None = None) -> StereoSolution:
        """Solve with every captured view; the result is kept in :attr:`solution`."""
        self.solution = solve([c.view for c in self.captured], self.board, self.options.solve,
                              self.options.coverage, progress)
        return self.solution

    def solution_problems(self) -> list[str]:
        if self.solution is None:
            return ["not calibrated yet"]
        return check_solution(self.solution, self.options.accept)


def _ro(a: np.ndarray) -> np.ndarray:
    a = np.array(a, copy=True)
    a.flags.writeable = False
    return a


__all__ = ["CalibrationSession", "SessionOptions", "Verdict", "Reason", "Captured"]
