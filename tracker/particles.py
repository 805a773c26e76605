"""Particle-filter primitives, as pure vectorised functions (filterpy style).

A particle set is an ``(N, 6)`` float64 array of states ``(cx, cy, sx, sy, vx, vy)``: the
target's centre in pixels, its scale factors relative to the reference box it was initialised
with, and its velocity in pixels per frame (the paper's constant-velocity model, section 3.3).
Weights are an ``(N,)`` array that sums to one. Randomness always comes from an explicit
:class:`numpy.random.Generator`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: Column indexes of the state vector.
CX, CY, SX, SY, VX, VY = range(6)
STATE_DIM = 6


@dataclass(frozen=True)
class MotionModel:
    """Constant-velocity motion with Gaussian process noise (``S_t = A S_{t-1} + W_t``).

    ``pos_noise`` and ``vel_noise`` are standard deviations in pixels (per frame) at the
    reference scale; they are multiplied by the particle's scale so that a target near the
    camera (large in the image) may move more pixels. ``scale_noise`` is the standard deviation
    of the log scale change per frame; ``damping`` multiplies the velocity each frame (1 = pure
    constant velocity, 0 = random walk).
    """

    pos_noise: float = 4.0
    vel_noise: float = 2.0
    scale_noise: float = 0.02
    damping: float = 0.8
    min_scale: float = 0.4
    max_scale: float = 2.5

    def __post_init__(self) -> None:
        for name in ("pos_noise", "vel_noise", "scale_noise"):
            if getattr(self, name) < 0:
                raise ValueError(f"MotionModel.{name} must be >= 0")
        if not 0.0 <= self.damping <= 1.0:
            raise ValueError("MotionModel.damping must lie in [0, 1]")
        if not 0 < self.min_scale < self.max_scale:
            raise ValueError("MotionModel needs 0 < min_scale < max_scale")


def init_particles(n: int, cx: float, cy: float, rng: np.random.Generator,
                   spread: float = 2.0, scale: float = 1.0,
                   scale_spread: float = 0.03) -> np.ndarray:
    """``n`` particles scattered around ``(cx, cy)`` at rest."""
    p = np.zeros((n, STATE_DIM))
    p[:, CX] = cx + rng.normal(0.0, spread, n)
    p[:, CY] = cy + rng.normal(0.0, spread, n)
    p[:, SX] = scale * np.exp(rng.normal(0.0, scale_spread, n))
    p[:, SY] = p[:, SX] * np.exp(rng.normal(0.0, scale_spread * 0.5, n))
    return p


def systematic_resample(weights: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Indexes of the resampled particles (systematic resampling, O(N log N)).

    As in the paper: one uniform ``r`` and ``N`` evenly spaced positions ``(r + i) / N``; each
    picks the smallest ``j`` with cumulative weight ``C_j >= position``, found by binary search
    (:func:`numpy.searchsorted`). The expected number of copies of particle ``j`` is
    ``N * w_j`` and the actual number differs from it by less than one.
    """
    w = np.asarray(weights, dtype=np.float64)
    n = w.shape[0]
    if n == 0:
        return np.zeros(0, dtype=np.intp)
    total = w.sum()
    if not np.isfinite(total) or total <= 0:
        return np.arange(n, dtype=np.intp)
    c = np.cumsum(w / total)
    c[-1] = 1.0  # guard against round-off leaving the last position unmatched
    positions = (rng.random() + np.arange(n)) / n
    return np.searchsorted(c, positions, side="left").astype(np.intp)


def predict(particles: np.ndarray, model: MotionModel, rng: np.random.Generator) -> np.ndarray:
    """Propagate particles one frame with the constant-velocity model (returns a new array)."""
    p = particles.copy()
    n = p.shape[0]
    # the frame's seven noise draws in one call: the same numbers in the same order as seven
    # rng.normal(0, sigma, n) calls (each is sigma times the generator's next standard
    # normals), without six calls' overhead
    z = rng.standard_normal((7, n))
    scale = np.sqrt(p[:, SX] * p[:, SY])
    p[:, VX] = model.damping * p[:, VX] + z[0] * model.vel_noise * scale
    p[:, VY] = model.damping * p[:, VY] + z[1] * model.vel_noise * scale
    p[:, CX] += p[:, VX] + z[2] * model.pos_noise * scale
    p[:, CY] += p[:, VY] + z[3] * model.pos_noise * scale
    ds = z[4] * model.scale_noise
    p[:, SX] *= np.exp(ds + z[5] * (model.scale_noise * 0.5))
    p[:, SY] *= np.exp(ds + z[6] * (model.scale_noise * 0.5))
    sc = p[:, SX:SY + 1]  # (np.clip's own overhead is most of its cost at this size)
    np.minimum(np.maximum(sc, model.min_scale, out=sc), model.max_scale, out=sc)
    return p


def normalise(weights: np.ndarray) -> np.ndarray:
    """Weights scaled to sum to one (uniform if they are all zero or not finite)."""
    w = np.where(np.isfinite(weights), weights, 0.0)
    w = np.maximum(w, 0.0)
    s = w.sum()
    if s <= 0:
        return np.full(w.shape, 1.0 / max(1, w.shape[0]))
    return w / s


def estimate(particles: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """The weighted mean state (the paper's step 5)."""
    w = normalise(weights)
    return w @ particles


def effective_sample_size(weights: np.ndarray) -> float:
    """``1 / sum(w^2)`` of the normalised weights: N for uniform weights, 1 for a single spike."""
    w = normalise(weights)
    return float(1.0 / np.sum(w * w))


def weighted_spread(particles: np.ndarray, weights: np.ndarray) -> float:
    """Weighted standard deviation of the particle centres, in pixels."""
    w = normalise(weights)
    m = w @ particles[:, :2]
    d = particles[:, :2] - m
    return float(np.sqrt(w @ np.sum(d * d, axis=1)))
