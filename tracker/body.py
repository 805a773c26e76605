"""The 3D upper-body model (the paper's section 2 and 3.5, and past it): eight control points
from the tracked head and hands, and - when the pipeline passes them - the working depth image
and foreground mask.

- Head and hands: the robust (median) depth of the target's region is its visible surface;
  the joint lies behind it (``head_behind_m``: a head's centre is about 9 cm behind the face,
  ``hand_behind_m``: a hand's about 3 cm behind its skin) and is back-projected through the
  calibrated intrinsics (:meth:`Calibration.backproject`).
- Torso and shoulders: metric offsets from the head centre, as fractions of the person's
  stature (anthropometric proportions, see :class:`BodyOptions` and docs/tracker.md), instead of
  the paper's multiples of the face size (a detector's face box is not a body measurement: its
  framing varies by detector and by person). With depth, the torso's depth is the robust
  depth of the person's chest region (its surface plus half the chest's depth) rather than the
  head's, counting only the chest's samples near the trunk's surface (hands held in front of
  the chest are not the chest); each shoulder's depth is the surface under it when that agrees
  with the chest; the shoulders are centred on the trunk's midline, the middle of the
  silhouette's run at the shoulder line (in profile the face the head tracker follows is ahead
  of the trunk), each a deltoid inside its edge (a turned person's shoulders come closer),
  never wider than the proportions; before a foreground is learned the silhouette is the
  depth layer around the chest.
- Elbows: closed form for the paper's two bone-length equations: the elbow lies on the circle
  where the sphere of the upper arm's length around the shoulder meets the sphere of the
  forearm's length around the hand. Which point of that circle: with depth and foreground,
  candidates around the circle are projected and scored by whether the person's surface is
  where the two bones would be (:func:`arm_support`); without them (or when the image does not
  decide) a natural prior (elbow below, outside and slightly behind). Every candidate keeps
  both bone lengths exactly. A hand beyond the arm's reach is a wrong hand: the elbow is then
  sought on the upper arm's sphere by the image alone. The arm's length is learned for the
  person over time (a robust maximum of the shoulder-hand distances seen, impossible ones
  rejected, within a bounded factor of the proportions). A hand measured far beyond the
  reach on a ray that passes within it has something else's depth (the wall): it is put on
  its ray within the reach, and its elbow found from the image as for a hand out of reach.
- ``BodyOptions.paper()``: the paper's model (face-size proportions at the head's depth).
- Stereo: the hands' depth is measured again on the working depth image (the person's
  pixels around the hand point, outliers dropped, a nearer quantile, smoothed over frames):
  the hand tracker's box takes in the forearm and the wall behind (``hand_surface``).
- One camera: the head's distance from the breadth of its silhouette in the foreground (a
  body measurement: ``head_silhouette_m``), with the face detections (``face_px``, taken as
  ``face_width_m`` wide) as the fallback and the gate - never from the tracked box, which
  drifts without depth; the hands on their rays within the arm's reach of the shoulders;
  every 3D point gets a lower confidence (``mono_confidence``).
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import cv2
import numpy as np

from .calib import Calibration

SIDES = ("left", "right")


def _norm3(v: np.ndarray) -> float:
    """The length of a 3-vector (np.linalg.norm's overhead dominates at this size)."""
    return math.sqrt(float(v @ v))


class _Ring:
    """The last ``n`` floats in a preallocated array (the arm's reaches: ranked every frame
    a reach is added, so no deque-to-array copy per frame)."""

    def __init__(self, n: int) -> None:
        self.a = np.empty(max(int(n), 1))
        self.i = 0
        self.full = False

    def append(self, x: float) -> None:
        self.a[self.i] = x
        self.i += 1
        if self.i == self.a.size:
            self.i, self.full = 0, True

    def values(self) -> np.ndarray:
        return self.a if self.full else self.a[:self.i]

    def __len__(self) -> int:
        return self.a.size if self.full else self.i

    def clear(self) -> None:
        self.i, self.full = 0, False


@dataclass(frozen=True)
class BodyOptions:
    head_behind_m: float = 0.09
    hand_behind_m: float = 0.03
    face_width_m: float = 0.155  # physical width of a tracked face box (Haar's framing)
    # the paper's model (``BodyOptions.paper()``): trunk offsets in face widths at the head's
    # depth, bone lengths 2.2 and 1.9 face heights; the tracker's `paper` configuration
    paper_model: bool = False
    paper_upper_arm: float = 2.2
    paper_forearm: float = 1.9
    face_height_ratio: float = 1.0  # face box height / width
    # image-plane proportions in face widths (x out, y down), used by the tracker's 2D hand
    # search around the shoulders (tracker/pipeline.py); the 3D model uses the metric ones below
    shoulder_half_width: float = 1.2
    shoulder_drop: float = 1.55
    torso_drop: float = 2.8
    # --- metric body proportions, fractions of stature (docs/tracker.md, "3D model"): Drillis &
    # Contini (1966) as tabulated by Winter, Biomechanics and Motor Control of Human Movement,
    # fig. 4.1: head centre 0.935 H (vertex 1.0, chin 0.870), shoulder 0.818 H, hip 0.530 H;
    # biacromial breadth about 0.23 H (ANSUR), glenohumeral centres ~1.5 cm inside the acromia.
    stature_m: float = 1.70  # a sex-averaged adult; the arms are learned per person
    # head centre -> shoulder joints, down: Drillis & Contini's shoulder (0.818 H) is the
    # acromion's height; the glenohumeral centre lies below it (anatomy: 2-5 cm), taken as
    # 1.8 cm (0.0106 H): 0.117 + 0.0106 H. Measured (session 4, recorded tracker inputs):
    # shoulders on the real Kinect recording's person mask 82/84 -> 98/99 % of frames, the
    # studio's shoulder error lower on 22 of 24 scenario/kind/seed runs (3.5 cm below the
    # acromion: shoulders alike, but elbows up to 5 cm worse)
    shoulder_drop_h: float = 0.1276
    shoulder_half_h: float = 0.106  # body midline -> each shoulder joint
    torso_drop_h: float = 0.261  # head centre -> torso point (mid-trunk, halfway shoulder-hip)
    torso_behind_m: float = 0.11  # torso point behind the chest's surface (half a chest depth)
    shoulder_behind_m: float = 0.05  # shoulder joint behind the shoulder's front surface
    # upper arm: Winter's 0.186 H (shoulder to elbow); forearm to the hand's point, the
    # palm's centre (tracker.hands' palm_centre): Winter's elbow-wrist 0.146 H plus half the
    # palm (the hand 0.108 H, the palm about 0.6 of it: 0.032 H) = 0.178 H. The paper's
    # ratio (1.9 / 2.2 head heights: 0.161 H) measured worse (session 6, recorded tracker
    # inputs, 14 RGB-D/stereo rows: median elbow error 7.96 -> 7.57 cm, mean 19.5 -> 18.6 px)
    upper_arm_h: float = 0.186
    forearm_h: float = 0.178
    arm_learning: bool = True
    trunk_follows_arms: bool = False  # the learned size scales the trunk too (measured: mixed)
    arm_history: int = 300
    arm_min_samples: int = 30
    arm_quantile: float = 0.9  # the arm's length: a robust maximum of the reaches seen
    arm_max_growth: float = 1.1  # learned arm length at most this times the proportions'
    arm_min_factor: float = 0.9  # ... and at least this times (about the 5-95 % of statures)
    elbow_prior: tuple[float, float, float] = (0.45, 1.0, 0.35)  # outward, down, back
    # --- image evidence (with depth and foreground)
    use_images: bool = True
    anchor_on_vertex: bool = False  # trunk from the head centre found from its top (hair: off)
    vertex_drop_h: float = 0.065  # head centre below the vertex (half a 0.13 H head)
    vertex_band_h: float = 0.012  # half width of the column scanned (fraction of H)
    vertex_search_h: float = 0.15  # how far up from the head point (fraction of H)
    vertex_depth_m: float = 0.15  # person pixels within this of the face's depth (hair...)
    vertex_gate_h: float = 0.04  # used only within this of the tracked head point
    shoulder_surface: bool = True  # each shoulder's depth from the surface under it
    shoulder_silhouette: bool = False  # measured worse on the studio (docs/tracker.md)
    elbow_images: bool = True
    chest_half_w_h: float = 0.05  # chest sampling box: half width, fraction of stature
    chest_half_h_h: float = 0.04  # ... half height
    # the trunk's surface first, from a box around the torso point over most of the chest's
    # breadth and from near the shoulders' line to near the hips; the chest box's samples
    # count only from trunk_front_m in front of it to trunk_layer_m behind it (hands held at
    # the chest covered 93 % of the chest box on the studio's `sign`: its median was the
    # hands', 20 cm in front; the trunk's sides are farther than its front, so its median
    # lies behind the chest's front: more room in front)
    trunk_half_w_h: float = 0.07
    trunk_half_h_h: float = 0.13
    trunk_layer_m: float = 0.08
    trunk_front_m: float = 0.10
    chest_gate_m: float = 0.5  # chest samples within this of the head's depth count
    chest_quantile: float = 0.5  # of the chest's depths (above 0.5: arms in front ignored)
    shoulder_quantile: float = 0.5  # of the shoulder's surface depths
    shoulder_gate_m: float = 0.06  # a shoulder's surface at most this behind the chest's...
    shoulder_front_m: float = 0.03  # ... or this in front of it (an arm across it) is used
    silhouette_band_m: float = 0.3  # the person: up to this behind the chest surface (turned)
    shoulder_width_from_silhouette: bool = True  # a turned person's shoulders come closer
    deltoid_m: float = 0.05  # shoulder joint centre inside the silhouette's outer edge
    shoulder_band_h: float = 0.04  # rows below the shoulder line used (fraction of H)
    shoulder_band_up_h: float = 0.0  # ... and above it
    shoulder_midline: bool = True  # the shoulders centred on the silhouette, not the face
    shoulder_mid_h: float = 0.05  # the trunk's midline at most this from the head's column
    # a trunk whose silhouette is at least this share of the frontal breadth is not turned:
    # the head's column must then lie head_inside_m inside each shoulder (else the
    # silhouette is not used)
    frontal_width: float = 0.7
    head_inside_m: float = 0.02
    torso_on_midline: bool = True  # the torso point on that midline too
    silhouette_front_m: float = 0.5  # no foreground yet: the person within this in front
    silhouette_gap_m: float = 0.03  # gaps up to this wide in a row of the person are closed
    shoulder_edge_quantile: float = 0.75  # of the rows' outer edges
    min_shoulder_half: float = 0.3  # of the proportions' half width (a side view)
    silhouette_rows_h: float = 0.08  # search the shoulder line this far around the prior
    silhouette_width: float = 0.75  # the shoulder line: silhouette this fraction of its width
    chest_half_width_h: float = 0.087  # half the chest's breadth (Winter: 0.174 H)
    elbow_candidates: int = 24
    out_of_reach: float = 1.05  # a hand beyond this x the arm's length is not trusted (0: off)
    elbow_sphere_candidates: int = 96
    # a hand's depth beyond hand_reach_clamp x the arm from its shoulder (well past the
    # shoulder's and the arm's own errors: a stretched arm measured 1.05-1.1 x), on a ray that
    # passes within that reach, is not the hand's (the wall behind it, a hole's edge): the
    # hand goes on its ray within the reach, hand_forward_m in front of the shoulder as far
    # as the ray allows (as with one camera; 0: off)
    hand_reach_clamp: float = 1.3
    hand_reach_confidence: float = 0.5
    elbow_bone_samples: int = 6
    arm_radius_m: float = 0.045  # an arm's surface lies this much nearer than its axis
    arm_depth_tol_m: float = 0.08
    elbow_prior_weight: float = 0.15  # the prior's share of a candidate's score
    elbow_smooth_weight: float = 0.15  # nearness to the last elbow's share
    elbow_min_contrast: float = 0.08  # the image decides only if the best beats the worst by this
    # --- the hands' depth from the working depth image (stereo's is noisy and its hand
    # regions take in the forearm and the wall behind): the person's pixels in a box of
    # hand_box_m around the hand point, within hand_gate_m of the tracker's depth, outliers
    # beyond hand_mad_k robust deviations from their median dropped, then the nearer
    # hand_quantile (the hand is the nearest surface there); the tracker's depth when fewer
    # than hand_min_pixels remain. Used for the calibration kinds in hand_surface (RGB-D's
    # own hand depth measured as good: calm, fast, cross within +-0.7 cm either way)
    hand_surface: tuple[str, ...] = ("stereo",)
    hand_box_m: float = 0.08  # about a palm's breadth (8.5 cm)
    hand_gate_m: float = 0.25
    hand_mad_k: float = 3.0
    hand_quantile: float = 0.2
    hand_min_pixels: int = 6
    # ... smoothed over frames like the trackers' own depth: this share of the new
    # measurement; a change beyond hand_jump_m (a new hand, a jump) is taken at once
    hand_smooth: float = 0.5
    hand_jump_m: float = 0.10
    # --- one camera (no depth): the person's distance from body measurements
    mono_confidence: float = 0.4
    # the head's silhouette breadth: head breadth (maximum, above the ears) about 0.155 m for
    # adults (ANSUR: men ~15.7 cm, women ~15.0 cm) plus hair; the silhouette's widest rows
    # measured 0.18 m (the real Kinect recording's person masks) and 0.20 m (Skeltrack's
    # depth silhouettes) on real people, 0.165 m on the studio's rendered one
    head_silhouette_m: float = 0.18
    mono_silhouette: bool = True  # the head's distance from its silhouette's breadth
    # the rows measured: from the silhouette's top (vertex, hair) down, these many expected
    # head breadths (the head is widest above the ears, about half a breadth below the
    # vertex); around the head point (+- head_rows) when no top is found
    head_rows_from_top: tuple[float, float] = (0.4, 0.8)
    head_rows_quantile: float = 0.5  # of the rows' breadths
    head_rows: float = 0.2
    mono_gate: float = 1.6  # a silhouette breadth this factor off the face box's is not the head
    # a silhouette distance this far (relative) from the current one is a hand or an arm at
    # the head, not the person moving (unless it persists for distance_history frames)
    mono_jump: float = 0.2
    distance_history: int = 30  # frames of silhouette distances whose median is the head's
    distance_min_samples: int = 5
    detection_history: int = 9  # face detections whose distances' median is the fallback
    # the distance reported moves at most this share a frame (a person walks 1-2 m/s: at 2 m
    # and 30 frames/s, 3-6 cm a frame; 0.05 allows 10 cm): whatever the estimate's inputs do
    # (a new detection's reset, a silhouette that changes its mind), the head does not jump
    # by a metre between frames (a new acquisition - two detections agreeing on another
    # distance - is another person: it may; 0: off)
    mono_max_step: float = 0.05
    # hands: this far in front of their shoulder, on the ray through the tracked hand point,
    # clamped to the arm's reach around the shoulder
    hand_forward_m: float = 0.10
    size_history: int = 60

    @staticmethod
    def paper() -> "BodyOptions":
        """The paper's 3D model as published: an upright body at the head's depth with its
        face-size proportions, the elbow towards the prior, fixed bone lengths, no image
        evidence."""
        return BodyOptions(paper_model=True, use_images=False, arm_learning=False,
                           hand_reach_clamp=0.0)

    def __post_init__(self) -> None:
        if self.face_width_m <= 0 or self.upper_arm_h <= 0 or self.forearm_h <= 0:
            raise ValueError("BodyOptions: face_width_m, upper_arm_h and forearm_h must be > 0")
        if self.stature_m <= 0:
            raise ValueError("BodyOptions: stature_m must be > 0")
        if not 0 < self.arm_quantile <= 1:
            raise ValueError("BodyOptions.arm_quantile lies in (0, 1]")
        if self.hand_box_m <= 0 or self.hand_gate_m <= 0 or self.hand_mad_k <= 0 \
                or not 0 <= self.hand_quantile <= 1 or self.hand_min_pixels < 1 \
                or not 0 < self.hand_smooth <= 1 or self.hand_jump_m < 0:
            raise ValueError("BodyOptions: hand_box_m, hand_gate_m and hand_mad_k > 0, "
                             "hand_quantile in [0, 1], hand_min_pixels >= 1, hand_smooth in "
                             "(0, 1], hand_jump_m >= 0")
        if self.head_silhouette_m <= 0 or self.mono_gate < 1 or self.head_rows <= 0 \
                or self.distance_history < 1 or self.distance_min_samples < 1 \
                or self.detection_history < 1 or not 0 <= self.mono_max_step < 1:
            raise ValueError("BodyOptions: head_silhouette_m and head_rows > 0, mono_gate >= 1, "
                             "distance_history and distance_min_samples >= 1, "
                             "mono_max_step in [0, 1)")
        if self.arm_max_growth < 1:
            raise ValueError("BodyOptions.arm_max_growth must be >= 1")
        if self.elbow_candidates < 4 or self.elbow_bone_samples < 1 \
                or self.elbow_sphere_candidates < 4:
            raise ValueError("BodyOptions: elbow_candidates and elbow_sphere_candidates >= 4, "
                             "elbow_bone_samples >= 1")
        if not 0 < self.arm_min_factor <= 1:
            raise ValueError("BodyOptions.arm_min_factor lies in (0, 1]")
        for name in ("chest_quantile", "shoulder_quantile", "shoulder_edge_quantile",
                     "head_rows_quantile"):
            if not 0 <= getattr(self, name) <= 1:
                raise ValueError(f"BodyOptions.{name} lies in [0, 1]")
        if self.trunk_half_w_h <= 0 or self.trunk_half_h_h <= 0 or self.trunk_layer_m <= 0 \
                or self.trunk_front_m <= 0 or self.shoulder_mid_h < 0 \
                or self.silhouette_gap_m < 0 or self.silhouette_front_m < 0 \
                or self.frontal_width <= 0 or self.head_inside_m < 0 \
                or self.shoulder_band_up_h < 0:
            raise ValueError("BodyOptions: the trunk box, layer and front > 0; shoulder_mid_h, "
                             "silhouette_gap_m, silhouette_front_m, head_inside_m and "
                             "shoulder_band_up_h >= 0; frontal_width > 0")
        if self.hand_reach_clamp < 0 or not 0 < self.hand_reach_confidence <= 1:
            raise ValueError("BodyOptions: hand_reach_clamp >= 0, hand_reach_confidence in "
                             "(0, 1]")
        if self.out_of_reach < 0 or not 0 <= self.min_shoulder_half <= 1:
            raise ValueError("BodyOptions: out_of_reach >= 0, min_shoulder_half in [0, 1]")
        if self.elbow_prior_weight < 0 or self.elbow_smooth_weight < 0 \
                or self.elbow_prior_weight + self.elbow_smooth_weight > 1:
            raise ValueError("BodyOptions: the elbow's prior and smoothing weights are >= 0 "
                             "and sum to at most 1")


def elbow_position(shoulder: np.ndarray, hand: np.ndarray, upper: float, fore: float,
                   prefer: np.ndarray) -> np.ndarray:
    """The elbow keeping |elbow - shoulder| = upper and |elbow - hand| = fore.

    The solutions form a circle (two spheres' intersection); the one returned is the point of
    the circle in the direction of ``prefer`` (projected onto the circle's plane). When the
    hand is out of reach the arm is straight towards it (upper length kept); when it is closer
    than ``|upper - fore|`` the distance is clamped to that limit.
    """
    c, r, e1, e2, straight = elbow_circle(shoulder, hand, upper, fore, prefer)
    return straight if straight is not None else c + r * e1


def elbow_circle(shoulder: np.ndarray, hand: np.ndarray, upper: float, fore: float,
                 prefer: np.ndarray):
    """The circle of elbow solutions: ``(centre, radius, e1, e2, straight)``.

    ``e1`` points from the centre towards ``prefer`` (projected onto the circle's plane) and
    ``e2`` completes the plane's basis; ``straight`` is the single solution when there is no
    circle (hand out of reach, or on the shoulder), else ``None``."""
    s = np.asarray(shoulder, float)
    h = np.asarray(hand, float)
    d = h - s
    L = _norm3(d)
    pref = np.asarray(prefer, float)
    if L < 1e-9:
        n = _norm3(pref)
        p = s + (pref / n if n > 0 else np.array([0.0, 1.0, 0.0])) * upper
        return s, 0.0, np.zeros(3), np.zeros(3), p
    u = d / L
    if L >= upper + fore:
        return s, 0.0, np.zeros(3), np.zeros(3), s + u * upper
    L = max(L, abs(upper - fore) + 1e-9)
    a = (upper * upper - fore * fore + L * L) / (2.0 * L)
    r = float(np.sqrt(max(upper * upper - a * a, 0.0)))
    c = s + a * u
    p = pref - np.dot(pref, u) * u
    n = _norm3(p)
    if n < 1e-9:
        alt = np.array([1.0, 0.0, 0.0]) if abs(u[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
        p = alt - np.dot(alt, u) * u
        n = _norm3(p)
    e1 = p / n
    e2 = np.array([u[1] * e1[2] - u[2] * e1[1], u[2] * e1[0] - u[0] * e1[2],
                   u[0] * e1[1] - u[1] * e1[0]])  # u x e1 (np.cross is slow on 3-vectors)
    return c, r, e1, e2, None


def _lookup(cal: Calibration, images: "BodyImages", xyz: np.ndarray):
    """Depth (NaN unknown) and foreground (bool) under 3D points (N,3), and in-image flags."""
    k = images.scale
    zz = np.maximum(xyz[:, 2], 1e-6)
    h, w = images.shape
    iu = np.floor((xyz[:, 0] / zz * cal.fx + cal.cx) * k).astype(np.intp)
    iv = np.floor((xyz[:, 1] / zz * cal.fy + cal.cy) * k).astype(np.intp)
    inside = (iu >= 0) & (iu < w) & (iv >= 0) & (iv < h) & (xyz[:, 2] > 1e-3)
    iu, iv = np.clip(iu, 0, w - 1), np.clip(iv, 0, h - 1)
    z = images.depth[iv, iu] if images.depth is not None else np.full(len(xyz), np.nan)
    fg = images.foreground[iv, iu] if images.foreground is not None else np.ones(len(xyz), bool)
    return np.where(inside, z, np.nan), fg & inside, inside


def arm_support(points: np.ndarray, surface: np.ndarray, fg: np.ndarray, inside: np.ndarray,
                radius: float, tol: float, on_trunk: np.ndarray | None = None) -> np.ndarray:
    """How much the image supports arm-axis points (..., 3): per point 1 when the person's
    surface lies where the arm's would (``radius`` nearer than the axis, within ``tol``), 0.5
    when something nearer hides it (occluded: no evidence either way) or the depth is unknown
    on the foreground, 0 when the camera sees the background or a surface behind it (the arm
    would have been in the way). Out of the image: 0.5. Points seen on the trunk
    (``on_trunk``: the pixel shows the chest's own surface) are 0.5 too: the trunk explains
    that surface already, so an arm lying on it is neither supported nor refuted."""
    expect = points[..., 2] - radius
    dz = surface - expect
    known = np.isfinite(surface)
    s = np.where(~fg, 0.0, 0.5)
    s = np.where(fg & known & (np.abs(dz) <= tol), 1.0, s)
    s = np.where(fg & known & (dz > tol), 0.0, s)
    if on_trunk is not None:
        s = np.where(on_trunk & (s > 0), 0.5, s)
    return np.where(inside, s, 0.5)


def run_extent(layer: np.ndarray, col: int) -> tuple[np.ndarray, np.ndarray]:
    """Per row of a boolean image (R, C): the columns of the first gap left and right of
    ``col`` in the run of True containing it (``col`` itself when it is False there), i.e.
    the run spans ``(left, right)`` exclusive. Rows where ``col`` is False get ``(col, col)``."""
    R, C = layer.shape
    col = min(max(int(col), 0), C - 1)
    on = layer[:, col]
    right_part = ~layer[:, col:]
    r = np.where(right_part.any(axis=1), right_part.argmax(axis=1), C - col) + col
    left_part = ~layer[:, :col + 1][:, ::-1]
    l_ = col - np.where(left_part.any(axis=1), left_part.argmax(axis=1), col + 1)
    return np.where(on, l_, col), np.where(on, r, col)


@dataclass(frozen=True)
class PartObservation:
    """A tracked part in full-resolution pixels, with its surface depth (m) if known."""

    uv: tuple[float, float]
    depth: float | None
    confidence: float
    width_px: float = 0.0  # the tracked box's width (head: the face box)


@dataclass(frozen=True)
class BodyImages:
    """The pipeline's working images: depth (m, NaN unknown) and foreground, both at the
    working resolution, which is ``scale`` times the calibration's (full) resolution."""

    depth: np.ndarray | None
    foreground: np.ndarray | None
    scale: float = 1.0

    @property
    def shape(self) -> tuple[int, int]:
        a = self.depth if self.depth is not None else self.foreground
        return a.shape[:2]

    @property
    def usable(self) -> bool:
        """Something to look at, and depth and mask of one size (else nothing is used)."""
        if self.depth is None and self.foreground is None:
            return False
        if self.depth is not None and self.foreground is not None \
                and self.depth.shape[:2] != self.foreground.shape[:2]:
            return False
        a = self.depth if self.depth is not None else self.foreground
        return a.ndim >= 2 and a.shape[0] > 0 and a.shape[1] > 0 and self.scale > 0


def robust_depth(values: np.ndarray, q: float = 0.5) -> float | None:
    """The ``q`` quantile (default: the median; nearest rank) of the finite values (None if
    there are none)."""
    v = values[np.isfinite(values)]
    return _rank(v, q) if v.size else None


def _rank(v: np.ndarray, q: float) -> float:
    """The nearest-rank ``q`` quantile of a non-empty 1-D array (a partition, not a sort)."""
    k = int(round(q * (v.size - 1)))
    return float(np.partition(v, k)[k])


class BodyModel:
    """``process(head, left_hand, right_hand, images=None) -> {joint: (uv, xyz, confidence) |
    None}``."""

    def __init__(self, calibration: Calibration, options: BodyOptions | None = None) -> None:
        self.cal = calibration
        self.options = options or BodyOptions()
        # the intrinsics as floats (Calibration's properties index K on every use)
        self._fx, self._fy = calibration.fx, calibration.fy
        self._cx, self._cy = calibration.cx, calibration.cy
        o = self.options
        # the elbow's candidates: angles round the bone-length circle, the sampling of the
        # bones, Fibonacci directions over the upper arm's sphere (fixed for the options)
        ang = np.arange(o.elbow_candidates) * (2 * np.pi / o.elbow_candidates)
        self._ring_cos, self._ring_sin = np.cos(ang)[:, None], np.sin(ang)[:, None]
        self._ring_prior = 0.5 * (1.0 + np.cos(ang))  # 1 at the prior's point, 0 opposite
        m = o.elbow_bone_samples
        self._bone_t = ((np.arange(m) + 0.5) / m)[None, :, None]
        n = o.elbow_sphere_candidates
        kk = np.arange(n) + 0.5
        zc = 1.0 - 2.0 * kk / n
        rr = np.sqrt(np.maximum(1.0 - zc * zc, 0.0))
        phi = np.pi * (1.0 + 5 ** 0.5) * kk
        self._sphere_dirs = np.stack([rr * np.cos(phi), rr * np.sin(phi), zc], axis=1)
        self._face_w: deque[float] = deque(maxlen=self.options.size_history)
        self._reach: dict[str, _Ring] = {s: _Ring(self.options.arm_history) for s in SIDES}
        self._last_elbow: dict[str, np.ndarray | None] = {s: None for s in SIDES}
        self._hand_z: dict[str, float | None] = {s: None for s in SIDES}  # smoothed surfaces
        self._images: BodyImages | None = None
        self._k: float | None = None  # size_factor's value until a reach is added
        # one camera: the face detection the head was started from, and the head distances
        # measured from its silhouette since
        self._det_px: float | None = None
        self._det_z: deque[float] = deque(maxlen=self.options.detection_history)
        self._det_pending: float | None = None  # a detection off the others' distance
        self._mono_z: deque[float] = deque(maxlen=self.options.distance_history)
        self._mono_rejected = 0
        self._mono_last: float | None = None  # the distance reported last
        self._mono_ratio: float | None = None  # silhouette distance / detections' distance

    def observe(self, depth: np.ndarray | None, foreground: np.ndarray | None,
                scale: float = 1.0) -> None:
        """Hand over this frame's working depth and foreground (``scale`` = working / full
        resolution) for the next :meth:`process` call that is given no ``images`` (the
        pipeline's way in; used once, then forgotten)."""
        self._images = BodyImages(depth, foreground, float(scale))

    def reset(self) -> None:
        self._face_w.clear()
        for d in self._reach.values():
            d.clear()
        self._last_elbow = {s: None for s in SIDES}
        self._hand_z = {s: None for s in SIDES}
        self._images = None
        self._k = None
        self._det_px = None
        self._det_z.clear()
        self._det_pending = None
        self._mono_z.clear()
        self._mono_rejected = 0
        self._mono_last = None
        self._mono_ratio = None

    def face_width_m(self) -> float:
        return float(np.median(self._face_w)) if self._face_w else self.options.face_width_m

    def size_factor(self) -> float:
        """The person's size relative to the reference stature, learned from the arm's reach
        (1 until enough reaches were seen, or without learning), within the options' bounds."""
        if self._k is None:
            self._k = self._size_factor()
        return self._k

    def _size_factor(self) -> float:
        o = self.options
        if not o.arm_learning:
            return 1.0
        n = sum(len(d) for d in self._reach.values())
        if n < o.arm_min_samples:
            return 1.0
        seen = np.concatenate([d.values() for d in self._reach.values()])
        reach = _rank(seen, o.arm_quantile)
        total = (o.upper_arm_h + o.forearm_h) * o.stature_m
        return min(max(reach / total, o.arm_min_factor), o.arm_max_growth)

    def stature_m(self) -> float:
        """The stature the trunk's proportions are scaled by."""
        o = self.options
        return o.stature_m * (self.size_factor() if o.trunk_follows_arms else 1.0)

    def arm_lengths(self) -> tuple[float, float]:
        o = self.options
        if o.paper_model:
            fh = self.face_width_m() * o.face_height_ratio
            return o.paper_upper_arm * fh, o.paper_forearm * fh
        k = self.size_factor()
        return o.upper_arm_h * o.stature_m * k, o.forearm_h * o.stature_m * k

    def _point(self, uv, z):
        """:meth:`Calibration.backproject` of one pixel."""
        z = float(z)
        return np.array([(uv[0] - self._cx) / self._fx * z, (uv[1] - self._cy) / self._fy * z, z])

    # ------------------------------------------------------------------ hands
    def _hand_surface(self, images: BodyImages, uv, z_track: float) -> float:
        """The hand's surface depth (m) from the working depth image (see ``hand_surface``);
        ``z_track`` (the hand tracker's depth) when the image does not tell."""
        o = self.options
        if images.depth is None:
            return z_track
        k = images.scale
        h, w = images.shape
        r = max(1, int(round(self._fx * o.hand_box_m / 2 / max(z_track, 1e-3) * k)))
        u, v = int(round(uv[0] * k)), int(round(uv[1] * k))
        y0, y1, x0, x1 = max(v - r, 0), min(v + r + 1, h), max(u - r, 0), min(u + r + 1, w)
        if y1 <= y0 or x1 <= x0:
            return z_track
        z = images.depth[y0:y1, x0:x1]
        with np.errstate(invalid="ignore"):
            keep = np.abs(z - z_track) <= o.hand_gate_m  # False for NaN (holes)
        if images.foreground is not None:
            keep &= images.foreground[y0:y1, x0:x1]
        vals = z[keep]
        if vals.size < o.hand_min_pixels:
            return z_track
        med = _rank(vals, 0.5)
        mad = 1.4826 * _rank(np.abs(vals - med), 0.5)
        if mad > 0:
            vals = vals[np.abs(vals - med) <= o.hand_mad_k * mad]
        if vals.size < o.hand_min_pixels:
            return z_track
        return _rank(vals, o.hand_quantile)

    # ------------------------------------------------------------------ one camera
    def _mono_distance(self, head: PartObservation, images: BodyImages | None,
                       face_px: float | None) -> float:
        """The head centre's distance (m) without depth. Face detections (``face_px``: the
        width of the latest Haar face - the acquisition's, or a re-detection's - a new value
        being a new detection; else the tracked box) are taken as ``face_width_m`` wide and
        the median of the last ``detection_history`` detections' distances is used; a
        detection more than ``mono_jump`` off that median is left out (a turned face), unless
        the next one agrees with it: then it is another person or place and everything
        starts again. The head's silhouette breadth in the foreground, where it is
        measured and within ``mono_gate`` of the detections' distance, is taken as
        ``head_silhouette_m`` - a body measurement, unlike the tracked box (which drifts
        without depth) or the detector's framing (which varies with the face, its turn and
        the detector): the median of the last ``distance_history`` frames' silhouette
        distances is the head's distance once there are ``distance_min_samples``."""
        o = self.options
        fx = self._fx
        if face_px is not None and face_px > 0:
            if face_px != self._det_px:
                self._det_px = float(face_px)
                z_new = fx * self.face_width_m() / float(face_px) + o.head_behind_m
                ref = float(np.median(self._det_z)) if self._det_z else None
                if ref is None or abs(z_new - ref) <= o.mono_jump * ref:
                    self._det_z.append(z_new)
                    self._det_pending = None
                elif self._det_pending is not None \
                        and abs(z_new - self._det_pending) <= o.mono_jump * self._det_pending:
                    # two detections in a row agree on another distance: a new acquisition
                    # (another person, another place), not one turned face
                    self._det_z.clear()
                    self._det_z.extend((self._det_pending, z_new))
                    self._mono_z.clear()
                    self._det_pending = None
                    self._mono_last = None  # another person: no continuity to keep
                    self._mono_ratio = None
                else:
                    self._det_pending = z_new
            z_det = (float(np.median(self._det_z)) if self._det_z
                     else fx * self.face_width_m() / float(face_px) + o.head_behind_m)
        else:
            z_det = fx * self.face_width_m() / max(head.width_px, 1.0) + o.head_behind_m
        if o.mono_silhouette and images is not None and images.foreground is not None \
                and images.usable:
            now = (float(np.median(self._mono_z))
                   if len(self._mono_z) >= o.distance_min_samples else None)
            w = self._head_breadth_px(images, head.uv, fx * o.head_silhouette_m / (now or z_det))
            if w is not None:
                z = fx * o.head_silhouette_m / w
                if z_det / o.mono_gate <= z <= z_det * o.mono_gate:
                    if now is None or abs(z - now) <= o.mono_jump * now:
                        self._mono_z.append(z)
                        self._mono_rejected = 0
                        if now is not None:
                            self._mono_ratio = now / z_det
                    else:
                        self._mono_rejected += 1
                        ratio = self._mono_ratio
                        if self._mono_rejected >= o.distance_history:
                            self._mono_rejected = 0
                            # they moved - if the face detections moved with the silhouette
                            # (its distance keeps its ratio to theirs: that ratio is the
                            # person's, face and head sizes differ from the assumed); a
                            # silhouette that widened alone is hands or arms at the head
                            if ratio is None or abs(z / z_det - ratio) <= o.mono_jump * ratio:
                                self._mono_z.clear()
        z = (float(np.median(self._mono_z)) if len(self._mono_z) >= o.distance_min_samples
             else z_det)
        last = self._mono_last
        if last is not None and o.mono_max_step > 0:
            z = min(max(z, last * (1 - o.mono_max_step)), last * (1 + o.mono_max_step))
        self._mono_last = z
        return z

    def _head_breadth_px(self, images: BodyImages, uv, expect_px: float) -> float | None:
        """The head's breadth (full-resolution px) in the foreground: the median, over the
        rows ``head_rows_from_top`` expected breadths below the silhouette's top in the head's
        column (else within ``head_rows`` of the head point), of the run of foreground
        containing the head's column; None when fewer than half those rows have the head's
        column on the foreground."""
        o = self.options
        k = images.scale
        h, w = images.shape
        fg = images.foreground
        u, v = uv[0] * k, uv[1] * k
        e = expect_px * k
        col = int(round(u))
        if not 0 <= col < w:
            return None
        # the silhouette's top: up the head's column from the head point, the last
        # foreground row before two without (searched up to one breadth)
        vi = min(max(int(round(v)), 0), h - 1)
        top = None
        r_up = max(vi - int(round(e)), 0)
        up = fg[r_up:vi + 1, col][::-1]
        gap = ~up[:-1] & ~up[1:]
        if up.size > 2 and up[0] and gap.any():
            top = vi - int(np.argmax(gap))
        if top is not None:
            r0 = top + int(round(o.head_rows_from_top[0] * e))
            r1 = top + int(round(o.head_rows_from_top[1] * e)) + 1
        else:
            band = max(1, int(round(o.head_rows * e)))
            r0, r1 = int(round(v)) - band, int(round(v)) + band + 1
        r0, r1 = max(r0, 0), min(r1, h)
        if r1 <= r0:
            return None
        left, right = run_extent(fg[r0:r1], col)
        width = right - left - 1
        ok = width > 0
        if ok.sum() * 2 < (r1 - r0):
            return None
        return _rank(width[ok].astype(float), o.head_rows_quantile) / k

    def _reach_depth(self, uv, shoulder: np.ndarray, reach: float, prefer: float) -> float:
        """A hand's depth without depth: ``prefer`` clamped to the stretch of the hand's ray
        (through ``uv``) that lies within ``reach`` of the shoulder; the ray's point nearest
        the shoulder when none does (the hand then looks farther out than an arm: its place
        or the person's scale is wrong, and the arm is put straight towards it)."""
        d = self.cal.backproject(np.array([uv], float), 1.0)[0]  # the ray at z = 1
        dd = float(d @ d)
        ds = float(d @ shoulder)
        disc = ds * ds - dd * (float(shoulder @ shoulder) - reach * reach)
        if disc <= 0:
            return max(ds / dd, 1e-3)
        r = disc ** 0.5
        lo, hi = (ds - r) / dd, (ds + r) / dd
        return float(min(max(prefer, lo, 1e-3), hi))

    # ------------------------------------------------------------------ trunk from images
    def _region(self, images: BodyImages, centre: np.ndarray, half_w_m: float, half_h_m: float):
        """Working-image slices of a metric box around a 3D point (None if off the image)."""
        z = max(float(centre[2]), 1e-3)
        k = images.scale
        uv = ((centre[0] / centre[2] * self._fx + self._cx) * k,
              (centre[1] / centre[2] * self._fy + self._cy) * k)
        hw = max(1, int(round(self._fx * half_w_m / z * images.scale)))
        hh = max(1, int(round(self._fy * half_h_m / z * images.scale)))
        h, w = images.shape
        x0, x1 = int(round(uv[0])) - hw, int(round(uv[0])) + hw + 1
        y0, y1 = int(round(uv[1])) - hh, int(round(uv[1])) + hh + 1
        x0, x1, y0, y1 = max(x0, 0), min(x1, w), max(y0, 0), min(y1, h)
        if x1 <= x0 or y1 <= y0:
            return None
        return slice(y0, y1), slice(x0, x1)

    def _surface(self, images: BodyImages, centre, half_w_m, half_h_m, lo, hi,
                 q: float = 0.5) -> float | None:
        if images.depth is None:
            return None
        reg = self._region(images, centre, half_w_m, half_h_m)
        if reg is None:
            return None
        z = images.depth[reg]
        keep = np.isfinite(z) & (z >= lo) & (z <= hi)
        if images.foreground is not None:
            keep &= images.foreground[reg]
        return robust_depth(z[keep], q)

    def _shoulder_line(self, images: BodyImages, hx: np.ndarray, sh_y: float, z_surf: float,
                       half_m: float) -> float | None:
        """The shoulders' height (camera y, m) where the silhouette at the torso's depth widens
        below the head: the first row (scanning down) whose extent around the head's column
        reaches ``silhouette_width`` of the shoulders' expected breadth; None if no row in the
        searched band does."""
        o = self.options
        if images.depth is None or images.foreground is None:
            return None
        H = o.stature_m
        z = max(float(hx[2]), 1e-3)
        k = images.scale
        top = np.array([hx[0], sh_y - o.silhouette_rows_h * H, hx[2]])
        bot = np.array([hx[0], sh_y + o.silhouette_rows_h * H, hx[2]])
        (u0, v0), (_, v1) = self.cal.project(np.stack([top, bot])) * k
        h, w = images.shape
        r0, r1 = max(int(round(v0)), 0), min(int(round(v1)) + 1, h)
        if r1 - r0 < 3:
            return None
        reach = self._fx * (half_m + 0.06 * H) / z * k  # outer edge of the deltoids, px
        c0, c1 = max(int(round(u0 - 1.5 * reach)), 0), min(int(round(u0 + 1.5 * reach)) + 1, w)
        if c1 - c0 < 3:
            return None
        zz = images.depth[r0:r1, c0:c1]
        layer = images.foreground[r0:r1, c0:c1] & np.isfinite(zz) & (
            np.abs(zz - z_surf) <= o.silhouette_band_m)
        if not layer.any():
            return None
        cols = np.arange(c0, c1)[None, :]
        left = np.where(layer, cols - u0, 0.0).max(axis=1)
        right = np.where(layer, u0 - cols, 0.0).max(axis=1)
        width = np.minimum(left, right)  # the narrower side (one arm may be raised)
        hit = np.nonzero(width >= o.silhouette_width * reach)[0]
        if hit.size == 0 or hit[0] == 0:
            return None
        v = (r0 + hit[0] + 0.5) / k
        # the silhouette's top at the shoulder is the top of the deltoid: the joint is about a
        # deltoid's radius lower
        y_top = (v - self._cy) / self._fy * z
        return float(y_top + o.shoulder_behind_m)

    def _vertex_y(self, images: BodyImages, uv, z_face: float, z_head: float) -> float | None:
        """Camera y (m) of the top of the head: scanning up the head's column (a band of
        ``vertex_band_h`` either side), the last row of the person at the face's depth before
        two rows without; None when the person goes on past ``vertex_search_h`` (a hand held
        above the head) or nothing is found."""
        o = self.options
        if images.depth is None or images.foreground is None:
            return None
        H = self.stature_m()
        k = images.scale
        z = max(float(z_face), 1e-3)
        u, v = uv[0] * k, uv[1] * k
        bw = max(1, int(round(self._fx * o.vertex_band_h * H / z * k)))
        reach = int(round(self._fy * o.vertex_search_h * H / z * k))
        h, w = images.shape
        c0, c1 = max(int(round(u)) - bw, 0), min(int(round(u)) + bw + 1, w)
        r1 = min(int(round(v)), h)
        r0 = r1 - reach
        if c1 <= c0 or r0 < 0 or r1 <= r0 + 2:
            return None
        zz = images.depth[r0:r1, c0:c1]
        with np.errstate(invalid="ignore"):
            person = images.foreground[r0:r1, c0:c1] & ~(np.abs(zz - z) > o.vertex_depth_m)
        rows = person.any(axis=1)[::-1]  # upwards from the head point
        gap = ~rows[:-1] & ~rows[1:]
        if not gap.any():
            return None
        i = int(np.argmax(gap))  # rows[i] and rows[i + 1] are the first two empty rows
        if i == 0:
            return None
        v_top = (r1 - i + 0.5) / k
        return float((v_top - self._cy) / self._fy * z_head)

    def _shoulder_halves(self, images: BodyImages, hx: np.ndarray, sh_y: float,
                         z_surf: float, half: float) -> tuple[float, dict[str, float]] | None:
        """The shoulders from the silhouette at the torso's depth: ``(mid, halves)``, the
        trunk's midline (camera x offset from the head's, m) and each shoulder's distance from
        it. Per row of the shoulder band the run of the person containing the head's column
        gives each side's outer edge (a quantile over the rows), each edge no farther out than
        the proportions' shoulder plus a deltoid (an arm held out sideways widens the
        silhouette); the midline is the clamped edges' middle (a turned person's trunk is not
        under the face the head tracker follows: in profile the face is the front of the
        head), at most ``shoulder_mid_h`` from the head's column; the joints a deltoid inside
        the edges, between ``min_shoulder_half`` of the proportions (a side view) and the
        proportions. Without a foreground mask (the background not learned yet) the person
        is the depth layer around the torso's surface."""
        o = self.options
        if images.depth is None:
            return None
        H = self.stature_m()
        k = images.scale
        z = max(float(z_surf), 1e-3)
        u0 = (hx[0] / z * self._fx + self._cx) * k
        v0 = ((sh_y - o.shoulder_band_up_h * H) / z * self._fy + self._cy) * k
        v1 = ((sh_y + o.shoulder_band_h * H) / z * self._fy + self._cy) * k
        h, w = images.shape
        r0, r1 = max(int(round(v0)), 0), min(int(round(v1)) + 1, h)
        if r1 <= r0 or not 0 <= u0 < w:
            return None
        zz = images.depth[r0:r1]
        # the person at the torso's depth or anything of theirs in front of it (an arm across
        # the shoulder does not end the silhouette); depth holes on the person count as theirs
        with np.errstate(invalid="ignore"):
            if images.foreground is not None:
                layer = images.foreground[r0:r1] & ~(zz > z + o.silhouette_band_m)
            else:
                layer = (zz <= z + o.silhouette_band_m) & (zz >= z - o.silhouette_front_m)
        gap = int(o.silhouette_gap_m * self._fx * k / z)
        if gap >= 1:  # depth holes and speckles on the person do not end the run
            layer = cv2.morphologyEx(layer.view(np.uint8), cv2.MORPH_CLOSE,
                                     np.ones((1, 2 * gap + 1), np.uint8)).view(bool)
        m_per_px = z / (self._fx * k)
        left_end, right_end = run_extent(layer, int(round(u0)))
        ok = right_end - left_end > 2
        if not ok.any():
            return None
        q = o.shoulder_edge_quantile
        out_max = half + o.deltoid_m
        # the image's right (larger u) is the person's left; edges exclusive: the last person
        # pixel is one inside
        re_seen = _rank((right_end[ok] - 1 - u0).astype(float), q) * m_per_px
        le_seen = _rank((u0 - left_end[ok] - 1).astype(float), q) * m_per_px
        re, le = min(re_seen, out_max), min(le_seen, out_max)
        mid = 0.0
        if o.shoulder_midline:
            lim = o.shoulder_mid_h * H
            mid = min(max(0.5 * (re - le), -lim), lim)
        lo = o.min_shoulder_half * half
        hl = min(max(re - mid - o.deltoid_m, lo), half)
        hr = min(max(le + mid - o.deltoid_m, lo), half)
        if re_seen + le_seen >= o.frontal_width * 2 * out_max \
                and not o.head_inside_m - hl <= mid <= hr - o.head_inside_m:
            # a trunk seen broad (not turned) has the neck between the shoulders, the head's
            # column at least head_inside_m inside each (in profile the face the head tracker
            # follows is ahead of both, and this does not hold): a broad silhouette that puts
            # the head outside is not this head's trunk (another part of the person, a wrong
            # head point); the proportions are used
            return None
        return mid, {"left": hl, "right": hr}

    # ------------------------------------------------------------------ elbows
    def _image_support(self, pts: np.ndarray, images: BodyImages,
                       trunk: tuple[float, float, float] | None) -> np.ndarray:
        """Mean :func:`arm_support` of each candidate's arm points (n, k, 3) -> (n,)."""
        return self._image_supports([pts], images, trunk)[0]

    def _image_supports(self, sets: list[np.ndarray], images: BodyImages,
                        trunk: tuple[float, float, float] | None) -> list[np.ndarray]:
        """:meth:`_image_support` of several candidate sets (both arms) in one pass."""
        o = self.options
        flat = np.concatenate([p.reshape(-1, 3) for p in sets]) if len(sets) > 1 \
            else sets[0].reshape(-1, 3)
        z, fg, inside = _lookup(self.cal, images, flat)
        on_trunk = None
        if trunk is not None:
            tx, thw, tz = trunk
            # the pixel's ray at the chest's surface depth lies within the chest's breadth
            ray_x = flat[:, 0] / np.maximum(flat[:, 2], 1e-3) * tz
            with np.errstate(invalid="ignore"):
                on_trunk = (np.abs(ray_x - tx) <= thw) & (np.abs(z - tz) <= o.arm_depth_tol_m)
        sup = arm_support(flat, z, fg, inside, o.arm_radius_m, o.arm_depth_tol_m, on_trunk)
        out, at = [], 0
        for p in sets:
            k = p.shape[0] * p.shape[1]
            out.append(sup[at:at + k].reshape(p.shape[0], -1).mean(axis=1))
            at += k
        return out

    def _pick(self, side: str, cand: np.ndarray, image: np.ndarray, prior: np.ndarray,
              scale: float) -> int | None:
        """The best candidate (index) by image, prior and nearness to the last elbow; None
        when the image does not discriminate between them."""
        o = self.options
        if image.max() - image.min() < o.elbow_min_contrast:
            return None
        score = (1 - o.elbow_prior_weight - o.elbow_smooth_weight) * image \
            + o.elbow_prior_weight * prior
        last = self._last_elbow[side]
        if last is not None:
            d = np.linalg.norm(cand - last[None], axis=1) / max(scale, 1e-6)
            score += o.elbow_smooth_weight * (1.0 - np.clip(d, 0.0, 1.0))
        else:
            score += o.elbow_smooth_weight * prior
        return int(np.argmax(score))

    def _elbow(self, side: str, sh: np.ndarray, hand: np.ndarray, upper: float, fore: float,
               pref: np.ndarray, images: BodyImages | None,
               trunk: tuple[float, float, float] | None = None) -> np.ndarray:
        """The elbow on the bone-length circle; ``trunk`` = (x centre, half width, surface
        depth) of the chest, whose own surface says nothing about the arms. A hand far out of
        the arm's reach (``out_of_reach`` x its length) is a wrong hand: the elbow is then
        sought on the upper arm's sphere around the shoulder by the image alone."""
        plan = self._elbow_plan(sh, hand, upper, fore, pref, images)
        if isinstance(plan, np.ndarray):
            return plan
        return self._elbow_finish(side, plan, self._image_support(plan[1], images, trunk))

    def _elbow_plan(self, sh, hand, upper, fore, pref, images, trusted=True):
        """The elbow when no image is to be consulted (an array), else the candidates to score:
        ``(candidates (n, 3), their arm points (n, k, 3), prior (n,), scale, fallback)``.
        ``trusted=False``: the hand's place is a guess (its depth was refused), the elbow is
        sought as for a hand out of reach."""
        o = self.options
        use_img = images is not None and images.usable and o.elbow_images
        reach = _norm3(hand - sh)
        if use_img and (not trusted or o.out_of_reach > 0
                        and reach > o.out_of_reach * (upper + fore)):
            return self._elbow_free_plan(sh, upper, pref, hand)
        c, r, e1, e2, straight = elbow_circle(sh, hand, upper, fore, pref)
        if straight is not None:
            return straight
        if not use_img or r < 1e-6:
            return c + r * e1
        cand = c[None] + r * (self._ring_cos * e1[None] + self._ring_sin * e2[None])
        t = self._bone_t
        up_pts = sh[None, None] + t * (cand[:, None] - sh[None, None])
        fo_pts = cand[:, None] + t * (hand[None, None] - cand[:, None])
        pts = np.concatenate([up_pts, fo_pts, cand[:, None]], axis=1)  # (n, 2m+1, 3)
        return cand, pts, self._ring_prior, 2 * r, c + r * e1

    def _elbow_free_plan(self, sh, upper, pref, hand):
        """Candidates on the sphere of the upper arm's length around the shoulder, scored by
        the image of the upper arm alone (the hand is not trusted); straight towards the hand
        when the image does not decide."""
        dirs = self._sphere_dirs
        cand = sh[None] + upper * dirs
        t = self._bone_t
        pts = np.concatenate([sh[None, None] + t * (cand[:, None] - sh[None, None]),
                              cand[:, None]], axis=1)
        pn = pref / max(_norm3(pref), 1e-9)
        prior = 0.5 * (1.0 + dirs @ pn)
        u = (hand - sh) / max(_norm3(hand - sh), 1e-9)
        return cand, pts, prior, 2 * upper, sh + upper * u

    def _elbow_finish(self, side: str, plan, image: np.ndarray) -> np.ndarray:
        cand, _, prior, scale, fallback = plan
        i = self._pick(side, cand, image, prior, scale)
        return fallback if i is None else cand[i]

    def _ray_on_sphere(self, uv, centre: np.ndarray, radius: float,
                       prefer: float) -> float | None:
        """The depth of the point of the ray through ``uv`` at ``radius`` from ``centre``
        nearest the depth ``prefer`` (None when the ray misses that sphere)."""
        d = np.array([(uv[0] - self._cx) / self._fx, (uv[1] - self._cy) / self._fy, 1.0])
        dd, dc = float(d @ d), float(d @ centre)
        disc = dc * dc - dd * (float(centre @ centre) - radius * radius)
        if disc < 0:
            return None
        r = disc ** 0.5
        ts = [t for t in ((dc - r) / dd, (dc + r) / dd) if t > 1e-3]
        return min(ts, key=lambda t: abs(t - prefer)) if ts else None

    # ------------------------------------------------------------------ per frame
    def process(self, head: PartObservation | None, left: PartObservation | None,
                right: PartObservation | None, images: BodyImages | None = None,
                face_px: float | None = None) -> dict[str, tuple | None]:
        """The eight control points. ``images``: this frame's working depth and foreground
        (default: what :meth:`observe` handed over); ``face_px``: the width (full-resolution
        px) of the face detection the head tracker was started from (one camera: the
        distance's fallback and the silhouette's gate)."""
        o = self.options
        if images is None:
            images, self._images = self._images, None
        out: dict[str, tuple | None] = {k: None for k in (
            "head", "torso", "left_shoulder", "left_elbow", "left_hand",
            "right_shoulder", "right_elbow", "right_hand")}
        if head is None:
            for name, part in (("left_hand", left), ("right_hand", right)):
                if part is not None:
                    xyz = None
                    if part.depth is not None:
                        xyz = self._point(part.uv, part.depth + o.hand_behind_m)
                    out[name] = (part.uv, xyz, part.confidence)
            self._last_elbow = {s: None for s in SIDES}
            self._hand_z = {s: None for s in SIDES}
            self._mono_last = None  # no head: no continuity to keep
            return out
        mono = head.depth is None
        if mono:
            z_face = self._mono_distance(head, images, face_px) - o.head_behind_m
        else:
            z_face = head.depth
            if head.width_px > 0:
                self._face_w.append(head.width_px * z_face / self._fx)
        if not (o.use_images and images is not None and images.usable) or mono \
                or not np.isfinite(z_face):
            images = None
        conf_k = o.mono_confidence if mono else 1.0
        z_head = z_face + o.head_behind_m
        hx = self._point(head.uv, z_head)
        out["head"] = (head.uv, hx, head.confidence * (conf_k if mono else 1.0))
        H = self.stature_m()
        # the trunk below the head: metric proportions; its depth from the chest if seen. Its
        # vertical anchor: the head's centre from the silhouette's top when seen (the tracked
        # face point sits a few cm off the head's centre), else the tracked head point
        half = o.shoulder_half_h * H
        if o.paper_model:  # the paper: offsets in face widths, the body at the head's depth
            fw = self.face_width_m()
            half = o.shoulder_half_width * fw
            H = fw * o.torso_drop / o.torso_drop_h  # so that torso_drop_h * H = torso_drop fw
            images = None
        anchor_y = hx[1]
        if images is not None and o.anchor_on_vertex:
            top = self._vertex_y(images, head.uv, z_face, hx[2])
            if top is not None and abs(top + o.vertex_drop_h * H - hx[1]) <= o.vertex_gate_h * H:
                anchor_y = top + o.vertex_drop_h * H
        sh_y = anchor_y + (o.shoulder_drop * self.face_width_m() if o.paper_model
                           else o.shoulder_drop_h * H)
        torso = np.array([hx[0], anchor_y + o.torso_drop_h * H, hx[2]])
        sh_z = {"left": hx[2], "right": hx[2]}
        halves = {"left": half, "right": half}
        mid_x = 0.0  # the trunk's midline from the head's column (camera x, m)
        z_chest = None
        if images is not None:
            z_trunk = self._surface(images, torso, o.trunk_half_w_h * H, o.trunk_half_h_h * H,
                                    z_face - o.chest_gate_m, z_face + o.chest_gate_m,
                                    o.chest_quantile)
            if z_trunk is not None:
                z_chest = self._surface(images, torso, o.chest_half_w_h * H,
                                        o.chest_half_h_h * H, z_trunk - o.trunk_front_m,
                                        z_trunk + o.trunk_layer_m, o.chest_quantile)
                if z_chest is None:
                    z_chest = z_trunk
        if z_chest is not None:
            torso = np.array([torso[0], torso[1], z_chest + o.torso_behind_m])
            if o.shoulder_silhouette:
                line = self._shoulder_line(images, hx, sh_y, z_chest, half)
                if line is not None:
                    sh_y = line
            if o.shoulder_width_from_silhouette:
                seen = self._shoulder_halves(images, hx, sh_y, z_chest, half)
                if seen is not None:
                    mid_x, halves = seen
            for side, sign in (("left", 1.0), ("right", -1.0)):
                p = np.array([hx[0] + mid_x + sign * halves[side], sh_y, torso[2]])
                zs = self._surface(images, p, 0.03 * H, 0.02 * H, z_chest - o.shoulder_front_m,
                                   z_chest + o.shoulder_gate_m, o.shoulder_quantile)
                sh_z[side] = (zs + o.shoulder_behind_m) if (zs is not None and
                                                              o.shoulder_surface) else torso[2]
        shoulders = {"left": np.array([hx[0] + mid_x + halves["left"], sh_y, sh_z["left"]]),
                     "right": np.array([hx[0] + mid_x - halves["right"], sh_y,
                                        sh_z["right"]])}
        if o.torso_on_midline:
            torso = np.array([torso[0] + mid_x, torso[1], torso[2]])
        base_c = 0.6 * head.confidence * conf_k
        out["torso"] = (None, torso, base_c)  # (the image points: one projection at the end)
        upper, fore = self.arm_lengths()
        plans: dict[str, tuple] = {}
        for side, part in (("left", left), ("right", right)):
            sh = shoulders[side]
            out[f"{side}_shoulder"] = (None, sh, base_c)
            if part is None:
                self._last_elbow[side] = None
                self._hand_z[side] = None
                continue
            if part.depth is None:
                prefer = float(sh[2]) - o.hand_forward_m
                # a hand seen over the trunk (within the chest's breadth, between the
                # shoulders' line and the hips) is in front of the chest, not inside it
                ray = self.cal.backproject(np.array([part.uv], float), float(torso[2]))[0]
                if abs(ray[0] - torso[0]) <= o.chest_half_width_h * H \
                        and sh_y <= ray[1] <= torso[1] + (torso[1] - sh_y):
                    prefer = min(prefer, float(torso[2]) - o.torso_behind_m
                                 - o.hand_behind_m)
                z_hand = self._reach_depth(part.uv, sh, upper + fore, prefer)
                hc = part.confidence * o.mono_confidence
            else:
                z_surf = part.depth
                if images is not None and self.cal.kind in o.hand_surface:
                    z_surf = self._hand_surface(images, part.uv, part.depth)
                    prev = self._hand_z[side]
                    if prev is not None and abs(z_surf - prev) <= o.hand_jump_m:
                        z_surf = (1 - o.hand_smooth) * prev + o.hand_smooth * z_surf
                    self._hand_z[side] = z_surf
                z_hand = z_surf + o.hand_behind_m
                hc = part.confidence
            hand = self._point(part.uv, z_hand)
            reach = _norm3(hand - sh)
            clamped = False
            limit = o.hand_reach_clamp * (upper + fore)
            if part.depth is not None and limit > 0 and reach > limit:
                # measured beyond the arm's reach but seen where an arm can be: the depth is
                # something else's (the wall behind, a depth hole's edge), not the hand's; the
                # hand is put on its ray within the reach, as without depth (in front of its
                # shoulder, nearest to that)
                z_in = self._reach_depth(part.uv, sh, limit, float(sh[2]) - o.hand_forward_m)
                inside = self._point(part.uv, z_in)
                if _norm3(inside - sh) <= limit * (1 + 1e-6):
                    hand, reach, clamped = inside, _norm3(inside - sh), True
                    hc *= o.hand_reach_confidence
            out[f"{side}_hand"] = (part.uv, hand, hc)
            # a reach beyond the longest arm allowed is a wrong hand, not a long arm
            if not mono and part.depth is not None and not clamped \
                    and reach <= o.arm_max_growth * (o.upper_arm_h + o.forearm_h) * o.stature_m:
                self._reach[side].append(reach)
                self._k = None
            sign = 1.0 if side == "left" else -1.0
            pref = np.array([sign * o.elbow_prior[0], o.elbow_prior[1], o.elbow_prior[2]])
            plans[side] = (self._elbow_plan(sh, hand, upper, fore, pref, images,
                                            trusted=not clamped),
                           0.5 * min(hc, base_c / 0.6), sh, hand, clamped)
        # the elbows: both arms' candidates scored against the image in one pass
        trunk = (None if z_chest is None else
                 (float(torso[0]), o.chest_half_width_h * H, float(z_chest)))
        scored = [s for s, (p, *_) in plans.items() if not isinstance(p, np.ndarray)]
        images_of = dict(zip(scored, self._image_supports(
            [plans[s][0][1] for s in scored], images, trunk))) if scored else {}
        for side, (plan, conf, sh, hand, clamped) in plans.items():
            el = plan if side not in images_of else self._elbow_finish(side, plan,
                                                                        images_of[side])
            if clamped:
                # the hand's depth was a guess (its ray within the reach): the hand goes where
                # its ray meets the forearm's sphere round the elbow found, nearest the guess,
                # so that both bones keep their lengths here too (a ray that misses it is a
                # wrong hand's: the elbow stays where the image put the upper arm)
                uv, _, hc = out[f"{side}_hand"]
                z = self._ray_on_sphere(uv, el, fore, float(hand[2]))
                if z is not None:
                    out[f"{side}_hand"] = (uv, self._point(uv, z), hc)
            self._last_elbow[side] = el
            out[f"{side}_elbow"] = (None, el, conf)
        names = [k for k, v in out.items() if v is not None and v[0] is None]
        uv = self.cal.project(np.stack([out[k][1] for k in names]))
        for k, p in zip(names, uv):
            out[k] = ((float(p[0]), float(p[1])),) + out[k][1:]
        return out
