"""Face detection with OpenCV's Haar cascades (the paper's section 3.3 initialisation).

Runs only at (re)initialisation, restricted to regions of interest and to the face sizes that
are plausible there, and keeps only faces that lie on the foreground. A profile cascade (both
orientations, by mirroring) can be tried when the frontal one finds nothing.

The cost of a Haar search grows with the searched area and falls with the smallest face size
searched (each image pyramid level is an area). :func:`search_regions` turns the tracker's
knowledge into :class:`Region` s: the upper parts of the person-sized blobs of a mask (a face is
on top of its person, see the tracker's ``head_top_margin``), each with the face widths its
depth allows (a human face box is ``face_width_m`` wide); :meth:`FaceDetector.process_regions`
searches each region at the scale that brings its smallest plausible face down to
``detect_min_px`` (never up). docs/benchmarks.md has the measured effect.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass

import numpy as np

from .errors import DeviceError


@dataclass(frozen=True)
class FaceOptions:
    frontal: str = "haarcascade_frontalface_default.xml"
    profile: str | None = "haarcascade_profileface.xml"
    detect_width: int = 640  # the image is scaled to this width for detection (Haar needs >= 24 px faces)
    scale_factor: float = 1.05
    min_neighbors: int = 3
    min_face_frac: float = 0.045  # smallest face side, as a fraction of the image width
    #: smallest face *part* searched for (the tracker's face_part_m), likewise
    min_part_frac: float = 0.035
    max_face_frac: float = 0.5
    min_foreground: float = 0.5  # share of the face box that must be foreground
    # a face's core must have a human skin hue: every skin tone lies in the red-orange-yellow
    # sector (hue as a fraction of the circle, circular), with some but not full saturation
    skin_hue: tuple[float, float] = (-0.10, 0.17)
    skin_saturation: tuple[float, float] = (0.05, 0.75)
    overlap: float = 0.1  # a detection overlapping a larger one by this much is dropped
    #: a region whose smallest plausible face is wider than this (px) is searched shrunk so
    #: that it is this wide (Haar's window is 24 px; the cost falls with the square)
    detect_min_px: int = 32
    #: a search region extends this many (largest plausible) face widths beyond its blob
    region_pad: float = 0.25
    #: while the frontal cascade finds nothing, the profile cascade (twice: it is one-sided) is
    #: tried on one frame in this many (it triples a search's cost)
    profile_every: int = 2
    #: the tracker's acquisition searches leave the profile cascade's mirrored orientation
    #: to the next search (the same work) instead of both after a failed frontal search on
    #: one frame (a walk-in frame cost a frontal search plus two profile searches: 20-40 ms).
    #: Off: it changes which detection starts the head, and on stereo `fast` seed 7 the head
    #: then sat 17 px off for the whole clip (mean head px 5.8 -> 17.3, median 3D 2.3 -> 4.9
    #: cm, `bench accuracy --kind stereo --scenarios fast`); the face stage's cost is then
    #: main's (max 120 ms CPU on a walk-in frame of calm against 79 with it)
    profile_alternate: bool = False
    #: detections in consecutive searches (same place, widths within confirm_size_ratio) that
    #: start the head on the foreground (the tracker's schedule)
    confirm_foreground: int = 1
    #: the tracker searches the foreground's box down to its lowest face band, unless that is
    #: more than this many times the bands' own area (then each band alone)
    union_area: float = 2.0
    #: consecutive detections whose widths differ by more than this factor are different
    #: faces (1.3 broke acquisition of the real Kinect person turning away: 104 -> 79 px in
    #: three frames)
    confirm_size_ratio: float = 1.5
    #: coarse to fine (searches asked for it, ``process_regions(coarse=True)``; the tracker's
    #: ``coarse_face_kinds``): each cascade first runs with this pyramid step (None: off), and
    #: only where it fires again with the search's own step (``scale_factor``), in a window
    #: of ``refine_pad`` face widths round the hit and for widths within ``refine_ratio`` of
    #: it. A fruitless search, the usual case while a person walks in, then costs about half
    #: (the pyramid's area falls with the step); a found face keeps the fine search's box, or
    #: the coarse one where the fine search in its window finds nothing
    coarse_scale_factor: float | None = 1.1
    #: the coarse pass's own ``min_neighbors`` (below the search's: a face the fine step finds
    #: may have fewer neighbours at the coarse one; the fine pass applies the full count)
    coarse_min_neighbors: int = 1
    refine_pad: float = 0.5
    refine_ratio: float = 1.3
    #: a coarse hit that the fine step in its window does not confirm stands as found
    coarse_keep_unconfirmed: bool = True

    def __post_init__(self) -> None:
        if self.detect_width < 64:
            raise ValueError("FaceOptions.detect_width must be >= 64")
        if self.scale_factor <= 1.0:
            raise ValueError("FaceOptions.scale_factor must be > 1")
        if not 0 < self.min_face_frac < self.max_face_frac <= 1 or self.min_part_frac <= 0:
            raise ValueError("FaceOptions: 0 < min_face_frac < max_face_frac <= 1, "
                             "min_part_frac > 0")
        if not 0 <= self.min_foreground <= 1:
            raise ValueError("FaceOptions.min_foreground lies in [0, 1]")
        if self.region_pad < 0 or self.profile_every < 1:
            raise ValueError("FaceOptions: region_pad must be >= 0 and profile_every >= 1")
        if self.confirm_foreground < 1 or self.confirm_size_ratio < 1:
            raise ValueError("FaceOptions: confirm_foreground >= 1, confirm_size_ratio >= 1")
        if self.detect_min_px < 24:
            raise ValueError("FaceOptions.detect_min_px must be >= 24 (the cascade's window)")
        if self.coarse_scale_factor is not None and not self.coarse_scale_factor > 1.0:
            raise ValueError("FaceOptions.coarse_scale_factor must be > 1 (or None: off)")
        if self.refine_pad < 0 or self.refine_ratio < 1 or self.coarse_min_neighbors < 0:
            raise ValueError("FaceOptions: refine_pad >= 0, refine_ratio >= 1 and "
                             "coarse_min_neighbors >= 0")


@dataclass(frozen=True)
class Region:
    """Where to look and for which face widths: full-resolution pixels, ``x1``/``y1``
    exclusive; ``min_w``/``max_w`` the plausible face box widths there (0: the options' own
    ``min_face_frac``/``max_face_frac`` bounds)."""

    x0: int
    y0: int
    x1: int
    y1: int
    min_w: float = 0.0
    max_w: float = 0.0
    #: the rectangle (x0, y0, x1, y1) whose grey levels are histogram-equalised for this
    #: search (regions cut from one area see the same image); None: the region itself
    ref: tuple[int, int, int, int] | None = None

    @property
    def area(self) -> int:
        return max(0, self.x1 - self.x0) * max(0, self.y1 - self.y0)


def search_regions(mask: np.ndarray, inv_scale: float, depth: np.ndarray | None = None,
                   fx: float | None = None, face_width_m: tuple[float, float] = (0.08, 0.30),
                   top_margin: float = 1.0, min_w: float = 24.0, max_w: float = 320.0,
                   pad: float = 0.25, depth_quantiles: tuple[float, float] = (5.0, 95.0),
                   max_regions: int = 4,
                   ref: tuple[int, int, int, int] | None = None) -> list[Region]:
    """Regions of full-resolution pixels worth a face search, from a bool ``mask`` at a
    working resolution (``inv_scale`` full pixels per mask pixel).

    Each 8-connected blob of ``mask`` wide enough to hold a face gives one region: its upper
    part, from its top row down to ``(1 + top_margin)`` of the largest plausible face heights
    (a face is at most ``top_margin`` face heights under its blob's top, the tracker's
    ``_on_top`` rule), over the columns the blob occupies there, grown by ``pad`` face widths.
    With ``depth`` (metres, same size as ``mask``) and the full-resolution focal length ``fx``
    the plausible face widths are ``face_width_m * fx / z`` over the blob's depth quantiles,
    within ``[min_w, max_w]``; without, ``[min_w, max_w]`` (faces are taken as square). The
    largest ``max_regions`` blobs are kept; ``ref`` is each region's equalisation rectangle
    (:class:`Region`). Returns ``[]`` for an empty mask.
    """
    import cv2

    m = np.ascontiguousarray(mask, dtype=np.uint8)
    if not m.any():
        return []
    n, lab, stats, _ = cv2.connectedComponentsWithStats(m, connectivity=8)
    H, W = m.shape
    order = np.argsort(-stats[1:, cv2.CC_STAT_AREA]) + 1
    out: list[Region] = []

    def widths(x: int, y: int, w: int, rows: int, c: int, lo: float, hi: float):
        """(lo, hi) narrowed to the face widths the depth of blob ``c`` in the box allows."""
        sub = depth[y:y + rows, x:x + w][lab[y:y + rows, x:x + w] == c]
        sub = sub[np.isfinite(sub) & (sub > 0)]
        if sub.size < 3:
            return lo, hi
        z_near, z_far = np.percentile(sub, depth_quantiles)
        return (max(lo, face_width_m[0] * fx / float(z_far)),
                min(hi, face_width_m[1] * fx / max(float(z_near), 1e-3)))

    for c in order[:max_regions]:
        x, y, w, h, _area = (int(v) for v in stats[c])
        lo, hi = float(min_w), float(max_w)
        if depth is not None and fx:
            # the blob's depth, sampled on its bounding box (a few thousand pixels at most)
            lo, hi = widths(x, y, w, h, c, lo, hi)
        hi = min(hi, w * inv_scale * (1.0 + 2.0 * pad))  # a face is no wider than its blob
        if hi < lo or min(w, h) * inv_scale * (1.0 + 2.0 * pad) < lo:
            continue
        band = int(math.ceil((1.0 + top_margin) * hi / inv_scale)) + 1
        if depth is not None and fx and band < h:
            # the face is in the band: its depth there bounds the face size again (a blob
            # reaching from the person's head to the floor near the camera searches no giants)
            lo, hi = widths(x, y, w, band, c, lo, hi)
            if hi < lo:
                continue
            band = int(math.ceil((1.0 + top_margin) * hi / inv_scale)) + 1
        rows = lab[y:min(H, y + band), x:x + w] == c
        cols = np.flatnonzero(rows.any(axis=0))
        p = pad * hi
        x0 = (x + int(cols[0])) * inv_scale - p
        x1 = (x + int(cols[-1]) + 1) * inv_scale + p
        y0 = y * inv_scale - p
        y1 = (y + min(band, h)) * inv_scale + p
        out.append(Region(int(math.floor(x0)), int(math.floor(y0)), int(math.ceil(x1)),
                          int(math.ceil(y1)), lo, hi, ref))
    return out


@dataclass(frozen=True)
class FaceDetection:
    box: tuple[float, float, float, float]  # x, y, w, h in full-resolution pixels
    profile: bool = False
    #: a face *part* (a box smaller than a face at its depth, on a turned face): the head
    #: box (cx, cy, half_w, half_h, full-resolution pixels) the silhouette holds round it
    head: tuple[float, float, float, float] | None = None

    @property
    def centre(self) -> tuple[float, float]:
        x, y, w, h = self.box
        return x + w / 2.0, y + h / 2.0


def _cascade(name: str):
    import cv2

    path = os.path.join(cv2.data.haarcascades, name)
    c = cv2.CascadeClassifier(path)
    if c.empty():
        raise DeviceError(f"{path}: the Haar cascade could not be loaded; reinstall "
                          "opencv-python-headless (>=4.10,<5), which ships the cascades")
    return c


class FaceDetector:
    """``process(bgr, foreground=None, roi=None) -> list[FaceDetection]``, largest first."""

    def __init__(self, options: FaceOptions | None = None) -> None:
        self.options = options or FaceOptions()
        self._frontal = _cascade(self.options.frontal)
        self._profile = _cascade(self.options.profile) if self.options.profile else None

    def process(self, bgr: np.ndarray, foreground: np.ndarray | None = None,
                roi: tuple[int, int, int, int] | None = None,
                use_profile: bool = False) -> list[FaceDetection]:
        """Faces in ``roi`` (x0, y0, x1, y1; default the whole image) of the options' sizes."""
        H, W = bgr.shape[:2]
        x0, y0, x1, y1 = (0, 0, W, H) if roi is None else roi
        return self.process_regions(bgr, [Region(int(x0), int(y0), int(x1), int(y1))],
                                    foreground, use_profile)

    def process_regions(self, bgr: np.ndarray, regions: list[Region],
                        foreground: np.ndarray | None = None,
                        use_profile: bool = False,
                        scale_factor: float | None = None,
                        parts: bool = False,
                        profile_flips: tuple[bool, ...] = (False, True),
                        use_frontal: bool = True,
                        coarse: bool = False) -> list[FaceDetection]:
        """Faces in each region with a width in the region's plausible range (narrowed to the
        options' ``min_face_frac``/``max_face_frac`` of the image width), largest first, with
        overlapping detections merged. ``foreground``: a bool mask of any resolution (it is
        sampled at the face box's place); a face must be ``min_foreground`` on it.
        ``scale_factor``: the pyramid's step for this search (default the options').
        ``parts``: down to ``min_part_frac`` of the image width (face parts) instead of
        ``min_face_frac``. ``profile_flips``: the profile cascade's orientations tried (False:
        as is, True: mirrored; it is one-sided). ``use_frontal`` False: the profile cascade
        alone (the tracker's second search when every frontal detection failed its checks).
        ``coarse``: coarse to fine (the options' ``coarse_scale_factor``, when set)."""
        import cv2

        o = self.options
        sf = o.scale_factor if scale_factor is None else float(scale_factor)
        H, W = bgr.shape[:2]
        base = min(1.0, o.detect_width / float(W))
        found: list[tuple[np.ndarray, bool]] = []
        equalised: dict[tuple[int, int, int, int], np.ndarray] = {}
        for reg in regions:
            x0, y0 = max(0, int(reg.x0)), max(0, int(reg.y0))
            x1, y1 = min(W, int(reg.x1)), min(H, int(reg.y1))
            if x1 - x0 < 16 or y1 - y0 < 16:
                continue
            lo = max((o.min_part_frac if parts else o.min_face_frac) * W, float(reg.min_w))
            hi = o.max_face_frac * W if reg.max_w <= 0 else min(o.max_face_frac * W,
                                                                 float(reg.max_w))
            if hi < lo:
                continue
            scale = min(base, o.detect_min_px / lo)
            rx0, ry0, rx1, ry1 = reg.ref if reg.ref is not None else (x0, y0, x1, y1)
            rx0, ry0 = max(0, min(int(rx0), x0)), max(0, min(int(ry0), y0))
            rx1, ry1 = min(W, max(int(rx1), x1)), min(H, max(int(ry1), y1))
            key = (rx0, ry0, rx1, ry1)
            if key not in equalised:
                equalised[key] = cv2.equalizeHist(cv2.cvtColor(bgr[ry0:ry1, rx0:rx1],
                                                               cv2.COLOR_BGR2GRAY))
            grey = equalised[key][y0 - ry0:y1 - ry0, x0 - rx0:x1 - rx0]
            if scale < 1.0:
                grey = cv2.resize(grey, (max(1, int(round(grey.shape[1] * scale))),
                                         max(1, int(round(grey.shape[0] * scale)))),
                                  interpolation=cv2.INTER_AREA)
            sx, sy = grey.shape[1] / float(x1 - x0), grey.shape[0] / float(y1 - y0)
            mn = max(12, int(lo * scale))
            mx = max(mn + 1, int(math.ceil(hi * scale)))
            if mn > min(grey.shape):
                continue
            here: list[tuple[np.ndarray, bool]] = []
            if use_frontal:
                r = self._detect(self._frontal, grey, sf, mn, mx, coarse)
                here += [(np.asarray(b, float), False) for b in r]
            if not here and use_profile and self._profile is not None:
                for flip in profile_flips:
                    g = grey[:, ::-1].copy() if flip else grey
                    r = self._detect(self._profile, g, sf, mn, mx, coarse)
                    for b in r:
                        b = np.asarray(b, float)
                        if flip:
                            b[0] = g.shape[1] - b[0] - b[2]
                        here.append((b, True))
            for b, prof in here:
                found.append((np.array([b[0] / sx + x0, b[1] / sy + y0, b[2] / sx, b[3] / sy]),
                              prof))
        out: list[FaceDetection] = []
        for box, prof in found:
            if foreground is not None and o.min_foreground > 0:
                fy, fxs = foreground.shape[0] / float(H), foreground.shape[1] / float(W)
                fx0, fy0 = int(max(0, box[0] * fxs)), int(max(0, box[1] * fy))
                fx1 = int(min(foreground.shape[1], math.ceil((box[0] + box[2]) * fxs)))
                fy1 = int(min(foreground.shape[0], math.ceil((box[1] + box[3]) * fy)))
                patch = foreground[fy0:fy1, fx0:fx1]
                if patch.size == 0 or patch.mean() < o.min_foreground:
                    continue
            if not self._skin_coloured(bgr, box):
                continue
            out.append(FaceDetection(box=tuple(float(v) for v in box), profile=prof))
        out.sort(key=lambda d: -d.box[2] * d.box[3])
        kept: list[FaceDetection] = []
        for d in out:  # non-maximum suppression: the larger box wins
            if all(_overlap(d.box, k.box) <= o.overlap for k in kept):
                kept.append(d)
        return kept

    def _detect(self, cascade, grey: np.ndarray, sf: float, mn: int, mx: int,
                coarse: bool) -> list:
        """The cascade's boxes (x, y, w, h) in ``grey`` for sizes ``mn``..``mx`` at pyramid
        step ``sf``, coarse to fine when ``coarse`` and the options' ``coarse_scale_factor`` is
        coarser than ``sf`` (else the plain search)."""
        o = self.options
        csf = o.coarse_scale_factor
        if not coarse or csf is None or csf <= sf:
            r = cascade.detectMultiScale(grey, scaleFactor=sf, minNeighbors=o.min_neighbors,
                                         minSize=(mn, mn), maxSize=(mx, mx))
            return list(r) if len(r) else []
        hits = cascade.detectMultiScale(grey, scaleFactor=csf,
                                        minNeighbors=o.coarse_min_neighbors,
                                        minSize=(mn, mn), maxSize=(mx, mx))
        out: list = []
        H, W = grey.shape[:2]
        for cx, cy, cw, ch in (hits if len(hits) else []):
            pad = int(math.ceil(o.refine_pad * max(cw, ch)))
            x0, y0 = max(0, int(cx) - pad), max(0, int(cy) - pad)
            x1, y1 = min(W, int(cx + cw) + pad), min(H, int(cy + ch) + pad)
            lo = max(mn, int(math.floor(cw / o.refine_ratio)))
            hi = min(mx, int(math.ceil(cw * o.refine_ratio)))
            fine = (cascade.detectMultiScale(grey[y0:y1, x0:x1], scaleFactor=sf,
                                             minNeighbors=o.min_neighbors, minSize=(lo, lo),
                                             maxSize=(hi, hi))
                    if hi > lo and min(x1 - x0, y1 - y0) >= lo else ())
            # (overlapping boxes, from neighbouring windows or one face's parts, are left
            # to process_regions' suppression, where the larger box wins as in a plain search)
            if len(fine):
                out += [np.array([b[0] + x0, b[1] + y0, b[2], b[3]], float) for b in fine]
            elif o.coarse_keep_unconfirmed:
                out.append(np.array([cx, cy, cw, ch], float))  # the coarse hit stands
        return out

    @staticmethod
    def _core(bgr: np.ndarray, box) -> np.ndarray | None:
        """The pixels of ``box``'s core (its central 40 % each way), or ``None`` when the core
        lies outside the image."""
        x, y, w, h = box
        H, W = bgr.shape[:2]
        core = bgr[int(max(0, y + h * 0.3)):int(min(H, y + h * 0.7)),
                   int(max(0, x + w * 0.3)):int(min(W, x + w * 0.7))]
        return core if core.size else None

    @staticmethod
    def _hsi(patch: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(hue as a signed fraction of the circle, saturation, intensity) of a BGR patch's
        pixels."""
        from .color import bgr_to_hsi

        hsi = bgr_to_hsi(patch).reshape(-1, 3)
        return ((hsi[:, 0] + 0.5) % 1.0) - 0.5, hsi[:, 1], hsi[:, 2]

    def _core_hue_sat(self, bgr: np.ndarray, box) -> tuple[np.ndarray, np.ndarray] | None:
        """(hue as a signed fraction of the circle, saturation) of the pixels of ``box``'s core,
        or ``None`` when the core lies outside the image."""
        core = self._core(bgr, box)
        if core is None:
            return None
        hue, sat, _ = self._hsi(core)
        return hue, sat

    def sector_share(self, patch: np.ndarray, min_intensity: float = 0.0) -> float:
        """Share of the pixels of the BGR ``patch`` whose hue and saturation lie in the skin
        sector (``skin_hue``, ``skin_saturation``), at least ``min_intensity`` bright (HSI,
        0-1)."""
        o = self.options
        if patch.size == 0:
            return 0.0
        hue, sat, i = self._hsi(patch)
        return float(np.mean((hue >= o.skin_hue[0]) & (hue <= o.skin_hue[1])
                             & (sat >= o.skin_saturation[0]) & (sat <= o.skin_saturation[1])
                             & (i >= min_intensity)))

    def skin_share(self, bgr: np.ndarray, box) -> float:
        """:meth:`sector_share` of ``box``'s core (0 when it lies outside the image)."""
        core = self._core(bgr, box)
        return 0.0 if core is None else self.sector_share(core)

    def _skin_coloured(self, bgr: np.ndarray, box) -> bool:
        o = self.options
        hs = self._core_hue_sat(bgr, box)
        if hs is None:
            return False
        hue, sat = float(np.median(hs[0])), float(np.median(hs[1]))
        return (o.skin_hue[0] <= hue <= o.skin_hue[1]
                and o.skin_saturation[0] <= sat <= o.skin_saturation[1])


def _overlap(a, b) -> float:
    """Intersection over the smaller box's area."""
    ix = max(0.0, min(a[0] + a[2], b[0] + b[2]) - max(a[0], b[0]))
    iy = max(0.0, min(a[1] + a[3], b[1] + b[3]) - max(a[1], b[1]))
    small = min(a[2] * a[3], b[2] * b[3])
    return ix * iy / small if small > 0 else 0.0
