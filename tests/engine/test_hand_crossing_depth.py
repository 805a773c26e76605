"""Hands through crossings, session 6: a forearm seen behind the other parted from it by
depth (tracker.hands.depth_pieces, HandFinder.tips), both trackers on one hand split up
(Tracker._split_pair), and a crossing named wrong by one forearm alone (Tracker._check_sides).

Synthetic masks and depths with known hands (the measured cases these stand for are named in
each test)."""

import math

import numpy as np
import pytest

from tracker.hands import HandFinder, HandFinderOptions, depth_pieces

from ._fakes import disc as _disc
from ._fakes import hand_tracker
from ._fakes import line as _line

HALF = 9.0


def _raised_crossed():
    """Both hands raised crossed at the face (cross RGB-D seed 7 frames 205-245): the left
    arm bare from its shoulder, its hand at the top; the right forearm comes up from its
    elbow at the chest and its hand lies on the left forearm, 9 cm behind it. Returns the
    skin mask, depth (m), shoulders, the left and the right hand."""
    m = np.zeros((240, 320), bool)
    z = np.full(m.shape, np.nan)
    lsh, rsh = (190, 100), (130, 100)
    lel, lh = (200, 150), (165, 60)
    rel, rh = (135, 130), (166, 90)  # the hand overlaps the left forearm's side
    back = np.zeros_like(m)
    _line(back, rel, rh, 9)
    _disc(back, rh, 8)
    front = np.zeros_like(m)
    _line(front, lsh, lel, 9)
    _line(front, lel, lh, 9)
    _disc(front, lh, 8)
    m |= back | front
    z[back] = 1.30
    z[front] = 1.21  # the left forearm in front
    return m, z, {"left": lsh, "right": rsh}, lh, rh


def test_depth_pieces_part_an_arm_seen_behind_the_other():
    m, z, _, lh, rh = _raised_crossed()
    pieces = depth_pieces(m, z, 0.05, 20)
    assert len(pieces) >= 2
    # the right hand's piece holds the right hand and none of the left arm
    hit = [p for p in pieces if np.min(np.hypot(p[:, 0] - rh[0], p[:, 1] - rh[1])) < 3]
    assert len(hit) == 1
    assert np.min(np.hypot(hit[0][:, 0] - lh[0], hit[0][:, 1] - lh[1])) > 2 * HALF
    # one depth, no depth, or off: not cut
    assert depth_pieces(m, np.where(m, 1.25, np.nan), 0.05, 20) == []
    assert depth_pieces(m, None, 0.05, 20) == []
    assert depth_pieces(m, z, 0.0, 20) == []
    # a step within a hand's relief (3 cm) is no cut
    assert depth_pieces(m, np.where(m, np.where(z > 1.25, 1.24, 1.21), np.nan), 0.05, 20) == []


def test_hand_behind_the_other_forearm_gets_its_own_hand_point_with_depth():
    m, z, sh, lh, rh = _raised_crossed()
    f = HandFinder(HandFinderOptions(split_depth_m=0.05))  # off by default (measured)
    preds = [(lh[0] + 2.0, lh[1] + 2.0), (150.0, 112.0)]  # the right one lags on its forearm
    plain = f.tips(m, HALF, sh, preds)
    assert min(math.dist(t, rh) for t in plain) > HALF  # the joint region: no point there
    with_depth = f.tips(m, HALF, sh, preds, z)
    assert min(math.dist(t, rh) for t in with_depth) < HALF
    assert min(math.dist(t, lh) for t in with_depth) < HALF
    # off: as without depth
    off = HandFinder(HandFinderOptions(split_depth_m=0.0)).tips(m, HALF, sh, preds, z)
    assert off == plain


# ------------------------------------------------------------ trackers (a Tracker's pieces)
def _tracker(m, left, right, **kw):
    return hand_tracker(m, left, right, HALF, **kw)


def test_both_trackers_on_one_hand_the_weaker_is_looked_for_again():
    # sign RGB-D seed 7 frames 63-110: both on the left hand for 45 frames (each counted only
    # the frames it scored lower, and the scores alternated)
    m = np.zeros((240, 320), bool)
    tr = _tracker(m, (200.0, 150.0, 0.9), (203.0, 151.0, 0.5))
    n = tr.finder.options.pair_merge_frames
    for _ in range(n - 1):
        tr._split_pair({}, HALF)
    assert tr.hands["left_hand"].active and tr.hands["right_hand"].active
    tr._split_pair({}, HALF)
    assert tr.hands["left_hand"].active and not tr.hands["right_hand"].active  # lower score
    assert tr._last_hand["right_hand"] is None
    # the one with a hand point is kept, whatever the scores
    tr = _tracker(m, (200.0, 150.0, 0.9), (203.0, 151.0, 0.5))
    for _ in range(n):
        tr._split_pair({"right_hand": np.array([203.0, 151.0])}, HALF)
    assert not tr.hands["left_hand"].active and tr.hands["right_hand"].active
    # apart (two hands), or off: both kept
    for kw, right in ((dict(), (230.0, 150.0, 0.5)), (dict(pair_merge_frames=0),
                                                      (203.0, 151.0, 0.5))):
        tr = _tracker(m, (200.0, 150.0, 0.9), right, **kw)
        for _ in range(3 * n):
            tr._split_pair({}, HALF)
        assert tr.hands["left_hand"].active and tr.hands["right_hand"].active


def _one_forearm():
    """The right arm bare, hanging on its side, its hand on the image's left; the left hand
    on the image's right without a forearm of skin (a sleeve): face centre column 160."""
    m = np.zeros((240, 320), bool)
    _line(m, (136, 95), (128, 138), 9)
    _line(m, (128, 138), (124, 194), 9)
    _disc(m, (124, 194), 9)
    _disc(m, (196, 194), 9)
    return m, (196.0, 194.0), (124.0, 194.0)


def test_crossed_hands_named_wrong_by_one_forearm_are_renamed_after_a_few_frames():
    # cross RGB-D seed 11 frames 237-262: the left tracker on the right hand (its forearm
    # leads to the right elbow), the right tracker on the left hand (no evidence)
    m, lh, rh = _one_forearm()
    tr = _tracker(m, rh, lh)  # crossed in the image: named the wrong way round
    assert tr._arms_agree(*tr.hands.values()) == -1
    n = tr.finder.options.cross_one_sided_frames
    for _ in range(n - 1):
        tr._check_sides()
    assert tr.hands["left_hand"].state.estimate[0] == rh[0]  # not yet
    tr._check_sides()
    assert tr.hands["left_hand"].state.estimate[0] == lh[0]  # renamed
    assert tr.hands["right_hand"].state.estimate[0] == rh[0]
    # off: they wait for swap_frames, as before
    tr = _tracker(m, rh, lh, cross_one_sided_frames=0)
    for _ in range(tr.options.swap_frames - 1):
        tr._check_sides()
    assert tr.hands["left_hand"].state.estimate[0] == rh[0]


def test_crossed_for_real_with_one_forearm_to_see_is_not_renamed():
    # the right hand crossed to the image's right, its forearm leading back to its own elbow
    # (image left), the left hand on the image's left without a forearm: crossed for real
    m = np.zeros((240, 320), bool)
    _line(m, (136, 95), (128, 150), 9)
    _line(m, (128, 150), (180, 175), 9)
    _disc(m, (180, 175), 9)
    _disc(m, (120, 194), 9)
    tr = _tracker(m, (120.0, 194.0), (180.0, 175.0))
    assert tr._arms_agree(*tr.hands.values()) == 1
    for _ in range(tr.options.swap_frames - 1):
        tr._check_sides()
    assert tr.hands["left_hand"].state.estimate[0] == 120.0


def test_new_identity_options_are_validated():
    o = HandFinderOptions()
    assert (o.split_depth_m, o.split_kinds, o.pair_merge_frames, o.cross_one_sided_frames) \
        == (0.0, ("rgbd",), 12, 6)
    for bad in (dict(split_depth_m=-0.01), dict(pair_merge_frames=-1),
                dict(cross_one_sided_frames=-1), dict(split_kinds=("kinect",))):
        with pytest.raises(ValueError):
            HandFinderOptions(**bad)
