"""How good one view is: sharpness, tilt, motion (pure functions on images and corners)."""

from __future__ import annotations

import numpy as np

from .board import BoardSpec
from .coverage import outer_corners


def edge_width(gray: np.ndarray, corners: np.ndarray, percentile: float = 99.0) -> float:
    """Width in pixels of the board's black/white edges: the intensity step divided by the
    steepest gradient, inside the board's bounding box.

    A sharp edge is about 1 to 1.5 px wide whatever the contrast; motion or focus blur widens
    it (a Gaussian blur of sigma s gives about 2.5 s). Independent of the board's kind.
    """
    import cv2

    h, w = gray.shape[:2]
    if len(corners) < 2:
        return float("inf")
    x0, y0 = np.floor(corners.min(axis=0)).astype(int)
    x1, y1 = np.ceil(corners.max(axis=0)).astype(int) + 1
    x0, y0, x1, y1 = max(x0, 0), max(y0, 0), min(x1, w), min(y1, h)
    if x1 - x0 < 4 or y1 - y0 < 4:
        return float("inf")
    roi = gray[y0:y1, x0:x1].astype(np.float32)
    gx = cv2.Sobel(roi, cv2.CV_32F, 1, 0, ksize=3) / 8.0
    gy = cv2.Sobel(roi, cv2.CV_32F, 0, 1, ksize=3) / 8.0
    grad = np.sqrt(gx * gx + gy * gy)[1:-1, 1:-1]
    lo, hi = np.percentile(roi, [5.0, 95.0])
    steep = float(np.percentile(grad, percentile))
    if steep <= 1e-6:
        return float("inf")
    return float((hi - lo) / steep)


def tilt_deg(corners: np.ndarray, ids: np.ndarray, board: BoardSpec, K: np.ndarray,
             D: np.ndarray | None = None) -> float:
    """Angle in degrees between the board's normal and the camera's optical axis (0 = facing
    the camera), from a PnP pose with intrinsics ``K`` (a rough guess is enough)."""
    import cv2

    obj = board.object_points()[ids].astype(np.float64)
    ok, rvec, _ = cv2.solvePnP(obj, corners.astype(np.float64), np.asarray(K, dtype=np.float64),
                               None if D is None else np.asarray(D, dtype=np.float64),
                               flags=cv2.SOLVEPNP_IPPE)
    if not ok:
        return float("nan")
    Rm, _ = cv2.Rodrigues(rvec)
    nz = abs(float(Rm[2, 2]))
    return float(np.degrees(np.arccos(np.clip(nz, 0.0, 1.0))))


def motion_px(prev_corners: np.ndarray | None, prev_ids: np.ndarray | None,
              corners: np.ndarray, ids: np.ndarray) -> float:
    """Largest displacement in pixels of a corner seen in both frames (inf if none shared)."""
    if prev_corners is None or prev_ids is None or len(prev_ids) == 0 or len(ids) == 0:
        return float("inf")
    _, ia, ib = np.intersect1d(prev_ids, ids, assume_unique=True, return_indices=True)
    if len(ia) == 0:
        return float("inf")
    return float(np.max(np.linalg.norm(prev_corners[ia] - corners[ib], axis=1)))


def outline_polygon(corners: np.ndarray, ids: np.ndarray, board: BoardSpec) -> np.ndarray:
    """(4, 2) outline of the board's inner corners in the image (for drawing)."""
    return outer_corners(corners, ids, board)
