"""A hand tracker that sits on skin that is no region's end is let go sooner while the hands
are apart (``TrackerOptions.notip_apart_frames``, on stereo and one camera; docs/tracker.md
Hands).

A hand raised fast (a wave) leaves its tracker on the elbow: the arm's far end, where the
tracker is pulled, jumps to the hand faster than the tracker's motion model follows, and the
tracker then stays on the bare forearm until ``notip_frames`` (10) frames off every hand point
have passed. Crossed or touching hands share one skin region, and neither need be on one of its
ends: there the 10 frames stay (``HandFinder.last_shared``)."""

import math
from dataclasses import replace

import pytest

from tracker.errors import ConfigError
from tracker.hands import HandFinder
from tracker.pipeline import Tracker, TrackerOptions

from ._clips import bench_clip
from .test_hand_identity import HALF, LEFT_SH, RIGHT_SH, _crossed


def test_a_region_holding_both_hands_is_flagged():
    f = HandFinder()
    sh = {"left": LEFT_SH, "right": RIGHT_SH}
    m, lh, rh = _crossed()
    f.tips(m, HALF, sh, [lh, rh])
    assert f.last_shared
    # each hand on its own arm: no region holds both
    m, lh, rh = _crossed(crossed=False)
    f.tips(m, HALF, sh, [lh, rh])
    assert not f.last_shared
    # one tracked hand cannot be two on a region
    m, lh, rh = _crossed()
    f.tips(m, HALF, sh, [lh])
    assert not f.last_shared


def test_notip_apart_frames_is_validated():
    assert TrackerOptions().notip_apart_frames == 5
    # measured and not taken on RGB-D (its `skin` rows lost up to 19 points)
    assert TrackerOptions().notip_apart_kinds == ("stereo", "mono")
    TrackerOptions(notip_apart_frames=0)  # off: notip_frames always
    with pytest.raises(ConfigError):
        TrackerOptions(notip_apart_frames=-1)
    with pytest.raises(ConfigError):
        TrackerOptions(notip_frames=0)
    with pytest.raises(ConfigError):
        TrackerOptions(notip_apart_kinds=("kinect",))


def _right_hand_hits(cal, frames, gt, options, first: int) -> list[int]:
    """Frames from ``first`` on where the reported right hand lies within its true radius."""
    tr = Tracker(cal, options, seed=0)
    hits = []
    for i, f in enumerate(frames):
        r = tr.process(f)
        t, e = gt[i].joints.get("right_hand"), r.joints.get("right_hand")
        if i < first or t is None or t.box is None or not t.visible or e is None:
            continue
        if math.hypot(e.uv[0] - t.uv[0], e.uv[1] - t.uv[1]) <= max(t.box[2], t.box[3]) / 2:
            hits.append(i)
    return hits


@pytest.mark.slow
def test_a_tracker_left_on_the_elbow_by_a_wave_is_let_go_sooner():
    # the studio's RGB-D `leave`, seed 7 (the bench's clip: 300 frames): the right hand waves
    # up from frame 168, in 10 frames, past the shoulder; its tracker stays on the elbow. (The
    # clearest case of the studio is on RGB-D, where the option is measured and not taken:
    # the mechanism is the same on every kind)
    cal, frames, gt = bench_clip("leave", "rgbd", 7, 200)
    on = _right_hand_hits(cal, frames, gt,
                          replace(TrackerOptions(), notip_apart_kinds=("rgbd",)), 160)
    off = _right_hand_hits(cal, frames, gt, replace(TrackerOptions(), notip_apart_frames=0), 160)
    # RGB-D is not among the default kinds: there the 10 frames stay
    assert _right_hand_hits(cal, frames, gt, TrackerOptions(), 160) == off
    # both are on the hand before the wave and lose it at the wave
    assert 165 in on and 165 in off
    back_on = min(i for i in on if i > 172)
    back_off = min(i for i in off if i > 172)
    # measured (640x480): back on the hand at frame 182 with the option, 187 without
    assert back_on <= back_off - 3
    assert len(on) >= len(off) + 3
    assert all(i in on for i in range(back_on, 200))  # and stays on it
