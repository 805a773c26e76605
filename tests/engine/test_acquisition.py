"""Acquisition of the hands and the head at a walk-in: a skin-coloured picture that the mask
holds by depth alone is no hand, a tracked hand's own elbow does not rename it, and the
profile cascade gets its turn where the frontal one fired only on things that are no face."""

import numpy as np
import pytest

from tracker.calib import Calibration
from tracker.errors import ConfigError
from tracker.face import FaceDetector, FaceOptions, Region
from tracker.pipeline import Tracker, TrackerOptions

from ._fakes import Recorder as _Recorder


def _tracker(**kw):
    return Tracker(Calibration.from_fov("rgbd", 640, 480, 60.0, depth_scale=0.001), TrackerOptions(**kw), seed=0)


def test_a_skin_cluster_on_the_unchanged_background_is_no_hand():
    tr = _tracker()
    skin = np.zeros((240, 320), bool)
    skin[40:60, 60:80] = True  # a picture on the wall: the learned background's colours
    skin[180:200, 200:220] = True  # a hand come in front of the background
    vote = np.zeros((120, 160), bool)  # the foreground's colour vote (processing size)
    vote[:, 100:] = True
    vote[20:22, 30:40] = True  # a few of the picture's pixels changed (gains, a shadow)
    tr._color_vote = vote
    half = 10.0
    assert not tr._colour_changed((70, 50), half, skin)
    assert tr._colour_changed((210, 190), half, skin)
    # the picture's share of changed pixels is 0.2: at a lower bar it passes
    tr2 = _tracker(hand_min_changed=0.15)
    tr2._color_vote = vote
    assert tr2._colour_changed((70, 50), half, skin)
    # no colour model (vote None): the gate abstains
    tr._color_vote = None
    assert tr._colour_changed((70, 50), half, skin)


def test_a_point_on_the_tracked_hands_own_arm_is_its_elbow():
    tr = _tracker(own_arm_kinds=("rgbd",))  # by default stereo's rule only (measured)
    shoulder, hand, half = (100.0, 100.0), (110.0, 170.0), 8.0
    assert tr._on_own_arm((104.0, 135.0), shoulder, hand, half)  # the elbow, mid-arm
    assert tr._on_own_arm((96.0, 110.0), shoulder, hand, half)  # near the shoulder
    assert not tr._on_own_arm((60.0, 170.0), shoulder, hand, half)  # the other hand
    assert not tr._on_own_arm((112.0, 200.0), shoulder, hand, half)  # past the hand
    assert not _tracker(own_arm_width=0.0, own_arm_kinds=("rgbd",))._on_own_arm(
        (104.0, 135.0), shoulder, hand, half)
    # the default sources: stereo only, so an RGB-D tracker does not veto
    assert TrackerOptions().own_arm_kinds == ("stereo",)
    assert not _tracker()._on_own_arm((104.0, 135.0), shoulder, hand, half)
    with pytest.raises(ConfigError):
        TrackerOptions(own_arm_kinds=("kinect",))


def test_a_profile_only_search_skips_the_frontal_cascade():
    img = np.random.default_rng(0).integers(0, 255, (120, 160, 3)).astype(np.uint8)
    det = FaceDetector(FaceOptions())
    det._frontal, det._profile = _Recorder(), _Recorder()
    reg = [Region(0, 0, 160, 120)]
    det.process_regions(img, reg, use_profile=True, use_frontal=False)
    assert det._frontal.images == [] and len(det._profile.images) == 2
    det._profile.images.clear()
    det.process_regions(img, reg, use_profile=True)
    assert len(det._frontal.images) == 1 and len(det._profile.images) == 2


def test_the_profile_cascade_is_tried_where_the_frontal_one_fired_on_no_face():
    """The frontal cascade fires on a flat, featureless patch (no face: it fails the contrast
    check); the tracker searches the same regions again with the profile cascade alone."""
    tr = _tracker()
    calls = []

    class _Frontal:
        def detectMultiScale(self, grey, **kw):
            calls.append("frontal")
            return np.array([[10, 10, 40, 40]])

    tr.face._frontal, tr.face._profile = _Frontal(), _Recorder()
    real = tr.face.process_regions

    def spy(*a, **kw):
        calls.append(("search", kw.get("use_frontal", True), kw.get("use_profile")))
        return real(*a, **kw)

    tr.face.process_regions = spy
    col = np.full((480, 640, 3), (90, 120, 170), np.uint8)  # flat skin-hued: no contrast
    fg_full = np.zeros((480, 640), bool)
    fg_full[100:480, 200:440] = True
    fg_w = fg_full[::2, ::2].copy()
    tr._frames = 2 * tr.options.face.profile_every  # a frame of the profile schedule
    tr._look_for_face(col, col[::2, ::2].copy(), None, None, fg_full, fg_w, True)
    searches = [c for c in calls if isinstance(c, tuple)]
    assert searches[0] == ("search", True, True)
    assert searches[1] == ("search", False, True)  # the profile-only search
    assert len(tr.face._profile.images) >= 1 and not tr.head.active
    # off: no second search
    calls.clear()
    tr2 = _tracker(profile_after_rejected=False)
    tr2.face._frontal, tr2.face._profile = _Frontal(), _Recorder()
    real2 = tr2.face.process_regions
    tr2.face.process_regions = lambda *a, **kw: (calls.append(("search",)), real2(*a, **kw))[1]
    tr2._frames = tr._frames
    tr2._look_for_face(col, col[::2, ::2].copy(), None, None, fg_full, fg_w, True)
    assert len([c for c in calls if isinstance(c, tuple)]) == 1


@pytest.mark.slow
def test_real_kinect_hands_are_found_on_the_person_only(shared_data):
    """The real Kinect recording (the person there from frame 0, arms down, turning round):
    every hand the tracker reports lies on the person's mask (grown by half a face: the mask's
    outline is rough), never on the room (a hand held at its last place on skin while the
    person turned away from it was reported on the room for 14 frames: 14 of 190 reports)."""
    import cv2
    from dataclasses import replace as _replace

    from tracker.types import Frame

    root = shared_data / "rgbd_kinect_person_upper_body_uva_cv2"
    cal = Calibration.from_fov("rgbd", 640, 480, 60.0, depth_scale=0.001)
    cal = _replace(cal, K=np.array([[525.0, 0, 320], [0, 525.0, 240], [0, 0, 1]]))
    tr = Tracker(cal, TrackerOptions(), seed=0)
    grow = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (41, 41))
    reported = off = 0
    for i in range(0, 100):
        c = cv2.imread(str(root / f"{i:010d}.jpg"))
        d = cv2.imread(str(root / f"{i:010d}_depth.png"), cv2.IMREAD_UNCHANGED)
        m = cv2.imread(str(root / f"{i:010d}_mask.jpg"), cv2.IMREAD_GRAYSCALE) > 127
        m = cv2.dilate(m.astype(np.uint8), grow) > 0
        r = tr.process(Frame(i, i / 30.0, c, d))
        for name in ("left_hand", "right_hand"):
            j = r.joints[name]
            if j is None:
                continue
            reported += 1
            u, v = int(round(j.uv[0])), int(round(j.uv[1]))
            off += not (0 <= u < 640 and 0 <= v < 480 and m[v, u])
    assert reported >= 50, f"only {reported} hand reports in 100 frames"
    assert off <= 0.05 * reported, f"{off} of {reported} hand reports off the person"
