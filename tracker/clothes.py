"""The torso's surface: where clothing of the skin's colours may be removed from the skin mask.

A shirt of the skin's colours (beige, pink, brown, orange) cannot be told from the hands by
colour: learning the shirt's colours removes the hands with it. Depth and the body's layout
can: the clothing the chest and hip boxes learn is the torso's, so it is removed only where a
pixel lies on the torso, i.e.

- in the torso's column below the face (``half_width`` face widths either side of the face's
  centre, from the chin down): a hand hanging beside the hip or an arm raised to the side is
  outside it, and
- on the torso's depth surface: a plane fitted robustly to the foreground's depths of the chest
  rows, and one to the rows from the hips down (a sitting person's lap is not the chest's
  plane). A pixel more than the gap nearer than its plane is an arm or a hand in front of the
  body. The gap is relative to the surface's own spread (stereo depth is noisier than a depth
  camera's), never less than ``gap_m`` (a forearm is 6-8 cm thick, a flat hand 3 cm).

Pixels without depth inside the column count as the torso (as before this rule: clothing).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class TorsoSurface:
    """The torso's column (working pixels) and its two depth planes (z = a + b x + c y)."""

    x0: float
    x1: float
    top: float  # its first row (below the face and neck)
    split: float  # the chest's plane above this row, the hips' below
    planes: tuple[np.ndarray | None, np.ndarray | None]
    gaps: tuple[float, float]

    def on_torso(self, xs: np.ndarray, ys: np.ndarray, z: np.ndarray | None) -> np.ndarray:
        """Which of the pixels (xs, ys) with depths z (NaN unknown; None: no depth) lie on the
        torso: inside its column and not nearer than its surface by more than the gap."""
        inside = (xs >= self.x0) & (xs <= self.x1) & (ys >= self.top)
        if z is None:
            return inside
        lower = ys >= self.split
        front = np.zeros(xs.shape, bool)
        for k, sel in enumerate((~lower, lower)):
            p = self.planes[k]
            if p is None:
                continue
            s = inside & sel
            surf = p[0] + p[1] * xs[s] + p[2] * ys[s]
            with np.errstate(invalid="ignore"):
                front[s] = z[s] < surf - self.gaps[k]  # NaN: not in front
        return inside & ~front


def robust_plane(xs: np.ndarray, ys: np.ndarray, z: np.ndarray, gap_m: float, gap_sd: float,
                 iters: int = 2) -> tuple[np.ndarray, float] | None:
    """z = a + b x + c y by least squares, refitted ``iters`` times on the pixels that are not
    nearer than the fit by more than the gap (hands in front) nor farther by more than it (the
    wall seen past the body's outline). Returns (coefficients, gap): the gap is ``gap_sd``
    robust standard deviations (MAD) of the inliers' residuals, at least ``gap_m``."""
    if xs.size < 10:
        return None
    A = np.stack([np.ones(xs.size), xs.astype(np.float64), ys.astype(np.float64)], axis=1)
    zz = z.astype(np.float64)
    keep = np.ones(xs.size, bool)
    coef, gap = None, gap_m
    for _ in range(iters + 1):
        if keep.sum() < 10:
            break
        coef, *_ = np.linalg.lstsq(A[keep], zz[keep], rcond=None)
        res = zz - A @ coef
        mad = float(np.median(np.abs(res[keep] - np.median(res[keep]))))
        gap = max(gap_m, gap_sd * 1.4826 * mad)
        keep = np.abs(res) <= gap
    return (coef, gap) if coef is not None else None


def torso_surface(depth: np.ndarray | None, fg: np.ndarray | None,
                  head_box: tuple[float, float, float, float], half_width: float, top: float,
                  chest_rows: tuple[float, float], gap_m: float, gap_sd: float,
                  max_points: int) -> TorsoSurface:
    """The torso of a person whose face box (x, y, w, h, working pixels) is ``head_box``,
    from row ``top`` down.
    ``chest_rows`` = (first, last): the chest's rows (below them the hips' plane applies);
    ``max_points`` foreground pixels with depth at most are used per plane (a regular
    subsample)."""
    x, y, w, h = head_box
    cx = x + w / 2
    x0, x1 = cx - half_width * w, cx + half_width * w
    split = chest_rows[1]
    planes: list[np.ndarray | None] = [None, None]
    gaps = [gap_m, gap_m]
    if depth is not None:
        H, W = depth.shape
        c0, c1 = int(max(0, x0)), int(min(W, x1 + 1))
        bands = ((chest_rows[0], split), (split, H))
        for k, (r0, r1) in enumerate(bands):
            r0, r1 = int(max(0, r0)), int(min(H, r1))
            if r1 <= r0 or c1 <= c0:
                continue
            d = depth[r0:r1, c0:c1]
            ok = np.isfinite(d)
            if fg is not None:
                ok &= fg[r0:r1, c0:c1]
            ys, xs = np.nonzero(ok)
            if xs.size > max_points:
                step = int(np.ceil(xs.size / max_points))
                ys, xs = ys[::step], xs[::step]
            fit = robust_plane(xs + c0, ys + r0, d[ys, xs], gap_m, gap_sd)
            if fit is not None:
                planes[k], gaps[k] = fit
    return TorsoSurface(x0, x1, top, split, (planes[0], planes[1]), (gaps[0], gaps[1]))
