"""The head tracker: a colour-histogram particle filter started from a Haar face.

The paper tracks the face's centre and two scale factors with a slow, low-noise constant-
velocity model (section 3.3); :func:`head_options` holds those defaults (chosen by the sweep
in docs/sweeps.md) and :class:`HeadTracker` is the shared :class:`~tracker.target.TargetTracker`
named ``head``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from .histogram import HistogramOptions
from .particles import MotionModel
from .target import TargetOptions, TargetTracker


def head_options(**overrides) -> TargetOptions:
    """The head's defaults: slower and less noisy than the hands'."""
    base = TargetOptions(
        n_particles=60,
        motion=MotionModel(pos_noise=3.0, vel_noise=1.5, scale_noise=0.015, damping=0.9,
                           min_scale=0.5, max_scale=2.0),
        colour_lambda=20.0, sigma_depth_m=0.12, model_update=0.03, update_min_bc=0.6,
        lost_bc=0.3, lost_frames=10, min_foreground=0.3,
        # the head box holds hair and, beside it, the wall: its depth is its nearer part
        depth_quantile=0.3,
        # a hand in front of the face is not the head: samples 12 cm nearer are left out
        occluder_gate_m=0.12,
        # a head whose box no longer sees the head's depth is lost, not re-locked onto the
        # wall behind (the pipeline counts such frames as misses: HeadBoxOptions.min_support)
        relock_frames=10 ** 6)
    return replace(base, **overrides)


class HeadTracker(TargetTracker):
    def __init__(self, options: TargetOptions, hist: HistogramOptions,
                 rng: np.random.Generator) -> None:
        super().__init__("head", options, hist, rng)

    def adjust(self, centre: tuple[float, float], half: tuple[float, float],
               gain: float, deadband: float = 0.0) -> None:
        """Move the tracked box ``gain`` of the way towards the box ``centre`` +- ``half``
        (a confirming detection); of the centre's offset only what lies beyond ``deadband``
        pixels. Every particle is shifted by the same amount and the reference box is
        rescaled (in log scale), so the particle cloud keeps its shape and the scale from
        depth keeps following the distance."""
        s = self.state
        if s is None:
            return
        e = s.estimate
        off = np.asarray(centre, float) - e[:2]
        n = float(np.hypot(*off))
        d = gain * off * (max(0.0, n - deadband) / n if n > 0 else 0.0)
        s.particles[:, :2] += d[None, :]
        e[:2] = e[:2] + d
        cur = e[2:4] * s.ref_half
        ok = (cur > 0) & (np.asarray(half, float) > 0)
        k = np.where(ok, (np.asarray(half, float) / np.where(ok, cur, 1.0)) ** gain, 1.0)
        s.ref_half = s.ref_half * k


@dataclass(frozen=True)
class HeadBoxOptions:
    """How a Haar detection becomes the tracked head box, and how the tracked box is kept
    honest (its place and size) while it is tracked.

    A frontal Haar box frames eyebrows to mouth: the head (with hair) is wider and taller and
    its centre lies above the box's (``frontal_*``: the tracker's ``head_box_*``). A profile
    box frames most of the head: its centre is the head's (``profile_*``; the frontal factors
    are the tracker's ``head_box_w/h/up``, which also give the face box back). With depth the
    head's width in pixels follows from its distance, since adult head breadth varies little
    (about 15.5 cm, 5-95 % within 1.5 cm; with hair ``head_width_m``): the box's width is
    pulled towards ``head_width_m * fx / z`` (``metric_weight``: 0 the detection's size, 1
    the metric one), z the head's surface depth plus ``centre_behind_m``.
    """

    profile_w: float = 0.9
    profile_h: float = 1.1
    profile_up: float = 0.0  # in profile box heights
    head_width_m: float = 0.16
    centre_behind_m: float = 0.08
    metric_weight: float = 1.0
    #: a detection's box is this far wrong at most: the metric width is used within
    #: [1 / metric_range, metric_range] times the detection's
    metric_range: float = 2.0
    # ---- re-check: a Haar search in a small region around the tracked face, every
    # recheck_every frames, re-centres and re-sizes the head box by recheck_gain
    recheck_every: int = 8
    #: the re-check's pyramid step: its sizes span only recheck_sizes, a coarser step than
    #: the acquisition's finds the face as well at about half the cost
    recheck_scale_factor: float = 1.1
    recheck_gain: float = 0.5
    recheck_pad: float = 0.6  # the region: the face box grown by this many face widths a side
    recheck_sizes: tuple[float, float] = (0.7, 1.45)  # face widths searched, x the current one
    recheck_shift: float = 0.5  # a detection's head centre within this many head widths
    #: ...moves the box only by what lies beyond this many head widths (a detection's centre
    #: is only as good as its framing, +-0.1 face heights: the filter's own fit is finer)
    recheck_deadband: float = 0.3
    recheck_depth_m: float = 0.15  # ...and its depth within this of the head's (with depth)
    recheck_profile_every: int = 2  # the profile cascade on one re-check in this many
    # ---- top check: the head is the top of its person. Every top_check_every frames the
    # foreground (at the head's depth within top_check_band_m, where depth is known) in the
    # box's central columns is followed up from the box's top edge; a run longer than
    # top_check_heads box heights means the box sits on the body (a face-like pattern on a
    # shirt started it while the head was still out of the image, or it slid down). Haar
    # then searches the silhouette above the box, and a face found there that is the top of
    # its person restarts the head on it (0: off)
    top_check_every: int = 4
    top_check_heads: float = 0.6
    top_check_band_m: float = 0.3
    #: ...the region searched: this many head widths either side of the box's centre, faces
    #: top_check_sizes times the tracked face's width
    top_check_pad: float = 1.2
    top_check_sizes: tuple[float, float] = (0.6, 1.6)
    #: ...and when nothing runs on above the box itself, the runs above it shifted this many
    #: box widths to either side: a box on a shoulder has the neck and head running up beside
    #: it, not above it (0: only above)
    top_check_side: float = 1.0
    # ---- depth support (with depth): a head particle loses up to support_weight of its
    # weight by the share of its box's depth samples that are not at the head's depth
    # (within support_gate_m): a box half on the wall is not on the head even where the
    # foreground mask holds the wall (stereo's smeared silhouettes)
    support_weight: float = 0.6
    support_gate_m: float = 0.15
    support_grid: int = 7
    support_core: float = 0.8  # central share of the box sampled
    #: a frame whose estimated box has less support than this is a miss (the head's depth
    #: has left the box: the person walked out and the box sits on the wall)
    min_support: float = 0.2
    #: (with depth and a foreground) every frame the box's centre column moves this share of
    #: the way to the middle of the head's silhouette at its depth (within support_gate_m;
    #: :func:`outline_centre`: the rows of the head's upper 60 % below the crown), where that
    #: outline is clear (0: off). A head's colour is not symmetric once it turns (the face on
    #: one side, hair on the other) and its silhouette is wider in profile (a head is 1.25x
    #: longer than broad) than the metric box: the colour box slid to the face's side
    outline_gain: float = 0.5
    #: ...counting the rows whose extent is outline_widths head widths (wider: a hand or an
    #: arm touches the head there; narrower: no head), clear when outline_min_rows of them do
    outline_widths: tuple[float, float] = (0.4, 1.3)
    outline_min_rows: float = 0.5
    #: ...with the depth of these sources only: a depth camera's silhouette edges are the
    #: colour's; a stereo matcher's (left-view disparity, block matching) spill the head's
    #: depth onto the wall on its left by about half a block, so the outline's middle is
    #: pulled that way (studio stereo fast: 5.8 -> 7.0 px seed 7, 3.1 -> 3.8 seed 11)
    outline_kinds: tuple[str, ...] = ("rgbd",)

    def __post_init__(self) -> None:
        if min(self.profile_w, self.profile_h, self.head_width_m) <= 0:
            raise ValueError("HeadBoxOptions: profile_w, profile_h, head_width_m must be > 0")
        if not 0 <= self.metric_weight <= 1 or self.metric_range < 1:
            raise ValueError("HeadBoxOptions: metric_weight in [0, 1], metric_range >= 1")
        if self.recheck_every < 0 or self.recheck_profile_every < 1:
            raise ValueError("HeadBoxOptions: recheck_every >= 0 (0: never), "
                             "recheck_profile_every >= 1")
        if not 0 < self.recheck_gain <= 1:
            raise ValueError("HeadBoxOptions.recheck_gain lies in (0, 1]")
        if not 0 <= self.support_weight <= 1 or self.support_gate_m <= 0 \
                or self.support_grid < 2 or not 0 < self.support_core <= 1:
            raise ValueError("HeadBoxOptions: support_weight in [0, 1], support_gate_m > 0, "
                             "support_grid >= 2, support_core in (0, 1]")
        if not 0 <= self.outline_gain <= 1 or not 0 < self.outline_min_rows <= 1 \
                or not 0 < self.outline_widths[0] < self.outline_widths[1]:
            raise ValueError("HeadBoxOptions: outline_gain in [0, 1], outline_min_rows in "
                             "(0, 1], outline_widths (lo, hi) with 0 < lo < hi")
        if not set(self.outline_kinds) <= {"rgbd", "stereo"}:
            raise ValueError("HeadBoxOptions.outline_kinds: depth sources among 'rgbd', "
                             "'stereo'")
        if not 0 < self.recheck_sizes[0] < 1 < self.recheck_sizes[1]:
            raise ValueError("HeadBoxOptions.recheck_sizes: (lo < 1 < hi)")
        if self.top_check_every < 0 or self.top_check_heads <= 0 or self.top_check_band_m <= 0 \
                or self.top_check_pad <= 0 or self.top_check_side < 0 \
                or not 0 < self.top_check_sizes[0] < 1 \
                < self.top_check_sizes[1]:
            raise ValueError("HeadBoxOptions: top_check_every >= 0 (0: never), "
                             "top_check_heads, top_check_band_m, top_check_pad > 0, "
                             "top_check_side >= 0, top_check_sizes (lo < 1 < hi)")


def head_box_from_face(box, profile: bool, options: HeadBoxOptions, z: float | None = None,
                       fx: float | None = None,
                       frontal: tuple[float, float, float] = (1.05, 1.3, 0.1)
                       ) -> tuple[float, float, float, float]:
    """The head box ``(cx, cy, half_w, half_h)`` for a face detection ``box`` (x, y, w, h),
    in the box's pixels: ``frontal`` = (width and height in face box widths/heights, centre
    above the box's in face heights) or the options' ``profile_*``. With the head's surface
    depth ``z`` (m) and the
    focal length ``fx`` (same pixels) the width is pulled towards the metric head width (the
    height keeps the box's aspect) and the centre's offset above the face scales with it."""
    x, y, w, h = (float(v) for v in box)
    fw, fh, up = ((options.profile_w, options.profile_h, options.profile_up) if profile
                  else frontal)
    hw, hh = fw * w, fh * h
    if z is not None and fx and math.isfinite(z) and z > 0 and options.metric_weight > 0:
        wm = options.head_width_m * fx / (z + options.centre_behind_m)
        r = float(np.clip(wm / hw, 1.0 / options.metric_range, options.metric_range))
        k = r ** options.metric_weight
        hw, hh = hw * k, hh * k
    # the head's centre lies `up` face heights above the face box's: a share of the head's
    # height, so that a mis-sized detection's centre follows the corrected size
    cy = y + h / 2.0 - (up / fh) * hh
    return (x + w / 2.0, cy, hw / 2.0, hh / 2.0)


def recheck_region(face_box, options: HeadBoxOptions, width: int, height: int):
    """The full-resolution :class:`tracker.face.Region` searched by a re-check of the face box
    ``face_box`` (x, y, w, h, full pixels): the box grown by ``recheck_pad`` face widths,
    face widths ``recheck_sizes`` times the box's."""
    from .face import Region

    x, y, w, h = face_box
    p = options.recheck_pad * w
    lo, hi = options.recheck_sizes
    return Region(int(max(0, math.floor(x - p))), int(max(0, math.floor(y - p))),
                  int(min(width, math.ceil(x + w + p))), int(min(height, math.ceil(y + h + p))),
                  lo * w, hi * w)


def pick_recheck(candidates, centre, head_w: float, options: HeadBoxOptions,
                 depths=None, head_depth: float | None = None):
    """Index of the candidate head box (cx, cy, hw, hh) that confirms the tracked head at
    ``centre`` (width ``head_w``): the nearest within ``recheck_shift`` head widths and, with
    depths, within ``recheck_depth_m`` of ``head_depth``; None if none does."""
    best, best_d = None, math.inf
    for i, c in enumerate(candidates):
        d = math.hypot(c[0] - centre[0], c[1] - centre[1])
        if d > options.recheck_shift * head_w:
            continue
        if depths is not None and head_depth is not None:
            z = depths[i]
            if z is not None and math.isfinite(z) and abs(z - head_depth) > options.recheck_depth_m:
                continue
        if d < best_d:
            best, best_d = i, d
    return best


def depth_support(depth: np.ndarray, centres: np.ndarray, half: np.ndarray, z: float,
                  gate: float, grid: int, core: float) -> np.ndarray:
    """Per box (``centres`` (N, 2), ``half`` (N, 2)), the share of its depth samples (a
    ``grid`` x ``grid`` lattice over the central ``core`` of the box) within ``gate`` of ``z``
    among those not nearer than that (an occluder in front, a hand before the face, is no
    evidence either way); 1 where a box has no such sample."""
    from .histogram import sample_indexes

    idx, inside, _ = sample_indexes(centres, half * core, depth.shape[:2], grid, False)
    d = depth.reshape(-1)[idx]
    with np.errstate(invalid="ignore"):
        fin = inside & np.isfinite(d) & (d >= z - gate)
        on = fin & (np.abs(d - z) <= gate)
    n = fin.sum(axis=1)
    return np.where(n > 0, on.sum(axis=1) / np.maximum(n, 1), 1.0)


def _part_at(mask: np.ndarray, depth: np.ndarray, z: float, gate_m: float, window,
             ix: int, iy: int, r: int, y_end: int) -> np.ndarray | None:
    """The 8-connected part of the silhouette at depth ``z`` (``mask`` within ``gate_m`` of
    it) in ``window`` = (x0, x1, y0, y1) that holds most of the pixels near the seed (window
    coordinates ``ix``, ``iy``: columns within ``r``, rows from ``iy - r`` to ``y_end``), as a
    bool array of the window's shape; None where the window holds no such pixel."""
    import cv2

    x0, x1, y0, y1 = window
    with np.errstate(invalid="ignore"):
        m = mask[y0:y1, x0:x1] & (np.abs(depth[y0:y1, x0:x1] - z) <= gate_m)
    n, lab = cv2.connectedComponents(m.view(np.uint8), connectivity=8)
    if n < 2:
        return None
    near = lab[max(0, iy - r):y_end, max(0, ix - r):ix + r + 1]
    near = near[near > 0]
    if near.size == 0:
        return None
    return lab == int(np.bincount(near).argmax())


def silhouette_head(mask: np.ndarray, depth: np.ndarray, z: float, seed, head_w: float,
                    aspect: float, gate_m: float, max_width: float = 1.6,
                    min_width: float = 0.5):
    """The head box ``(cx, cy, half_w, half_h)`` that the person's silhouette at depth ``z``
    holds around ``seed`` (x, y: a point on the face, e.g. a small Haar box on a turned
    face's eye and cheek), or None when it holds no head there.

    The silhouette is ``mask`` (bool foreground) within ``gate_m`` of ``z`` (``depth`` in
    metres, same size), so wall that the mask holds round the head does not count. Its
    8-connected part under the seed (within a quarter head width) gives the crown: its top
    row over the columns within half a head width of the seed; the head, ``head_w`` wide
    and ``aspect`` times as tall, hangs from it. Its centre column is the median middle of
    the part's rows in the head's upper 60 % (within half a head width of the seed). A
    head is refused when the crown lies below the seed or more than one head height above
    it, when the part reaches the top of the searched window (1.5 head heights above the
    seed: a blob of wall at the head's depth), or when those rows are wider than
    ``max_width`` or narrower than ``min_width`` head widths (a wall blob; a hand or an
    arm's edge)."""
    H, W = mask.shape
    sx, sy = float(seed[0]), float(seed[1])
    hh = head_w * aspect
    x0, x1 = int(max(0, math.floor(sx - 1.5 * head_w))), int(min(W, math.ceil(sx + 1.5 * head_w) + 1))
    y0, y1 = int(max(0, math.floor(sy - 1.5 * hh))), int(min(H, math.ceil(sy + 0.5 * hh) + 1))
    if x1 - x0 < 3 or y1 - y0 < 3:
        return None
    r = max(1, int(round(0.25 * head_w)))
    ix, iy = int(round(sx)) - x0, int(round(sy)) - y0
    part = _part_at(mask, depth, z, gate_m, (x0, x1, y0, y1), ix, iy, r, iy + r + 1)
    if part is None:
        return None
    c0, c1 = max(0, ix - int(round(0.5 * head_w))), ix + int(round(0.5 * head_w)) + 1
    rows = np.flatnonzero(part[:, c0:c1].any(axis=1))
    top = int(rows[0])
    if (top == 0 and y0 > 0) or top > iy or iy - top > hh:
        return None
    band = part[top:top + max(1, int(round(0.6 * hh)))]
    have = band.any(axis=1)
    left = np.argmax(band, axis=1)[have]
    right = band.shape[1] - 1 - np.argmax(band[:, ::-1], axis=1)[have]
    width = float(np.median(right - left + 1))
    if not min_width * head_w <= width <= max_width * head_w:
        return None
    cx = float(np.median((left + right) / 2.0)) + x0
    cx = float(np.clip(cx, sx - 0.5 * head_w, sx + 0.5 * head_w))
    return (cx, y0 + top + hh / 2.0, head_w / 2.0, hh / 2.0)


def outline_centre(mask: np.ndarray, depth: np.ndarray, z: float, seed, head_w: float,
                   head_h: float, gate_m: float, widths: tuple[float, float] = (0.4, 1.3),
                   min_rows: float = 0.5) -> float | None:
    """The middle column of the head's silhouette round ``seed`` (x, y: the tracked head's
    centre), or None where its outline is not clear.

    The silhouette is ``mask`` within ``gate_m`` of the head's depth ``z``; its 8-connected
    part under the seed; the crown is the part's top row over the seed's columns (within
    half a head width). The rows of the head's upper 60 % below the crown (above the ears:
    no neck, no shoulders) count where their extent is ``widths`` head widths (``head_w``
    pixels): a row where a hand or an arm at the head's depth touches the head is wider, a
    row of a hand alone narrower. The outline is clear when at least ``min_rows`` of those
    rows count; the middle is the median of their midpoints."""
    H, W = mask.shape
    sx, sy = float(seed[0]), float(seed[1])
    x0, x1 = int(max(0, math.floor(sx - 1.2 * head_w))), int(min(W, math.ceil(sx + 1.2 * head_w) + 1))
    y0, y1 = int(max(0, math.floor(sy - 1.2 * head_h))), int(min(H, math.ceil(sy) + 1))
    if x1 - x0 < 3 or y1 - y0 < 3:
        return None
    ix, iy = int(round(sx)) - x0, min(int(round(sy)) - y0, y1 - y0 - 1)
    r = max(1, int(round(0.25 * head_w)))
    part = _part_at(mask, depth, z, gate_m, (x0, x1, y0, y1), ix, iy, r, iy + 1)
    if part is None:
        return None
    c0, c1 = max(0, ix - int(round(0.5 * head_w))), ix + int(round(0.5 * head_w)) + 1
    rows = np.flatnonzero(part[:, c0:c1].any(axis=1))
    if rows.size == 0 or (rows[0] == 0 and y0 > 0):
        return None  # no crown in the window: the part reaches above the head
    top = int(rows[0])
    band = part[top:top + max(2, int(round(0.6 * head_h)))]
    have = band.any(axis=1)
    left = np.argmax(band, axis=1)
    right = band.shape[1] - 1 - np.argmax(band[:, ::-1], axis=1)
    width = right - left + 1
    ok = have & (width >= widths[0] * head_w) & (width <= widths[1] * head_w)
    if ok.sum() < min_rows * band.shape[0]:
        return None
    return float(np.median((left[ok] + right[ok]) / 2.0)) + x0


def foreground_above(mask: np.ndarray, depth: np.ndarray | None, z: float | None, box,
                     gate_m: float, columns=(-0.25, 0.0, 0.25)) -> float:
    """How far the person goes on above the box ``box`` (x, y, w, h; the mask's pixels): in
    each of the box's ``columns`` (offsets from its centre, in box widths) the number of
    rows of ``mask`` (and, with ``depth`` and ``z``, within ``gate_m`` of ``z`` where the
    depth is known: holes count as the person) running up without a gap from the row above
    the box's top edge; the median over the columns, in pixels. 0 for a box at the top."""
    x, y, w, _ = box
    H, W = mask.shape[:2]
    top = int(min(H, np.floor(y)))
    if top <= 0:
        return 0.0
    xs = np.clip(np.rint(x + w / 2 + w * np.asarray(columns, float)).astype(np.intp), 0, W - 1)
    on = mask[:top, xs].astype(bool)
    if depth is not None and z is not None:
        with np.errstate(invalid="ignore"):
            on &= ~(np.abs(depth[:top, xs] - z) > gate_m)
    off = ~on[::-1]
    run = np.where(off.any(axis=0), off.argmax(axis=0), top)
    return float(np.median(run))
