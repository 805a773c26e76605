"""Where a hand can be: the face/neck zone and depth in the skin mask, the hand point of a bare
arm, and the naming of hands that were never seen uncrossed (synthetic ground truth)."""

import cv2
import numpy as np
import pytest

from tracker.calib import Calibration
from tracker.hands import HandFinder, HandFinderOptions, arm_tip
from tracker.histogram import colour_index
from tracker.pipeline import Tracker, TrackerOptions
from tracker.skin import SkinModel

from ._blobs import SHIRT, SKIN, background, draw_blob

FACE = (142.0, 38.0, 36.0, 44.0)  # x, y, w, h (working pixels)
SH = {"left": (200.0, 95.0), "right": (120.0, 95.0)}


def _person(rng, z_head=1.5):
    img = background(rng)
    fg = np.zeros(img.shape[:2], bool)
    depth = np.full(img.shape[:2], 3.0)
    draw_blob(img, (160, 150), (60, 90), SHIRT, rng, fg, depth, z_head + 0.05)  # body
    draw_blob(img, (160, 60), (18, 22), SKIN, rng, fg, depth, z_head)  # face
    draw_blob(img, (160, 92), (9, 12), SKIN, rng, fg, depth, z_head + 0.04)  # the neck
    return img, fg, depth


def _mask(img, fg, depth, z_head, options=None):
    skin = SkinModel.from_face(img, FACE)
    f = HandFinder(options)
    return f.skin_mask(skin.lut(5), colour_index(img, 5), fg, FACE, depth=depth,
                       head_depth=z_head)


def test_the_neck_is_no_hand_but_a_hand_in_front_of_the_chin_is(rng):
    img, fg, depth = _person(rng)
    m = _mask(img, fg, depth, 1.5)
    assert not m[82:104, 152:168].any()  # the neck (at the head's depth) is removed
    # a hand held in front of the chin, 25 cm nearer than the face
    hand = draw_blob(img, (160, 86), (9, 11), SKIN, rng, fg, depth, 1.25)
    m = _mask(img, fg, depth, 1.5)
    assert m[hand].mean() > 0.8
    # without depth the same zone cannot be told apart and is removed
    skin = SkinModel.from_face(img, FACE)
    m2 = HandFinder().skin_mask(skin.lut(5), colour_index(img, 5), fg, FACE)
    assert m2[hand].mean() < 0.2


def test_skin_far_behind_the_person_or_without_depth_is_no_hand(rng):
    img, fg, depth = _person(rng)
    near = draw_blob(img, (90, 170), (9, 11), SKIN, rng, fg, depth, 1.4)  # the real hand
    far = draw_blob(img, (230, 200), (9, 11), SKIN, rng, fg, depth, 2.6)  # a floor patch
    gap = draw_blob(img, (160, 225), (6, 8), SKIN, rng, fg, depth, np.nan)  # a depth shadow
    m = _mask(img, fg, depth, 1.5)
    assert m[near].mean() > 0.8
    assert not m[far].any() and not m[gap].any()
    # the rules are options: switched off, the patches come back
    loose = HandFinderOptions(behind_m=5.0, min_depth_share=0.0)
    m = _mask(img, fg, depth, 1.5, loose)
    assert m[far].mean() > 0.8 and m[gap].mean() > 0.8


def test_arm_tip_is_the_hand_at_the_far_end_of_a_bare_arm():
    # a 9 px wide capsule from the elbow (205, 120) to the fingertips (250, 210)
    m = np.zeros((240, 320), np.uint8)
    cv2.line(m, (205, 120), (250, 210), 1, 9)
    ys, xs = np.nonzero(m)
    pts = np.stack([xs, ys], 1).astype(float)
    length = 20.0  # a hand length along the arm
    tip = arm_tip(pts, tuple(pts.mean(0)), length, 1.4, SH)
    # the hand's centre: half a hand length back from the fingertips along the arm
    d = np.array([250 - 205, 210 - 120], float)
    d /= np.linalg.norm(d)
    end = pts[np.argmax(pts @ d)]  # the fingertips (the line's round cap)
    want = end - 0.5 * length * d
    assert np.hypot(*(np.asarray(tip) - want)) < 3
    assert np.hypot(tip[0] - 205, tip[1] - 120) > 70  # not the elbow, nor the forearm
    # a short blob (a hand alone) is its own centroid
    small = pts[np.hypot(pts[:, 0] - 245, pts[:, 1] - 200) < 10]
    c = tuple(small.mean(0))
    assert np.allclose(arm_tip(small, c, length, 1.4, SH), c, atol=1e-6)
    # the end is chosen by the shoulder: an arm hanging from the other side ends the other way
    tip2 = arm_tip(pts, tuple(pts.mean(0)), length, 1.4, {"left": (255.0, 215.0)})
    assert tip2[1] < 140


def test_options_are_validated():
    for bad in (dict(neck_below=-1), dict(front_gap_m=0), dict(behind_m=0),
                dict(min_depth_share=2), dict(tip_length=0), dict(tip_elongation=0.5),
                dict(forehead=-0.1)):
        with pytest.raises(ValueError):
            HandFinderOptions(**bad)


class _State:
    def __init__(self, x):
        self.estimate = np.array([x, 100.0, 1, 1, 0, 0])


class _Hand:
    active = True

    def __init__(self, x):
        self.state = _State(x)


def _tracker(**kw):
    cal = Calibration.from_fov("rgbd", 320, 240, 60.0, depth_scale=0.001)
    tr = Tracker(cal, TrackerOptions(**kw))
    tr._hand_half = lambda: 8.0
    return tr


def test_hands_crossed_since_they_were_found_are_renamed_at_once():
    tr = _tracker()
    # person's left hand named on the image's left (wrong): never seen uncrossed
    tr.hands = {"left_hand": _Hand(100.0), "right_hand": _Hand(220.0)}
    tr._pair_seen = False
    tr._check_sides()
    assert tr.hands["left_hand"].state.estimate[0] == 100.0  # one frame is not enough
    tr._check_sides()
    assert tr.hands["left_hand"].state.estimate[0] == 220.0  # swapped
    assert tr.hands["right_hand"].state.estimate[0] == 100.0


def test_hands_that_crossed_while_tracked_keep_their_names():
    tr = _tracker()
    tr.hands = {"left_hand": _Hand(220.0), "right_hand": _Hand(100.0)}
    tr._pair_seen = False
    tr._check_sides()  # seen uncrossed: the names are confirmed
    assert tr._pair_seen
    tr.hands["left_hand"].state.estimate[0] = 100.0  # the arms cross
    tr.hands["right_hand"].state.estimate[0] = 220.0
    for _ in range(tr.options.swap_frames - 1):
        tr._check_sides()
    assert tr.hands["left_hand"].state.estimate[0] == 100.0  # a crossing, not a naming error
    tr._check_sides()  # ...unless it lasts swap_frames
    assert tr.hands["left_hand"].state.estimate[0] == 220.0


def test_box_depth_quantile_reads_the_target_not_the_wall_behind_it():
    from tracker.target import box_depths

    depth = np.full((100, 100), 3.5)  # the wall
    depth[:, :60] = 1.3  # a head filling 60 % of the box
    c, h = np.array([[50.0, 50.0]]), np.array([[30.0, 30.0]])
    med = box_depths(depth, c, h, 9, 1.0)[0]
    near = box_depths(depth, c, h, 9, 1.0, 0.3)[0]
    assert abs(near - 1.3) < 1e-9
    depth[:, :40] = 1.3  # ...and when the box is more off the head than on it
    depth[:, 40:] = 3.5
    assert abs(box_depths(depth, c, h, 9, 1.0, 0.3)[0] - 1.3) < 1e-9
    assert box_depths(depth, c, h, 9, 1.0)[0] > 3.0  # the median reads the wall
    assert med > 0  # the default still works


def test_two_arms_hanging_side_by_side_stay_two_clusters(rng):
    from tracker.skin import reducing_kmeans

    m = np.zeros((240, 320), np.uint8)
    cv2.line(m, (120, 100), (118, 200), 1, 9)  # two long bare arms, their spreads overlap
    cv2.line(m, (170, 100), (172, 200), 1, 9)
    ys, xs = np.nonzero(m)
    _, lab = cv2.connectedComponents(m, connectivity=8)
    pts = np.stack([xs, ys], 1).astype(float)
    cl = reducing_kmeans(pts, 3, rng, min_size=20, regions=lab[ys, xs])
    assert len(cl) == 2
    assert sorted(round(c.centre[0] / 10) for c in cl) == [12, 17]


def test_a_hand_without_skin_is_reported_at_its_last_place_on_skin_for_a_while(rng):
    from tracker.histogram import HistogramOptions, bin_image

    tr = _tracker()
    img = background(rng)
    draw_blob(img, (160, 60), (18, 22), SKIN, rng)
    bins = bin_image(img, HistogramOptions(), None, colour_index(img, 5))
    assert tr.head.init(bins, (160.0, 60.0), (20.0, 24.0))
    tr._good["left_hand"] = (230.0, 170.0, None, 16.0, 0.9)  # seen on skin, then hidden
    tr._held["left_hand"] = 1
    scale = 1.0 / tr.scale
    joints, _ = tr._outputs(False)
    lh = joints["left_hand"]
    assert lh is not None and np.allclose(lh.uv, (230.0 * scale, 170.0 * scale))
    assert lh.confidence <= tr.options.hold_confidence + 1e-9  # reported as uncertain
    assert joints["right_hand"] is None  # never seen: nothing to hold
    tr._held["left_hand"] = tr.options.hold_frames  # held long enough: given up
    joints, _ = tr._outputs(False)
    assert joints["left_hand"] is None
