"""HSI colour histograms, the Bhattacharyya coefficient, and histograms of many boxes at once.

Per frame, every pixel is given its histogram bin once (:func:`bin_image`, a look-up table on
the quantised BGR colour built with :func:`tracker.color.bgr_to_hsi`, so the HSI conversion
keeps one home); background pixels get the extra *void* bin. The histograms of all particle
boxes of a target are then computed together (:func:`box_histograms`): each box is sampled on a
fixed ``g x g`` grid of points (scaled with the box, so the estimate does not depend on the
box's size), optionally weighted by an Epanechnikov kernel, and counted with a single
:func:`numpy.bincount`. The void bin is dropped but the normalisation counts it, so a box that
covers background scores lower against a foreground model (its histogram sums to less than 1).

The histogram form (``HistogramOptions``): hue x saturation bins for pixels that are coloured
enough to have a meaningful hue, plus ``i_bins`` intensity bins for the grey/dark ones
(Perez et al.'s split). :meth:`HistogramOptions.paper` is the paper's 20-bin form, which we
read as 20 hue bins. The default was chosen by the sweep in docs/sweeps.md.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from .color import bgr_to_hsi


@dataclass(frozen=True)
class HistogramOptions:
    h_bins: int = 10
    s_bins: int = 6
    i_bins: int = 4
    s_min: float = 0.10  # below this saturation the hue is meaningless: intensity bins
    i_min: float = 0.10  # below this intensity likewise
    grid: int = 10  # samples per box side
    kernel: bool = True  # Epanechnikov weighting of the samples
    lut_bits: int = 5  # bits per channel of the colour look-up table

    def __post_init__(self) -> None:
        if self.h_bins < 1 or self.s_bins < 1 or self.i_bins < 0:
            raise ValueError("HistogramOptions: h_bins, s_bins >= 1 and i_bins >= 0")
        if self.nbins > 250:
            raise ValueError("HistogramOptions: at most 250 bins in all")
        if not 0 <= self.s_min < 1 or not 0 <= self.i_min < 1:
            raise ValueError("HistogramOptions: s_min and i_min lie in [0, 1)")
        if self.grid < 2:
            raise ValueError("HistogramOptions.grid must be >= 2")
        if not 3 <= self.lut_bits <= 7:
            raise ValueError("HistogramOptions.lut_bits must lie in 3..7")

    @property
    def nbins(self) -> int:
        return self.h_bins * self.s_bins + self.i_bins

    @property
    def void(self) -> int:
        """The bin index given to background and out-of-image samples."""
        return self.nbins

    @staticmethod
    def paper() -> "HistogramOptions":
        """The paper's histogram: 20 bins (of hue), every pixel counted, no kernel."""
        return HistogramOptions(h_bins=20, s_bins=1, i_bins=0, s_min=0.0, i_min=0.0,
                                kernel=False)


def hsi_bins(hsi: np.ndarray, options: HistogramOptions) -> np.ndarray:
    """Bin index (uint8) of HSI values (..., 3) under ``options``."""
    h, s, i = hsi[..., 0], hsi[..., 1], hsi[..., 2]
    hb = np.minimum((h * options.h_bins).astype(np.int32), options.h_bins - 1)
    sb = np.minimum((s * options.s_bins).astype(np.int32), options.s_bins - 1)
    out = hb * options.s_bins + sb
    if options.i_bins > 0:
        grey = (s < options.s_min) | (i < options.i_min)
        ib = np.minimum((i * options.i_bins).astype(np.int32), options.i_bins - 1)
        out = np.where(grey, options.h_bins * options.s_bins + ib, out)
    return out.astype(np.uint8)


@lru_cache(maxsize=8)
def _lut(options: HistogramOptions) -> np.ndarray:
    bgr = lut_centres(options.lut_bits)
    lut = hsi_bins(bgr_to_hsi(bgr).reshape(-1, 3), options)
    lut.flags.writeable = False
    return lut


def colour_index(bgr: np.ndarray, bits: int) -> np.ndarray:
    """HxW int32 index of each pixel's colour quantised to ``bits`` per channel (B, G, R)."""
    q = np.asarray(bgr, dtype=np.uint8) >> (8 - bits)
    return ((q[..., 0].astype(np.int32) << (2 * bits)) | (q[..., 1].astype(np.int32) << bits)
            | q[..., 2])


def lut_centres(bits: int) -> np.ndarray:
    """(2^(3 bits), 1, 3) uint8 BGR colours at the centres of the quantisation cells, in
    :func:`colour_index` order (for building per-colour look-up tables)."""
    n = 1 << bits
    centres = ((np.arange(n) + 0.5) * (256.0 / n)).astype(np.uint8)
    b, g, r = np.meshgrid(centres, centres, centres, indexing="ij")
    return np.stack([b, g, r], axis=-1).reshape(-1, 1, 3)


def bin_image(bgr: np.ndarray, options: HistogramOptions,
              mask: np.ndarray | None = None, index: np.ndarray | None = None) -> np.ndarray:
    """HxW uint8 bin index of every pixel of a BGR image; ``~mask`` pixels get the void bin.
    ``index`` (from :func:`colour_index` with ``options.lut_bits``) saves recomputing it."""
    lut = _lut(options)
    idx = colour_index(bgr, options.lut_bits) if index is None else index
    out = np.take(lut, idx)  # = lut[idx], about 3x cheaper for a whole image
    if mask is not None:
        out = np.where(mask, out, np.uint8(options.void))
    return out


@lru_cache(maxsize=16)
def _grid(g: int, kernel: bool) -> tuple[np.ndarray, np.ndarray]:
    t = (2.0 * np.arange(g) + 1.0) / g - 1.0  # cell centres in (-1, 1)
    ox, oy = np.meshgrid(t, t)
    ox, oy = ox.ravel(), oy.ravel()
    if kernel:
        k = np.maximum(1.0 - (ox * ox + oy * oy), 0.0)
    else:
        k = np.ones_like(ox)
    offs = np.stack([ox, oy], axis=1)
    offs.flags.writeable = False
    k.flags.writeable = False
    return offs, k


@lru_cache(maxsize=16)
def _axis(g: int) -> np.ndarray:
    """The grid's cell centres along one side, in (-1, 1) (``_grid``'s ``t``)."""
    t = (2.0 * np.arange(g) + 1.0) / g - 1.0
    t.flags.writeable = False
    return t


@lru_cache(maxsize=64)
def _tiled_kernel(g: int, kernel: bool, n: int,
                  nb1: int) -> tuple[np.ndarray, np.ndarray, float]:
    """For ``n`` boxes: the kernel weights of all their samples (flattened, for one
    ``bincount``), each box's offset into the counts (``(n, 1)``: box ``i`` counts in bins
    ``i * nb1 ...``), and the kernel's sum."""
    _, k = _grid(g, kernel)
    w = np.ascontiguousarray(np.broadcast_to(k, (n, k.shape[0]))).ravel()
    off = (np.arange(n, dtype=np.intp) * nb1)[:, None]
    w.flags.writeable = False
    off.flags.writeable = False
    return w, off, float(k.sum())


def sample_axes(centres: np.ndarray, half: np.ndarray, shape: tuple[int, int],
                grid: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The ``grid x grid`` sampling of each box by its columns and rows: the grid is
    separable (sample ``(i, j)`` lies at ``(x_j, y_i)``), so the coordinates are computed per
    column and per row (N x g, not N x g^2) with the same arithmetic as per sample. Returns
    ``(xi, yw, in_x, in_y)``, each ``(N, g)``: the clipped column ``xi``, the clipped row times
    the image width ``yw`` (sample ``(i, j)``'s flat index is ``yw[:, i] + xi[:, j]``), and
    which columns and rows lie inside the image."""
    t = _axis(grid)
    h, w = shape
    xi = np.rint(centres[:, 0:1] + t[None, :] * half[:, 0:1]).astype(np.int32)
    yi = np.rint(centres[:, 1:2] + t[None, :] * half[:, 1:2]).astype(np.int32)
    in_x = (xi >= 0) & (xi < w)
    in_y = (yi >= 0) & (yi < h)
    np.minimum(np.maximum(xi, 0, out=xi), w - 1, out=xi)
    np.minimum(np.maximum(yi, 0, out=yi), h - 1, out=yi)
    yi *= w
    return xi, yi, in_x, in_y


def _blank_outside(v: np.ndarray, in_x: np.ndarray, in_y: np.ndarray, value) -> None:
    """Set the samples of ``v`` (N, g, g: rows, columns) outside the image to ``value``."""
    if not in_y.all():
        v[~in_y] = value
    if not in_x.all():
        v.transpose(0, 2, 1)[~in_x] = value


def sample_indexes(centres: np.ndarray, half: np.ndarray, shape: tuple[int, int],
                   grid: int, kernel: bool = False) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Flat pixel indexes of a ``grid x grid`` sampling of each box.

    ``centres`` and ``half`` are ``(N, 2)`` (x, y) in pixels of an image of ``shape`` (H, W).
    Returns ``(idx, inside, k)``: ``(N, G)`` flat indexes (clipped), an ``(N, G)`` mask of
    samples inside the image, and the ``(G,)`` kernel weights.
    """
    _, k = _grid(grid, kernel)
    xi, yw, in_x, in_y = sample_axes(centres, half, shape, grid)
    n = xi.shape[0]
    inside = (in_y[:, :, None] & in_x[:, None, :]).reshape(n, grid * grid)
    idx = (yw[:, :, None] + xi[:, None, :]).reshape(n, grid * grid)
    return idx, inside, k


def sample_image(image: np.ndarray, centres: np.ndarray, half: np.ndarray, grid: int,
                 outside) -> np.ndarray:
    """``(N, G)`` values of ``image`` (H, W) on each box's ``grid x grid`` sampling
    (:func:`sample_indexes`' order), ``outside`` where a sample lies outside the image."""
    xi, yw, in_x, in_y = sample_axes(centres, half, image.shape[:2], grid)
    v = np.take(image.reshape(-1), yw[:, :, None] + xi[:, None, :])
    _blank_outside(v, in_x, in_y, outside)
    return v.reshape(v.shape[0], grid * grid)


def box_histograms(bins: np.ndarray, centres: np.ndarray, half: np.ndarray,
                   options: HistogramOptions) -> np.ndarray:
    """``(N, nbins)`` histograms of N boxes, normalised by the total sample weight.

    Background (void) and out-of-image samples count in the normalisation but in no bin, so a
    row sums to the (kernel-weighted) fraction of the box that is foreground.
    """
    centres = np.atleast_2d(np.asarray(centres, dtype=np.float64))
    half = np.atleast_2d(np.asarray(half, dtype=np.float64))
    n = centres.shape[0]
    nb1 = options.nbins + 1
    wts, offsets, ksum = _tiled_kernel(options.grid, options.kernel, n, nb1)
    b = sample_image(bins, centres, half, options.grid, options.void)
    b = b + offsets  # each box's bins in its own block of nb1 (uint8 + intp: intp)
    counts = np.bincount(b.ravel(), weights=wts, minlength=n * nb1).reshape(n, nb1)
    return counts[:, : options.nbins] / ksum


def model_histogram(bins: np.ndarray, centre: tuple[float, float], half: tuple[float, float],
                    options: HistogramOptions) -> np.ndarray:
    """The reference histogram of one box, normalised over its foreground samples (sums to 1,
    or all zeros when the box holds no foreground)."""
    h = box_histograms(bins, np.array([centre]), np.array([half]), options)[0]
    s = h.sum()
    return h / s if s > 0 else h


def normalised(h: np.ndarray) -> np.ndarray:
    """A histogram (or rows of histograms) scaled to sum to one (zeros stay zeros)."""
    h = np.asarray(h, dtype=np.float64)
    s = h.sum(axis=-1, keepdims=True)
    return np.divide(h, s, out=np.zeros_like(h), where=s > 0)


def bhattacharyya(h1: np.ndarray, h2: np.ndarray) -> np.ndarray:
    """Bhattacharyya coefficient ``sum_b sqrt(h1_b h2_b)`` along the last axis (1 = identical
    normalised histograms, 0 = disjoint)."""
    p = np.multiply(np.asarray(h1, np.float64), np.asarray(h2, np.float64))
    return np.sqrt(p, out=p).sum(axis=-1)


def bhattacharyya_distance(h1: np.ndarray, h2: np.ndarray) -> np.ndarray:
    """``sqrt(1 - BC)``: 0 for identical histograms, 1 for disjoint ones."""
    return np.sqrt(np.maximum(0.0, 1.0 - bhattacharyya(h1, h2)))


def integral_histogram(bins: np.ndarray, nbins: int) -> np.ndarray:
    """``(H+1, W+1, nbins)`` integral histogram of a bin-index image (values >= nbins ignored),
    for exact box histograms (:func:`integral_box_counts`)."""
    h, w = bins.shape
    onehot = np.zeros((h + 1, w + 1, nbins + 1), np.int32)
    onehot[1:, 1:] = np.eye(nbins + 1, dtype=np.int32)[np.minimum(bins, nbins)]
    return onehot[..., :nbins].cumsum(axis=0).cumsum(axis=1)


def integral_box_counts(ih: np.ndarray, boxes: np.ndarray) -> np.ndarray:
    """Exact bin counts of integer boxes ``(N, 4)`` = x0, y0, x1, y1 (exclusive) from an
    integral histogram."""
    b = np.asarray(boxes, dtype=np.intp)
    hh, ww = ih.shape[0] - 1, ih.shape[1] - 1
    x0, x1 = np.clip(b[:, 0], 0, ww), np.clip(b[:, 2], 0, ww)
    y0, y1 = np.clip(b[:, 1], 0, hh), np.clip(b[:, 3], 0, hh)
    return ih[y1, x1] - ih[y0, x1] - ih[y1, x0] + ih[y0, x0]
