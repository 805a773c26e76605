"""Ray-cast stereo scenes of textured planes with exact depth, for tests and the stereo sweep.

A scene is a list of :class:`Plane` (a textured, possibly bounded, plane in the left camera's
frame). :func:`render_stereo` renders the raw (distorted) left and right images of a stereo
:class:`~tracker.calib.Calibration` and the true depth at every raw left pixel.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from ..calib import Calibration


@dataclass(frozen=True)
class Plane:
    origin: tuple[float, float, float]  # a point on the plane (left camera frame, metres)
    e1: tuple[float, float, float]  # unit in-plane axis (texture u)
    e2: tuple[float, float, float]  # unit in-plane axis (texture v)
    half_extent: tuple[float, float] = (math.inf, math.inf)  # metres along e1, e2
    texel_m: float = 0.004  # metres per texture pixel
    texture: int = 0  # index into the texture list


def frontal(z: float, x: float = 0.0, y: float = 0.0, half_w: float = math.inf,
            half_h: float = math.inf, texel_m: float = 0.004, texture: int = 0) -> Plane:
    return Plane((x, y, z), (1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (half_w, half_h), texel_m, texture)


def noise_texture(rng: np.random.Generator, size: int = 1024, contrast: float = 1.0,
                  scales: tuple[float, ...] = (1.0, 3.0, 9.0, 27.0)) -> np.ndarray:
    """A multi-scale blurred-noise grey texture (uint8), like cloth, wood or a painted wall."""
    acc = np.zeros((size, size), np.float32)
    for i, s in enumerate(scales):
        n = rng.standard_normal((size, size)).astype(np.float32)
        if s > 1:
            n = cv2.GaussianBlur(n, (0, 0), s)
        acc += n / (n.std() + 1e-6) * (0.6 ** i)
    acc = (acc - acc.mean()) / (acc.std() + 1e-6)
    return np.clip(128 + 40 * contrast * acc, 0, 255).astype(np.uint8)


def synthetic_rig(width: int = 640, height: int = 480, *, hfov_deg: float = 62.0,
                  baseline_m: float = 0.09, rotation_deg: tuple[float, float, float] = (0.4, -0.8, 0.3),
                  k1: float = -0.10, k2: float = 0.02
                  ) -> Calibration:
    """A side-by-side stereo rig with a small relative rotation and radial distortion."""
    fx = (width / 2.0) / math.tan(math.radians(hfov_deg) / 2.0)
    K1 = np.array([[fx, 0, (width - 1) / 2.0], [0, fx, (height - 1) / 2.0], [0, 0, 1]])
    K2 = K1.copy()
    K2[0, 0] *= 1.004
    K2[1, 1] *= 1.004
    K2[0, 2] += 3.0
    K2[1, 2] -= 2.0
    D1 = np.array([k1, k2, 0.0005, -0.0003, 0.0])
    D2 = np.array([k1 * 1.05, k2 * 0.9, -0.0004, 0.0002, 0.0])
    R, _ = cv2.Rodrigues(np.radians(np.asarray(rotation_deg, dtype=np.float64)))
    # Right camera centre at +baseline along the left camera's x: X2 = R (X1 - C), T = -R C.
    C = np.array([baseline_m, 0.002, -0.001])
    T = -R @ C
    return Calibration(kind="stereo", width=width, height=height, K=K1, D=D1, K2=K2, D2=D2,
                       R=R, T=T).validate("synthetic rig")


def ideal_rig(width: int = 640, height: int = 480, *, hfov_deg: float = 62.0,
              baseline_m: float = 0.09) -> Calibration:
    """An already rectified rig: identical pinholes, no rotation, no distortion."""
    fx = (width / 2.0) / math.tan(math.radians(hfov_deg) / 2.0)
    K = np.array([[fx, 0, (width - 1) / 2.0], [0, fx, (height - 1) / 2.0], [0, 0, 1]])
    return Calibration(kind="stereo", width=width, height=height, K=K, D=np.zeros(5),
                       K2=K.copy(), D2=np.zeros(5), R=np.eye(3),
                       T=np.array([-baseline_m, 0.0, 0.0])).validate("ideal rig")


def _rays(K: np.ndarray, D: np.ndarray, width: int, height: int) -> np.ndarray:
    """Unit-z ray directions (H, W, 3) of every raw pixel of a distorted camera."""
    u, v = np.meshgrid(np.arange(width, dtype=np.float64), np.arange(height, dtype=np.float64))
    pts = np.stack([u.ravel(), v.ravel()], axis=1).reshape(-1, 1, 2)
    xy = cv2.undistortPointsIter(pts, np.asarray(K, np.float64),
                                 np.asarray(D, np.float64).reshape(-1), None, None,
                                 (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 40, 1e-10))
    xy = xy.reshape(height, width, 2)
    return np.concatenate([xy, np.ones((height, width, 1))], axis=2)


def _cast(origin: np.ndarray, dirs: np.ndarray, planes: list[Plane],
          textures: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """Nearest plane hit per ray: (grey image float32, ray parameter t: hit = origin + t dir)."""
    h, w, _ = dirs.shape
    best_t = np.full((h, w), np.inf)
    img = np.zeros((h, w), np.float32)
    for pl in planes:
        o, e1, e2 = (np.asarray(a, np.float64) for a in (pl.origin, pl.e1, pl.e2))
        n = np.cross(e1, e2)
        denom = dirs @ n
        with np.errstate(divide="ignore", invalid="ignore"):
            t = ((o - origin) @ n) / denom
        p = origin + dirs * t[..., None]
        a, b = (p - o) @ e1, (p - o) @ e2
        hit = (t > 1e-6) & (np.abs(a) <= pl.half_extent[0]) & (np.abs(b) <= pl.half_extent[1])
        hit &= t < best_t
        if not hit.any():
            continue
        tex = textures[pl.texture]
        th, tw = tex.shape[:2]
        mx = np.mod(a / pl.texel_m + tw / 2.0, tw).astype(np.float32)
        my = np.mod(b / pl.texel_m + th / 2.0, th).astype(np.float32)
        val = cv2.remap(tex, mx, my, cv2.INTER_LINEAR, borderMode=cv2.BORDER_WRAP)
        img[hit] = val[hit]
        best_t[hit] = t[hit]
    return img, best_t


def render_stereo(calibration: Calibration, planes: list[Plane], textures: list[np.ndarray],
                  *, noise_sigma: float = 1.0, rng: np.random.Generator | None = None
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Raw left and right BGR uint8 images and the true depth (HxW float32 m, inf = no hit)."""
    cal = calibration
    rng = rng or np.random.default_rng(0)
    w, h = cal.width, cal.height
    dl = _rays(cal.K, cal.D, w, h)
    left, t_l = _cast(np.zeros(3), dl, planes, textures)
    depth = (t_l * dl[..., 2]).astype(np.float32)  # dirs have z = 1
    R, T = np.asarray(cal.R, np.float64), np.asarray(cal.T, np.float64).reshape(3)
    d2 = _rays(cal.K2, cal.D2, w, h) @ R  # R^T d for each row vector d
    c2 = -R.T @ T
    right, _ = _cast(c2, d2, planes, textures)
    out = []
    for img in (left, right):
        if noise_sigma > 0:
            img = img + rng.normal(0.0, noise_sigma, img.shape).astype(np.float32)
        g = np.clip(img, 0, 255).astype(np.uint8)
        out.append(cv2.cvtColor(g, cv2.COLOR_GRAY2BGR))
    return out[0], out[1], depth


def room_scene(rng: np.random.Generator) -> tuple[list[Plane], list[np.ndarray]]:
    """A working-range scene: a weakly textured wall at 3.8 m, a cupboard at 2.6 m, a person's
    torso at 1.6 m with a face (skin: faint texture) in front of it at 1.5 m, a slanted forearm,
    and a hand (skin) at 0.6 m."""
    textures = [noise_texture(rng, contrast=0.35), noise_texture(rng, contrast=0.8),
                noise_texture(rng, contrast=0.6), noise_texture(rng, contrast=0.7),
                noise_texture(rng, contrast=0.15, scales=(2.0, 6.0, 18.0))]
    c, s = math.cos(math.radians(35)), math.sin(math.radians(35))
    planes = [
        frontal(3.8, texel_m=0.006, texture=0),
        frontal(2.6, x=-1.0, y=0.1, half_w=0.45, half_h=0.9, texel_m=0.005, texture=1),
        frontal(1.5, x=0.1, y=-0.35, half_w=0.075, half_h=0.1, texel_m=0.001, texture=4),
        frontal(1.6, x=0.1, y=0.25, half_w=0.22, half_h=0.45, texel_m=0.002, texture=2),
        Plane((0.35, 0.05, 1.35), (c, 0.0, -s), (0.0, 1.0, 0.0), (0.18, 0.05), 0.0015, 3),
        frontal(0.6, x=-0.05, y=0.05, half_w=0.05, half_h=0.07, texel_m=0.001, texture=4),
    ]
    return planes, textures
