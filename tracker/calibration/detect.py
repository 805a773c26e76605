"""Find the board in an image and refine its corners to sub-pixel accuracy."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .board import BoardSpec


@dataclass(frozen=True)
class DetectOptions:
    """How boards are searched and refined.

    ``search_width``: images wider than this are searched downscaled (fast), the corners are
    then refined at full resolution. ``subpix_max_half_window``: the half-size of the
    ``cornerSubPix`` window is a third of the smallest corner spacing, capped by this (by
    ``charuco_max_half_window`` on ChArUco boards: measured on rendered boards, 3 px gives
    0.11 px RMS, 8 px 0.27 px, while chessboards keep improving up to 8 px).
    ``edge_margin_px``: a board with a corner closer than this to the image edge is *partial*
    (part of it may be cut off, so the outer corners are unreliable).
    """

    search_width: int = 1024
    fast_check: bool = False  # True: quicker rejection of board-less frames, but misses some boards
    subpix_min_half_window: int = 2
    subpix_max_half_window: int = 8
    charuco_max_half_window: int = 3  # a larger window reaches the markers and drifts
    subpix_iterations: int = 40
    subpix_epsilon: float = 1e-3
    edge_margin_px: float = 8.0  # ROS camera_calibration uses 8 px too
    charuco_min_corners: int = 6

    def __post_init__(self) -> None:
        if self.search_width < 160:
            raise ValueError("search_width must be at least 160 px")
        if not (1 <= self.subpix_min_half_window <= self.subpix_max_half_window):
            raise ValueError("need 1 <= subpix_min_half_window <= subpix_max_half_window")
        if self.charuco_max_half_window < self.subpix_min_half_window:
            raise ValueError("charuco_max_half_window must be >= subpix_min_half_window")
        if self.subpix_iterations < 1 or self.subpix_epsilon <= 0:
            raise ValueError("subpix_iterations >= 1 and subpix_epsilon > 0 are required")
        if self.edge_margin_px < 0 or self.charuco_min_corners < 4:
            raise ValueError("edge_margin_px >= 0 and charuco_min_corners >= 4 are required")


@dataclass(frozen=True)
class Detection:
    """The board's corners found in one image.

    ``corners`` (N, 2) float64 pixels, ``ids`` (N,) indices into ``BoardSpec.object_points()``.
    ``complete``: every corner of the board was found; ``touches_edge``: a corner lies within
    the edge margin. ``size`` is the image's (width, height).
    """

    corners: np.ndarray
    ids: np.ndarray
    complete: bool
    touches_edge: bool
    size: tuple[int, int]

    def __post_init__(self) -> None:
        self.corners.flags.writeable = False
        self.ids.flags.writeable = False

    @property
    def found(self) -> bool:
        return len(self.ids) >= 4

    @staticmethod
    def none(size: tuple[int, int]) -> "Detection":
        return Detection(np.zeros((0, 2)), np.zeros(0, dtype=np.int32), False, False, size)


def to_gray(image: np.ndarray) -> np.ndarray:
    """uint8 grey from a grey, BGR or BGRA image."""
    import cv2

    img = np.asarray(image)
    if img.ndim == 2:
        gray = img
    elif img.ndim == 3 and img.shape[2] == 3:
        gray = cv2.cvtColor(img, cv2.COLOR_BGR2GRAY)
    elif img.ndim == 3 and img.shape[2] == 4:
        gray = cv2.cvtColor(img, cv2.COLOR_BGRA2GRAY)
    elif img.ndim == 3 and img.shape[2] == 1:
        gray = img[:, :, 0]
    else:
        raise ValueError(f"expected a grey or colour image, got shape {img.shape}")
    if gray.dtype != np.uint8:
        gray = cv2.normalize(gray, None, 0, 255, cv2.NORM_MINMAX).astype(np.uint8)
    return np.ascontiguousarray(gray)


def min_spacing(corners: np.ndarray, ids: np.ndarray, board: BoardSpec) -> float:
    """Smallest image distance between two corners that are neighbours on the board."""
    if len(ids) < 2:
        return 0.0
    pos = np.full((board.n_corners, 2), np.nan)
    pos[ids] = corners
    grid = pos.reshape(board.rows, board.cols, 2)
    dx = np.linalg.norm(np.diff(grid, axis=1), axis=2)
    dy = np.linalg.norm(np.diff(grid, axis=0), axis=2)
    d = np.concatenate([dx.ravel(), dy.ravel()])
    d = d[np.isfinite(d)]
    return float(d.min()) if d.size else 0.0


def refine(gray: np.ndarray, corners: np.ndarray, ids: np.ndarray, board: BoardSpec,
           options: DetectOptions) -> np.ndarray:
    """``cornerSubPix`` with a window sized to the corner spacing (a too-large window slides
    onto the neighbouring corner; a too-small one is noisy)."""
    import cv2

    spacing = min_spacing(corners, ids, board)
    cap = options.charuco_max_half_window if board.charuco else options.subpix_max_half_window
    half = int(np.clip(np.floor(spacing / 3.0), options.subpix_min_half_window, cap))
    crit = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, options.subpix_iterations,
            options.subpix_epsilon)
    pts = np.ascontiguousarray(corners, dtype=np.float32).reshape(-1, 1, 2)
    cv2.cornerSubPix(gray, pts, (half, half), (-1, -1), crit)
    return pts.reshape(-1, 2).astype(np.float64)


def _touches_edge(corners: np.ndarray, size: tuple[int, int], margin: float) -> bool:
    if len(corners) == 0:
        return False
    w, h = size
    return bool(np.any((corners[:, 0] < margin) | (corners[:, 1] < margin)
                       | (corners[:, 0] > w - 1 - margin) | (corners[:, 1] > h - 1 - margin)))


def _chessboard(gray: np.ndarray, board: BoardSpec, options: DetectOptions):
    import cv2

    h, w = gray.shape
    scale = min(1.0, options.search_width / float(w))
    small = gray if scale == 1.0 else cv2.resize(gray, (int(round(w * scale)), int(round(h * scale))),
                                                 interpolation=cv2.INTER_AREA)
    flags = cv2.CALIB_CB_ADAPTIVE_THRESH | cv2.CALIB_CB_NORMALIZE_IMAGE
    if options.fast_check:
        flags |= cv2.CALIB_CB_FAST_CHECK
    ok, pts = cv2.findChessboardCorners(small, board.pattern_size, flags=flags)
    if not ok or pts is None:
        return None, None
    pts = pts.reshape(-1, 2).astype(np.float64) / scale
    # findChessboardCorners may return the grid starting from either end; make corner 0 the
    # one nearest the image's top-left so that ids are stable across views (the board is not
    # symmetric because cols != rows, so only a 180 degree flip is possible).
    if pts[0, 0] + pts[0, 1] > pts[-1, 0] + pts[-1, 1]:
        pts = pts[::-1].copy()
    return pts, np.arange(board.n_corners, dtype=np.int32)


def _charuco(gray: np.ndarray, board: BoardSpec, options: DetectOptions):
    import cv2

    detector = cv2.aruco.CharucoDetector(board.cv_charuco())
    corners, ids, _, _ = detector.detectBoard(gray)
    if ids is None or len(ids) < options.charuco_min_corners:
        return None, None
    return corners.reshape(-1, 2).astype(np.float64), ids.ravel().astype(np.int32)


def detect(image: np.ndarray, board: BoardSpec, options: DetectOptions = DetectOptions()) -> Detection:
    """Find ``board`` in ``image`` (grey or BGR) and refine the corners to sub-pixel accuracy."""
    gray = to_gray(image)
    size = (int(gray.shape[1]), int(gray.shape[0]))
    pts, ids = (_charuco if board.charuco else _chessboard)(gray, board, options)
    if pts is None:
        return Detection.none(size)
    pts = refine(gray, pts, ids, board, options)
    order = np.argsort(ids, kind="stable")
    pts, ids = pts[order], ids[order]
    return Detection(corners=pts, ids=ids, complete=len(ids) == board.n_corners,
                     touches_edge=_touches_edge(pts, size, options.edge_margin_px), size=size)


def common(left: Detection, right: Detection) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Corner ids seen in both images and their pixels: (ids, left (N,2), right (N,2))."""
    ids, il, ir = np.intersect1d(left.ids, right.ids, assume_unique=True, return_indices=True)
    return ids, left.corners[il], right.corners[ir]
