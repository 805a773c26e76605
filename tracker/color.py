"""Colour-space conversions (one home for each).

HSI as in the paper (Gonzalez & Woods): intensity ``I = (R+G+B)/3``, saturation
``S = 1 - min(R,G,B)/I``, hue ``H`` the angle on the colour circle, all scaled to [0, 1).
Grey pixels (S == 0) get H = 0.
"""

from __future__ import annotations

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
