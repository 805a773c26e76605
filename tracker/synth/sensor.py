"""Sensor models: what a real colour camera and a Kinect-like depth camera do to a clean render.

Colour: lens blur, vignetting, exposure, white balance, shot and read noise, gamma, 8 bits.
Depth: axial noise growing with the square of the distance (sigma = k z^2), the layering of
a disparity measured in 1/8 pixel steps, millimetre quantisation, the projector's shadow beside foreground edges, holes at depth discontinuities,
random dropouts (more on dark, glossy and glass surfaces), and a working range; 0 = no
measurement.

Random fields come from per-seed banks cropped at per-frame random offsets, so a frame is a pure
function of (seed, frame index) and costs no fresh full-image random draws.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np



@dataclass(frozen=True)
class ColorSensorOptions:
    blur_sigma: float = 0.75  # pixels, the lens's point spread
    vignetting: float = 0.28  # brightness lost at the image corners
    exposure: float = 1.0
    shot_noise: float = 0.0006  # variance per unit of linear signal
    read_noise: float = 0.003  # linear standard deviation
    bank: int = 3  # random fields kept per seed
    margin: int = 32  # extra rows/cols of each field for random offsets

    def __post_init__(self) -> None:
        if self.blur_sigma < 0 or not (0 <= self.vignetting < 1) or self.exposure <= 0:
            raise ValueError("ColorSensorOptions: blur_sigma >= 0, 0 <= vignetting < 1, exposure > 0")
        if self.shot_noise < 0 or self.read_noise < 0 or self.bank < 1 or self.margin < 0:
            raise ValueError("ColorSensorOptions: noise levels >= 0, bank >= 1, margin >= 0")


@dataclass(frozen=True)
class DepthSensorOptions:
    noise_k: float = 2.85e-3  # sigma = noise_k * z^2 (metres)
    min_range: float = 0.5
    max_range: float = 6.0
    projector_baseline: float = 0.075  # metres to the projector, on the camera's +x side
    disparity_subpixel: int = 8  # disparity steps per pixel (0: no depth quantisation)
    edge_jump: float = 0.05  # a depth step (metres) counted as an edge ...
    edge_rel: float = 0.06  # ... and at least this share of the nearer depth (slanted floors aren't edges)
    edge_hole_prob: float = 0.55
    dropout_prob: float = 0.004
    shadow_steps: int = 12  # horizontal search steps for the projector's shadow
    bank: int = 3
    margin: int = 32

    def __post_init__(self) -> None:
        if self.noise_k < 0 or not (0 < self.min_range < self.max_range):
            raise ValueError("DepthSensorOptions: noise_k >= 0 and 0 < min_range < max_range")
        for name in ("edge_hole_prob", "dropout_prob"):
            if not 0 <= getattr(self, name) <= 1:
                raise ValueError(f"DepthSensorOptions: {name} must be within [0, 1]")


class _Bank:
    def __init__(self, rng: np.random.Generator, n: int, shape: tuple[int, ...], margin: int,
                 kind: str) -> None:
        full = (shape[0] + margin, shape[1] + margin) + tuple(shape[2:])
        if kind == "normal":
            self.fields = [rng.standard_normal(full, dtype=np.float32) for _ in range(n)]
        else:
            self.fields = [rng.random(full, dtype=np.float32) for _ in range(n)]
        self.shape, self.margin = shape, margin

    def draw(self, rng: np.random.Generator) -> np.ndarray:
        f = self.fields[int(rng.integers(len(self.fields)))]
        dy, dx = (int(x) for x in rng.integers(0, self.margin + 1, 2))
        return f[dy:dy + self.shape[0], dx:dx + self.shape[1]]


class ColorSensor:
    """A colour camera's optics and sensor. :meth:`capture` is the plain full-frame pipeline;
    the studio runs an equivalent one that redoes only the people's region (tested against it)."""

    def __init__(self, width: int, height: int, wb: np.ndarray, rng: np.random.Generator,
                 options: ColorSensorOptions = ColorSensorOptions()) -> None:
        self.o = options
        yy, xx = np.mgrid[0:height, 0:width].astype(np.float32)
        r2 = ((xx - width / 2) ** 2 + (yy - height / 2) ** 2) / ((width / 2) ** 2 + (height / 2) ** 2)
        self.vignette = (1.0 - options.vignetting * r2 ** 1.5).astype(np.float32)[..., None]
        self.wb = np.asarray(wb, np.float32)
        self.noise = _Bank(rng, options.bank, (height, width, 3), options.margin, "normal")

    def capture(self, linear: np.ndarray, rng: np.random.Generator, gain: float = 1.0,
                tint: np.ndarray | None = None, ramp: np.ndarray | None = None) -> np.ndarray:
        """Linear radiance (H,W,3) -> 8-bit BGR image."""
        o = self.o
        img = cv2.GaussianBlur(linear, (0, 0), o.blur_sigma) if o.blur_sigma > 0 else linear.copy()
        g = self.wb * np.float32(gain * o.exposure)
        if tint is not None:
            g = g * tint.astype(np.float32)
        mult = self.vignette * g[None, None, :]
        if ramp is not None:
            mult = mult * ramp[..., None]
        img *= mult
        np.maximum(img, 0, out=img)
        # shot + read noise: sigma = sqrt(shot * x + read^2)
        sig = img * np.float32(o.shot_noise)
        sig += np.float32(o.read_noise ** 2)
        cv2.sqrt(sig, sig)
        sig *= self.noise.draw(rng)
        img += sig
        np.maximum(img, 0, out=img)
        cv2.pow(img, 1 / 2.2, img)
        return cv2.convertScaleAbs(img, alpha=255.0)


class DepthSensor:
    """Kinect-like depth: the random fields and the geometric hole tests (shadow, edges).

    The per-frame assembly (noise, holes, dropouts, range, millimetres) lives in
    :meth:`tracker.synth.source.SyntheticSource._capture_depth`, which redoes only the people's
    region over a precomputed room.
    """

    def __init__(self, fx: float, width: int, height: int, rng: np.random.Generator,
                 options: DepthSensorOptions = DepthSensorOptions()) -> None:
        self.o, self.fx = options, float(fx)
        self.noise = _Bank(rng, options.bank, (height, width), options.margin, "normal")
        self.uniform = _Bank(rng, options.bank, (height, width), options.margin, "uniform")

    def shadow(self, z: np.ndarray) -> np.ndarray:
        """Pixels the projector (to the camera's right) cannot light: left of foreground edges."""
        o = self.o
        fb = self.fx * o.projector_baseline
        inv = 1.0 / np.maximum(z, 1e-3)
        width_max = int(np.ceil(fb * (1.0 / o.min_range - 1.0 / o.max_range)))
        out = np.zeros(z.shape, bool)
        steps = np.unique(np.linspace(1, max(width_max, 1), o.shadow_steps).astype(int))
        for k in steps:
            if k >= z.shape[1]:
                break
            zf = z[:, k:]
            zb = z[:, :-k]
            cond = (zf < zb - o.edge_jump) & (k <= fb * (inv[:, k:] - inv[:, :-k]))
            out[:, :-k] |= cond
        return out

    def edges(self, z: np.ndarray) -> np.ndarray:
        k = np.ones((3, 3), np.uint8)
        lo = cv2.erode(z, k)
        return (cv2.dilate(z, k) - lo) > np.maximum(np.float32(self.o.edge_jump), np.float32(self.o.edge_rel) * lo)
