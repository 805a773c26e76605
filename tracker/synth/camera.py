"""The studio's virtual cameras: an ideal pinhole canvas rendered first, then distorted.

A :class:`VirtualCamera` has the raw image's intrinsics ``K`` and OpenCV distortion ``D``
(k1, k2, p1, p2, k3). The scene is ray-cast into an *ideal* (distortion-free) canvas with the same
focal lengths and a principal point shifted so that the canvas covers every raw pixel's
undistorted direction; :meth:`VirtualCamera.to_raw` then resamples it with ``cv2.remap`` so raw
images really are distorted. With ``D = 0`` the canvas is the raw image and no resampling happens.
"""

from __future__ import annotations

import math

import cv2
import numpy as np


def distort_normalised(xn: np.ndarray, yn: np.ndarray, D: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """OpenCV's radial-tangential model on normalised coordinates (same as cv2.projectPoints)."""
    k1, k2, p1, p2, k3 = (float(x) for x in np.asarray(D, dtype=np.float64).ravel()[:5])
    r2 = xn * xn + yn * yn
    radial = 1 + k1 * r2 + k2 * r2 * r2 + k3 * r2 * r2 * r2
    xd = xn * radial + 2 * p1 * xn * yn + p2 * (r2 + 2 * xn * xn)
    yd = yn * radial + p1 * (r2 + 2 * yn * yn) + 2 * p2 * xn * yn
    return xd, yd


class VirtualCamera:
    """Intrinsics of one raw camera plus the ideal canvas it is rendered through."""

    def __init__(self, K: np.ndarray, D: np.ndarray, width: int, height: int) -> None:
        self.K = np.asarray(K, dtype=np.float64)
        self.D = np.asarray(D, dtype=np.float64).ravel()
        self.width, self.height = int(width), int(height)
        self.fx, self.fy = float(self.K[0, 0]), float(self.K[1, 1])
        self.distorted = bool(np.any(self.D != 0))
        if not self.distorted:
            self.ccx, self.ccy = float(self.K[0, 2]), float(self.K[1, 2])
            self.cw, self.ch = self.width, self.height
            self.map_x = self.map_y = None
        else:
            uu, vv = np.meshgrid(np.arange(self.width, dtype=np.float64),
                                 np.arange(self.height, dtype=np.float64))
            pts = np.stack([uu.ravel(), vv.ravel()], axis=1).reshape(-1, 1, 2)
            und = cv2.undistortPointsIter(pts, self.K, self.D, None, None,
                                          (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 40, 1e-9))
            und = und.reshape(self.height, self.width, 2)
            ix = und[..., 0] * self.fx
            iy = und[..., 1] * self.fy
            x0, x1 = math.floor(ix.min()) - 2, math.ceil(ix.max()) + 2
            y0, y1 = math.floor(iy.min()) - 2, math.ceil(iy.max()) + 2
            self.ccx, self.ccy = float(-x0), float(-y0)
            self.cw, self.ch = int(x1 - x0 + 1), int(y1 - y0 + 1)
            self.map_x = (ix + self.ccx).astype(np.float32)
            self.map_y = (iy + self.ccy).astype(np.float32)
        self.xn = ((np.arange(self.cw) - self.ccx) / self.fx).astype(np.float32)
        self.yn = ((np.arange(self.ch) - self.ccy) / self.fy).astype(np.float32)

    # ------------------------------------------------------------------ conversions
    def to_raw(self, canvas: np.ndarray, interpolation: int = cv2.INTER_LINEAR) -> np.ndarray:
        """Resample an ideal canvas image into the raw (distorted) image."""
        if self.map_x is None:
            return canvas
        return cv2.remap(canvas, self.map_x, self.map_y, interpolation,
                         borderMode=cv2.BORDER_REPLICATE)

    def project(self, xyz: np.ndarray) -> np.ndarray:
        """(N,3) camera-frame points -> (N,2) raw pixels (distortion applied)."""
        xyz = np.atleast_2d(np.asarray(xyz, dtype=np.float64))
        xn = xyz[:, 0] / xyz[:, 2]
        yn = xyz[:, 1] / xyz[:, 2]
        return self.normalised_to_raw(xn, yn)

    def normalised_to_raw(self, xn: np.ndarray, yn: np.ndarray) -> np.ndarray:
        if self.distorted:
            xn, yn = distort_normalised(xn, yn, self.D)
        return np.stack([xn * self.fx + self.K[0, 2], yn * self.fy + self.K[1, 2]], axis=1)

    def canvas_to_raw(self, u: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Ideal-canvas pixel coordinates -> raw pixels."""
        return self.normalised_to_raw((np.asarray(u, dtype=np.float64) - self.ccx) / self.fx,
                                      (np.asarray(v, dtype=np.float64) - self.ccy) / self.fy)
