"""A bare forearm folded up, its hand by the shoulder (session 8): the far end of the arm's
skin from the shoulder is then the elbow, and with depth the hand is the end nearer the
camera (HandFinder.tips, ``tip_front_m``). RGB-D `intruder` seed 7, frames 141-240, is the
measured case; these masks and depths stand for it with known hand and elbow places."""

import math

import numpy as np
import pytest

from tracker.hands import HandFinder, HandFinderOptions, arm_near_end

from ._fakes import disc as _disc
from ._fakes import hand_rate
from ._fakes import line as _line

HALF = 9.0
SH = {"left": (190.0, 100.0), "right": (130.0, 100.0)}


def _folded(hand_z: float, elbow_z: float = 1.50):
    """The right forearm bare from its elbow at the body's side (120, 170) up and in to the
    hand in front of the chest (160, 135), nearer the shoulder (130, 100) than the elbow is
    (0.65 of the elbow's distance: the shoulder does not tell the ends apart).
    The depth runs linearly from the elbow's to the hand's along the forearm. Returns the
    skin mask, its depth (m), the hand and the elbow."""
    m = np.zeros((240, 320), bool)
    elbow, hand = (120, 170), (160, 135)
    _line(m, elbow, hand, 9)
    _disc(m, hand, 8)
    yy, xx = np.nonzero(m)
    d = np.array(hand, float) - elbow
    t = np.clip(((xx - elbow[0]) * d[0] + (yy - elbow[1]) * d[1]) / (d @ d), 0, 1)
    z = np.full(m.shape, np.nan)
    z[yy, xx] = elbow_z + t * (hand_z - elbow_z)
    return m, z, hand, elbow


def _near(p, q, r):
    return math.hypot(p[0] - q[0], p[1] - q[1]) <= r


def test_the_hand_in_front_of_its_elbow_is_the_hand_point_of_a_folded_forearm():
    m, z, hand, elbow = _folded(hand_z=1.30)  # the hand 20 cm in front of the elbow
    finder = HandFinder(HandFinderOptions())
    # without depth the far end from the shoulder is taken: here the elbow
    (tip,) = finder.tips(m, HALF, SH)
    assert _near(tip, elbow, 1.2 * HALF) and not _near(tip, hand, 2 * HALF)
    # with the depth: the hand
    (tip,) = finder.tips(m, HALF, SH, front_depth=z)
    assert _near(tip, hand, 1.2 * HALF)
    # the rule is an option: off, the elbow again
    off = HandFinder(HandFinderOptions(tip_front_m=0.0))
    (tip,) = off.tips(m, HALF, SH, front_depth=z)
    assert _near(tip, elbow, 1.2 * HALF)


def test_a_forearm_in_the_image_plane_keeps_the_far_end_from_the_shoulder():
    # hand and elbow at about one depth (the arm folded sideways): depth does not tell, the
    # shoulder rule stands; and a hand *behind* its elbow never moves the point to the elbow
    finder = HandFinder(HandFinderOptions())
    for hand_z in (1.47, 1.60):
        m, z, hand, elbow = _folded(hand_z=hand_z)
        (tip,) = finder.tips(m, HALF, SH, front_depth=z)
        assert _near(tip, elbow, 1.2 * HALF), hand_z
    # an arm hanging down, hand far below the shoulder and nearer the camera: the far end
    # (the shoulder tells the ends apart: tip_front_ratio)
    m = np.zeros((240, 320), bool)
    _line(m, (128, 112), (120, 200), 9)
    _disc(m, (120, 200), 8)
    z = np.where(m, 1.5, np.nan)
    z[150:, :] = np.where(m[150:, :], 1.35, np.nan)  # the forearm comes forward
    (tip,) = finder.tips(m, HALF, SH, front_depth=z)
    assert tip[1] > 180


def test_holes_at_one_end_leave_the_shoulder_rule():
    m, z, hand, elbow = _folded(hand_z=1.30)
    z[np.hypot(*np.mgrid[0:240, 0:320][::-1] - np.array(hand)[:, None, None]) < 14] = np.nan
    (tip,) = HandFinder(HandFinderOptions()).tips(m, HALF, SH, front_depth=z)
    assert _near(tip, elbow, 1.2 * HALF)


def test_arm_near_end_is_the_other_end_along_the_region():
    m, _, hand, elbow = _folded(hand_z=1.3)
    ys, xs = np.nonzero(m)
    pts = np.stack([xs, ys], 1).astype(float)
    other = arm_near_end(pts, 2.4 * HALF, hand)
    assert other is not None and _near(other, elbow, HALF)
    other = arm_near_end(pts, 2.4 * HALF, elbow)
    assert other is not None and _near(other, hand, HALF)
    # a blob no longer than two hand lengths has no other end
    blob = pts[np.hypot(pts[:, 0] - hand[0], pts[:, 1] - hand[1]) < 12]
    assert arm_near_end(blob, 2.4 * HALF, hand) is None


def test_a_clear_shoulder_answer_is_kept_however_the_depths_lie():
    # the hand well below the shoulder and the elbow beside it (an arm held out to the side
    # and a little back: RGB-D cross seed 11), the hand behind the elbow: the far end stays
    m = np.zeros((240, 320), bool)
    elbow, hand = (110, 120), (70, 170)
    _line(m, elbow, hand, 9)
    _disc(m, hand, 8)
    z = np.where(m, 1.6, np.nan)
    z[:, 95:] = np.where(m[:, 95:], 1.45, np.nan)  # the elbow's end 15 cm nearer
    (tip,) = HandFinder(HandFinderOptions()).tips(m, HALF, SH, front_depth=z)
    assert _near(tip, hand, 1.2 * HALF)
    # with no ratio gate the depth alone would have moved it
    (tip,) = HandFinder(HandFinderOptions(tip_front_ratio=0.0)).tips(m, HALF, SH,
                                                                     front_depth=z)
    assert not _near(tip, hand, 2 * HALF)


def test_a_region_holding_both_tracked_hands_is_left_to_the_crossing_rules():
    # crossed forearms are one region whose ends' depths are the two arms', not one arm's
    # hand and elbow (stereo cross seed 11 frames 230-250: both hands renamed)
    m, z, hand, elbow = _folded(hand_z=1.30)
    finder = HandFinder(HandFinderOptions(two_hand_ends=False))
    (tip,) = finder.tips(m, HALF, SH, hands=[(150.0, 140.0)], front_depth=z)
    assert _near(tip, hand, 1.2 * HALF)  # one tracked hand on it: the rule
    (tip,) = finder.tips(m, HALF, SH, hands=[(150.0, 140.0), (125.0, 165.0)], front_depth=z)
    assert _near(tip, elbow, 1.2 * HALF)  # both: the far end, as without depth


def test_tip_front_options_are_validated():
    for bad in (dict(tip_front_m=-0.1), dict(tip_front_ratio=-1),
                dict(tip_front_kinds=("kinect",))):
        with pytest.raises(ValueError):
            HandFinderOptions(**bad)


@pytest.mark.slow
def test_folded_forearms_keep_their_hands_in_the_intruder_clip():
    """RGB-D ``intruder`` at studio seed 7, frames 100-230: both bare forearms fold up with
    the hands by the shoulders (from frame 141). Without the rule both trackers sat on the
    elbows; the hand rate over these frames, both hands together, goes up with it."""
    from dataclasses import replace

    from tracker.pipeline import Tracker, TrackerOptions
    from tracker.synth import SyntheticSource

    src = SyntheticSource("intruder", kind="rgbd", frames=300, seed=7)
    frames = [src.read() for _ in range(230)]
    gt = [src.ground_truth(i) for i in range(230)]
    cal = src.calibration
    src.close()

    def rate(front_m: float) -> float:
        o = TrackerOptions()
        o = replace(o, hand_finder=replace(o.hand_finder, tip_front_m=front_m))
        return hand_rate(Tracker(cal, o, seed=0), frames, gt, start=100)

    off, on = rate(0.0), rate(TrackerOptions().hand_finder.tip_front_m)
    # measured: 0.52 off, 0.86 on
    assert on >= off + 0.2, (on, off)


def test_the_papers_configuration_runs_neither_session_8_hand_rule():
    from tracker.pipeline import TrackerOptions

    d, p = TrackerOptions().hand_finder, TrackerOptions.paper().hand_finder
    assert d.tip_front_m > 0 and d.torso_clothes and d.torso_skin_chest_only
    assert p.tip_front_m == 0 and not p.torso_clothes
