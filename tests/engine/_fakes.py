"""Stand-ins shared by the engine tests: drawn skin masks, hand trackers reduced to their
state, a Tracker wired to them, and a cascade that records what it is given."""

from __future__ import annotations

import numpy as np


def disc(m: np.ndarray, c, r: float) -> None:
    """Set the pixels of ``m`` within ``r`` of ``c`` (x, y)."""
    yy, xx = np.mgrid[0:m.shape[0], 0:m.shape[1]]
    m |= (xx - c[0]) ** 2 + (yy - c[1]) ** 2 <= r * r


def line(m: np.ndarray, a, b, width: int) -> None:
    """Set the pixels of ``m`` on a ``width``-pixel line from ``a`` to ``b``."""
    import cv2

    u = np.zeros(m.shape, np.uint8)
    cv2.line(u, a, b, 1, width)
    m |= u > 0


class FakeState:
    def __init__(self, x, y, score=1.0):
        self.estimate = np.array([x, y, 1, 1, 0, 0], float)
        self.score = score


class FakeHand:
    """A hand tracker as the identity rules see it: a side, an estimate, a score."""

    def __init__(self, side, x, y, score=1.0):
        self.side = side
        self.active = True
        self.state = FakeState(x, y, score)

    def reset(self):
        self.active = False
        self.state = None


def hand_tracker(m, left, right, half: float, **finder_options):
    """An RGB-D Tracker (320x240) whose skin mask is ``m``, hand half-side ``half``, face box
    at the top middle, its left hand tracker at ``left`` and right one at ``right`` (x, y or
    x, y, score), both names confirmed."""
    from tracker.calib import Calibration
    from tracker.hands import HandFinderOptions
    from tracker.pipeline import Tracker, TrackerOptions

    cal = Calibration.from_fov("rgbd", 320, 240, 60.0, depth_scale=0.001)
    tr = Tracker(cal, TrackerOptions(hand_finder=HandFinderOptions(**finder_options)))
    tr._hand_half = lambda: half
    tr._face_box = lambda: (150.0, 40.0, 20.0, 24.0)
    tr.finder.last_mask = m
    tr.hands = {"left_hand": FakeHand("left", *left), "right_hand": FakeHand("right", *right)}
    tr._pair_seen = True
    return tr


class Recorder:
    """Stands in for a cascade: records the images it is given, finds nothing."""

    def __init__(self):
        self.images = []

    def detectMultiScale(self, grey, **kw):
        self.images.append(grey.copy())
        return ()


def hand_rate(tracker, frames, truth, start: int = 0) -> float:
    """Share of the frames from ``start`` with a hand in view where ``tracker``'s hand is
    within half the larger side of its true box (the bench's rule), both hands together;
    every frame is tracked."""
    import math

    hits = scored = 0
    for i, (f, g) in enumerate(zip(frames, truth)):
        r = tracker.process(f)
        if i < start:
            continue
        for name in ("left_hand", "right_hand"):
            j = g.joints.get(name)
            if j is None or not j.visible or j.box is None:
                continue
            scored += 1
            e = r.joints.get(name)
            x, y, w, h = j.box
            hits += e is not None and math.hypot(e.uv[0] - (x + w / 2),
                                                 e.uv[1] - (y + h / 2)) <= max(w, h) / 2
    return hits / max(scored, 1)
