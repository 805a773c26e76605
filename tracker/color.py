"""Colour-space conversions (one home for each).

HSI as in the paper (Gonzalez & Woods): intensity ``I = (R+G+B)/3``, saturation
``S = 1 - min(R,G,B)/I``, hue ``H`` the angle on the colour circle, all scaled to [0, 1).
Grey pixels (S == 0) get H = 0.
"""

from __future__ import annotations

import cv2
import numpy as np


def bgr_to_hsi(img: np.ndarray) -> np.ndarray:
    """(..., 3) uint8 BGR -> (..., 3) float32 H, S, I in [0, 1]."""
    a = np.asarray(img, dtype=np.float32) * (1.0 / 255.0)
    b, g, r = a[..., 0], a[..., 1], a[..., 2]
    i = (r + g + b) * (1.0 / 3.0)
    mn = np.minimum(np.minimum(r, g), b)
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.where(i > 1e-6, 1.0 - mn / np.maximum(i, 1e-6), 0.0)
    # hue via atan2 of the opponent axes: equivalent to the arccos form, without its branch
    num = 0.8660254 * (g - b)
    den = r - 0.5 * (g + b)
    h = np.arctan2(num, den) * (1.0 / (2.0 * np.pi))
    h = np.where(h < 0, h + 1.0, h)
    h = np.where(s > 1e-6, h, 0.0)
    out = np.stack([h, s, i], axis=-1).astype(np.float32)
    return out


def packed_colour_index(bgr: np.ndarray, bits: int) -> np.ndarray:
    """:func:`tracker.histogram.colour_index` (HxW int32, ``(b >> q) << 2 bits | (g >> q) <<
    bits | r >> q`` with ``q = 8 - bits``) of an HxWx3 uint8 BGR image, for 3 <= ``bits`` <= 7,
    computed on the pixels packed into one little-endian 32-bit word (``b | g << 8 | r << 16``)
    by OpenCV: seven vector passes over one plane instead of three planes widened to int32
    (measured 0.14 -> 0.08 ms CPU at 320x240; ``tests/engine/test_color.py`` checks it
    equals ``colour_index``)."""
    if not 3 <= bits <= 7:
        raise ValueError("packed_colour_index: bits must lie in 3..7")
    q, m = 8 - bits, (1 << bits) - 1
    v = cv2.cvtColor(np.ascontiguousarray(bgr, dtype=np.uint8), cv2.COLOR_BGR2BGRA
                     ).view(np.dtype("<u4"))[..., 0]
    idx = v & np.uint32(m << q)
    idx <<= np.uint32(3 * bits - 8)
    t = v & np.uint32(m << (q + 8))
    t >>= np.uint32(16 - 2 * bits)
    idx |= t
    v &= np.uint32(m << (q + 16))
    v >>= np.uint32(24 - bits)
    idx |= v
    return idx.view(np.int32)


def hsi_to_bgr(hsi: np.ndarray) -> np.ndarray:
    """Inverse of :func:`bgr_to_hsi` (float32 H, S, I in [0, 1] -> uint8 BGR)."""
    h = np.asarray(hsi[..., 0], np.float64) * 2 * np.pi
    s = np.asarray(hsi[..., 1], np.float64)
    i = np.asarray(hsi[..., 2], np.float64)
    r = np.empty_like(h)
    g = np.empty_like(h)
    b = np.empty_like(h)
    for lo, (x, y, z) in ((0.0, ("b", "r", "g")), (2 * np.pi / 3, ("r", "g", "b")),
                          (4 * np.pi / 3, ("g", "b", "r"))):
        m = (h >= lo) & (h < lo + 2 * np.pi / 3)
        hh = h[m] - lo
        low = i[m] * (1 - s[m])
        mid = i[m] * (1 + s[m] * np.cos(hh) / np.cos(np.pi / 3 - hh))
        high = 3 * i[m] - (low + mid)
        chans = {"r": r, "g": g, "b": b}
        chans[x][m] = low
        chans[y][m] = mid
        chans[z][m] = high
    out = np.stack([b, g, r], axis=-1)
    return np.clip(np.round(out * 255.0), 0, 255).astype(np.uint8)
