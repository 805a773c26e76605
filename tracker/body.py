"""The 3D upper-body model (the paper's section 2 and 3.5): eight control points from the
tracked head and hands.

- Head and hands: the robust (median) depth of the target's region is its visible surface;
  the joint lies behind it (``head_behind_m``: a head's centre is about 9 cm behind the face,
  ``hand_behind_m``: a hand's about 3 cm behind its skin) and is back-projected through the
  calibrated intrinsics (:meth:`Calibration.backproject`).
- Torso and shoulders: the paper assumes an upright body with head, shoulders and torso at one
  depth; their offsets from the head are body proportions scaled by the measured face size.
- Elbows: closed form for the paper's two bone-length equations: the elbow lies on the circle
  where the sphere of the upper arm's length around the shoulder meets the sphere of the
  forearm's length around the hand; the point on that circle is chosen by a natural prior
  (elbow below, outside and slightly behind). The arm's length is estimated for the person
  over time from the shoulder-hand distances seen.
- One camera: the head's depth comes from its apparent size (``face_width_m``), the hands are
  put ``hand_forward_m`` in front of it, and every 3D point gets a lower confidence.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np

from .calib import Calibration


@dataclass(frozen=True)
class BodyOptions:
    head_behind_m: float = 0.09
    hand_behind_m: float = 0.03
    face_width_m: float = 0.155  # physical width of a tracked face box (Haar's framing)
    # offsets from the head centre in units of the face width (x out, y down)
    shoulder_half_width: float = 1.2
    shoulder_drop: float = 1.55
    torso_drop: float = 2.8
    # the paper's bone proportions: upper arm 2.2, forearm 1.9 head heights
    upper_arm: float = 2.2
    forearm: float = 1.9
    face_height_ratio: float = 1.0  # face box height / width
    arm_learning: bool = True
    arm_history: int = 300
    arm_quantile: float = 0.95
    arm_max_growth: float = 1.25  # learned arm length at most this times the proportions'
    elbow_prior: tuple[float, float, float] = (0.45, 1.0, 0.35)  # outward, down, back
    mono_confidence: float = 0.4
    hand_forward_m: float = 0.15
    size_history: int = 60

    def __post_init__(self) -> None:
        if self.face_width_m <= 0 or self.upper_arm <= 0 or self.forearm <= 0:
            raise ValueError("BodyOptions: face_width_m, upper_arm and forearm must be > 0")
        if not 0 < self.arm_quantile <= 1:
            raise ValueError("BodyOptions.arm_quantile lies in (0, 1]")
        if self.arm_max_growth < 1:
            raise ValueError("BodyOptions.arm_max_growth must be >= 1")


def elbow_position(shoulder: np.ndarray, hand: np.ndarray, upper: float, fore: float,
                   prefer: np.ndarray) -> np.ndarray:
    """The elbow keeping |elbow - shoulder| = upper and |elbow - hand| = fore.

    The solutions form a circle (two spheres' intersection); the one returned is the point of
    the circle in the direction of ``prefer`` (projected onto the circle's plane). When the
    hand is out of reach the arm is straight towards it (upper length kept); when it is closer
    than ``|upper - fore|`` the distance is clamped to that limit.
    """
    s = np.asarray(shoulder, float)
    h = np.asarray(hand, float)
    d = h - s
    L = float(np.linalg.norm(d))
    pref = np.asarray(prefer, float)
    if L < 1e-9:
        n = np.linalg.norm(pref)
        return s + (pref / n if n > 0 else np.array([0.0, 1.0, 0.0])) * upper
    u = d / L
    if L >= upper + fore:
        return s + u * upper
    L = max(L, abs(upper - fore) + 1e-9)
    a = (upper * upper - fore * fore + L * L) / (2.0 * L)
    r = float(np.sqrt(max(upper * upper - a * a, 0.0)))
    c = s + a * u
    p = pref - np.dot(pref, u) * u
    n = float(np.linalg.norm(p))
    if n < 1e-9:
        alt = np.array([1.0, 0.0, 0.0]) if abs(u[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
        p = alt - np.dot(alt, u) * u
        n = float(np.linalg.norm(p))
    return c + r * p / n


@dataclass(frozen=True)
class PartObservation:
    """A tracked part in full-resolution pixels, with its surface depth (m) if known."""

    uv: tuple[float, float]
    depth: float | None
    confidence: float
    width_px: float = 0.0  # the tracked box's width (head: the face box)


class BodyModel:
    """``process(head, left_hand, right_hand) -> {joint: (uv, xyz, confidence) | None}``."""

    def __init__(self, calibration: Calibration, options: BodyOptions | None = None) -> None:
        self.cal = calibration
        self.options = options or BodyOptions()
        self._face_w: deque[float] = deque(maxlen=self.options.size_history)
        self._reach: dict[str, deque[float]] = {
            s: deque(maxlen=self.options.arm_history) for s in ("left", "right")}

    def reset(self) -> None:
        self._face_w.clear()
        for d in self._reach.values():
            d.clear()

    def face_width_m(self) -> float:
        return float(np.median(self._face_w)) if self._face_w else self.options.face_width_m

    def arm_lengths(self) -> tuple[float, float]:
        o = self.options
        fh = self.face_width_m() * o.face_height_ratio
        upper, fore = o.upper_arm * fh, o.forearm * fh
        if o.arm_learning:
            seen = [x for d in self._reach.values() for x in d]
            if len(seen) >= 30:
                reach = float(np.quantile(seen, o.arm_quantile))
                total = upper + fore
                k = min(max(reach / total, 1.0), o.arm_max_growth)
                upper, fore = upper * k, fore * k
        return upper, fore

    def _point(self, uv, z):
        return self.cal.backproject(np.array([uv], float), z)[0]

    def process(self, head: PartObservation | None, left: PartObservation | None,
                right: PartObservation | None) -> dict[str, tuple | None]:
        o = self.options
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
            return out
        mono = head.depth is None
        if mono:
            w_m = self.face_width_m()
            z_face = self.cal.fx * w_m / max(head.width_px, 1.0)
        else:
            z_face = head.depth
            if head.width_px > 0:
                self._face_w.append(head.width_px * z_face / self.cal.fx)
        conf_k = o.mono_confidence if mono else 1.0
        z_head = z_face + o.head_behind_m
        hx = self._point(head.uv, z_head)
        out["head"] = (head.uv, hx, head.confidence * (conf_k if mono else 1.0))
        fw = self.face_width_m()
        # upright body at the head's depth
        sh_y = hx[1] + o.shoulder_drop * fw
        shoulders = {"left": np.array([hx[0] + o.shoulder_half_width * fw, sh_y, hx[2]]),
                     "right": np.array([hx[0] - o.shoulder_half_width * fw, sh_y, hx[2]])}
        torso = np.array([hx[0], hx[1] + o.torso_drop * fw, hx[2]])
        base_c = 0.6 * head.confidence * conf_k
        out["torso"] = (tuple(self.cal.project(torso[None])[0]), torso, base_c)
        upper, fore = self.arm_lengths()
        for side, part in (("left", left), ("right", right)):
            sh = shoulders[side]
            out[f"{side}_shoulder"] = (tuple(self.cal.project(sh[None])[0]), sh, base_c)
            if part is None:
                continue
            if part.depth is None:
                z_hand = z_head - o.hand_forward_m
                hc = part.confidence * o.mono_confidence
            else:
                z_hand = part.depth + o.hand_behind_m
                hc = part.confidence
            hand = self._point(part.uv, z_hand)
            out[f"{side}_hand"] = (part.uv, hand, hc)
            if not mono and part.depth is not None:
                self._reach[side].append(float(np.linalg.norm(hand - sh)))
            sign = 1.0 if side == "left" else -1.0
            pref = np.array([sign * o.elbow_prior[0], o.elbow_prior[1], o.elbow_prior[2]])
            el = elbow_position(sh, hand, upper, fore, pref)
            out[f"{side}_elbow"] = (tuple(self.cal.project(el[None])[0]), el,
                                    0.5 * min(hc, base_c / 0.6))
        return out
