"""The depth stage: metres registered to the raw colour (left) image, NaN where unknown.

- :class:`RGBDDepth` passes an RGB-D camera's depth through (``depth_scale``, 0 -> NaN);
- :class:`StereoDepth` rectifies a raw stereo pair, matches it (SGBM or BM) and registers the
  depth back to the raw left image;
- :func:`make_depth_stage` picks one for a calibration (``None`` for ``mono``).

``python -m tracker.depth`` runs the option sweep behind the defaults (docs/stereo.md).
"""

from __future__ import annotations

from ..calib import Calibration
from .rgbd import RGBDDepth, RGBDOptions, depth_units_to_m
from .stereo import (
    DepthResult,
    Rectification,
    StereoDepth,
    StereoOptions,
    compute_disparity,
    depth_to_disparity,
    disparity_to_depth,
    edge_check,
    fixed_to_float,
    lr_consistency,
    rectify,
)

__all__ = [
    "DepthResult", "RGBDDepth", "RGBDOptions", "Rectification", "StereoDepth", "StereoOptions",
    "bench_stereo", "compute_disparity", "depth_to_disparity", "depth_units_to_m",
    "disparity_to_depth", "edge_check", "fixed_to_float", "lr_consistency", "make_depth_stage", "rectify",
]


def make_depth_stage(calibration: Calibration, options: StereoOptions | None = None
                     ) -> RGBDDepth | StereoDepth | None:
    """The depth stage for ``calibration.kind``: RGB-D, stereo, or ``None`` for mono."""
    if calibration.kind == "rgbd":
        return RGBDDepth(calibration)
    if calibration.kind == "stereo":
        return StereoDepth(calibration, options)
    return None


def bench_stereo(*args, **kwargs):
    """Median milliseconds of the stereo depth stage (see :func:`tracker.depth.bench.bench_stereo`)."""
    from .bench import bench_stereo as _b

    return _b(*args, **kwargs)
