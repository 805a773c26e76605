"""Tiny synthetic scenes with known trajectories for the tracker tests (no renderer)."""

from __future__ import annotations

import cv2
import numpy as np

SKIN = (95, 130, 190)  # BGR
SHIRT = (150, 60, 40)


def background(rng, w=320, h=240):
    bg = rng.integers(30, 230, (h // 16, w // 16, 3)).astype(np.uint8)
    bg = cv2.resize(bg, (w, h), interpolation=cv2.INTER_NEAREST)
    return np.clip(bg.astype(int) + rng.integers(-5, 6, bg.shape), 0, 255).astype(np.uint8)


def draw_blob(img, c, r, colour, rng, mask=None, depth=None, z=None):
    yy, xx = np.mgrid[0:img.shape[0], 0:img.shape[1]]
    m = (xx - c[0]) ** 2 / r[0] ** 2 + (yy - c[1]) ** 2 / r[1] ** 2 <= 1
    tex = np.clip(np.asarray(colour, int) + rng.integers(-8, 9, (int(m.sum()), 3)), 0, 255)
    img[m] = tex.astype(np.uint8)
    if mask is not None:
        mask |= m
    if depth is not None:
        depth[m] = z
    return m


def trajectory(n, start, amp, period):
    t = np.arange(n)
    return np.stack([start[0] + amp[0] * np.sin(2 * np.pi * t / period),
                     start[1] + amp[1] * np.sin(2 * np.pi * t / (period * 1.3))], axis=1)
