"""Scripted 3D body tracks with known gestures, for tests and for checking the recognisers
without the camera pipeline.

A :class:`Script` moves the two hands between key positions with minimum-jerk profiles (the way
people move) and records a :class:`~tracker.types.GestureLabel` for every scripted gesture; the
rest of the body stands still. :meth:`Script.samples` renders :class:`BodySample` frames with
Gaussian noise on every joint from an explicit generator.

Positions are camera-frame metres (x right, y down, z forward) for a person facing the camera
at ``distance`` metres: the user's left is +x.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..types import GestureLabel
from .body import BodySample

HANDS = ("left", "right")


@dataclass
class Body:
    """Where a standing person's fixed joints are (metres, camera frame)."""

    distance: float = 2.0

    @property
    def torso(self) -> np.ndarray:
        return np.array([0.0, 0.0, self.distance])

    @property
    def head(self) -> np.ndarray:
        return np.array([0.0, -0.45, self.distance])

    def shoulder(self, hand: str) -> np.ndarray:
        return np.array([0.18 if hand == "left" else -0.18, -0.30, self.distance])

    def rest(self, hand: str) -> np.ndarray:
        """Hand hanging at the side."""
        return np.array([0.24 if hand == "left" else -0.24, 0.30, self.distance - 0.05])

    def front(self, hand: str) -> np.ndarray:
        """Hand held in front of the chest (the engaged rest position)."""
        return np.array([0.12 if hand == "left" else -0.12, -0.08, self.distance - 0.38])


def min_jerk(tau: np.ndarray) -> np.ndarray:
    tau = np.clip(tau, 0.0, 1.0)
    return tau ** 3 * (10.0 - 15.0 * tau + 6.0 * tau ** 2)


@dataclass
class Script:
    """Keyframes of both hands plus labels; times in seconds."""

    fps: float = 30.0
    body: Body = field(default_factory=Body)
    t: float = 0.0
    keys: dict = field(default_factory=dict)
    labels: list = field(default_factory=list)
    absent: list = field(default_factory=list)  # (t0, t1) spans with no person

    def __post_init__(self) -> None:
        if not self.keys:
            self.keys = {h: [(0.0, self.body.rest(h))] for h in HANDS}

    def pos(self, hand: str) -> np.ndarray:
        return self.keys[hand][-1][1].copy()

    def move(self, duration: float, **targets: np.ndarray) -> "Script":
        """Move the named hands to their targets in ``duration`` (the others hold still)."""
        t1 = self.t + duration
        for h in HANDS:
            if self.keys[h][-1][0] < self.t:
                self.keys[h].append((self.t, self.pos(h)))
            target = targets.get(h)
            self.keys[h].append((t1, np.asarray(target, float) if target is not None
                                 else self.pos(h)))
        self.t = t1
        return self

    def shift(self, duration: float, **deltas) -> "Script":
        return self.move(duration, **{h: self.pos(h) + np.asarray(d, float)
                                      for h, d in deltas.items()})

    def hold(self, duration: float) -> "Script":
        return self.move(duration)

    def leave(self, duration: float) -> "Script":
        self.absent.append((self.t, self.t + duration))
        return self.hold(duration)

    def label(self, name: str, hand: str, t0: float, t1: float) -> None:
        self.labels.append(GestureLabel(name, hand, int(round(t0 * self.fps)),
                                        int(round(t1 * self.fps))))

    # -------------------------------------------------------------- gesture vocabulary
    def engage(self, hand: str = "right", swings: int = 5, amplitude: float = 0.09,
               swing_s: float = 0.23) -> "Script":
        """The focus wave (the default engage): raise the hand beside the head, wave it side to
        side (``swings`` swings of twice ``amplitude``), then lower it in front of the chest."""
        side = 1.0 if hand == "left" else -1.0
        up = self.body.shoulder(hand) + np.array([side * 0.15, -0.18, -0.12])
        self.move(1.3, **{hand: up}).hold(0.2)
        t0 = self.t
        for i in range(swings):
            self.move(swing_s, **{hand: up + np.array([amplitude * (1 if i % 2 == 0 else -1),
                                                       0, 0])})
        self.move(swing_s, **{hand: up})
        self.label("engage", hand, t0, self.t)
        self.hold(0.2)
        self.move(1.5, **{hand: self.body.front(hand)})
        return self.hold(0.5)

    def engage_pose(self, hand: str = "right") -> "Script":
        """The engage pose (``engage_mode = "pose"``): the hand held in front of the chest."""
        t0 = self.t
        self.move(0.7, **{hand: self.body.front(hand)})
        self.hold(0.9)
        self.label("engage", hand, t0, self.t)
        return self

    def stroke(self, name: str, hand: str, distance: float, duration: float = 0.4,
               back: float = 0.5, rest: float = 1.2) -> "Script":
        axis = {"swipe_left": (1, 0, 0), "swipe_right": (-1, 0, 0), "swipe_up": (0, -1, 0),
                "swipe_down": (0, 1, 0), "push": (0, 0, -1), "pull": (0, 0, 1)}[name]
        start = self.pos(hand)
        t0 = self.t
        self.shift(duration, **{hand: distance * np.array(axis, float)})
        self.label(name, hand, t0, self.t)
        self.hold(0.2)
        if back:
            self.move(back, **{hand: start})
        return self.hold(rest)

    def raise_hand(self, hand: str, hold: float = 1.0, rest: float = 1.2) -> "Script":
        start = self.pos(hand)
        t0 = self.t
        self.move(0.6, **{hand: self.body.head + np.array([0.08 if hand == "left" else -0.08,
                                                           -0.22, -0.1])})
        self.hold(hold)
        self.label("raise_hand", hand, t0, self.t)
        self.move(0.6, **{hand: start})
        return self.hold(rest)

    def wave(self, hand: str, amplitude: float = 0.12, swings: int = 5, swing_s: float = 0.3,
             rest: float = 1.2) -> "Script":
        start = self.pos(hand)
        side = 1.0 if hand == "left" else -1.0
        up = self.body.shoulder(hand) + np.array([side * 0.1, -0.18, -0.15])
        self.move(0.5, **{hand: up})
        t0 = self.t
        for i in range(swings):
            self.move(swing_s, **{hand: up + np.array([amplitude * (1 if i % 2 == 0 else -1),
                                                       0, 0])})
        self.move(swing_s / 2, **{hand: up})
        self.label("wave", hand, t0, self.t)
        self.move(0.5, **{hand: start})
        return self.hold(rest)

    def two_hands(self, name: str, change: float = 0.35, duration: float = 0.5,
                  rest: float = 1.2, prep: float = 2.0) -> "Script":
        """spread / pinch / clap with both hands in front of the chest."""
        c = (self.body.front("left") + self.body.front("right")) / 2 + np.array([0, 0, -0.05])
        gap = {"spread": 0.15, "pinch": 0.15 + change, "clap": 0.45}[name]
        end = {"spread": 0.15 + change, "pinch": 0.15, "clap": 0.04}[name]
        self.move(prep, left=c + [gap / 2, 0, 0], right=c - [gap / 2, 0, 0])
        self.hold(0.2 if prep < 1.5 else 0.6)
        t0 = self.t
        self.move(duration if name != "clap" else 0.3, left=c + [end / 2, 0, 0],
                  right=c - [end / 2, 0, 0])
        self.label(name, "both", t0, self.t)
        self.hold(0.3)
        self.move(0.6, left=self.body.front("left"), right=self.body.front("right"))
        return self.hold(rest)

    # -------------------------------------------------------------- rendering
    def hand_at(self, hand: str, t: np.ndarray) -> np.ndarray:
        keys = self.keys[hand]
        kt = np.array([k[0] for k in keys])
        kp = np.array([k[1] for k in keys])
        out = np.repeat(kp[-1:], len(t), axis=0)
        for i in range(len(keys) - 1):
            t0, t1 = kt[i], kt[i + 1]
            m = (t >= t0) & (t < t1)
            if not np.any(m):
                continue
            s = min_jerk((t[m] - t0) / max(t1 - t0, 1e-9))[:, None]
            out[m] = kp[i] + s * (kp[i + 1] - kp[i])
        out[t < kt[0]] = kp[0]
        return out

    def samples(self, noise: float = 0.005, rng: np.random.Generator | None = None,
                start_frame: int = 0) -> list[BodySample]:
        rng = rng if rng is not None else np.random.default_rng(0)
        n = int(np.floor(self.t * self.fps)) + 1
        t = np.arange(n) / self.fps
        b = self.body
        hands = {h: self.hand_at(h, t) for h in HANDS}
        out = []
        for i in range(n):
            if any(a <= t[i] < z for a, z in self.absent):
                out.append(BodySample.from_arrays(start_frame + i, float(t[i]), {}, person=False))
                continue
            joints = {"head": b.head, "torso": b.torso}
            for h in HANDS:
                sh = b.shoulder(h)
                joints[f"{h}_shoulder"] = sh
                joints[f"{h}_hand"] = hands[h][i]
                joints[f"{h}_elbow"] = (sh + hands[h][i]) / 2 + np.array([0, 0.08, 0.02])
            joints = {k: np.asarray(v, float) + rng.normal(0.0, noise, 3)
                      for k, v in joints.items()}
            out.append(BodySample.from_arrays(start_frame + i, float(t[i]), joints))
        return out
