"""RGB-D depth pass-through: uint16 units * ``depth_scale`` -> metres, 0 -> NaN."""

from __future__ import annotations

import time
from dataclasses import dataclass
from functools import lru_cache

import cv2
import numpy as np

from ..calib import Calibration
from ..errors import ConfigError
from ..types import Frame
from .stereo import DepthResult


@dataclass(frozen=True)
class RGBDOptions:
    """Depths outside ``[min_depth_m, max_depth_m]`` become NaN (sensor garbage)."""

    min_depth_m: float = 0.0
    max_depth_m: float = float("inf")

    def __post_init__(self) -> None:
        if not (0.0 <= self.min_depth_m < self.max_depth_m):
            raise ConfigError(f"rgbd options: need 0 <= min_depth_m < max_depth_m, got "
                              f"{self.min_depth_m}, {self.max_depth_m}")


def depth_units_to_m(depth: np.ndarray, depth_scale: float, min_depth_m: float = 0.0,
                     max_depth_m: float = float("inf")) -> np.ndarray:
    """uint16 depth in units of ``depth_scale`` -> float32 metres; 0 and out-of-range -> NaN."""
    if (not (min_depth_m > 0 or np.isfinite(max_depth_m)) and depth.ndim == 2
            and depth.dtype == np.uint16 and depth.flags.c_contiguous):
        # the frame's usual case (no range limits): the same float32 products, the holes set
        # with OpenCV's masked copy (numpy's boolean-masked copy is ~10x slower; measured
        # 0.25 -> 0.15 ms CPU at 640x480, identical for all 65536 values)
        z = depth.astype(np.float32)
        z *= np.float32(depth_scale)
        cv2.copyTo(_nan_plane(depth.shape), cv2.compare(depth, 0, cv2.CMP_EQ), z)
        return z
    z = np.multiply(depth, np.float32(depth_scale), dtype=np.float32)  # = astype, then times
    bad = depth == 0
    if min_depth_m > 0:
        bad |= z < min_depth_m
    if np.isfinite(max_depth_m):
        bad |= z > max_depth_m
    np.copyto(z, np.float32(np.nan), where=bad)
    return z


@lru_cache(maxsize=4)
def _nan_plane(shape: tuple[int, int]) -> np.ndarray:
    """A read-only float32 NaN image of ``shape`` (the source of the holes' masked copy)."""
    a = np.full(shape, np.nan, np.float32)
    a.flags.writeable = False
    return a


def depth_lut(depth_scale: float, min_depth_m: float = 0.0,
              max_depth_m: float = float("inf")) -> np.ndarray:
    """:func:`depth_units_to_m` of every uint16 value, as a 65536-entry float32 table (the same
    float32 products; ``np.take(lut, depth)`` is faster than converting and masking)."""
    return depth_units_to_m(np.arange(65536, dtype=np.uint16), depth_scale, min_depth_m,
                            max_depth_m)


class RGBDDepth:
    """Depth stage for RGB-D frames (depth already registered to colour)."""

    def __init__(self, calibration: Calibration, options: RGBDOptions | None = None) -> None:
        if calibration.depth_scale is None or not calibration.depth_scale > 0:
            raise ConfigError("RGB-D depth needs a calibration with a positive depth_scale")
        self.calibration = calibration
        self.options = options or RGBDOptions()
        self._lut = depth_lut(float(calibration.depth_scale), self.options.min_depth_m,
                              self.options.max_depth_m)
        self._lut.flags.writeable = False
        # without range limits the direct conversion (one multiply, holes to NaN) is cheaper
        # than the table look-up (measured 0.75x at 640x480); with them the table saves the
        # two range tests
        o = self.options
        self._ranged = o.min_depth_m > 0 or bool(np.isfinite(o.max_depth_m))

    def process(self, frame: Frame) -> DepthResult:
        t0 = time.perf_counter()
        h, w = frame.color.shape[:2]
        if frame.depth is None:
            return DepthResult(depth_m=np.full((h, w), np.nan, np.float32),
                               message="RGB-D frame without a depth image")
        if frame.depth.shape[:2] != (h, w) or frame.depth.ndim != 2:
            return DepthResult(depth_m=np.full((h, w), np.nan, np.float32),
                               message=f"depth image {frame.depth.shape} does not match the "
                                       f"colour image {w}x{h}")
        if frame.depth.dtype == np.uint16 and self._ranged:
            z = np.take(self._lut, frame.depth)
        else:  # no range limits, or another integer type (a hand-made frame): directly
            z = depth_units_to_m(frame.depth, float(self.calibration.depth_scale),
                                 self.options.min_depth_m, self.options.max_depth_m)
        return DepthResult(depth_m=z, timings_ms={"depth": (time.perf_counter() - t0) * 1e3})
