"""Skin colour from the tracked face, and the paper's self-reducing K-means (section 3.4).

:class:`SkinModel` is a Gaussian in (hue, saturation) fitted to the pixels of the central part
of the face box (hue is circular: it is measured as an offset from the face's circular mean
hue). A pixel is skin when its Mahalanobis distance is below ``max_mahalanobis`` and its
intensity is within a factor of the face's. Thresholds are relative to the person's own face,
not to fixed colours.

:func:`reducing_kmeans` clusters skin pixel positions with K-means, starting from ``k_max``
clusters and lowering K while two centres are closer than their spreads allow (the regions have
merged) or a cluster is too small to be a hand; it returns the surviving clusters.
:func:`name_hands` applies the position constraints: facing the camera, the person's own left
hand appears on the image's right.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .color import bgr_to_hsi


@dataclass(frozen=True)
class SkinOptions:
    face_core: float = 0.6  # central fraction of the face box whose pixels train the model
    max_mahalanobis: float = 2.5
    intensity_range: tuple[float, float] = (0.5, 2.0)  # relative to the face's median intensity
    min_sigma: float = 0.02  # floor of the hue/saturation standard deviations
    k_max: int = 3
    merge_factor: float = 1.0  # centres closer than merge_factor*(r1+r2) are one region
    min_cluster_frac: float = 0.15  # of the expected hand area (pixels)
    kmeans_iters: int = 8

    def __post_init__(self) -> None:
        if not 0 < self.face_core <= 1:
            raise ValueError("SkinOptions.face_core lies in (0, 1]")
        if self.max_mahalanobis <= 0 or self.min_sigma <= 0:
            raise ValueError("SkinOptions: max_mahalanobis and min_sigma must be > 0")
        lo, hi = self.intensity_range
        if not 0 <= lo < 1 < hi:
            raise ValueError("SkinOptions.intensity_range must bracket 1")
        if self.k_max < 1:
            raise ValueError("SkinOptions.k_max must be >= 1")


class SkinModel:
    """A (hue offset, saturation) Gaussian learned from face pixels."""

    def __init__(self, mean_hue: float, mean: np.ndarray, icov: np.ndarray, intensity: float,
                 options: SkinOptions) -> None:
        self.mean_hue = float(mean_hue)
        self.mean = np.asarray(mean, float)
        self.icov = np.asarray(icov, float)
        self.intensity = float(intensity)
        self.options = options

    @staticmethod
    def from_face(bgr: np.ndarray, box: tuple[float, float, float, float],
                  options: SkinOptions | None = None,
                  mask: np.ndarray | None = None) -> "SkinModel | None":
        """Fit to the central part of ``box`` (x, y, w, h); ``None`` when too few pixels."""
        o = options or SkinOptions()
        x, y, w, h = box
        cx, cy = x + w / 2, y + h / 2
        hw, hh = w * o.face_core / 2, h * o.face_core / 2
        H, W = bgr.shape[:2]
        x0, x1 = int(max(0, cx - hw)), int(min(W, cx + hw))
        y0, y1 = int(max(0, cy - hh)), int(min(H, cy + hh))
        patch = bgr[y0:y1, x0:x1].reshape(-1, 3)
        if mask is not None:
            patch = patch[mask[y0:y1, x0:x1].reshape(-1)]
        if patch.shape[0] < 20:
            return None
        hsi = bgr_to_hsi(patch.reshape(-1, 1, 3)).reshape(-1, 3).astype(np.float64)
        ang = hsi[:, 0] * 2 * np.pi
        mh = (np.arctan2(np.sin(ang).mean(), np.cos(ang).mean()) / (2 * np.pi)) % 1.0
        dh = ((hsi[:, 0] - mh + 0.5) % 1.0) - 0.5
        feats = np.stack([dh, hsi[:, 1]], axis=1)
        # robust: drop the 10% farthest (eyes, eyebrows, lips) and refit
        m = np.median(feats, axis=0)
        d = np.sum((feats - m) ** 2, axis=1)
        keep = d <= np.quantile(d, 0.9)
        feats = feats[keep]
        mean = feats.mean(axis=0)
        cov = np.cov(feats.T) + np.eye(2) * o.min_sigma ** 2
        return SkinModel(mh, mean, np.linalg.inv(cov), float(np.median(hsi[keep, 2])), o)

    def lut(self, bits: int) -> np.ndarray:
        """Bool look-up table over colours quantised to ``bits`` per channel
        (:func:`tracker.histogram.colour_index` order): skin or not."""
        from .histogram import lut_centres

        return self.mask(lut_centres(bits)).reshape(-1)

    def mask(self, bgr: np.ndarray) -> np.ndarray:
        """HxW bool: the pixels whose colour fits the face's skin."""
        hsi = bgr_to_hsi(bgr)
        dh = ((hsi[..., 0] - self.mean_hue + 0.5) % 1.0) - 0.5 - self.mean[0]
        ds = hsi[..., 1] - self.mean[1]
        ic = self.icov
        m2 = ic[0, 0] * dh * dh + 2 * ic[0, 1] * dh * ds + ic[1, 1] * ds * ds
        lo, hi = self.options.intensity_range
        i = hsi[..., 2]
        return ((m2 <= self.options.max_mahalanobis ** 2) & (i >= lo * self.intensity)
                & (i <= hi * self.intensity))


@dataclass(frozen=True)
class Cluster:
    centre: tuple[float, float]  # x, y pixels
    size: int  # pixel count
    radius: float  # RMS distance of its points from the centre
    points: np.ndarray  # (M, 2) x, y


def _kmeans(pts: np.ndarray, k: int, iters: int, rng: np.random.Generator,
            regions: np.ndarray | None = None) -> np.ndarray:
    # seeds: the centroids of the k largest connected regions when there are that many (two
    # separate arms are not split across their length), else k-means++; then Lloyd iterations
    if regions is not None:
        ids, counts = np.unique(regions, return_counts=True)
        if len(ids) >= k:
            top = ids[np.argsort(-counts)[:k]]
            centres = np.array([pts[regions == r].mean(axis=0) for r in top], float)
            return _lloyd(pts, centres, iters)
    c = [pts[rng.integers(len(pts))]]
    for _ in range(1, k):
        d = np.min(np.sum((pts[:, None, :] - np.array(c)[None]) ** 2, axis=2), axis=1)
        s = d.sum()
        c.append(pts[rng.choice(len(pts), p=d / s)] if s > 0 else pts[rng.integers(len(pts))])
    return _lloyd(pts, np.array(c, float), iters)


def _lloyd(pts: np.ndarray, centres: np.ndarray, iters: int) -> np.ndarray:
    k = len(centres)
    lab = np.zeros(len(pts), np.intp)
    # squared distances as dx^2 + dy^2 on the coordinate columns: the same sums as summing
    # the (M, k, 2) squares over their last axis, without the 3-D temporaries
    px, py = pts[:, 0:1], pts[:, 1:2]
    wx, wy = np.ascontiguousarray(pts[:, 0]), np.ascontiguousarray(pts[:, 1])
    for _ in range(iters):
        dx = px - centres[None, :, 0]
        dy = py - centres[None, :, 1]
        dx *= dx
        dy *= dy
        dx += dy
        lab = np.argmin(dx, axis=1)
        # each cluster's mean by bincount: the same in-order sums as pts[lab == j].mean(axis=0)
        n = np.bincount(lab, minlength=k)
        has = n > 0
        centres[has, 0] = np.bincount(lab, weights=wx, minlength=k)[has] / n[has]
        centres[has, 1] = np.bincount(lab, weights=wy, minlength=k)[has] / n[has]
    return lab


def reducing_kmeans(points: np.ndarray, k_max: int, rng: np.random.Generator,
                    min_size: int = 1, merge_factor: float = 1.0,
                    iters: int = 8, regions: np.ndarray | None = None) -> list[Cluster]:
    """K-means on (M, 2) points that lowers K (k_max -> ... -> 1) until the clusters are
    separate regions and none has fewer than ``min_size`` points.

    Two clusters are one region when their centres are closer than ``merge_factor * (r1 +
    r2)`` or, if ``regions`` (an (M,) connected-component label per point) is given, exactly
    when their points mostly lie in the same connected region (an elongated blob such as a
    bare forearm and its hand is one region however K-means splits it; two separate arms are
    two however close their spreads make them). Returns the clusters,
    largest first (empty if there are fewer than ``min_size`` points)."""
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    reg = None if regions is None else np.asarray(regions).reshape(-1)
    if len(pts) < max(1, min_size):
        return []
    for k in range(min(k_max, len(pts)), 0, -1):
        lab = _kmeans(pts, k, iters, rng, reg)
        clusters = []
        owner = []
        for j in range(k):
            p = pts[lab == j]
            if len(p) == 0:
                continue
            if reg is not None:
                owner.append(int(np.bincount(reg[lab == j]).argmax()))
            c = p.mean(axis=0)
            r = float(np.sqrt(np.mean(np.sum((p - c) ** 2, axis=1))))
            clusters.append(Cluster((float(c[0]), float(c[1])), len(p), r, p))
        ok = len(clusters) == k and all(c.size >= min_size for c in clusters)
        if ok:
            for a in range(len(clusters)):
                for b in range(a + 1, len(clusters)):
                    d = np.hypot(clusters[a].centre[0] - clusters[b].centre[0],
                                 clusters[a].centre[1] - clusters[b].centre[1])
                    if owner:
                        # connected regions known: two regions are two things however near
                        # (two arms hanging side by side have large spreads)
                        if owner[a] == owner[b]:
                            ok = False
                    elif d < merge_factor * (clusters[a].radius + clusters[b].radius):
                        ok = False
        if ok or k == 1:
            clusters = [c for c in clusters if c.size >= min_size]
            return sorted(clusters, key=lambda c: -c.size)
    return []


def name_hands(clusters: list[tuple[float, float]], head_x: float) -> dict[str, int]:
    """Position constraints: which cluster is which hand (person's own left = image right).

    With two clusters the one with the larger x is the left hand; with one, its side of the
    head decides. Returns ``{"left_hand": i, "right_hand": j}`` (a subset)."""
    if not clusters:
        return {}
    if len(clusters) == 1:
        return {"left_hand" if clusters[0][0] >= head_x else "right_hand": 0}
    order = np.argsort([c[0] for c in clusters[:2]])
    return {"right_hand": int(order[0]), "left_hand": int(order[1])}
