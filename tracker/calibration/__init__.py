"""Stereo rig calibration: board detection, coverage, view quality, the solve, refusal checks,
ROS export, and the session that the interactive wizard drives (engine only: no Qt)."""

from .board import BoardSpec
from .coverage import Coverage, CoverageOptions, coverage, hint, view_parameters
from .detect import Detection, DetectOptions, detect
from .session import CalibrationSession, Reason, SessionOptions, Verdict
from .solve import (AcceptOptions, SolveOptions, StereoSolution, StereoView, check_solution,
                    check_views, depth_check, epipolar_error, solve, solve_dropping_outliers)

__all__ = [
    "AcceptOptions", "BoardSpec", "CalibrationSession", "Coverage", "CoverageOptions",
    "Detection", "DetectOptions", "Reason", "SessionOptions", "SolveOptions", "StereoSolution",
    "StereoView", "Verdict", "check_solution", "check_views", "coverage", "depth_check", "detect",
    "epipolar_error", "hint", "solve", "solve_dropping_outliers", "view_parameters",
]
