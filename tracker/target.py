"""One colour-histogram particle filter (the paper's section 3.3 algorithm), shared by the
head (:mod:`tracker.head`) and the hands (:mod:`tracker.hands`).

Per frame: resample (systematic), predict (constant velocity), observe (HSI histogram of every
particle's box against the reference, Bhattacharyya), weight, estimate (weighted mean). Beyond
the paper, the weight also has a depth term: a particle whose box's median depth disagrees with
the target's tracked depth loses weight (``sigma_depth_m``), which keeps a person passing
behind, a skin-coloured wall or the other hand from capturing the tracker; and the reference
histogram adapts slowly while the match is good, which carries it through head turns and
lighting changes.

Coordinates are pixels of the *working* image (the pipeline tracks at a reduced resolution).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from . import particles as pf
from .histogram import (HistogramOptions, bhattacharyya, box_histograms, model_histogram,
                        normalised, sample_image)


@dataclass(frozen=True)
class TargetOptions:
    n_particles: int = 120
    motion: pf.MotionModel = field(default_factory=pf.MotionModel)
    colour_lambda: float = 20.0  # weight = exp(-lambda * (1 - BC))
    paper_weights: bool = False  # weight = 1 / Bhattacharyya distance, as published
    use_depth: bool = True
    sigma_depth_m: float = 0.10
    no_depth_factor: float = 0.6  # weight factor of a particle whose box has no depth
    depth_grid: int = 5
    depth_core: float = 0.6  # central fraction of the box sampled for depth
    depth_quantile: float = 0.5  # of the box's depth samples: the target's depth
    model_update: float = 0.02  # reference histogram adaptation per frame
    anchor: float = 0.5  # share of the initial histogram kept in the reference (no drift)
    update_min_bc: float = 0.7  # adapt only while the match is at least this good
    lost_bc: float = 0.35  # below this the frame counts as a miss
    lost_frames: int = 8  # this many misses in a row: the target is lost
    min_foreground: float = 0.25  # box foreground share below which the frame is a miss
    resample_ess: float = 1.0  # resample when ESS < resample_ess * N (1.0 = every frame)
    # with depth the box's size follows the target's distance (a rigid head or hand has a fixed
    # physical size): particle scales are drawn around z_start / z_now
    depth_scale: bool = True
    depth_jump_m: float = 0.25
    #: > 0: a box's depth is read without the samples more than this nearer than the tracked
    #: depth (an occluder, e.g. a hand in front of the face, is not the target's surface; what
    #: lies behind, the wall, still counts against a box that drifts onto it); 0: every sample
    occluder_gate_m: float = 0.0
    #: a depth jump that persists this many frames re-locks the tracked depth onto it
    relock_frames: int = 5

    def __post_init__(self) -> None:
        if self.n_particles < 2:
            raise ValueError("TargetOptions.n_particles must be >= 2")
        if self.colour_lambda <= 0 or self.sigma_depth_m <= 0:
            raise ValueError("TargetOptions: colour_lambda and sigma_depth_m must be > 0")
        if not 0 <= self.anchor <= 1:
            raise ValueError("TargetOptions.anchor lies in [0, 1]")
        if not 0 <= self.model_update < 1:
            raise ValueError("TargetOptions.model_update lies in [0, 1)")
        if self.lost_frames < 1:
            raise ValueError("TargetOptions.lost_frames must be >= 1")
        if not 0 < self.depth_quantile < 1:
            raise ValueError("TargetOptions.depth_quantile lies in (0, 1)")
        if not 0 < self.resample_ess <= 1:
            raise ValueError("TargetOptions.resample_ess lies in (0, 1]")


def box_depths(depth: np.ndarray, centres: np.ndarray, half: np.ndarray, grid: int,
               core: float, quantile: float = 0.5, ref: float | None = None,
               gate: float = 0.0, gate_far: float = math.inf) -> np.ndarray:
    """The ``quantile`` (0.5: the median) of the finite depth samples in the central part of
    each box (NaN if none). A lower quantile reads the target rather than what is seen past
    its edges when the box is a little off (a head box on hair and the wall behind). With
    ``ref`` and ``gate`` > 0 samples more than ``gate`` nearer than ``ref`` do not count (an
    occluder in front of the target is not its surface), nor those more than ``gate_far``
    behind it."""
    return _row_quantiles(sample_image(depth, centres, half * core, grid, np.nan), quantile,
                          ref, gate, gate_far)


def _row_quantiles(z: np.ndarray, quantile: float, ref: float | None = None,
                   gate: float = 0.0, gate_far: float = math.inf) -> np.ndarray:
    """:func:`box_depths` on depth samples ``z`` (N, G) already taken (left unchanged)."""
    if ref is not None and gate > 0:
        with np.errstate(invalid="ignore"):
            z = np.where((z >= ref - gate) & (z <= ref + gate_far), z, np.nan)
        z.sort(axis=1)  # NaNs sort last
    else:
        z = np.sort(z, axis=1)
    n = np.count_nonzero(np.isfinite(z), axis=1)
    out = np.full(z.shape[0], np.nan)
    ok = n > 0
    if ok.any():
        rows = np.nonzero(ok)[0]
        pos = quantile * (n[ok] - 1)
        lo = np.floor(pos).astype(np.intp)
        hi = np.ceil(pos).astype(np.intp)
        f = pos - lo
        out[ok] = (1 - f) * z[rows, lo] + f * z[rows, hi]
    return out


@dataclass
class TargetState:
    particles: np.ndarray
    weights: np.ndarray
    ref_half: np.ndarray  # (2,) half width/height at scale 1
    model: np.ndarray  # reference histogram (what the particles are compared with)
    initial: np.ndarray  # the histogram the target was started from
    adapted: np.ndarray  # the slowly adapted histogram
    depth: float | None  # tracked depth (m) of the target's surface
    estimate: np.ndarray  # (6,) state
    score: float = 1.0  # Bhattacharyya coefficient at the estimate
    fg_share: float = 1.0
    misses: int = 0
    age: int = 0
    depth0: float | None = None  # depth at the start, for the scale from depth
    jumps: int = 0  # consecutive frames whose depth jumped away from the tracked one


class TargetTracker:
    """``init(...)`` from a box, then ``process(bins, depth, exclude=None)`` per frame."""

    def __init__(self, name: str, options: TargetOptions, hist: HistogramOptions,
                 rng: np.random.Generator) -> None:
        self.name = name
        self.options = options
        self.hist = hist
        self.rng = rng
        self.state: TargetState | None = None

    # ------------------------------------------------------------------ lifecycle
    @property
    def active(self) -> bool:
        return self.state is not None

    @property
    def lost(self) -> bool:
        return self.state is not None and self.state.misses >= self.options.lost_frames

    def reset(self) -> None:
        self.state = None

    def init(self, bins: np.ndarray, centre: tuple[float, float], half: tuple[float, float],
             depth: np.ndarray | None = None, model: np.ndarray | None = None,
             velocity: tuple[float, float] = (0.0, 0.0)) -> bool:
        """Start on the box ``centre`` +- ``half``; False if it holds no foreground colour."""
        o = self.options
        m = model if model is not None else model_histogram(bins, centre, half, self.hist)
        if m.sum() <= 0:
            return False
        p = pf.init_particles(o.n_particles, centre[0], centre[1], self.rng,
                              spread=max(1.0, 0.1 * min(half)))
        p[:, pf.VX], p[:, pf.VY] = velocity
        z = None
        if depth is not None:
            zz = box_depths(depth, np.array([centre]), np.array([half]), o.depth_grid,
                            o.depth_core, o.depth_quantile)[0]
            z = float(zz) if np.isfinite(zz) else None
        est = np.array([centre[0], centre[1], 1.0, 1.0, velocity[0], velocity[1]])
        self.state = TargetState(p, np.full(o.n_particles, 1.0 / o.n_particles),
                                 np.asarray(half, float), m.copy(), m.copy(), m.copy(), z, est,
                                 depth0=z)
        return True

    # ------------------------------------------------------------------ per frame
    def boxes(self, particles: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        s = self.state
        assert s is not None
        half = particles[:, [pf.SX, pf.SY]] * s.ref_half[None, :]
        return particles[:, :2], half

    def process(self, bins: np.ndarray, depth: np.ndarray | None = None,
                penalty=None) -> TargetState | None:
        """Advance one frame. ``penalty(centres, half) -> (N,) factors`` may down-weight
        particles (e.g. a hand's particles on the other hand)."""
        s = self.state
        if s is None:
            return None
        o = self.options
        if pf.effective_sample_size(s.weights) < o.resample_ess * o.n_particles + 1e-9:
            idx = pf.systematic_resample(s.weights, self.rng)
            s.particles = s.particles[idx]
            s.weights = np.full(o.n_particles, 1.0 / o.n_particles)
        p = pf.predict(s.particles, o.motion, self.rng)
        if o.depth_scale and depth is not None and s.depth is not None and s.depth0:
            k = s.depth0 / max(s.depth, 1e-3)
            jitter = np.exp(self.rng.normal(0.0, o.motion.scale_noise, (p.shape[0], 2)))
            p[:, pf.SX:pf.SY + 1] = np.minimum(np.maximum(k * jitter, o.motion.min_scale),
                                               o.motion.max_scale)
        centres, half = self.boxes(p)
        hists = box_histograms(bins, centres, half, self.hist)
        bc = bhattacharyya(s.model[None, :], hists)
        if o.paper_weights:
            w = 1.0 / np.maximum(np.sqrt(np.maximum(0.0, 1.0 - bc)), 1e-3)
        else:
            w = np.exp(-o.colour_lambda * (1.0 - bc))
        zs = None
        if o.use_depth and depth is not None and s.depth is not None:
            zs = box_depths(depth, centres, half, o.depth_grid, o.depth_core, o.depth_quantile,
                            s.depth, o.occluder_gate_m)
            dz = (zs - s.depth) / o.sigma_depth_m
            w = w * np.where(np.isfinite(dz), np.exp(-0.5 * np.minimum(dz * dz, 50.0)),
                             o.no_depth_factor)
        if penalty is not None:
            w = w * penalty(centres, half)
        w = w * s.weights
        if not np.any(w > 0) or not np.all(np.isfinite(w)):
            w = np.ones_like(w)
        s.weights = pf.normalise(w)
        s.particles = p
        est = pf.estimate(p, s.weights)
        s.estimate = est
        eh = est[[pf.SX, pf.SY]] * s.ref_half
        h_est = box_histograms(bins, est[None, :2], eh[None, :], self.hist)[0]
        s.fg_share = float(h_est.sum())
        s.score = float(bhattacharyya(s.model, h_est))
        s.age += 1
        good = s.score >= o.lost_bc and s.fg_share >= o.min_foreground
        s.misses = 0 if good else s.misses + 1
        if depth is not None:
            # the estimate's box is sampled once for both readings of its depth
            ze = sample_image(depth, est[None, :2], eh[None, :] * o.depth_core, o.depth_grid,
                              np.nan)
            z = _row_quantiles(ze, o.depth_quantile)[0]
            if o.occluder_gate_m > 0 and s.depth is not None:
                # the median of the samples within the gate on either side of the tracked
                # depth: an occluder creeping nearer (a hand raised to the face) or the wall
                # behind moves it only while it covers half the box
                zg = _row_quantiles(ze, 0.5, s.depth, o.occluder_gate_m,
                                    o.occluder_gate_m)[0]
                z = zg if np.isfinite(zg) else z
            # a jump beyond depth_jump_m is not the target moving (30 frames a second) but its
            # box seeing past it (edges, holes, depth offset from colour): ignored
            # (unless the jump persists: then the old depth was the wrong one)
            if np.isfinite(z):
                if s.depth is None or abs(z - s.depth) <= o.depth_jump_m:
                    s.depth = float(z) if s.depth is None else float(0.5 * s.depth + 0.5 * z)
                    s.jumps = 0
                elif s.jumps >= o.relock_frames:  # re-lock, keeping the box's current size
                    if s.depth0:
                        s.depth0 = float(s.depth0 / s.depth * z)
                    s.depth = float(z)
                    s.jumps = 0
                else:
                    s.jumps += 1
        if o.model_update > 0 and s.score >= o.update_min_bc and s.fg_share > 0:
            s.adapted = (1 - o.model_update) * s.adapted + o.model_update * normalised(h_est)
            s.model = o.anchor * s.initial + (1 - o.anchor) * s.adapted
        return s

    # ------------------------------------------------------------------ views
    def box(self) -> tuple[float, float, float, float] | None:
        """x, y, w, h of the estimate in working pixels."""
        s = self.state
        if s is None:
            return None
        hw, hh = s.estimate[pf.SX] * s.ref_half[0], s.estimate[pf.SY] * s.ref_half[1]
        return (s.estimate[0] - hw, s.estimate[1] - hh, 2 * hw, 2 * hh)
