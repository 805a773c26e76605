"""Stage 2: foreground (the person) by colour + depth background subtraction.

The paper (section 3.2) learns a background from the first frames, assumed empty: the mean depth
per pixel and a per-pixel HSI colour Gaussian. A pixel is foreground when it is nearer than the
background depth AND its colour deviates from the background Gaussian; the intersection is cleaned
up by morphology. This module does that and adds what a desk user needs:

- **Illumination.** Before the colour test the frame is divided by a robust global per-channel
  gain field (median ratios of frame to background over pixels believed to be background,
  globally and per tile of a coarse grid, interpolated), so a lamp switched on, a light from one
  side or an automatic white-balance step does not flood the mask. Background pixels then
  adapt slowly (exponential forgetting of mean and variance), never where the person is.
- **Hue without wrap-around or noise.** The colour Gaussian lives in the Cartesian form of the HSI
  cone, ``(S cos 2piH, S sin 2piH, I)``: hue is circular by construction, its weight vanishes with
  the saturation (where hue is meaningless), and the chroma of dark pixels (``I`` below
  ``dark_intensity``) is shrunk towards grey because it is mostly sensor noise there.
- **Depth holes.** Explicit rules, see :func:`depth_decision`.
- **A person already in view.** ``person_hint`` pixels are never learned. Pixels that have no
  background estimate yet are completed from the frames in which they are seen as background (the
  person moved); until then the depth background there is interpolated from the surrounding known
  background (push-pull fill) and the colour test abstains (RGB-D: depth decides; colour only:
  such a pixel is foreground iff it is inside the hint). Without any hint, a person learned into
  the background is recovered as they move: nothing stands behind the background, so a pixel
  measured farther than it for ``recede_frames`` frames takes the new depth.
- **Bad input.** Blank (black or saturated) frames give an empty mask and are not learned; a
  depth map with almost no measurements counts as no depth.

docs/foreground.md has the rules in one table, the hint contract and the measured IoU.

Everything runs at a reduced processing resolution (``processing_width``) in float32 with OpenCV
primitives; the masks are upsampled to the input resolution at the end. ``python -m
tracker.foreground --bench`` prints the median cost per 640x480 frame.
"""

from __future__ import annotations

import argparse
import math
import os
import time
from dataclasses import dataclass, field
from functools import cached_property, lru_cache
from typing import Mapping

import cv2
import numpy as np

from .color import bgr_to_hsi
from .errors import ConfigError, InputError

__all__ = [
    "ForegroundOptions",
    "ForegroundResult",
    "Foreground",
    "PreparedInput",
    "Decision",
    "color_features",
    "color_deviation",
    "depth_decision",
    "estimate_gain_field",
    "push_pull_fill",
]


# ---------------------------------------------------------------------------------------- options
@dataclass(frozen=True)
class ForegroundOptions:
    """Every threshold of the foreground stage. Distances in metres, sizes in processing pixels."""

    #: frames that build the initial background model (the paper assumes they hold no person)
    learn_frames: int = 30
    #: a pixel needs this share of ``learn_frames`` samples to count as learned at the end of
    #: learning; otherwise it stays unknown and is completed later
    learn_min_fraction: float = 0.2
    #: samples an unknown pixel needs (seen as background) before it counts as learned
    complete_samples: int = 8
    #: width the stage works at (the height follows the aspect ratio); >= input width: full size
    processing_width: int = 160

    #: a frame whose every processing pixel is at or below blank_levels[0], or at or above
    #: blank_levels[1] (8-bit, all channels), is blank: an empty mask and no learning
    blank_levels: tuple[int, int] = (6, 250)

    # depth model
    use_depth: bool = True
    #: depth foreground: nearer than the background by margin_m + margin_rel * background depth
    depth_margin_m: float = 0.06
    depth_margin_rel: float = 0.03
    #: nearer than the background by more than this: foreground on depth alone, colour not asked
    #: (``math.inf`` gives the paper's plain AND of the two masks)
    strong_depth_margin_m: float = 0.30
    #: a pixel with no measurement now is a foreground candidate within this radius of measured
    #: depth-foreground pixels (hair, silhouette edges: depth holes hug the person); a
    #: candidate is foreground only if the colour model (not an abstention) confirms it
    hole_radius: int = 3
    #: where no background depth is known and none can be interpolated, a measured pixel is
    #: depth-foreground when nearer than this (the distance band a seated user occupies)
    max_person_distance_m: float = 2.5
    #: share of learning samples with a measurement below which the background counts as a hole
    depth_valid_fraction: float = 0.3
    #: a frame whose depth map has fewer measured pixels than this share is treated as having
    #: no depth (a dropped-out or blank depth stream), so colour alone decides
    min_depth_fraction: float = 0.05
    #: a learned pixel measured farther than its background (by the depth margin) this many
    #: frames in a row takes the new depth and forgets its colour model (0: never)
    recede_frames: int = 3

    # colour model
    use_color: bool = True
    #: chroma deviation (Mahalanobis radius over the two chroma axes) in standard deviations
    color_k_sigma: float = 3.5
    #: intensity deviation in standard deviations (after the global gain correction)
    intensity_k_sigma: float = 4.0
    min_sigma_chroma: float = 0.015
    min_sigma_intensity: float = 0.035
    #: below this intensity the chroma is shrunk linearly towards grey (sensor noise dominates)
    dark_intensity: float = 0.12
    #: a pixel with the background's chroma and between this share of its intensity and all of
    #: it is a cast shadow, not foreground (0: no shadow model)
    shadow_min_ratio: float = 0.0

    # illumination
    normalize_illumination: bool = True
    #: gains are medians over a lattice of samples gain_sample_step processing pixels apart,
    #: taken where the background is believed visible: one global gain (needs
    #: gain_min_samples) and one per tile of a (columns, rows) grid (needs gain_min_tile_samples,
    #: else interpolated from the neighbouring tiles), interpolated bilinearly between tile
    #: centres, so a light from one side is corrected too; (1, 1) gives a single global gain;
    #: gains are bounded by max_gain
    gain_sample_step: int = 3
    gain_tiles: tuple[int, int] = (4, 3)
    gain_min_samples: int = 100
    gain_min_tile_samples: int = 12
    #: 8-bit level from which a channel counts as clipped (a lower bound on the true value)
    saturation_level: int = 250
    max_gain: float = 4.0

    # adaptation
    adapt_rate: float = 0.02
    depth_adapt_rate: float = 0.02
    #: background pixels this close to the foreground (or the hint) neither adapt nor complete
    adapt_margin: int = 3

    # clean-up (kernel sizes; 0 or 1 disables)
    open_size: int = 3
    close_size: int = 5
    #: connected components smaller than this share of the processing image are dropped (0: off)
    min_blob_fraction: float = 0.002

    @classmethod
    def paper(cls, **overrides) -> "ForegroundOptions":
        """The paper's section 3.2 as published: a static background (no adaptation, no
        illumination correction) and the plain AND of the depth and colour masks."""
        base = dict(adapt_rate=0.0, depth_adapt_rate=0.0, normalize_illumination=False,
                    strong_depth_margin_m=math.inf, recede_frames=0)
        base.update(overrides)
        return cls(**base)

    def __post_init__(self) -> None:
        def need(cond: bool, what: str) -> None:
            if not cond:
                raise ConfigError(f"foreground options: {what}; fix the tracker settings")

        need(self.learn_frames >= 1, f"learn_frames must be >= 1 (got {self.learn_frames})")
        need(0.0 < self.learn_min_fraction <= 1.0, "learn_min_fraction must be in (0, 1]")
        need(self.complete_samples >= 1, "complete_samples must be >= 1")
        need(self.processing_width >= 16, "processing_width must be >= 16")
        need(len(self.blank_levels) == 2 and 0 <= self.blank_levels[0] < self.blank_levels[1]
             <= 255, "blank_levels must be two 8-bit levels, dark < bright")
        need(self.depth_margin_m >= 0 and self.depth_margin_rel >= 0,
             "depth margins must be >= 0")
        need(self.strong_depth_margin_m >= self.depth_margin_m,
             "strong_depth_margin_m must be >= depth_margin_m")
        need(self.hole_radius >= 0 and self.adapt_margin >= 0, "radii must be >= 0")
        need(self.max_person_distance_m > 0, "max_person_distance_m must be > 0")
        need(0.0 <= self.depth_valid_fraction <= 1.0, "depth_valid_fraction must be in [0, 1]")
        need(self.recede_frames >= 0, "recede_frames must be >= 0")
        need(0.0 <= self.min_depth_fraction <= 1.0, "min_depth_fraction must be in [0, 1]")
        need(self.color_k_sigma > 0 and self.intensity_k_sigma > 0, "k_sigma must be > 0")
        need(self.min_sigma_chroma > 0 and self.min_sigma_intensity > 0,
             "minimum sigmas must be > 0")
        need(0.0 < self.dark_intensity < 1.0, "dark_intensity must be in (0, 1)")
        need(0.0 <= self.shadow_min_ratio < 1.0, "shadow_min_ratio must be in [0, 1)")
        need(self.gain_sample_step >= 1 and self.gain_min_samples >= 1
             and self.gain_min_tile_samples >= 1, "gain sampling must be >= 1")
        need(len(self.gain_tiles) == 2 and min(self.gain_tiles) >= 1,
             "gain_tiles must be two positive integers (columns, rows)")
        need(self.max_gain > 1.0, "max_gain must be > 1")
        need(128 <= self.saturation_level <= 255, "saturation_level must be in 128..255")
        need(0.0 <= self.adapt_rate <= 1.0 and 0.0 <= self.depth_adapt_rate <= 1.0,
             "adaptation rates must be in [0, 1]")
        need(self.open_size >= 0 and self.close_size >= 0, "morphology sizes must be >= 0")
        need(0.0 <= self.min_blob_fraction < 1.0, "min_blob_fraction must be in [0, 1)")
        need(self.use_depth or self.use_color, "use_depth and use_color cannot both be off")


def _nearest_up(m: np.ndarray, size: tuple[int, int]) -> np.ndarray:
    if (m.shape[1], m.shape[0]) == size:
        out = m.copy()
    else:
        out = cv2.resize(m.view(np.uint8), size, interpolation=cv2.INTER_NEAREST).view(bool)
    out.flags.writeable = False
    return out


@dataclass(frozen=True)
class ForegroundResult:
    """One frame's foreground. Masks are HxW bool at the input resolution, read-only.

    ``mask`` is the stage's answer. ``color_mask`` (the colour model's own vote, including its
    rules for pixels without a model) and ``depth_mask`` (the depth model's vote on measured
    pixels, rules 1-2 of :func:`depth_decision`; ``None`` without depth) are upsampled from the
    processing resolution on first access only, so a caller that does not look at them does not
    pay for them.
    """

    mask: np.ndarray
    ready: bool  # the initial learning is complete
    learned_fraction: float  # share of pixels with a background estimate (colour, else depth)
    timings_ms: Mapping[str, float] = field(default_factory=dict)
    mask_small: np.ndarray | None = field(default=None, repr=False)  # processing resolution
    color_small: np.ndarray | None = field(default=None, repr=False)
    depth_small: np.ndarray | None = field(default=None, repr=False)

    def __post_init__(self) -> None:
        self.mask.flags.writeable = False
        for a in (self.mask_small, self.color_small, self.depth_small):
            if a is not None:
                a.flags.writeable = False

    def mask_at(self, width: int, height: int) -> np.ndarray:
        """The mask at another resolution (e.g. a later stage's working size), resized from the
        processing-resolution mask (nearest neighbour), which is cheaper than from ``mask``."""
        src = self.mask if self.mask_small is None else self.mask_small
        if (src.shape[1], src.shape[0]) == (width, height):
            return src
        return _nearest_up(src, (int(width), int(height)))

    @cached_property
    def color_mask(self) -> np.ndarray:
        if self.color_small is None:
            return self.mask
        return _nearest_up(self.color_small, (self.mask.shape[1], self.mask.shape[0]))

    @cached_property
    def depth_mask(self) -> np.ndarray | None:
        if self.depth_small is None:
            return None
        return _nearest_up(self.depth_small, (self.mask.shape[1], self.mask.shape[0]))


@dataclass(frozen=True)
class PreparedInput:
    """:meth:`Foreground.prepare`'s result: one frame at the processing size. ``x``: float32
    BGR; ``z``: float32 metres with NaN unknown, ``None`` without (usable) depth; ``size``: the
    input frame's (width, height); ``ms``: what preparing it cost."""

    x: np.ndarray
    z: np.ndarray | None
    size: tuple[int, int]
    ms: float = 0.0


@dataclass(frozen=True, eq=False)
class Decision:
    """:meth:`Foreground.decide`'s result: one frame's masks from the model as it was, and what
    :meth:`Foreground.learn` needs to learn from the frame. ``mask`` (input resolution,
    read-only) and ``ready`` are what the frame's :class:`ForegroundResult` will say."""

    owner: object
    generation: int  # the owner's relearn() count when made
    frames: int  # the owner's learned-frame count when made
    blank: bool
    ready: bool
    mask: np.ndarray
    mask_small: np.ndarray
    color_vote: np.ndarray | None
    depth_vote: np.ndarray | None
    holes: np.ndarray | None
    x: np.ndarray
    feat: np.ndarray | None
    z: np.ndarray | None
    use_color: bool
    times: dict
    t0: float

    @property
    def ms(self) -> float:
        """Milliseconds from the frame's preparation to the end of the decision."""
        return sum(self.times.values())


# ---------------------------------------------------------------------------- pure functions
def color_features(bgr: np.ndarray, dark_intensity: float) -> np.ndarray:
    """(h, w, 3) BGR (uint8 or float in 0..255) -> float32 ``(S cos 2piH, S sin 2piH, I)``.

    The chroma of pixels darker than ``dark_intensity`` is scaled by ``I / dark_intensity``.
    """
    # the HSI of tracker.color without its angle: cos and sin of the hue angle are the
    # opponent axes (r - (g + b) / 2, sqrt(3) / 2 (g - b)) over their length, so no atan2,
    # cos or sin is needed (the same values to float32 rounding)
    a = np.asarray(bgr, dtype=np.float32)
    shape = a.shape
    # contiguous planes (cheaper than cv2.split for float32), every operation in place where
    # it can be: the same float32 products and sums in the same order as the plain formulas
    # (identical values), fewer and faster passes
    b, g, r = np.ascontiguousarray(np.moveaxis(a.reshape(-1, 1, 3) if a.ndim != 3 else a, -1, 0))
    gb = g + b
    i = r + gb
    i *= np.float32(1.0 / (3.0 * 255.0))
    mn = np.minimum(r, g)
    np.minimum(mn, b, out=mn)
    mn *= np.float32(1.0 / 255.0)
    gb *= np.float32(0.5)
    den = np.subtract(r, gb, out=r)  # r - (g + b) / 2
    num = np.subtract(g, b, out=g)
    num *= np.float32(0.8660254)  # sqrt(3) / 2 (g - b)
    norm = den * den
    norm += num * num
    np.sqrt(norm, out=norm)
    # S = 1 - min / I (0 for black); S is 0 for grey pixels (hue 0: cos 1, sin 0, times S)
    s = np.maximum(i, np.float32(1e-6))
    np.divide(mn, s, out=s)
    np.subtract(np.float32(1.0), s, out=s)
    keep = (i > 1e-6) & (s > 1e-6) & (norm > 0)
    # = np.divide(s, norm, where=keep) onto zeros: the division everywhere (the same IEEE
    # quotients where keep), the rest zeroed by OpenCV's masked copy (numpy's masked loops
    # are several times slower)
    with np.errstate(divide="ignore", invalid="ignore"):
        w = np.divide(s, norm, out=s)
    cv2.copyTo(np.zeros(i.shape, np.float32), (~keep).view(np.uint8), w)
    dark = np.multiply(i, np.float32(1.0 / dark_intensity), out=mn)
    np.minimum(dark, np.float32(1.0), out=dark)
    w *= dark
    den *= w
    num *= w
    return cv2.merge((den, num, i)).reshape(shape)


@lru_cache(maxsize=8)
def _floors(min_sigma_chroma: float, min_sigma_intensity: float) -> np.ndarray:
    f = np.array([min_sigma_chroma ** 2, min_sigma_chroma ** 2, min_sigma_intensity ** 2],
                 np.float32)
    f.flags.writeable = False
    return f


@lru_cache(maxsize=8)
def _floor_image(shape: tuple[int, ...], min_sigma_chroma: float,
                 min_sigma_intensity: float) -> np.ndarray:
    """:func:`_floors` repeated to ``shape``: numpy's maximum against a (3,) array loops three
    elements at a time (measured 0.1 ms at 160x120), against a same-shaped one it is a single
    vector loop (the same values)."""
    f = np.ascontiguousarray(np.broadcast_to(_floors(min_sigma_chroma, min_sigma_intensity),
                                             shape))
    f.flags.writeable = False
    return f


def color_deviation(feat: np.ndarray, mean: np.ndarray, var: np.ndarray,
                    options: ForegroundOptions) -> np.ndarray:
    """Per-pixel colour test: True where ``feat`` is outside the background Gaussian.

    With ``shadow_min_ratio > 0`` a pixel whose chroma matches and whose intensity is between
    ``shadow_min_ratio`` and 1 times the background's is a cast shadow, not a deviation.
    """
    d = feat - mean
    d *= d
    # the variance floors of the three channels in one (contiguous) pass, then the squared
    # deviations over them: the same float32 values as per channel, fewer strided passes
    floors = (_floor_image(var.shape, options.min_sigma_chroma, options.min_sigma_intensity)
              if var.ndim == 3 else _floors(options.min_sigma_chroma, options.min_sigma_intensity))
    v = np.maximum(var, floors)
    # the intensity test before the division (v's intensity channel is max(var, floor_i))
    int_dev = d[..., 2] > v[..., 2] * np.float32(options.intensity_k_sigma ** 2)
    q = np.divide(d, v, out=v)
    chroma2 = q[..., 0] + q[..., 1]
    chroma_dev = chroma2 > np.float32(options.color_k_sigma ** 2)
    if options.shadow_min_ratio > 0:
        i, mi = feat[..., 2], mean[..., 2]
        shadow = (i < mi) & (i >= np.float32(options.shadow_min_ratio) * mi)
        int_dev &= ~shadow
    return chroma_dev | int_dev


@lru_cache(maxsize=16)
def _ellipse(size: int) -> np.ndarray:
    """The elliptic structuring element of a side (made once per size)."""
    k = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (size, size))
    k.flags.writeable = False
    return k


def _dilate(mask: np.ndarray, radius: int) -> np.ndarray:
    if radius <= 0:
        return mask
    return cv2.dilate(mask.view(np.uint8), _ellipse(2 * radius + 1)).view(bool)


def depth_decision(z: np.ndarray, bg: np.ndarray, options: ForegroundOptions
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The depth model's vote. ``z`` current depth, ``bg`` background depth (NaN: unknown;
    both finite elsewhere).

    Rules (``bg`` here already holds the interpolated background where none was learned):

    1. measured now, background known: foreground iff ``z < bg - (margin_m + margin_rel * bg)``;
    2. measured now, no background at all (nothing to interpolate from): foreground iff
       ``z < max_person_distance_m``;
    3. no measurement now: a *candidate* iff within ``hole_radius`` of a pixel that is
       foreground by rule 1 or 2 (hair and silhouette edges, where depth cameras leave holes);
       candidates become foreground only if the colour test confirms them.

    Returns ``(measured, candidates, strong)``: foreground by rules 1-2, hole candidates by
    rule 3, and the measured pixels nearer than the background by at least
    ``strong_depth_margin_m`` (or by rule 2), which need no colour confirmation.
    """
    valid = np.isfinite(z)
    known = np.isfinite(bg)
    with np.errstate(invalid="ignore"):
        gap = bg - z  # NaN where either is unknown: every comparison below is False there
        thr = np.float32(options.depth_margin_m) + np.float32(options.depth_margin_rel) * bg
        measured = gap > thr  # = valid & known & (gap > thr)
        strong = gap > np.float32(options.strong_depth_margin_m)
        if not known.all():
            far_band = valid & ~known & (z < np.float32(options.max_person_distance_m))
            measured |= far_band
            strong |= far_band
    candidates = ~valid & _dilate(measured, options.hole_radius)
    return measured, candidates, strong


def _median_along_last(v: np.ndarray, n: np.ndarray) -> np.ndarray:
    """Median over the last axis of ``v`` whose invalid entries are NaN (``n`` valid each)."""
    srt = np.sort(v, axis=-1).reshape(-1, v.shape[-1])  # NaN sort last
    n = np.broadcast_to(n, v.shape[:-1]).ravel()
    rows = np.arange(srt.shape[0])
    lo = srt[rows, np.maximum((n - 1) // 2, 0)]
    hi = srt[rows, np.maximum(n // 2, 0)]
    return (0.5 * (lo + hi)).reshape(v.shape[:-1])


def estimate_gain_field(x: np.ndarray, bg_bgr: np.ndarray, usable: np.ndarray,
                        tiles: tuple[int, int], min_samples: int, min_tile_samples: int,
                        max_gain: float) -> tuple[np.ndarray, np.ndarray]:
    """Robust illumination gains of frame ``x`` against background ``bg_bgr``, per channel.

    ``x``, ``bg_bgr``: (Ly, Lx, 3) float32 in 0..255, sampled on a regular lattice;
    ``usable``: (Ly, Lx) bool, the samples believed to be background. ``tiles`` = (columns,
    rows); Ly and Lx must be multiples of them. A sample counts when neither dark nor saturated.

    Returns ``(global_gain (3,), tile_gains (rows, columns, 3))``: medians of ``x / bg`` over
    all samples and per tile. Tiles with fewer than ``min_tile_samples`` samples take the global
    gain; with fewer than ``min_samples`` samples overall every gain is 1. Gains are clipped
    to ``[1/max_gain, max_gain]``.
    """
    tx, ty = tiles
    c = (bg_bgr > 12) & (bg_bgr < 243) & (x < 254)  # all channels at once
    ok = usable & c[..., 0] & c[..., 1] & c[..., 2]
    n = int(np.count_nonzero(ok))
    ones = np.ones(3, np.float32)
    if n < min_samples:
        return ones, np.ones((ty, tx, 3), np.float32)
    r = x / np.maximum(bg_bgr, np.float32(1.0))
    # the global median of the n usable samples: their two middle order statistics
    lo, hi = (n - 1) // 2, n // 2
    part = np.partition(r[ok], (lo, hi) if hi > lo else lo, axis=0)
    g = 0.5 * (part[lo] + part[hi])
    # (np.minimum(np.maximum()) is np.clip without its Python-level overhead)
    g = np.minimum(np.maximum(g, 1.0 / max_gain), max_gain).astype(np.float32)
    r[~ok] = np.nan
    ly, lx = ok.shape
    if tx * ty == 1:
        return g, g.reshape(1, 1, 3)
    ky, kx = ly // ty, lx // tx
    rt = r.reshape(ty, ky, tx, kx, 3).transpose(0, 2, 4, 1, 3).reshape(ty, tx, 3, ky * kx)
    cnt = ok.reshape(ty, ky, tx, kx).sum(axis=(1, 3))
    tg = _median_along_last(rt, np.broadcast_to(cnt[..., None], (ty, tx, 3)))
    enough = cnt >= min_tile_samples
    if not enough.any():
        tg = np.broadcast_to(g, (ty, tx, 3))
    elif not enough.all():  # thin tiles (the person, glare) take their neighbours' gains
        tg = np.stack([push_pull_fill(tg[..., c], enough) for c in range(3)], axis=-1)
    return g, np.minimum(np.maximum(tg, 1.0 / max_gain), max_gain).astype(np.float32)


def push_pull_fill(values: np.ndarray, known: np.ndarray) -> np.ndarray:
    """Fill the unknown pixels of a 2D float image from the known ones (push-pull pyramid).

    Known pixels keep their value; unknown ones get a smooth interpolation of the nearest known
    surroundings. Returns NaN everywhere when nothing is known.
    """
    v = np.where(known, values, 0.0).astype(np.float32)
    w = known.astype(np.float32)
    if not w.any():
        return np.full(values.shape, np.nan, np.float32)
    levels: list[tuple[np.ndarray, np.ndarray]] = []
    while True:
        levels.append((v, w))
        h, wd = v.shape
        if h <= 2 or wd <= 2:
            break
        size = ((wd + 1) // 2, (h + 1) // 2)
        v = cv2.resize(v * 1.0, size, interpolation=cv2.INTER_AREA)
        w = cv2.resize(w, size, interpolation=cv2.INTER_AREA)
    # coarsest level: normalise (weights > 0 somewhere since something is known)
    v, w = levels[-1]
    with np.errstate(invalid="ignore", divide="ignore"):
        cur = np.where(w > 0, v / np.maximum(w, 1e-12), np.nan).astype(np.float32)
    if np.isnan(cur).any():
        cur = np.where(np.isnan(cur), np.nanmean(cur), cur).astype(np.float32)
    for v, w in reversed(levels[:-1]):
        up = cv2.resize(cur, (v.shape[1], v.shape[0]), interpolation=cv2.INTER_LINEAR)
        with np.errstate(invalid="ignore", divide="ignore"):
            own = v / np.maximum(w, 1e-12)
        a = np.minimum(w, 1.0)
        cur = (a * np.where(w > 0, own, 0.0) + (1.0 - a) * up).astype(np.float32)
    return np.where(known, values, cur).astype(np.float32)


def clean_mask(mask: np.ndarray, options: ForegroundOptions) -> np.ndarray:
    """Opening, closing and small-component removal of a bool mask (processing resolution)."""
    m = mask.view(np.uint8)
    if options.open_size > 1:
        m = cv2.morphologyEx(m, cv2.MORPH_OPEN, _ellipse(options.open_size))
    if options.close_size > 1:
        m = cv2.morphologyEx(m, cv2.MORPH_CLOSE, _ellipse(options.close_size))
    if options.min_blob_fraction > 0 and m.any():
        n, lab, stats, _ = cv2.connectedComponentsWithStats(m, connectivity=8)
        if n > 1:
            keep = stats[:, cv2.CC_STAT_AREA] >= options.min_blob_fraction * m.size
            keep[0] = False
            if not keep[1:].all():  # else the mask stays as it is
                m = np.take(keep, lab).view(np.uint8)
    return m.astype(bool, copy=False)


@lru_cache(maxsize=8)
def _area_threshold(f: int) -> int:
    """The fewest set pixels of an f x f block of a 0/1 uint8 image that OpenCV's
    ``INTER_AREA`` shrink by f gives a non-zero value (measured once: OpenCV's rounding
    differs between its shrink paths)."""
    n = f * f
    img = np.zeros((f, f * (n + 1)), np.uint8)
    for c in range(n + 1):
        blk = np.zeros(n, np.uint8)
        blk[:c] = 1
        img[:, c * f:(c + 1) * f] = blk.reshape(f, f)
    out = cv2.resize(img, (n + 1, 1), interpolation=cv2.INTER_AREA)[0]
    return int(np.argmax(out > 0)) if (out > 0).any() else n + 1


# ------------------------------------------------------------------------------------- stage
#: :meth:`Foreground.box_hint` computes at the processing size for up to this many boxes
#: (2^n - 1 inclusion-exclusion terms); more go through an input-sized image
_BOX_HINT_MAX = 4


class Foreground:
    """Colour + depth background subtraction with a slowly adapting, self-completing model."""

    def __init__(self, options: ForegroundOptions, width: int, height: int) -> None:
        if width < 1 or height < 1:
            raise ConfigError(f"foreground: image size must be positive (got {width}x{height})")
        self.options = options
        self.width = int(width)
        self.height = int(height)
        pw = min(options.processing_width, self.width)
        self.pw = pw
        self.ph = max(1, int(round(self.height * pw / self.width)))
        # the gain lattice: a whole number of samples per tile, spread over the image
        tx, ty = options.gain_tiles
        step = options.gain_sample_step
        ly = max(ty, (self.ph // step) // ty * ty)
        lx = max(tx, (self.pw // step) // tx * tx)
        self._lat_y = ((np.arange(ly) + 0.5) * self.ph / ly).astype(np.intp)
        self._lat_x = ((np.arange(lx) + 0.5) * self.pw / lx).astype(np.intp)
        # the lattice's flat pixel indexes, (ly, lx): np.take on them is cheaper than np.ix_
        self._lat = self._lat_y[:, None] * self.pw + self._lat_x[None, :]
        self.relearn()

    # ------------------------------------------------------------------ state
    def relearn(self) -> None:
        """Forget the background; the next ``learn_frames`` frames build a new one."""
        shp = (self.ph, self.pw)
        self._frames = 0
        self._generation = getattr(self, "_generation", -1) + 1
        # colour: accumulation sums (learning and completion), then an adaptive Gaussian
        self._c_cnt = np.zeros(shp, np.float32)
        self._c_s1 = np.zeros(shp + (3,), np.float32)
        self._c_s2 = np.zeros(shp + (3,), np.float32)
        self._c_bgr = np.zeros(shp + (3,), np.float32)  # BGR sums, then BGR mean (for gains)
        self._c_known = np.zeros(shp, bool)  # learned (final, adaptive)
        self._c_model = np.zeros(shp, bool)  # has a model to test against (incl. provisional)
        self._c_mean = np.zeros(shp + (3,), np.float32)
        self._c_var = np.zeros(shp + (3,), np.float32)
        self._bgr_mean = np.zeros(shp + (3,), np.float32)
        # depth
        self._z_obs = np.zeros(shp, np.float32)  # frames seen as background
        self._z_cnt = np.zeros(shp, np.float32)  # ... with a measurement
        self._z_sum = np.zeros(shp, np.float32)
        self._z_known = np.zeros(shp, bool)
        self._z_complete = False  # every pixel's depth background is learned
        self._z_hole = np.zeros(shp, bool)  # background seen but (almost) never measured
        self._z_mean = np.full(shp, np.nan, np.float32)
        self._z_fill: np.ndarray | None = None  # interpolated background, refreshed on change
        self._z_fill_dirty = True
        self._recede = np.zeros(shp, np.uint16)  # frames in a row seen behind the background
        self._exclude = np.zeros(shp, bool)  # previous frame's no-learn zone
        self._hinted = np.zeros(shp, bool)  # pixels the hint has covered at least once
        self._gains = np.ones(3, np.float32)
        tx, ty = self.options.gain_tiles
        self._gain_tiles = np.ones((ty, tx, 3), np.float32)

    @property
    def processing_size(self) -> tuple[int, int]:
        """(width, height) the stage works at; a ``person_hint`` may be given at this size."""
        return self.pw, self.ph

    @property
    def ready(self) -> bool:
        return self._frames >= self.options.learn_frames

    @property
    def gains(self) -> np.ndarray:
        """The last global per-channel (B, G, R) illumination gain against the background."""
        return self._gains.copy()

    @property
    def tile_gains(self) -> np.ndarray:
        """The last per-tile gains, (rows, columns, 3) BGR."""
        return self._gain_tiles.copy()

    def known_mask(self) -> np.ndarray:
        """HxW bool (input resolution): pixels whose colour background is modelled (final or
        provisional); with colour off, those whose depth background is learned."""
        m = self._c_model if self.options.use_color else np.isfinite(self._z_mean)
        return self._upsample(m)

    def background(self) -> tuple[np.ndarray, np.ndarray]:
        """The model at processing resolution, for display: (BGR uint8 mean in the gain-corrected
        space, background depth in metres with NaN where not learned)."""
        bgr = np.clip(self._bgr_mean, 0, 255).astype(np.uint8)
        bgr[~self._c_model] = 0
        return bgr, self._z_mean.copy()

    # ------------------------------------------------------------------ main
    def prepare(self, color_bgr: np.ndarray, depth_m: np.ndarray | None,
                halved: np.ndarray | None = None) -> "PreparedInput":
        """The part of :meth:`process` that depends on the frame alone (no model state):
        validation, the colour image and the depth map at the processing size. Thread-safe
        (it reads only the stage's sizes and options), so it can run ahead of the model in
        another thread (:mod:`tracker.pipelined`); pass the result to :meth:`process`.
        ``halved``: ``color_bgr`` already shrunk to half its size with ``INTER_AREA`` (the
        first step of the downsampling, saved when a caller has it anyway)."""
        o = self.options
        t0 = time.perf_counter()
        H, W = self.height, self.width
        color_bgr = np.asarray(color_bgr)
        if color_bgr.shape != (H, W, 3) or color_bgr.dtype != np.uint8:
            raise InputError(f"foreground: expected a {W}x{H} 8-bit BGR colour image, got shape "
                             f"{color_bgr.shape} {color_bgr.dtype}; check the source's size")
        use_depth = o.use_depth and depth_m is not None
        size = (self.pw, self.ph)
        small_full = (self.pw, self.ph) == (W, H)
        x = self._downsample(color_bgr, halved).astype(np.float32)
        z = None
        if use_depth:
            d = np.asarray(depth_m, dtype=np.float32)
            if d.shape != (H, W):
                raise InputError(f"foreground: expected a {W}x{H} depth map, got shape {d.shape};"
                                 " the depth must be registered to the colour image")
            f = W // self.pw
            if small_full:
                z = d
            elif f * self.pw == W and f * self.ph == H:
                z = d[::f, ::f]  # what INTER_NEAREST picks at an integer factor, without a copy
            else:
                z = cv2.resize(d, size, interpolation=cv2.INTER_NEAREST)
            z = np.array(z, dtype=np.float32)  # contiguous, owned
            # measured: positive and finite (NaN fails both comparisons)
            ok = (z > 0) & (z < np.float32(np.inf))
            # (OpenCV's masked copy: numpy's boolean-masked copyto is several times slower)
            cv2.copyTo(np.full(z.shape, np.nan, np.float32), (~ok).view(np.uint8), z)
            if np.count_nonzero(ok) < o.min_depth_fraction * ok.size:  # depth dropped out:
                z = None  # colour decides
        return PreparedInput(x=x, z=z, size=(W, H), ms=(time.perf_counter() - t0) * 1e3)

    def process(self, color_bgr: np.ndarray, depth_m: np.ndarray | None,
                person_hint: np.ndarray | None = None,
                prepared: "PreparedInput | None" = None) -> ForegroundResult:
        """Segment one frame and learn from it (:meth:`decide`, then :meth:`learn`).

        ``depth_m``: HxW float32 metres registered to colour, NaN unknown (``None`` for
        colour-only input). ``person_hint``: HxW bool (or at :attr:`processing_size`), where the
        person is believed to be (never learned into the background; unknown pixels inside it
        count as foreground when there is no depth). ``prepared``: :meth:`prepare`'s result for
        this same frame (then ``color_bgr`` and ``depth_m`` are not read again)."""
        if prepared is None:
            prepared = self.prepare(color_bgr, depth_m)
        hint = self._hint(person_hint)
        return self.learn(self.decide(prepared, hint), hint)

    def box_hint(self, boxes) -> np.ndarray:
        """A person hint made of boxes, at :attr:`processing_size`: ``boxes`` are
        ``(x0, y0, x1, y1)`` integer pixel bounds at the input resolution (end exclusive).

        The same mask as filling the boxes in an input-sized bool image and passing that as
        ``person_hint`` (which :meth:`process` shrinks with ``INTER_AREA``: a processing pixel
        is hinted when its block is more than half covered), computed from the boxes' overlap
        with each block (inclusion-exclusion over the boxes) instead of from an input-sized
        image, when the input is a whole multiple of the processing size and there are at
        most ``_BOX_HINT_MAX`` boxes; otherwise through the input-sized image."""
        H, W = self.height, self.width
        f = W // self.pw
        boxes = [tuple(int(v) for v in b) for b in boxes]
        boxes = [(max(0, x0), max(0, y0), min(W, x1), min(H, y1)) for x0, y0, x1, y1 in boxes]
        boxes = [b for b in boxes if b[2] > b[0] and b[3] > b[1]]
        if f < 1 or f * self.pw != W or f * self.ph != H or len(boxes) > _BOX_HINT_MAX:
            full = np.zeros((H, W), bool)
            for x0, y0, x1, y1 in boxes:
                full[y0:y1, x0:x1] = True
            return self._hint(full)
        if not boxes:
            return np.zeros((self.ph, self.pw), bool)
        # every non-empty intersection of the boxes, with its inclusion-exclusion sign
        terms, signs = [], []
        n = len(boxes)
        for sub in range(1, 1 << n):
            x0, y0, x1, y1 = 0, 0, W, H
            for k in range(n):
                if sub >> k & 1:
                    b = boxes[k]
                    x0, y0, x1, y1 = max(x0, b[0]), max(y0, b[1]), min(x1, b[2]), min(y1, b[3])
            if x1 > x0 and y1 > y0:
                terms.append((x0, y0, x1, y1))
                signs.append(1 if bin(sub).count("1") % 2 else -1)
        t = np.array(terms, np.int64)
        lo = np.arange(max(self.ph, self.pw), dtype=np.int64) * f
        # covered rows of each block row and columns of each block column, per term
        rows = np.maximum(np.minimum(lo[None, :self.ph] + f, t[:, 3:4])
                          - np.maximum(lo[None, :self.ph], t[:, 1:2]), 0)
        cols = np.maximum(np.minimum(lo[None, :self.pw] + f, t[:, 2:3])
                          - np.maximum(lo[None, :self.pw], t[:, 0:1]), 0)
        # covered pixels a block (float64 products: BLAS, exact for these small integers)
        count = (rows * np.array(signs, np.float64)[:, None]).T @ cols.astype(np.float64)
        return count >= _area_threshold(f)

    def _hint(self, person_hint: np.ndarray | None) -> np.ndarray | None:
        """The hint at the processing size."""
        if person_hint is None:
            return None
        H, W = self.height, self.width
        ph = np.asarray(person_hint)
        if ph.shape == (self.ph, self.pw):  # already at the processing size
            return ph.astype(bool)
        if ph.shape == (H, W):
            hu = ph.view(np.uint8) if ph.dtype == bool else ph.astype(np.uint8)  # no copy
            if (self.pw, self.ph) == (W, H):
                return hu > 0
            return cv2.resize(hu, (self.pw, self.ph), interpolation=cv2.INTER_AREA) > 0
        raise InputError(f"foreground: person_hint must be {W}x{H} (or the processing "
                         f"size {self.pw}x{self.ph}), got {ph.shape}")

    @staticmethod
    def needs_hint(prepared: "PreparedInput") -> bool:
        """Whether :meth:`decide` on this frame depends on the person hint: only without depth
        (colour alone decides, and unknown pixels inside the hint are foreground). With depth
        the hint matters to :meth:`learn` alone, so the next frame's decision can be made as
        soon as this one has learned."""
        return prepared.z is None

    def owns(self, decision: "Decision") -> bool:
        """``decision`` was made by this stage from its current model (no learning, relearning
        since), so :meth:`learn` may take it."""
        return (decision.owner is self and decision.generation == self._generation
                and decision.frames == self._frames)

    def decide(self, prepared: "PreparedInput", person_hint: np.ndarray | None = None
               ) -> "Decision":
        """The frame's masks from the current model, without learning from it. ``person_hint``
        as for :meth:`process` (it matters here only when :meth:`needs_hint`). Changes no
        model state (only the caches of the gains and of the interpolated depth background)."""
        o = self.options
        times: dict[str, float] = {}
        H, W = self.height, self.width
        if prepared.size != (W, H):
            raise InputError(f"foreground: prepared input is for {prepared.size[0]}x"
                             f"{prepared.size[1]} frames, the stage for {W}x{H}")
        # the clock starts at the preparation's (which may have run elsewhere, earlier)
        t0 = time.perf_counter() - prepared.ms * 1e-3
        x, z = prepared.x, prepared.z
        use_depth = z is not None
        use_color = o.use_color or not use_depth
        # with depth the hint matters to learn() only (a wrong-sized one is refused there)
        hint = None if use_depth else self._hint(person_hint)
        times["resize"] = (time.perf_counter() - t0) * 1e3
        lo, hi = o.blank_levels
        x_min, x_max = cv2.minMaxLoc(x.reshape(x.shape[0], -1))[:2]  # one pass for both
        if x_max <= lo or x_min >= hi:
            # a black or saturated frame (lens covered, camera failing): nothing to see, and
            # nothing to learn from
            empty = np.zeros((self.ph, self.pw), bool)
            return Decision(owner=self, generation=self._generation, frames=self._frames,
                            blank=True, ready=self.ready, mask=np.zeros((H, W), bool),
                            mask_small=empty, color_vote=empty,
                            depth_vote=empty if use_depth else None, holes=None, x=x,
                            feat=None, z=z, use_color=use_color, times=times, t0=t0)

        # ---------------- colour
        t1 = time.perf_counter()
        feat = None
        color_vote = color_seen = None
        if use_color:
            if o.normalize_illumination and self._c_model.any():
                lat = self._lat
                usable = (np.take(self._c_model, lat) & ~np.take(self._exclude, lat))
                self._gains, tg = estimate_gain_field(
                    np.take(x.reshape(-1, 3), lat, axis=0),
                    np.take(self._bgr_mean.reshape(-1, 3), lat, axis=0), usable, o.gain_tiles,
                    o.gain_min_samples, o.gain_min_tile_samples, o.max_gain)
                self._gain_tiles = tg
                clipped = x >= np.float32(o.saturation_level)
                if tg.shape[0] * tg.shape[1] == 1:
                    x = x * (1.0 / tg[0, 0])
                else:  # (into the resized gains: a new array, prepared.x stays as it is)
                    g_img = cv2.resize(tg, (self.pw, self.ph), interpolation=cv2.INTER_LINEAR)
                    x = np.divide(x, g_img, out=g_img)
                # a clipped channel only says "at least this bright": where the background is
                # brighter still, that is consistent with the background
                if clipped.any():
                    np.maximum(x, self._bgr_mean, out=x, where=clipped)
                np.minimum(x, 255.0, out=x)
            feat = color_features(x, o.dark_intensity)
            color_vote = color_deviation(feat, self._c_mean, self._c_var, o)
            unknown = ~self._c_model
            color_seen = color_vote & self._c_model  # a deviation from an actual model
            if unknown.any():
                # no colour model: abstain when depth decides; colour only, the pixel is
                # foreground inside the hint, or (no hint) if it was last known as the person
                if use_depth:
                    color_vote |= unknown
                elif hint is not None:
                    color_vote = np.where(unknown, hint, color_vote)
                else:
                    color_vote = np.where(unknown, self._hinted, color_vote)
        times["color"] = (time.perf_counter() - t1) * 1e3

        # ---------------- depth
        t2 = time.perf_counter()
        depth_vote = holes = strong = None
        if use_depth:
            bg = self._depth_background()
            depth_vote, holes, strong = depth_decision(z, bg, o)
        times["depth"] = (time.perf_counter() - t2) * 1e3

        # ---------------- combine + clean
        t3 = time.perf_counter()
        if depth_vote is not None and color_vote is not None and o.use_color:
            # hole candidates need a real colour deviation (not an abstention)
            raw = (depth_vote & color_vote) | (holes & color_seen) | strong
        elif depth_vote is not None:
            raw = depth_vote
        else:
            raw = color_vote
        mask = clean_mask(raw, o)
        times["morph"] = (time.perf_counter() - t3) * 1e3

        # ---------------- upsample
        t5 = time.perf_counter()
        full_mask = self._upsample(mask, smooth=True)
        full_mask.flags.writeable = False
        times["upsample"] = (time.perf_counter() - t5) * 1e3
        return Decision(owner=self, generation=self._generation, frames=self._frames,
                        blank=False, ready=self._frames + 1 >= o.learn_frames, mask=full_mask,
                        mask_small=mask, color_vote=color_vote, depth_vote=depth_vote,
                        holes=holes, x=x, feat=feat, z=z, use_color=use_color, times=times,
                        t0=t0)

    def learn(self, decision: "Decision", person_hint: np.ndarray | None = None
              ) -> ForegroundResult:
        """Learn from the frame of ``decision`` (the learning frames, completion of unknown
        pixels, adaptation; ``person_hint`` pixels are never learned) and return its result.
        ``decision`` must come from :meth:`decide` on the current model (:meth:`owns`)."""
        if not self.owns(decision):
            raise RuntimeError("foreground: learn() needs a decision made on the current model "
                               "(one per frame, in order, none across relearn())")
        o = self.options
        d = decision
        times = dict(d.times)
        if d.blank:
            times["total"] = (time.perf_counter() - d.t0) * 1e3
            return ForegroundResult(mask=d.mask, ready=self.ready,
                                    learned_fraction=float(np.count_nonzero(self._c_model)
                                                           / self._c_model.size),
                                    timings_ms=times, mask_small=d.mask_small,
                                    color_small=d.color_vote, depth_small=d.depth_vote)
        hint = self._hint(person_hint)
        # ---------------- learning / adaptation
        t4 = time.perf_counter()
        if d.depth_vote is not None:
            busy = d.mask_small | d.depth_vote | d.holes
        else:
            busy = d.mask_small | d.color_vote
        if hint is not None:
            busy = busy | hint
        busy = _dilate(busy, o.adapt_margin)
        self._exclude = busy
        self._update(d.x, d.feat, d.z, hint, busy)
        self._frames += 1
        times["learn"] = (time.perf_counter() - t4) * 1e3
        known = self._c_model if d.use_color else np.isfinite(self._z_mean) | self._z_hole
        times["total"] = (time.perf_counter() - d.t0) * 1e3
        return ForegroundResult(mask=d.mask, ready=self.ready,
                                # = float(known.mean()), without numpy's float64 mean pass
                                learned_fraction=float(np.count_nonzero(known) / known.size),
                                timings_ms=times,
                                mask_small=d.mask_small, color_small=d.color_vote,
                                depth_small=d.depth_vote)

    # ------------------------------------------------------------------ internals
    def _downsample(self, img: np.ndarray, halved: np.ndarray | None = None) -> np.ndarray:
        """Area-average to the processing size, halving first (OpenCV's 2x path is fastest).
        ``halved``: ``img`` already halved (used as the first step when it would be one)."""
        w, h = img.shape[1], img.shape[0]
        if (halved is not None and halved.shape == (h // 2, w // 2) + img.shape[2:]
                and w >= 2 * self.pw and h >= 2 * self.ph):
            img, w, h = halved, w // 2, h // 2
        while w >= 2 * self.pw and h >= 2 * self.ph and (w // 2, h // 2) != (self.pw, self.ph):
            w, h = w // 2, h // 2
            img = cv2.resize(img, (w, h), interpolation=cv2.INTER_AREA)
        if (w, h) != (self.pw, self.ph):
            img = cv2.resize(img, (self.pw, self.ph), interpolation=cv2.INTER_AREA)
        return img

    def _upsample(self, m: np.ndarray, smooth: bool = False) -> np.ndarray:
        """Processing-size bool mask -> input size: bilinear + threshold (smooth edges) for the
        final mask, nearest neighbour (cheaper) for the per-model masks."""
        if (self.pw, self.ph) == (self.width, self.height):
            return m.copy()
        size = (self.width, self.height)
        if smooth:
            u = cv2.resize(m.view(np.uint8) * np.uint8(255), size, interpolation=cv2.INTER_LINEAR)
            # u > 127 as 0/1 bytes, in one (threaded) OpenCV pass
            return cv2.threshold(u, 127, 1, cv2.THRESH_BINARY)[1].view(bool)
        return cv2.resize(m.view(np.uint8), size, interpolation=cv2.INTER_NEAREST).view(bool)

    def _depth_background(self) -> np.ndarray:
        """Background depth for the decision: the model where it has a value, elsewhere the
        push-pull interpolation of the surrounding background (refreshed when the set of known
        pixels changes); NaN everywhere only when nothing is known."""
        have = np.isfinite(self._z_mean)
        if have.all():
            return self._z_mean
        if self._z_fill_dirty or self._z_fill is None:
            self._z_fill = push_pull_fill(self._z_mean, have)
            self._z_fill_dirty = False
        # = np.where(have, self._z_mean, self._z_fill), as OpenCV's (faster) masked copy
        return cv2.copyTo(self._z_mean, have.view(np.uint8), self._z_fill.copy())

    def _update(self, x: np.ndarray, feat: np.ndarray | None, z: np.ndarray | None,
                hint: np.ndarray | None, busy: np.ndarray) -> None:
        """Learning (first ``learn_frames`` frames), completion of unknown pixels, adaptation."""
        o = self.options
        learning = self._frames < o.learn_frames
        last_learning = self._frames + 1 == o.learn_frames
        need_learn = max(1.0, o.learn_min_fraction * o.learn_frames)
        if hint is not None:
            first = hint & ~self._hinted
            if first.any():
                # samples taken before a pixel was first hinted may have been the person
                self._forget_unknown(first)
                self._hinted |= first
        if learning:
            # the paper's learning frames: every pixel outside the hint is a background sample
            eligible = ~hint if hint is not None else np.ones(busy.shape, bool)
            complete = eligible
        else:
            eligible = ~busy
            # a hint is trusted to cover the person: unknown pixels outside it are completed
            # even where the provisional rules call them foreground (e.g. a cabinet in front of
            # an interpolated wall); without a hint only where depth says background
            if hint is not None:
                complete = ~_dilate(hint, self.options.adapt_margin)
            elif z is not None:
                complete = eligible
            else:  # colour only, no hint: nothing can vouch for an unknown pixel
                complete = np.zeros(busy.shape, bool)
            self._restart_changing(feat, z, complete)
        if feat is not None:
            self._update_color(x, feat, eligible, complete, learning, last_learning, need_learn)
        if z is not None:
            self._update_depth(z, eligible, complete, learning, last_learning, need_learn)

    def _restart_changing(self, feat: np.ndarray | None, z: np.ndarray | None,
                          complete: np.ndarray) -> None:
        """Completion wants a *still* background: a pixel being completed whose new sample
        disagrees with its samples so far (depth beyond the depth margin, or colour beyond the
        colour test) starts over, so a limb that passes outside the hint is not averaged in."""
        o = self.options
        cand = complete & ~(self._c_known & self._z_known)
        idx = np.flatnonzero(cand)
        if idx.size == 0:
            return
        # only the candidates are tested (once the background is learned, a few hole pixels)
        sub = np.zeros(idx.size, bool)
        if z is not None:
            cnt = self._z_cnt.ravel()[idx]
            with np.errstate(invalid="ignore", divide="ignore"):
                m = self._z_sum.ravel()[idx] / cnt
                thr = np.float32(o.depth_margin_m) + np.float32(o.depth_margin_rel) * m
                sub |= (cnt >= 1) & ~self._z_known.ravel()[idx] & (np.abs(z.ravel()[idx] - m)
                                                                    > thr)
        if feat is not None:
            cnt = self._c_cnt.ravel()[idx]
            pending = (cnt >= 1) & ~self._c_known.ravel()[idx]
            if pending.any():  # (else the colour cannot restart any: skip its test)
                n = np.maximum(cnt, 1.0)[:, None]
                mean = self._c_s1.reshape(-1, 3)[idx] / n
                var = np.maximum(self._c_s2.reshape(-1, 3)[idx] / n - mean * mean, 0.0)
                sub |= pending & color_deviation(feat.reshape(-1, 3)[idx], mean, var, o)
        if sub.any():
            changed = np.zeros(cand.shape, bool)
            changed.ravel()[idx[sub]] = True
            self._forget_unknown(changed)

    def _update_color(self, x: np.ndarray, feat: np.ndarray, eligible: np.ndarray,
                      complete: np.ndarray, learning: bool, last_learning: bool,
                      need_learn: float) -> None:
        """Pixels without a final model accumulate samples (``complete``); with at least one
        sample they have a provisional Gaussian from the sums; with enough samples the model
        becomes final and from then on adapts (``eligible``)."""
        o = self.options
        if not learning and self._c_known.all():  # every pixel learned: adapt only
            self._adapt_color(x, feat, eligible)
            return
        acc = complete & ~self._c_known
        ai = np.flatnonzero(acc)
        if ai.size and ai.size < acc.size // 4:  # a few pixels: add at their indices only
            f3, x3 = feat.reshape(-1, 3)[ai], x.reshape(-1, 3)[ai]
            self._c_cnt.ravel()[ai] += np.float32(1)
            self._c_s1.reshape(-1, 3)[ai] += f3
            self._c_s2.reshape(-1, 3)[ai] += f3 * f3
            self._c_bgr.reshape(-1, 3)[ai] += x3
        elif ai.size:
            a3 = acc.astype(np.float32)[..., None]
            self._c_cnt += a3[..., 0]
            self._c_s1 += feat * a3
            self._c_s2 += feat * feat * a3
            self._c_bgr += x * a3
        if learning and not last_learning:
            self._c_model = self._c_cnt >= 1
            if acc.any():
                self._set_color_from_sums(self._c_model)
            return
        need = need_learn if learning else float(o.complete_samples)
        pending = ~self._c_known & (self._c_cnt >= 1)
        if acc.any() or last_learning:
            self._set_color_from_sums(pending)
        newly = pending & (self._c_cnt >= need)
        if newly.any():
            self._c_known |= newly
            self._reset_color_sums(newly)
        self._c_model = self._c_known | (self._c_cnt >= 1)
        if not learning:
            self._adapt_color(x, feat, eligible & ~newly)

    def _adapt_color(self, x: np.ndarray, feat: np.ndarray, eligible: np.ndarray) -> None:
        o = self.options
        ad = eligible & self._c_known
        if o.adapt_rate > 0 and ad.any():
            m8 = ad.view(np.uint8)
            d = feat - self._c_mean
            cv2.accumulateWeighted(d * d, self._c_var, o.adapt_rate, m8)
            cv2.accumulateWeighted(feat, self._c_mean, o.adapt_rate, m8)
            cv2.accumulateWeighted(x, self._bgr_mean, o.adapt_rate, m8)

    def _update_depth(self, z: np.ndarray, eligible: np.ndarray, complete: np.ndarray,
                      learning: bool, last_learning: bool, need_learn: float) -> None:
        """As :meth:`_update_color` for the depth mean; a pixel seen often enough but measured
        in fewer than ``depth_valid_fraction`` of those frames is a background hole (its
        background depth is interpolated from the surroundings)."""
        o = self.options
        valid = np.isfinite(z)
        if not learning and self._z_complete:  # every pixel learned: adapt and recede only
            self._adapt_depth(z, valid, eligible)
            return
        if not learning:  # completion: only the pixels still without a background
            self._complete_depth(z, valid, eligible, complete)
            return
        acc = complete & ~self._z_known
        if acc.any():
            self._z_obs += acc
            m = acc & valid
            self._z_cnt += m
            self._z_sum += np.where(m, z, np.float32(0))
        before = np.isfinite(self._z_mean)
        with np.errstate(invalid="ignore", divide="ignore"):
            mean = (self._z_sum / self._z_cnt).astype(np.float32)
        have = self._z_cnt >= 1
        if learning and not last_learning:
            self._z_mean = np.where(have, mean, np.float32(np.nan))
        else:
            need = need_learn if learning else float(o.complete_samples)
            seen = ~self._z_known & (self._z_obs >= need)
            ratio = self._z_cnt / np.maximum(self._z_obs, 1.0)
            solid = ratio >= o.depth_valid_fraction
            newly = seen & solid & have
            self._z_hole = seen & ~newly
            provisional = ~self._z_known & have & solid
            self._z_mean = np.where(self._z_known, self._z_mean,
                                    np.where(provisional, mean, np.float32(np.nan)))
            self._z_known |= newly
            self._z_obs[newly] = 0
            self._z_cnt[newly] = 0
            self._z_sum[newly] = 0
            if not learning:
                self._adapt_depth(z, valid, eligible & ~newly)
            self._z_complete = bool(self._z_known.all())
        if not np.array_equal(before, np.isfinite(self._z_mean)):
            self._z_fill_dirty = True

    def _complete_depth(self, z: np.ndarray, valid: np.ndarray, eligible: np.ndarray,
                        complete: np.ndarray) -> None:
        """:meth:`_update_depth` after learning, on the unknown pixels only (flat indices): the
        same sums, rules and results, at the cost of the few pixels (holes) still unknown."""
        o = self.options
        u = np.flatnonzero(~self._z_known)
        obs, cnt, tot = self._z_obs.ravel(), self._z_cnt.ravel(), self._z_sum.ravel()
        zm = self._z_mean.ravel()
        zu, vu = z.ravel()[u], valid.ravel()[u]
        acc = complete.ravel()[u]
        m = acc & vu
        obs[u] += acc
        cnt[u] += m
        tot[u] += np.where(m, zu, np.float32(0))
        before = np.isfinite(zm[u])
        cu, ou = cnt[u], obs[u]
        with np.errstate(invalid="ignore", divide="ignore"):
            mean = (tot[u] / cu).astype(np.float32)
        have = cu >= 1
        seen = ou >= float(o.complete_samples)
        solid = cu / np.maximum(ou, 1.0) >= o.depth_valid_fraction
        newly = seen & solid & have
        self._z_hole = np.zeros(self._z_known.shape, bool)
        self._z_hole.ravel()[u] = seen & ~newly
        zm[u] = np.where(have & solid, mean, np.float32(np.nan))
        nu = u[newly]
        if nu.size:
            self._z_known.ravel()[nu] = True
            obs[nu] = 0
            cnt[nu] = 0
            tot[nu] = 0
            new_mask = np.zeros(self._z_known.shape, bool)
            new_mask.ravel()[nu] = True
            eligible = eligible & ~new_mask
        self._adapt_depth(z, valid, eligible)
        self._z_complete = nu.size == u.size
        if not np.array_equal(before, np.isfinite(zm[u])):
            self._z_fill_dirty = True

    def _adapt_depth(self, z: np.ndarray, valid: np.ndarray, eligible: np.ndarray) -> None:
        o = self.options
        ad = eligible & self._z_known & valid
        if o.depth_adapt_rate > 0 and ad.any():
            # OpenCV blends NaN sources even outside the mask: pass zeros there
            # (np.where(valid, z, 0) as OpenCV's masked copy onto zeros: the same, faster)
            cv2.accumulateWeighted(cv2.copyTo(z, valid.view(np.uint8),
                                              np.zeros(z.shape, np.float32)), self._z_mean,
                                   o.depth_adapt_rate, ad.view(np.uint8))
        if o.recede_frames > 0:
            self._recede_background(z, valid)

    def _recede_background(self, z: np.ndarray, valid: np.ndarray) -> None:
        """Nothing stands behind the background: a learned pixel measured farther than its
        background (by the depth margin) for ``recede_frames`` frames in a row learned
        something that has since moved away (a person present while learning, a chair moved).
        Its depth becomes the new measurement and its colour model is dropped (to be completed
        again while the depth says background)."""
        o = self.options
        with np.errstate(invalid="ignore"):
            thr = np.float32(o.depth_margin_m) + np.float32(o.depth_margin_rel) * self._z_mean
            far = valid & self._z_known & (z > self._z_mean + thr)
        r = self._recede  # frames in a row: +1 where far, 0 elsewhere (in place)
        r += np.uint16(1)
        r *= far
        flip = r >= o.recede_frames
        if flip.any():
            self._z_mean[flip] = z[flip]
            self._recede[flip] = 0
            self._c_known &= ~flip
            self._c_model &= ~flip
            self._reset_color_sums(flip)

    def _set_color_from_sums(self, sel: np.ndarray) -> None:
        si = np.flatnonzero(sel)
        if si.size < sel.size // 4:  # a few pixels (completion): at their indices only
            n = np.maximum(self._c_cnt.ravel()[si], 1.0)[:, None]
            mean = self._c_s1.reshape(-1, 3)[si] / n
            var = np.maximum(self._c_s2.reshape(-1, 3)[si] / n - mean * mean, 0.0)
            # (the three are C-contiguous, made by np.zeros or np.where: reshape is a view)
            self._c_mean.reshape(-1, 3)[si] = mean
            self._c_var.reshape(-1, 3)[si] = var
            self._bgr_mean.reshape(-1, 3)[si] = self._c_bgr.reshape(-1, 3)[si] / n
            return
        n = np.maximum(self._c_cnt, 1.0)[..., None]
        mean = self._c_s1 / n
        var = np.maximum(self._c_s2 / n - mean * mean, 0.0)
        s3 = sel[..., None]
        self._c_mean = np.where(s3, mean, self._c_mean).astype(np.float32)
        self._c_var = np.where(s3, var, self._c_var).astype(np.float32)
        self._bgr_mean = np.where(s3, self._c_bgr / n, self._bgr_mean).astype(np.float32)

    def _forget_unknown(self, sel: np.ndarray) -> None:
        """Drop the learning samples of the pixels in ``sel`` whose background is not known
        yet (they may have seen the person): colour and depth sums start again."""
        self._reset_color_sums(sel & ~self._c_known)
        fz = sel & ~self._z_known
        self._z_obs[fz] = 0
        self._z_cnt[fz] = 0
        self._z_sum[fz] = 0

    def _reset_color_sums(self, sel: np.ndarray) -> None:
        self._c_cnt[sel] = 0
        self._c_s1[sel] = 0
        self._c_s2[sel] = 0
        self._c_bgr[sel] = 0


# --------------------------------------------------------------------------------- benchmark
def bench(frames: int = 300, width: int = 640, height: int = 480, depth: bool = True,
          options: ForegroundOptions | None = None, seed: int = 0) -> dict[str, float]:
    """Median per-frame milliseconds of :meth:`Foreground.process` on a synthetic moving blob.

    The frames (a textured wall with sensor noise, a blob nearer than it) are made before timing
    and cycled. Returns the per-part medians of ``timings_ms``, the median wall time of the
    whole call (``call``) and its 10th percentile (``call_p10``: on a machine busy with other
    work, closer to the stage's own cost).
    """
    rng = np.random.default_rng(seed)
    o = options or ForegroundOptions()
    bg = rng.integers(40, 220, (height // 8, width // 8, 3), dtype=np.uint8)
    bg = cv2.resize(bg, (width, height), interpolation=cv2.INTER_LINEAR)
    zbg = np.full((height, width), 2.5, np.float32)
    yy, xx = np.mgrid[0:height, 0:width]
    bank = []
    for i in range(60):
        cx = width * (0.3 + 0.4 * (0.5 + 0.5 * math.sin(i / 20.0)))
        blob = ((xx - cx) ** 2 / (width * 0.12) ** 2 + (yy - height * 0.55) ** 2
                / (height * 0.3) ** 2) < 1
        img = np.clip(bg.astype(np.int16) + rng.integers(-3, 4, bg.shape), 0, 255
                      ).astype(np.uint8)
        img[blob] = (60, 90, 170)
        z = zbg.copy()
        z[blob] = 1.2
        z[rng.random(z.shape) < 0.02] = np.nan
        bank.append((img, z))
    empty = [(np.clip(bg.astype(np.int16) + rng.integers(-3, 4, bg.shape), 0, 255
                      ).astype(np.uint8), zbg) for _ in range(4)]
    fg = Foreground(o, width, height)
    for i in range(o.learn_frames):
        img, z = empty[i % len(empty)]
        fg.process(img, z if depth else None)
    per: dict[str, list[float]] = {"call": []}
    for i in range(frames):
        img, z = bank[i % len(bank)]
        w0 = time.perf_counter()
        r = fg.process(img, z if depth else None)
        per["call"].append((time.perf_counter() - w0) * 1e3)
        for k, v in r.timings_ms.items():
            per.setdefault(k, []).append(v)
    out = {k: float(np.median(v)) for k, v in per.items()}
    out["call_p10"] = float(np.percentile(per["call"], 10))
    return out


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m tracker.foreground",
                                description="Foreground stage utilities")
    p.add_argument("--bench", action="store_true", help="median ms per 640x480 frame")
    p.add_argument("--frames", type=int, default=300)
    p.add_argument("--mono", action="store_true", help="colour only (no depth)")
    p.add_argument("--processing-width", type=int, default=ForegroundOptions.processing_width)
    a = p.parse_args(argv)
    if not a.bench:
        p.print_help()
        return 0
    res = bench(frames=a.frames, depth=not a.mono,
                options=ForegroundOptions(processing_width=a.processing_width))
    kind = "mono" if a.mono else "rgbd"
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(f"foreground {kind} 640x480 at processing width {a.processing_width}, median over "
          f"{a.frames} frames (ms); {os.cpu_count()} cores, load average {load:.1f}:")
    for k, v in res.items():
        print(f"  {k:10s} {v:7.3f}")
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
