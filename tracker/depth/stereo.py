"""Depth from a raw (unrectified) stereo pair, registered to the raw left (colour) image.

Pipeline per frame (all maps are computed once per calibration in :class:`StereoDepth`):

1. both raw images to grey, shrunk to the processing scale (``cv2.resize`` with ``INTER_AREA``);
2. rectified with ``initUndistortRectifyMap`` maps of the *scaled* rectified cameras;
3. disparity with SGBM or BM (:func:`compute_disparity`: the one home of OpenCV's fixed-point
   ``/16``), OpenCV's speckle filter and left-right check (``disp12MaxDiff``, or a full second
   match with ``lr_check="full"``);
4. sampled back onto the raw left pixel grid with ``cv2.remap`` (nearest neighbour, so that no
   depth is invented across an edge) through a raw-left -> rectified map that ``undistortPoints``
   built once;
5. converted to metres with the ``Q`` of ``stereoRectify`` (:func:`disparity_to_depth`).

Pixel conventions: a scale ``s`` image pixel ``j`` covers full-resolution pixels
``[j/s - 0.5/s + ..]`` as ``INTER_AREA`` does, i.e. ``x_s = (x + 0.5) * s - 0.5``.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Mapping

import cv2
import numpy as np

from ..calib import Calibration
from ..errors import ConfigError
from ..types import Frame, readonly

MATCHERS = ("sgbm", "bm")
SGBM_MODES = {
    "sgbm": cv2.STEREO_SGBM_MODE_SGBM,
    "hh": cv2.STEREO_SGBM_MODE_HH,
    "3way": cv2.STEREO_SGBM_MODE_SGBM_3WAY,
    "hh4": cv2.STEREO_SGBM_MODE_HH4,
}
LR_CHECKS = ("opencv", "full", "off")


@dataclass(frozen=True)
class StereoOptions:
    """How disparity and depth are computed. Defaults chosen by measurement (docs/stereo.md).

    ``min_disparity``/``num_disparities`` are in *processing-scale* pixels; when ``None`` they are
    derived from the calibration so that depths in ``[min_depth_m, max_depth_m]`` are searched.
    """

    matcher: str = "sgbm"
    mode: str = "3way"  # SGBM only: sgbm | hh | 3way | hh4
    block_size: int = 5
    min_disparity: int | None = None
    num_disparities: int | None = None  # a multiple of 16
    min_depth_m: float = 0.5
    max_depth_m: float = 4.0
    #: with a tracked person at depth ``z`` (``StereoDepth.process(frame, person_depth_m=z)``)
    #: only depths from ``max(min_depth_m, z - person_reach_m)`` out are searched: nothing of
    #: the person is nearer than an arm's length in front of the head, and a narrower search
    #: is a cheaper match; ``None`` (default) always searches the whole range
    person_reach_m: float | None = None  # 0.9 m measured, off: docs/stereo.md "The person's range"
    scale: float = 0.4  # processing scale relative to the raw image (measured: docs/stereo.md)
    uniqueness_ratio: int = 10
    speckle_window: int = 50  # in processing-scale pixels; 0 disables
    speckle_range: int = 2  # disparity levels (integer px) within a speckle
    lr_check: str = "opencv"  # opencv (disp12MaxDiff) | full (second match) | off
    lr_max_diff: float = 1.0  # px, processing scale
    p1: int | None = None  # SGBM smoothness; None -> 8 * block_size**2
    p2: int | None = None  # None -> 32 * block_size**2
    pre_filter_cap: int = 31
    texture_threshold: int = 10  # BM only
    pad_left: bool = True  # pad the left border so that it gets disparities too
    refine_window: int = 9  # sub-pixel refinement (1D Lucas-Kanade) window, px; 0 disables
    refine_sigma: float = 0.8  # Gaussian pre-smoothing for the refinement, px
    refine_max_step: float = 0.75  # a refinement step larger than this (px) is not applied
    refine_min_texture: float = 0.0  # mean squared x-gradient (grey levels^2/px^2) needed to refine
    refine_max_spread: float = 2.0  # px; no refinement where the window spans a depth edge
    # the grey-level-guided edge check (docs/stereo.md "Depth edges"); px at the processing
    # scale, grey levels for the variance floor
    edge_check: bool = True
    edge_jump: float = 3.0  # disparity step (px) that makes a depth edge
    edge_window: int = 27  # side of the window in which near and far sides are told apart
    edge_reach: int = 5  # near pixels within this many px of a far one are checked
    edge_stats_window: int = 15  # side of the window of the two sides' grey-level statistics
    edge_margin: float = 2.0  # far side's negative log-likelihood (x2) must win by this much
    edge_var_floor: float = 4.0  # grey levels^2 added to both sides' variances
    edge_passes: int = 1  # peel a spill wider than the reach from the outside in (edge_check)
    alpha: float = 1.0  # stereoRectify free scaling: 1 keeps every raw pixel (measured: the
    #                     border rows and columns, where hands hang, keep their depth)
    num_threads: int | None = None  # cv2.setNumThreads for the stage; None leaves it alone

    def __post_init__(self) -> None:
        def bad(msg: str) -> None:
            raise ConfigError(f"stereo options: {msg}")

        if self.matcher not in MATCHERS:
            bad(f"matcher must be one of {', '.join(MATCHERS)}, got {self.matcher!r}")
        if self.mode not in SGBM_MODES:
            bad(f"mode must be one of {', '.join(SGBM_MODES)}, got {self.mode!r}")
        if self.lr_check not in LR_CHECKS:
            bad(f"lr_check must be one of {', '.join(LR_CHECKS)}, got {self.lr_check!r}")
        if self.block_size < 1 or self.block_size % 2 == 0:
            bad(f"block_size must be a positive odd number, got {self.block_size}")
        if self.matcher == "bm" and not 5 <= self.block_size <= 255:
            bad(f"block matching needs a block_size between 5 and 255, got {self.block_size}")
        if self.num_disparities is not None and (self.num_disparities <= 0
                                                 or self.num_disparities % 16):
            bad(f"num_disparities must be a positive multiple of 16, got {self.num_disparities}")
        if self.min_disparity is not None and self.min_disparity < -1024:
            bad(f"min_disparity {self.min_disparity} is implausible")
        if not (0 < self.min_depth_m < self.max_depth_m and math.isfinite(self.max_depth_m)):
            bad(f"need 0 < min_depth_m < max_depth_m, got {self.min_depth_m}, {self.max_depth_m}")
        if self.person_reach_m is not None and not (self.person_reach_m > 0
                                                    and math.isfinite(self.person_reach_m)):
            bad(f"person_reach_m must be None or a positive length, got {self.person_reach_m}")
        if not 0.1 <= self.scale <= 1.0:
            bad(f"scale must be in [0.1, 1], got {self.scale}")
        if not 0 <= self.uniqueness_ratio <= 100:
            bad(f"uniqueness_ratio must be a percentage, got {self.uniqueness_ratio}")
        if self.speckle_window < 0 or self.speckle_range < 0:
            bad("speckle_window and speckle_range must be >= 0")
        if self.lr_max_diff < 0:
            bad(f"lr_max_diff must be >= 0, got {self.lr_max_diff}")
        if self.p1 is not None and self.p2 is not None and not 0 < self.p1 < self.p2:
            bad(f"need 0 < p1 < p2, got {self.p1}, {self.p2}")
        if not 1 <= self.pre_filter_cap <= 63:
            bad(f"pre_filter_cap must be in [1, 63], got {self.pre_filter_cap}")
        if self.texture_threshold < 0:
            bad("texture_threshold must be >= 0")
        if not (-1.0 <= self.alpha <= 1.0):
            bad(f"alpha must be in [-1, 1] (-1 = OpenCV's default), got {self.alpha}")
        if self.refine_window < 0 or (self.refine_window and self.refine_window % 2 == 0):
            bad(f"refine_window must be 0 (off) or a positive odd number, got {self.refine_window}")
        if (self.refine_sigma < 0 or self.refine_max_step <= 0 or self.refine_min_texture < 0
                or self.refine_max_spread <= 0):
            bad("refine_sigma and refine_min_texture must be >= 0, refine_max_step and "
                "refine_max_spread > 0")
        if self.num_threads is not None and self.num_threads < 0:
            bad("num_threads must be >= 0")
        if self.edge_passes < 1:
            bad(f"edge_passes must be >= 1, got {self.edge_passes}")
        if (self.edge_jump <= 0 or self.edge_reach < 1 or self.edge_margin < 0
                or self.edge_var_floor <= 0):
            bad("edge_jump and edge_var_floor must be > 0, edge_reach >= 1, edge_margin >= 0")
        for name in ("edge_window", "edge_stats_window"):
            v = getattr(self, name)
            if v < 3 or v % 2 == 0:
                bad(f"{name} must be an odd number >= 3, got {v}")
        if self.edge_window <= 2 * self.edge_reach + 1:
            bad(f"edge_window ({self.edge_window}) must be wider than the reach's "
                f"2 * {self.edge_reach} + 1: the near side's statistics come from beyond the reach")

    def with_range(self, min_disparity: int, num_disparities: int) -> "StereoOptions":
        from dataclasses import replace

        return replace(self, min_disparity=int(min_disparity), num_disparities=int(num_disparities))


@dataclass(frozen=True)
class DepthResult:
    """Depth for one frame.

    ``depth_m``: HxW float32 metres registered to the raw colour (left) image, NaN = unknown.
    ``disparity``: the rectified left view's disparity at the processing scale (float32 px of
    that scale, NaN = invalid), for debugging and display; ``None`` for RGB-D.
    """

    depth_m: np.ndarray
    disparity: np.ndarray | None = None
    timings_ms: Mapping[str, float] = field(default_factory=dict)
    scale: float = 1.0  # the disparity image's scale relative to the raw image
    message: str = ""  # why depth is missing, when it is (bad frame)

    def __post_init__(self) -> None:
        readonly(self.depth_m)
        readonly(self.disparity)


# --------------------------------------------------------------------------- pure functions
def make_matcher(options: StereoOptions, min_disparity: int, num_disparities: int):
    """An OpenCV matcher for ``options`` (not thread-safe: one per thread)."""
    bs = options.block_size
    if options.matcher == "bm":
        m = cv2.StereoBM_create(numDisparities=num_disparities, blockSize=bs)
        m.setMinDisparity(min_disparity)
        m.setPreFilterCap(options.pre_filter_cap)
        m.setTextureThreshold(options.texture_threshold)
    else:
        cn = 1
        p1 = options.p1 if options.p1 is not None else 8 * cn * bs * bs
        p2 = options.p2 if options.p2 is not None else 32 * cn * bs * bs
        m = cv2.StereoSGBM_create(minDisparity=min_disparity, numDisparities=num_disparities,
                                  blockSize=bs, P1=p1, P2=p2, preFilterCap=options.pre_filter_cap,
                                  mode=SGBM_MODES[options.mode])
    m.setUniquenessRatio(options.uniqueness_ratio)
    m.setSpeckleWindowSize(options.speckle_window)
    m.setSpeckleRange(options.speckle_range)  # OpenCV multiplies it by 16 itself
    if options.lr_check == "opencv":
        m.setDisp12MaxDiff(max(0, int(math.ceil(options.lr_max_diff))))
    else:
        m.setDisp12MaxDiff(-1)
    return m


def fixed_to_float(raw: np.ndarray, min_disparity: int) -> np.ndarray:
    """OpenCV's 16x fixed-point disparity (int16) -> float32 pixels, NaN where invalid.

    The one place where the ``/16`` happens.
    """
    d = raw.astype(np.float32) * np.float32(1.0 / 16.0)
    d[raw < min_disparity * 16] = np.nan
    return d


def _to_grey(img: np.ndarray) -> np.ndarray:
    if img.ndim == 3 and img.shape[2] == 3:
        return cv2.cvtColor(img, cv2.COLOR_BGR2GRAY)
    if img.ndim == 3 and img.shape[2] == 4:
        return cv2.cvtColor(img, cv2.COLOR_BGRA2GRAY)
    if img.ndim == 3 and img.shape[2] == 1:
        return img[:, :, 0]
    return img


def _match(left: np.ndarray, right: np.ndarray, matcher, min_d: int, num_d: int,
           pad: bool) -> np.ndarray:
    """Raw fixed-point disparity of ``left`` w.r.t. ``right`` (grey uint8), left border padded."""
    padw = max(0, min_d + num_d) if pad else 0
    if padw:
        left = cv2.copyMakeBorder(left, 0, 0, padw, 0, cv2.BORDER_REPLICATE)
        right = cv2.copyMakeBorder(right, 0, 0, padw, 0, cv2.BORDER_REPLICATE)
    raw = matcher.compute(left, right)
    return raw[:, padw:] if padw else raw


def lr_consistency(d_left: np.ndarray, d_right: np.ndarray, max_diff: float) -> np.ndarray:
    """Mask of left pixels whose disparity agrees with the right view's at ``x - d``.

    ``d_right`` is the right view's disparity (a right pixel ``x`` matches left ``x + d``).
    """
    h, w = d_left.shape
    xs = np.arange(w, dtype=np.float32)[None, :]
    with np.errstate(invalid="ignore"):
        xr = np.rint(xs - d_left)
    ok = np.isfinite(xr) & (xr >= 0) & (xr < w)
    xr_i = np.where(ok, xr, 0).astype(np.intp)
    dr = np.take_along_axis(d_right, xr_i, axis=1)
    with np.errstate(invalid="ignore"):
        ok &= np.abs(dr - d_left) <= max_diff
    return ok


def refine_subpixel(disparity: np.ndarray, left: np.ndarray, right: np.ndarray, window: int,
                    sigma: float, max_step: float, min_texture: float = 0.0,
                    max_spread: float = math.inf) -> np.ndarray:
    """One Gauss-Newton (1D Lucas-Kanade) step on each valid disparity.

    SGBM's and BM's parabola fit pulls disparities towards whole pixels ("pixel locking"), a bias
    of up to ~0.25 px that a region's median does not average away. Minimising
    ``sum_window (L(x) - R(x - d - delta))^2`` over ``delta`` removes it; steps larger than
    ``max_step`` (occlusions, edges, no texture) are not applied, nor are steps where the
    window's mean squared gradient is below ``min_texture`` (the step would be mostly noise), nor
    where the raw disparities inside the window spread over more than ``max_spread`` px (the
    window straddles a depth edge, e.g. a hand in front of the body).
    """
    lf = left.astype(np.float32)
    rf = right.astype(np.float32)
    if sigma > 0:
        lf = cv2.GaussianBlur(lf, (0, 0), sigma)
        rf = cv2.GaussianBlur(rf, (0, 0), sigma)
    grad = cv2.Sobel(rf, cv2.CV_32F, 1, 0, ksize=3, scale=1.0 / 8.0)
    h, w = disparity.shape
    valid = np.isfinite(disparity)
    d0 = np.where(valid, disparity, np.float32(0)).astype(np.float32)
    mx = np.arange(w, dtype=np.float32)[None, :] - d0
    my = np.broadcast_to(np.arange(h, dtype=np.float32)[:, None], (h, w)).copy()
    rw = cv2.remap(rf, mx, my, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
    gw = cv2.remap(grad, mx, my, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
    num = cv2.boxFilter(gw * (rw - lf), -1, (window, window))
    den = cv2.boxFilter(gw * gw, -1, (window, window))
    step = num / (den + np.float32(1e-3))
    keep = np.abs(step) <= max_step
    if min_texture > 0:
        keep &= den >= min_texture
    if math.isfinite(max_spread):
        kernel = np.ones((window, window), np.uint8)
        hi = cv2.dilate(np.where(valid, disparity, -1e6).astype(np.float32), kernel)
        lo = cv2.erode(np.where(valid, disparity, 1e6).astype(np.float32), kernel)
        keep &= (hi - lo) <= max_spread
    out = np.where(keep, d0 + step, d0)
    out[~valid] = np.nan
    return out


def edge_check(disparity: np.ndarray, guide: np.ndarray, *, jump: float, window: int, reach: int,
               stats_window: int, margin: float = 0.0, var_floor: float = 4.0,
               passes: int = 1) -> np.ndarray:
    """Invalidate the near side's disparities that look like the far side (foreground fattening).

    Matching windows and SGM's smoothness carry a near surface's disparity a few pixels onto the
    weakly textured surface behind it (on both sides of the near object: in the left view the
    occluded band on its left, and on a textureless wall wherever SGM's paths carry it). At a
    depth edge (a disparity step of more than ``jump`` within ``window``) the pixels are split
    into a *far* side and a *near* side; the near pixels within ``reach`` of a far one are the
    suspects, the near pixels beyond are the near side's *core*. Each suspect is given to
    whichever side's local grey-level Gaussian (mean and variance over ``stats_window``, the far
    pixels / the core pixels, variances floored by ``var_floor``) explains its grey level
    better; when the far side wins by ``margin`` (in negative log-likelihood), its disparity
    becomes NaN: unknown, not refilled. Where both sides look alike (a hand before a
    skin-coloured wall, an arm before the body) nothing is dropped.

    ``passes`` > 1 peels a spill wider than ``reach`` from the outside in: the pixels dropped in
    one pass count as far side in the next (their grey levels join the far side's statistics),
    and the near pixels within ``reach`` of them are the next pass's suspects; it stops early
    when a pass drops nothing. ``guide``: the rectified left image (grey uint8) the disparity
    belongs to.
    """
    d = np.asarray(disparity, np.float32)
    valid = np.isfinite(d)
    kw = cv2.getStructuringElement(cv2.MORPH_RECT, (window, window))
    with np.errstate(invalid="ignore"):
        hi = cv2.dilate(np.where(valid, d, np.float32(-1e6)), kw)
        lo = cv2.erode(np.where(valid, d, np.float32(1e6)), kw)
        near0 = d > lo + np.float32(jump)
        far0 = d < hi - np.float32(jump)
    kr = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * reach + 1, 2 * reach + 1))
    out = d.copy()
    dropped = np.zeros(d.shape, bool)
    new = None
    grey = _to_grey(guide)
    h, w = d.shape
    r = stats_window // 2
    ks = (stats_window, stats_window)
    box = dict(normalize=False, borderType=cv2.BORDER_CONSTANT)
    for _ in range(passes):
        far = far0 | dropped if new is not None else far0
        near = near0 & ~dropped if new is not None else near0
        far_near = cv2.dilate(far.view(np.uint8), kr).view(bool)
        suspect = near & far_near
        if new is not None:  # a later pass: only the near pixels next to the last drops
            suspect &= cv2.dilate(new.view(np.uint8), kr).view(bool)
        if not suspect.any():
            break
        # only the suspects' bounding box (plus the statistics' reach) needs the statistics
        rows = np.flatnonzero(suspect.any(axis=1))
        cols = np.flatnonzero(suspect.any(axis=0))
        y0, y1 = max(0, rows[0] - r), min(h, rows[-1] + r + 1)
        x0, x1 = max(0, cols[0] - r), min(w, cols[-1] + r + 1)
        g = grey[y0:y1, x0:x1]
        flat = np.flatnonzero(suspect[y0:y1, x0:x1])
        v = g.reshape(-1)[flat].astype(np.float64)
        nll = []
        for m in (far[y0:y1, x0:x1], (near & ~far_near)[y0:y1, x0:x1]):
            m8 = np.ascontiguousarray(m).view(np.uint8)
            gm = cv2.copyTo(g, m8)
            n = cv2.boxFilter(m8, cv2.CV_32F, ks, **box).reshape(-1)[flat].astype(np.float64)
            s1 = cv2.boxFilter(gm, cv2.CV_32F, ks, **box).reshape(-1)[flat].astype(np.float64)
            s2 = cv2.sqrBoxFilter(gm, cv2.CV_64F, ks, **box).reshape(-1)[flat]
            k = np.maximum(n, 1.0)
            mu = s1 / k
            var = np.maximum(s2 / k - mu * mu, 0.0) + var_floor
            nll.append(np.where(n > 0, (v - mu) ** 2 / var + np.log(var), np.inf))
        drop = (nll[0] + margin < nll[1]) & np.isfinite(nll[1])
        if not drop.any():
            break
        ys, xs = np.divmod(flat[drop], x1 - x0)
        new = np.zeros(d.shape, bool)
        new[ys + y0, xs + x0] = True
        dropped |= new
    out[dropped] = np.nan
    return out


def compute_disparity(left_rect: np.ndarray, right_rect: np.ndarray,
                      options: StereoOptions | None = None, *, matcher=None) -> np.ndarray:
    """Left-view disparity of an already rectified pair, float32 pixels, NaN = invalid.

    Works at the images' own resolution (``options.scale`` is for :class:`StereoDepth`).
    ``options.min_disparity``/``num_disparities`` default to 0 and ``16 * ceil(width / 128)``
    here (a search over an eighth of the width) when not given.
    """
    options = options or StereoOptions()
    if left_rect.shape[:2] != right_rect.shape[:2]:
        raise ValueError(f"left and right images differ in size: {left_rect.shape[:2]} vs "
                         f"{right_rect.shape[:2]}")
    lg, rg = _to_grey(left_rect), _to_grey(right_rect)
    if lg.dtype != np.uint8 or rg.dtype != np.uint8:
        raise ValueError("disparity needs 8-bit images")
    w = lg.shape[1]
    min_d = 0 if options.min_disparity is None else int(options.min_disparity)
    num_d = (16 * max(1, math.ceil(w / 128)) if options.num_disparities is None
             else int(options.num_disparities))
    if matcher is None:
        matcher = make_matcher(options, min_d, num_d)
    raw = _match(lg, rg, matcher, min_d, num_d, options.pad_left)
    d = fixed_to_float(raw, min_d)
    if options.refine_window:
        d = refine_subpixel(d, lg, rg, options.refine_window, options.refine_sigma,
                            options.refine_max_step, options.refine_min_texture,
                            options.refine_max_spread)
    if options.lr_check == "full":
        rraw = _match(cv2.flip(rg, 1), cv2.flip(lg, 1), matcher, min_d, num_d, options.pad_left)
        dr = cv2.flip(fixed_to_float(rraw, min_d), 1)
        d[~lr_consistency(d, dr, options.lr_max_diff)] = np.nan
    if options.edge_check:
        d = edge_check(d, lg, jump=options.edge_jump, window=options.edge_window,
                       reach=options.edge_reach, stats_window=options.edge_stats_window,
                       margin=options.edge_margin, var_floor=options.edge_var_floor,
                       passes=options.edge_passes)
    return d


def disparity_to_depth(disparity: np.ndarray, Q: np.ndarray) -> np.ndarray:
    """Depth (metres, float32) of each rectified-left disparity via ``stereoRectify``'s ``Q``.

    ``[X Y Z W]^T = Q [x y d 1]^T`` gives ``Z/W = Q[2,3] / (Q[3,2] d + Q[3,3])``; no focal length
    is guessed. Non-positive or invalid disparities give NaN. ``disparity`` must be in the
    pixels that ``Q`` was made for.
    """
    Q = np.asarray(Q, dtype=np.float64)
    f, a, b = Q[2, 3], Q[3, 2], Q[3, 3]
    d = np.asarray(disparity, dtype=np.float32)
    with np.errstate(divide="ignore", invalid="ignore"):
        w = np.float32(a) * d + np.float32(b)
        z = np.float32(f) / w
    z[~(w > 0)] = np.nan
    return z.astype(np.float32, copy=False)


def depth_to_disparity(depth_m: float | np.ndarray, Q: np.ndarray) -> np.ndarray | float:
    """Inverse of :func:`disparity_to_depth` (for choosing disparity ranges)."""
    Q = np.asarray(Q, dtype=np.float64)
    return (Q[2, 3] / np.asarray(depth_m, dtype=np.float64) - Q[3, 3]) / Q[3, 2]


@dataclass(frozen=True)
class Rectification:
    """Everything computed once per calibration and options."""

    R1: np.ndarray
    R2: np.ndarray
    P1: np.ndarray
    P2: np.ndarray
    Q: np.ndarray  # for full-resolution rectified pixels
    scale: float
    size_s: tuple[int, int]  # (w, h) of the processing-scale images
    maps_left: tuple[np.ndarray, np.ndarray]
    maps_right: tuple[np.ndarray, np.ndarray]
    raw_to_rect: tuple[np.ndarray, np.ndarray]  # raw-left full-res pixel -> rect pixel at scale
    min_disparity: int
    num_disparities: int


def _scaled_K(K: np.ndarray, sx: float, sy: float) -> np.ndarray:
    """Intrinsics (3x3) or a projection (3x4) for an image resized by (sx, sy) with the
    INTER_AREA pixel convention ``x_s = (x + 0.5) * s - 0.5``."""
    Ks = np.array(K, dtype=np.float64).copy()
    Ks[0, :] *= sx
    Ks[1, :] *= sy
    Ks[0, :] += (0.5 * sx - 0.5) * Ks[2, :]
    Ks[1, :] += (0.5 * sy - 0.5) * Ks[2, :]
    return Ks


def rectify(calibration: Calibration, options: StereoOptions) -> Rectification:
    """Rectification, scaled maps and the raw-left -> rectified map, for one calibration."""
    cal = calibration
    if cal.kind != "stereo" or cal.K2 is None or cal.R is None or cal.T is None:
        raise ConfigError("stereo depth needs a stereo calibration (K1, D1, K2, D2, R, T)")
    size = (int(cal.width), int(cal.height))
    K1, D1 = np.asarray(cal.K, np.float64), np.asarray(cal.D, np.float64).reshape(-1)
    K2, D2 = np.asarray(cal.K2, np.float64), np.asarray(cal.D2, np.float64).reshape(-1)
    if all(getattr(cal, k) is not None for k in ("R1", "R2", "P1", "P2", "Q")):
        R1, R2, P1, P2, Q = (np.asarray(getattr(cal, k), np.float64)
                             for k in ("R1", "R2", "P1", "P2", "Q"))
    else:
        R1, R2, P1, P2, Q, _, _ = cv2.stereoRectify(
            K1, D1, K2, D2, size, np.asarray(cal.R, np.float64),
            np.asarray(cal.T, np.float64).reshape(3, 1),
            flags=cv2.CALIB_ZERO_DISPARITY, alpha=options.alpha)
    if abs(P2[1, 3]) > 1e-9 * max(1.0, abs(P2[0, 3])) or abs(P2[0, 3]) < 1e-12:
        raise ConfigError("the stereo calibration is not side-by-side (vertical rig); "
                          "only horizontal rigs are supported")
    s = float(options.scale)
    ws, hs = max(1, int(round(size[0] * s))), max(1, int(round(size[1] * s)))
    sx, sy = ws / size[0], hs / size[1]
    K1s, K2s = _scaled_K(K1, sx, sy), _scaled_K(K2, sx, sy)
    P1s, P2s = _scaled_K(P1, sx, sy), _scaled_K(P2, sx, sy)
    ml = cv2.initUndistortRectifyMap(K1s, D1, R1, P1s, (ws, hs), cv2.CV_16SC2)
    mr = cv2.initUndistortRectifyMap(K2s, D2, R2, P2s, (ws, hs), cv2.CV_16SC2)
    # raw-left pixel -> rectified pixel at the processing scale (computed once).
    u, v = np.meshgrid(np.arange(size[0], dtype=np.float64), np.arange(size[1], dtype=np.float64))
    pts = np.stack([u.ravel(), v.ravel()], axis=1).reshape(-1, 1, 2)
    rp = cv2.undistortPoints(pts, K1, D1, R=R1, P=P1s).reshape(size[1], size[0], 2)
    raw_to_rect = (np.ascontiguousarray(rp[..., 0], dtype=np.float32),
                   np.ascontiguousarray(rp[..., 1], dtype=np.float32))
    # disparity search range (processing-scale px) from the working depth range.
    # Disparity at scale s is s * full disparity (x_s = (x + .5) s - .5 is affine with slope s).
    if options.min_disparity is not None and options.num_disparities is not None:
        min_d, num_d = int(options.min_disparity), int(options.num_disparities)
    else:
        d_far = float(depth_to_disparity(options.max_depth_m, Q)) * sx
        d_near = float(depth_to_disparity(options.min_depth_m, Q)) * sx
        min_d = (int(math.floor(d_far)) - 1 if options.min_disparity is None
                 else int(options.min_disparity))
        num_d = (16 * max(1, math.ceil((d_near + 1 - min_d) / 16))
                 if options.num_disparities is None else int(options.num_disparities))
    for a in (R1, R2, P1, P2, Q):
        a.flags.writeable = False
    return Rectification(R1=R1, R2=R2, P1=P1, P2=P2, Q=Q, scale=sx, size_s=(ws, hs),
                         maps_left=ml, maps_right=mr, raw_to_rect=raw_to_rect,
                         min_disparity=min_d, num_disparities=num_d)


class StereoDepth:
    """Depth in metres from a raw stereo :class:`~tracker.types.Frame` (``color`` + ``right``)."""

    def __init__(self, calibration: Calibration, options: StereoOptions | None = None) -> None:
        self.calibration = calibration
        self.options = options or StereoOptions()
        self.rect = rectify(calibration, self.options)
        self._opts = self.options.with_range(self.rect.min_disparity, self.rect.num_disparities)
        self._matcher = make_matcher(self._opts, self.rect.min_disparity,
                                     self.rect.num_disparities)
        # narrower searches (person_depth_m): options and matcher per number of disparities
        self._narrow: dict[int, tuple[StereoOptions, object]] = {
            self.rect.num_disparities: (self._opts, self._matcher)}
        self._qs: np.ndarray | None = None  # register(): made on first use
        self._nn_maps: tuple[np.ndarray, np.ndarray] | None = None

    @property
    def disparity_range(self) -> tuple[int, int]:
        """(min_disparity, num_disparities) searched, in processing-scale pixels."""
        return self.rect.min_disparity, self.rect.num_disparities

    def search_for(self, person_depth_m: float | None) -> tuple[int, int]:
        """(min_disparity, num_disparities) searched with a person tracked at
        ``person_depth_m``: the far end stays, the near end is ``person_reach_m`` in front of
        the person (never nearer than ``min_depth_m``, never wider than the whole range). The
        whole range when no person is given, the option is off or the range was fixed."""
        o, r = self.options, self.rect
        full = (r.min_disparity, r.num_disparities)
        if (person_depth_m is None or o.person_reach_m is None or o.num_disparities is not None
                or not math.isfinite(person_depth_m) or person_depth_m <= 0):
            return full
        near = max(o.min_depth_m, float(person_depth_m) - o.person_reach_m)
        d_near = float(depth_to_disparity(near, r.Q)) * r.scale
        num = 16 * max(1, math.ceil((d_near + 1 - r.min_disparity) / 16))
        return r.min_disparity, min(num, r.num_disparities)

    def _empty(self, frame: Frame, message: str) -> DepthResult:
        h, w = frame.color.shape[:2] if frame.color is not None and frame.color.ndim >= 2 \
            else (self.calibration.height, self.calibration.width)
        return DepthResult(depth_m=np.full((h, w), np.nan, np.float32), disparity=None,
                           timings_ms={}, scale=self.rect.scale, message=message)

    def rectify_pair(self, left: np.ndarray, right: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Grey rectified images at the processing scale."""
        r = self.rect
        lg, rg = _to_grey(left), _to_grey(right)
        if r.size_s != (lg.shape[1], lg.shape[0]):
            lg = cv2.resize(lg, r.size_s, interpolation=cv2.INTER_AREA)
            rg = cv2.resize(rg, r.size_s, interpolation=cv2.INTER_AREA)
        lr = cv2.remap(lg, r.maps_left[0], r.maps_left[1], cv2.INTER_LINEAR)
        rr = cv2.remap(rg, r.maps_right[0], r.maps_right[1], cv2.INTER_LINEAR)
        return lr, rr

    def process(self, frame: Frame, person_depth_m: float | None = None) -> DepthResult:
        """Depth of one raw stereo frame; ``person_depth_m`` (the tracked person's depth, m)
        narrows the disparity search to the person's range (:meth:`search_for`)."""
        cal = self.calibration
        if frame.right is None:
            return self._empty(frame, "stereo frame without a right image")
        want = (cal.height, cal.width)
        if frame.color.shape[:2] != want or frame.right.shape[:2] != want:
            return self._empty(frame, f"frame size {frame.color.shape[1]}x{frame.color.shape[0]}"
                               f" / {frame.right.shape[1]}x{frame.right.shape[0]} differs from "
                               f"the calibration's {cal.width}x{cal.height}")
        prev_threads = None
        if self.options.num_threads is not None:
            prev_threads = cv2.getNumThreads()
            cv2.setNumThreads(self.options.num_threads)
        try:
            t0 = time.perf_counter()
            lr, rr = self.rectify_pair(frame.color, frame.right)
            t1 = time.perf_counter()
            _, num = self.search_for(person_depth_m)
            if num not in self._narrow:
                opts = self._opts.with_range(self.rect.min_disparity, num)
                self._narrow[num] = (opts, make_matcher(opts, self.rect.min_disparity, num))
            opts, matcher = self._narrow[num]
            disp = compute_disparity(lr, rr, opts, matcher=matcher)
            t2 = time.perf_counter()
            depth = self.register(disp)
            t3 = time.perf_counter()
        finally:
            if prev_threads is not None:
                cv2.setNumThreads(prev_threads)
        return DepthResult(depth_m=depth, disparity=disp, scale=self.rect.scale,
                           timings_ms={"rectify": (t1 - t0) * 1e3, "disparity": (t2 - t1) * 1e3,
                                       "register": (t3 - t2) * 1e3})

    def register(self, disparity_s: np.ndarray) -> np.ndarray:
        """Processing-scale rectified disparity -> depth (m) on the raw left pixel grid.

        Depth is computed at the processing scale and then sampled onto the raw grid: with
        nearest-neighbour sampling the two steps commute, and the conversion then touches
        ``scale**2`` as many pixels; the sampling uses the integer form of the raw-left ->
        rectified map (``convertMaps``, made once), OpenCV's fast path."""
        r = self.rect
        if self._qs is None:
            # Q for processing-scale disparities: d_full = d_s / scale, folded into Q's
            # disparity term
            self._qs = np.array(r.Q, dtype=np.float64)
            self._qs[3, 2] /= r.scale
            self._nn_maps = cv2.convertMaps(r.raw_to_rect[0], r.raw_to_rect[1], cv2.CV_16SC2,
                                            nninterpolation=True)
        z_s = disparity_to_depth(disparity_s, self._qs)
        return cv2.remap(z_s, self._nn_maps[0], self._nn_maps[1], cv2.INTER_NEAREST,
                         borderMode=cv2.BORDER_CONSTANT, borderValue=float("nan"))
