"""The solve: each camera, then the pair, then the rectification; per-view errors, outliers,
epipolar error; and the checks that refuse a calibration the data cannot support."""

from __future__ import annotations

import datetime as _dt
import math
from dataclasses import dataclass, field, replace
from typing import Callable, Sequence

import numpy as np

from ..calib import Calibration
from ..errors import InputError
from .board import BoardSpec
from .coverage import Coverage, CoverageOptions, coverage, view_parameters
from .detect import Detection, common

Progress = Callable[[float, str], None]


@dataclass(frozen=True)
class StereoView:
    """One stereo view: the board found in the left and the right image."""

    name: str
    left: Detection
    right: Detection

    def points(self, board: BoardSpec) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(object (N,3) float32, left (N,2) float32, right (N,2) float32) for shared corners."""
        ids, pl, pr = common(self.left, self.right)
        return (board.object_points()[ids], pl.astype(np.float32), pr.astype(np.float32))


@dataclass(frozen=True)
class SolveOptions:
    """``fix_intrinsics_in_stereo``: the pair's solve keeps each camera's own intrinsics (more
    stable with few views; OpenCV's CALIB_FIX_INTRINSIC). ``rectify_alpha``: 0 keeps only valid
    pixels after rectification, 1 keeps every source pixel. A view is an outlier when its error
    exceeds ``outlier_factor`` times the median view error and ``outlier_min_px``."""

    fix_intrinsics_in_stereo: bool = True
    rectify_alpha: float = 0.0
    outlier_factor: float = 2.0
    outlier_min_px: float = 0.25
    max_iterations: int = 100
    epsilon: float = 1e-7
    min_views: int = 3  # below this nothing can be solved at all
    min_shared_corners: int = 6  # corners seen by both cameras for a view to count

    def __post_init__(self) -> None:
        if not (-1.0 <= self.rectify_alpha <= 1.0):
            raise ValueError("rectify_alpha must be in [0, 1] (or -1 for OpenCV's default)")
        if self.outlier_factor <= 1.0 or self.outlier_min_px < 0:
            raise ValueError("outlier_factor must exceed 1 and outlier_min_px be >= 0")
        if self.max_iterations < 1 or self.epsilon <= 0 or self.min_views < 3:
            raise ValueError("max_iterations >= 1, epsilon > 0 and min_views >= 3 are required")
        if self.min_shared_corners < 4:
            raise ValueError("min_shared_corners must be at least 4")


@dataclass(frozen=True)
class CameraFit:
    """One camera's intrinsics with their standard deviations and per-view RMS errors (px)."""

    K: np.ndarray
    D: np.ndarray
    rms: float
    std: np.ndarray  # (4,) standard deviations of fx, fy, cx, cy (px)
    view_errors: np.ndarray  # (N,)


@dataclass(frozen=True)
class EpipolarStats:
    """|y_left - y_right| of matching corners after rectification (px)."""

    mean: float
    rms: float
    max: float
    per_view: np.ndarray  # (N,) RMS per view


@dataclass(frozen=True)
class StereoSolution:
    calibration: Calibration
    left: CameraFit
    right: CameraFit
    rms: float  # the pair's RMS reprojection error (px)
    view_errors: np.ndarray  # (N, 2) per view, left and right camera (px)
    view_names: tuple[str, ...]
    outliers: tuple[int, ...]
    epipolar: EpipolarStats
    coverage: Coverage  # of the left camera's views
    coverage_right: Coverage
    dropped: tuple[str, ...] = field(default_factory=tuple)

    @property
    def view_rms(self) -> np.ndarray:
        """(N,) the per-view error combining both cameras."""
        return np.sqrt(np.mean(self.view_errors ** 2, axis=1))


def _criteria(options: SolveOptions):
    import cv2

    return (cv2.TERM_CRITERIA_COUNT + cv2.TERM_CRITERIA_EPS, options.max_iterations, options.epsilon)


def calibrate_camera(obj: Sequence[np.ndarray], img: Sequence[np.ndarray], size: tuple[int, int],
                     options: SolveOptions = SolveOptions()) -> CameraFit:
    """calibrateCamera (5-coefficient plumb-bob model) with per-view errors and std devs."""
    import cv2

    rms, K, D, _, _, std_int, _, per_view = cv2.calibrateCameraExtended(
        list(obj), list(img), tuple(size), None, None, criteria=_criteria(options))
    return CameraFit(K=np.asarray(K, dtype=np.float64), D=np.asarray(D, dtype=np.float64).ravel()[:5],
                     rms=float(rms), std=np.asarray(std_int, dtype=np.float64).ravel()[:4],
                     view_errors=np.asarray(per_view, dtype=np.float64).ravel())


def coverage_of(views: Sequence[StereoView], board: BoardSpec,
                options: CoverageOptions = CoverageOptions()) -> tuple[Coverage, Coverage]:
    """Coverage of the left and the right camera's views."""
    out = []
    for side in ("left", "right"):
        params = [view_parameters(getattr(v, side).corners, getattr(v, side).ids, board,
                                  getattr(v, side).size) for v in views]
        out.append(coverage(np.array(params).reshape(-1, 4), options))
    return out[0], out[1]


def rectified_points(cal: Calibration, left: np.ndarray, right: np.ndarray):
    """Corners mapped into the rectified images: (left (N,2), right (N,2))."""
    import cv2

    pl = cv2.undistortPoints(left.reshape(-1, 1, 2).astype(np.float64), cal.K, cal.D, R=cal.R1, P=cal.P1)
    pr = cv2.undistortPoints(right.reshape(-1, 1, 2).astype(np.float64), cal.K2, cal.D2, R=cal.R2, P=cal.P2)
    return pl.reshape(-1, 2), pr.reshape(-1, 2)


def epipolar_error(cal: Calibration, views: Sequence[StereoView], board: BoardSpec) -> EpipolarStats:
    """Vertical disparity of matching corners after rectification (0 for a perfect rig)."""
    per_view, allv = [], []
    for v in views:
        _, pl, pr = v.points(board)
        a, b = rectified_points(cal, pl, pr)
        dy = np.abs(a[:, 1] - b[:, 1])
        per_view.append(float(np.sqrt(np.mean(dy ** 2))))
        allv.append(dy)
    d = np.concatenate(allv) if allv else np.zeros(0)
    if d.size == 0:
        return EpipolarStats(float("nan"), float("nan"), float("nan"), np.zeros(0))
    return EpipolarStats(float(d.mean()), float(np.sqrt(np.mean(d ** 2))), float(d.max()),
                         np.array(per_view))


def find_outliers(errors: np.ndarray, options: SolveOptions = SolveOptions()) -> tuple[int, ...]:
    """Indices of views whose error is far above the typical one (see :class:`SolveOptions`)."""
    e = np.asarray(errors, dtype=np.float64)
    if e.size < 3:
        return ()
    med = float(np.median(e))
    bad = (e > options.outlier_factor * med) & (e > options.outlier_min_px)
    return tuple(int(i) for i in np.flatnonzero(bad))


def solve(views: Sequence[StereoView], board: BoardSpec, options: SolveOptions = SolveOptions(),
          coverage_options: CoverageOptions = CoverageOptions(),
          progress: Progress | None = None) -> StereoSolution:
    """Calibrate each camera, then the pair, then rectify. Raises InputError with too few views."""
    import cv2

    def report(f: float, msg: str) -> None:
        if progress is not None:
            progress(f, msg)

    views = [v for v in views if len(common(v.left, v.right)[0]) >= options.min_shared_corners]
    if len(views) < options.min_views:
        raise InputError(f"only {len(views)} view(s) with the board found in both images; "
                         f"at least {options.min_views} are needed to solve anything")
    size = views[0].left.size
    if any(v.left.size != size or v.right.size != size for v in views):
        raise InputError("the views do not all have the same image size; calibrate one "
                         "resolution at a time")
    obj, il, ir = zip(*(v.points(board) for v in views))
    report(0.05, "calibrating the left camera")
    left = calibrate_camera(obj, il, size, options)
    report(0.35, "calibrating the right camera")
    right = calibrate_camera(obj, ir, size, options)
    report(0.65, "calibrating the pair")
    flags = cv2.CALIB_FIX_INTRINSIC if options.fix_intrinsics_in_stereo else cv2.CALIB_USE_INTRINSIC_GUESS
    out = cv2.stereoCalibrateExtended(list(obj), list(il), list(ir), left.K.copy(), left.D.copy(),
                                      right.K.copy(), right.D.copy(), tuple(size), None, None,
                                      flags=flags, criteria=_criteria(options))
    rms, K1, D1, K2, D2, R, T = out[:7]
    per_view = np.asarray(out[11], dtype=np.float64).reshape(-1, 2)
    report(0.85, "rectifying")
    R1, R2, P1, P2, Q, _, _ = cv2.stereoRectify(K1, D1, K2, D2, tuple(size), R, T,
                                                flags=cv2.CALIB_ZERO_DISPARITY,
                                                alpha=options.rectify_alpha)
    cov_l, cov_r = coverage_of(views, board, coverage_options)
    cal = Calibration(kind="stereo", width=int(size[0]), height=int(size[1]),
                      K=_ro(K1), D=_ro(np.ravel(D1)[:5]), K2=_ro(K2), D2=_ro(np.ravel(D2)[:5]),
                      R=_ro(R), T=_ro(np.ravel(T)), R1=_ro(R1), R2=_ro(R2), P1=_ro(P1), P2=_ro(P2),
                      Q=_ro(Q))
    epi = epipolar_error(cal, views, board)
    meta = {
        "board": f"{board.cols}x{board.rows}" + (f" charuco {board.charuco}" if board.charuco else " chessboard"),
        "square_size": float(board.square),
        "rms": float(rms),
        "rms_left": left.rms,
        "rms_right": right.rms,
        "epipolar_rms": epi.rms,
        "views": float(len(views)),
        "date": _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ"),
    }
    cal = replace(cal, meta=meta)
    sol = StereoSolution(calibration=cal, left=left, right=right, rms=float(rms),
                         view_errors=per_view, view_names=tuple(v.name for v in views),
                         outliers=(), epipolar=epi, coverage=cov_l, coverage_right=cov_r)
    sol = replace(sol, outliers=find_outliers(sol.view_rms, options))
    report(1.0, "done")
    return sol


def solve_dropping_outliers(views: Sequence[StereoView], board: BoardSpec,
                            options: SolveOptions = SolveOptions(),
                            coverage_options: CoverageOptions = CoverageOptions(),
                            progress: Progress | None = None) -> StereoSolution:
    """Solve, drop the outlier views, solve again (once)."""
    first = solve(views, board, options, coverage_options, progress)
    if not first.outliers:
        return first
    bad = {first.view_names[i] for i in first.outliers}
    kept = [v for v in views if v.name not in bad]
    second = solve(kept, board, options, coverage_options, progress)
    return replace(second, dropped=tuple(sorted(bad)))


def _ro(a) -> np.ndarray:
    a = np.array(a, dtype=np.float64)
    a.flags.writeable = False
    return a


# ---------------------------------------------------------------------------------- refusal
@dataclass(frozen=True)
class AcceptOptions:
    """When a calibration is refused (each threshold is a user-facing rule in docs/calibration.md).

    - fewer than ``min_views`` stereo views;
    - coverage below ``coverage.required`` (per X, Y, size, skew);
    - intrinsics that disagree with the image: a horizontal field of view outside
      [``min_hfov_deg``, ``max_hfov_deg``], fx/fy beyond ``max_aspect``, a principal point more
      than ``max_principal_offset`` of the image from its centre, or a focal length whose
      standard deviation exceeds ``max_focal_rel_std`` of itself (ill-posed: the views don't
      constrain it);
    - a stereo RMS above ``max_rms_px`` or a rectified epipolar RMS above ``max_epipolar_px``.
    """

    min_views: int = 10
    coverage: CoverageOptions = CoverageOptions(required=(0.6, 0.6, 0.6, 0.6))
    min_hfov_deg: float = 15.0
    max_hfov_deg: float = 150.0
    max_aspect: float = 1.1
    max_principal_offset: float = 0.2
    max_focal_rel_std: float = 0.02
    max_rms_px: float = 1.0
    max_epipolar_px: float = 1.0

    def __post_init__(self) -> None:
        if self.min_views < 3:
            raise ValueError("min_views must be at least 3")
        if not (0 < self.min_hfov_deg < self.max_hfov_deg < 180):
            raise ValueError("need 0 < min_hfov_deg < max_hfov_deg < 180")
        if self.max_aspect < 1 or self.max_principal_offset <= 0 or self.max_focal_rel_std <= 0:
            raise ValueError("max_aspect >= 1, max_principal_offset > 0, max_focal_rel_std > 0")
        if self.max_rms_px <= 0 or self.max_epipolar_px <= 0:
            raise ValueError("max_rms_px and max_epipolar_px must be positive")


def check_views(n_views: int, cov: Coverage, options: AcceptOptions = AcceptOptions(),
                cov_right: Coverage | None = None) -> list[str]:
    """Problems with the set of views (before solving). Empty list = fine."""
    problems = []
    if n_views < options.min_views:
        problems.append(f"too few views: {n_views} with the board in both images, "
                        f"at least {options.min_views} needed")
    req = options.coverage.required
    for name, c in (("left", cov), ("right", cov_right)):
        miss = c.missing(req) if c is not None else []
        if miss:
            problems.append(f"too little coverage in the {name} camera: {', '.join(miss)}")
    return problems


def hfov_deg(K: np.ndarray, width: int) -> float:
    return float(2.0 * math.degrees(math.atan2(width / 2.0, float(K[0, 0]))))


def check_intrinsics(fit: CameraFit, size: tuple[int, int], name: str,
                     options: AcceptOptions = AcceptOptions()) -> list[str]:
    """Problems with one camera's intrinsics given its image size."""
    w, h = size
    K = fit.K
    fx, fy, cx, cy = float(K[0, 0]), float(K[1, 1]), float(K[0, 2]), float(K[1, 2])
    problems = []
    fov = hfov_deg(K, w)
    if not (options.min_hfov_deg <= fov <= options.max_hfov_deg):
        problems.append(f"{name} camera: focal length fx={fx:.1f} px gives a {fov:.0f} degree "
                        f"field of view for a {w} px wide image (expected "
                        f"{options.min_hfov_deg:.0f} to {options.max_hfov_deg:.0f})")
    if max(fx, fy) / max(min(fx, fy), 1e-9) > options.max_aspect:
        problems.append(f"{name} camera: fx={fx:.1f} and fy={fy:.1f} px differ by more than "
                        f"{(options.max_aspect - 1):.0%} (square pixels expected)")
    if (abs(cx - (w - 1) / 2.0) > options.max_principal_offset * w
            or abs(cy - (h - 1) / 2.0) > options.max_principal_offset * h):
        problems.append(f"{name} camera: principal point ({cx:.0f}, {cy:.0f}) is far from the "
                        f"image centre ({w / 2:.0f}, {h / 2:.0f})")
    rel = float(fit.std[0]) / max(abs(fx), 1e-9)
    if not (rel <= options.max_focal_rel_std):
        problems.append(f"{name} camera: the views do not pin down the focal length "
                        f"(fx={fx:.1f} +/- {fit.std[0]:.1f} px, {rel:.1%} > "
                        f"{options.max_focal_rel_std:.0%}); tilt the board and vary its distance")
    return problems


def check_solution(sol: StereoSolution, options: AcceptOptions = AcceptOptions()) -> list[str]:
    """Every reason to refuse ``sol`` (views, coverage, intrinsics, errors). Empty = accept."""
    cal = sol.calibration
    problems = check_views(len(sol.view_names), sol.coverage, options, sol.coverage_right)
    problems += check_intrinsics(sol.left, cal.size, "left", options)
    problems += check_intrinsics(sol.right, cal.size, "right", options)
    if not (sol.rms <= options.max_rms_px):
        problems.append(f"stereo RMS reprojection error {sol.rms:.2f} px exceeds "
                        f"{options.max_rms_px:.2f} px")
    if not (sol.epipolar.rms <= options.max_epipolar_px):
        problems.append(f"epipolar error after rectification {sol.epipolar.rms:.2f} px exceeds "
                        f"{options.max_epipolar_px:.2f} px")
    return problems


# ---------------------------------------------------------------------------------- checks
@dataclass(frozen=True)
class DepthCheck:
    """Distance (m) from the left camera to the board's centre, two ways."""

    from_size: float  # solvePnP in the left camera with the board's known square size
    from_stereo: float  # triangulated from both rectified images

    @property
    def difference(self) -> float:
        return self.from_stereo - self.from_size


def depth_check(cal: Calibration, view: StereoView, board: BoardSpec) -> DepthCheck:
    """Compare the board's distance from its known size with the stereo (triangulated) one."""
    import cv2

    obj, pl, pr = view.points(board)
    if len(obj) < 4:
        raise ValueError("the board is not visible in both images")
    ok, rvec, tvec = cv2.solvePnP(obj.astype(np.float64), pl.astype(np.float64), cal.K, cal.D)
    Rm, _ = cv2.Rodrigues(rvec)
    centre = (Rm @ obj.astype(np.float64).mean(axis=0)) + tvec.ravel()
    a, b = rectified_points(cal, pl, pr)
    X = cv2.triangulatePoints(cal.P1, cal.P2, a.T, b.T)
    X = (X[:3] / X[3]).T
    return DepthCheck(from_size=float(np.linalg.norm(centre)),
                      from_stereo=float(np.linalg.norm(X.mean(axis=0))))


def rectify_maps(cal: Calibration):
    """(map1x, map1y, map2x, map2y) for cv2.remap of the left and right raw images."""
    import cv2

    m1 = cv2.initUndistortRectifyMap(cal.K, cal.D, cal.R1, cal.P1, cal.size, cv2.CV_32FC1)
    m2 = cv2.initUndistortRectifyMap(cal.K2, cal.D2, cal.R2, cal.P2, cal.size, cv2.CV_32FC1)
    return m1[0], m1[1], m2[0], m2[1]
