"""The head box kept honest: its size from depth, profile boxes, the Haar re-check, and a hand
in front of the face that must not drag the head's depth (synthetic ground truth first, then
a rendered studio scene where a signer's hands sit at the face)."""

import math

import numpy as np
import pytest

from tracker.head import (HeadBoxOptions, HeadTracker, head_box_from_face, head_options,
                          pick_recheck, recheck_region)
from tracker.histogram import HistogramOptions, bin_image
from tracker.target import box_depths

from ._blobs import SKIN, background, draw_blob


def test_metric_width_from_depth_whatever_the_detection_size():
    o = HeadBoxOptions()
    fx, z = 525.0, 1.6
    want = o.head_width_m * fx / (z + o.centre_behind_m)
    for w in (30.0, 50.0, 70.0):  # detections framing the same face too small / too large
        cx, cy, hw, hh = head_box_from_face((100.0, 80.0, w, w), False, o, z, fx)
        assert 2 * hw == pytest.approx(want, rel=1e-6)
        assert hh / hw == pytest.approx(1.3 / 1.05)
        assert cx == pytest.approx(100 + w / 2)
        # the head's centre lies a fixed share of the (corrected) head height above the face's
        assert (80 + w / 2 - cy) == pytest.approx(0.1 / 1.3 * 2 * hh)
    # without depth (one camera) the detection's own size, frontal vs profile framing
    _, _, hw, hh = head_box_from_face((0, 0, 40, 40), False, o)
    assert (2 * hw, 2 * hh) == pytest.approx((1.05 * 40, 1.3 * 40))
    cx, cy, hw, _ = head_box_from_face((0, 0, 40, 40), True, o)
    assert (cx, cy, 2 * hw) == pytest.approx((20, 20 - o.profile_up * 40, o.profile_w * 40))
    # a detection wildly off (3x) is pulled at most metric_range times
    _, _, hw, _ = head_box_from_face((0, 0, 3 * want / 1.05, 10), False, o, z, fx)
    assert 2 * hw == pytest.approx(3 * want / o.metric_range)
    # metric_weight 0 (the paper's configuration): the detection alone
    _, _, hw, _ = head_box_from_face((0, 0, 30, 30), False,
                                     HeadBoxOptions(metric_weight=0.0), z, fx)
    assert 2 * hw == pytest.approx(1.05 * 30)


def test_options_validate():
    for bad in (dict(metric_weight=1.5), dict(metric_range=0.5), dict(recheck_gain=0.0),
                dict(recheck_sizes=(1.1, 1.5)), dict(recheck_every=-1),
                dict(head_width_m=0.0)):
        with pytest.raises(ValueError):
            HeadBoxOptions(**bad)


def test_recheck_region_is_small_and_at_the_face_scale():
    o = HeadBoxOptions()
    r = recheck_region((300.0, 100.0, 40.0, 40.0), o, 640, 480)
    assert r.x0 == math.floor(300 - o.recheck_pad * 40) and r.x1 == math.ceil(340 + o.recheck_pad * 40)
    assert (r.min_w, r.max_w) == pytest.approx((o.recheck_sizes[0] * 40, o.recheck_sizes[1] * 40))
    assert r.area < 0.03 * 640 * 480  # 3 % of the frame
    edge = recheck_region((620.0, -10.0, 40.0, 40.0), o, 640, 480)
    assert edge.x1 == 640 and edge.y0 == 0


def test_recheck_takes_only_a_face_near_the_head_and_at_its_depth():
    o = HeadBoxOptions()
    head = (100.0, 100.0)
    cands = [(100 + 0.8 * 40, 100, 20, 25),  # too far: another face beside the head
             (104.0, 98.0, 20, 25),  # the head itself
             (101.0, 100.0, 20, 25)]  # nearer still, but 0.6 m behind: a second person
    assert pick_recheck(cands, head, 40.0, o) == 2
    assert pick_recheck(cands, head, 40.0, o, [1.5, 1.52, 2.1], 1.5) == 1
    assert pick_recheck(cands[:1], head, 40.0, o) is None


def _scene(rng, hand_z=None, hand_c=(160, 128)):
    bg = background(rng)
    img = bg.copy()
    fg = np.zeros(img.shape[:2], bool)
    depth = np.full(img.shape[:2], 3.0, np.float32)
    draw_blob(img, (160, 110), (18, 22), SKIN, rng, fg, depth, 1.5)
    draw_blob(img, (155, 104), (3, 2), (40, 40, 40), rng)  # an eye
    if hand_z is not None:  # a skin-coloured hand in front of the lower face
        draw_blob(img, hand_c, (14, 13), SKIN, rng, fg, depth, hand_z)
    return img, fg, depth


def test_adjust_moves_the_cloud_and_rescales_beyond_the_dead_band(rng):
    hist = HistogramOptions()
    img, fg, depth = _scene(rng)
    trk = HeadTracker(head_options(), hist, rng)
    bins = bin_image(img, hist, fg)
    assert trk.init(bins, (160.0, 110.0), (18.0, 22.0), depth)
    p0 = trk.state.particles.copy()
    trk.adjust((170.0, 110.0), (27.0, 33.0), 0.5, deadband=4.0)
    # half of what lies beyond the dead band: (10 - 4) / 2 = 3 px, every particle alike
    assert np.allclose(trk.state.particles[:, 0] - p0[:, 0], 3.0)
    assert np.allclose(trk.state.particles[:, 1], p0[:, 1])
    x, y, w, h = trk.box()
    assert w / 36.0 == pytest.approx(1.5 ** 0.5 * trk.state.estimate[2], rel=1e-6)
    trk.adjust((166.0, 110.0), (27.0, 33.0), 0.5, deadband=4.0)  # within the band: no shift
    assert trk.state.estimate[0] == pytest.approx(163.0)


@pytest.mark.parametrize("gate", [0.12, 0.0])
def test_a_hand_in_front_of_the_face_does_not_become_the_heads_depth(rng, gate):
    hist = HistogramOptions()
    trk = HeadTracker(head_options(occluder_gate_m=gate), hist, rng)
    img, fg, depth = _scene(rng)
    assert trk.init(bin_image(img, hist, fg), (160.0, 110.0), (18.0, 22.0), depth)
    assert trk.state.depth == pytest.approx(1.5)
    for i in range(25):  # a hand comes up in front of the face, then moves 0.3 m nearer
        z = 1.45 - 0.3 * min(i, 10) / 10.0
        img, fg, depth = _scene(rng, hand_z=z, hand_c=(160, 128 - min(i, 10)))
        s = trk.process(bin_image(img, hist, fg), depth)
    if gate > 0:
        assert s.depth == pytest.approx(1.5, abs=0.02)
        assert abs(s.estimate[1] - 110) < 6
    else:  # without the gate the hand takes the head's depth (the old behaviour)
        assert s.depth < 1.3


def test_box_depths_gate_leaves_out_only_what_is_in_front():
    depth = np.full((40, 40), 2.0, np.float32)
    depth[:, 20:] = 1.4  # an occluder on the right half
    c, h = np.array([[20.0, 20.0]]), np.array([[15.0, 15.0]])
    assert box_depths(depth, c, h, 5, 1.0, 0.3)[0] == pytest.approx(1.4)
    assert box_depths(depth, c, h, 5, 1.0, 0.3, ref=2.0, gate=0.12)[0] == pytest.approx(2.0)
    depth[:, 20:] = 2.8  # behind the target: it still counts (a box drifting onto the wall)
    assert box_depths(depth, c, h, 5, 1.0, 0.9, ref=2.0, gate=0.12)[0] == pytest.approx(2.8)


@pytest.mark.slow
def test_studio_signer_head_stays_on_the_head_with_hands_at_the_face():
    """Rendered studio scene ``sign`` (RGB-D): the hands sit beside and in front of the face
    for most of the run; the person turns to profile while walking in. Before the head box
    was kept honest the profile detection's box grew by 1.3 x 1.6 and a hand in front of the
    face took the head's depth: head 99 % but 10.8 px mean error; now within the issue's bars."""
    from tracker.commands.bench import render, track_frames
    from tracker.evaluation import evaluate

    cal, frames, gt, labels, fps = render("sign", "rgbd", 300)
    rep = evaluate(gt, [r.frame_json() for r in track_frames(cal, frames, "default")], fps=fps)
    head = rep.joints["head"]
    assert head.accuracy >= 0.98
    assert head.mean_px <= 3.5
    assert rep.worst_acquisition <= 30 and rep.phantom_heads == 0


def test_depth_support_counts_the_heads_depth_and_ignores_occluders():
    from tracker.head import depth_support

    depth = np.full((60, 60), 3.0, np.float32)  # the wall
    depth[10:50, 10:50] = 1.5  # the head
    c = np.array([[30.0, 30.0], [50.0, 30.0], [30.0, 30.0]])
    h = np.array([[10.0, 10.0], [10.0, 10.0], [10.0, 10.0]])
    s = depth_support(depth, c, h, 1.5, 0.15, 7, 1.0)
    assert s[0] == pytest.approx(1.0) and 0.3 < s[1] < 0.7
    depth[20:40, 20:40] = 1.1  # a hand in front of the face: no evidence either way
    assert depth_support(depth, c[:1], h[:1], 1.5, 0.15, 7, 1.0)[0] == pytest.approx(1.0)
    assert depth_support(np.full((60, 60), np.nan), c, h, 1.5, 0.15, 7, 1.0).tolist() == [1, 1, 1]


def _tracker(kind):
    from tracker.calib import Calibration
    from tracker.pipeline import Tracker, TrackerOptions

    cal = Calibration.from_fov(kind, 640, 480, 60.0, depth_scale=0.001 if kind == "rgbd" else None)
    return Tracker(cal, TrackerOptions(), seed=0)


def test_a_face_is_the_top_of_the_foreground_at_its_own_depth():
    """Stereo masks join the person to blobs of wall above the head: with depth only the
    foreground near the face's depth counts; a face-like pattern on the chest (the head above
    it at the same depth) is still refused."""
    from tracker.face import FaceDetection

    tr = _tracker("rgbd")  # working image 320x240
    fg = np.zeros((240, 320), bool)
    depth = np.full((240, 320), 3.0, np.float32)
    fg[60:240, 130:190] = True  # head and body
    depth[60:240, 130:190] = 1.5
    fg[0:62, 100:220] = True  # wall held by the mask, joined to the head's top
    face = FaceDetection(box=(280.0, 130.0, 40.0, 40.0))  # full-resolution px: (140, 65) work
    chest = FaceDetection(box=(280.0, 260.0, 40.0, 40.0))
    assert not tr._on_top(face, fg)  # the old rule: the region reaches far above
    assert tr._on_top(face, fg, depth)
    assert not tr._on_top(chest, fg, depth)
    # a face-like patch on an arm at the border, the body above it without usable depth
    # (stereo's left band): the plain rule refuses it and its own depth holds no person
    fg2 = np.zeros((240, 320), bool)
    depth2 = np.full((240, 320), 6.3, np.float32)
    fg2[40:240, 0:10] = True  # the body entering at the border, depth garbage
    fg2[130:150, 0:20] = True  # the arm
    depth2[130:150, 0:20] = 2.7
    arm = FaceDetection(box=(4.0, 262.0, 36.0, 36.0))
    tr._fg_components = None  # the components are cached per search (another mask now)
    assert not tr._on_top(arm, fg2) and not tr._on_top(arm, fg2, depth2)


@pytest.mark.slow
def test_studio_person_who_leaves_leaves_no_phantom_head_on_stereo():
    """Stereo ``leave``: the mask holds wall around the person; once they walk out, the head
    box that sat on the wall (its depth re-locked onto it) was reported for 64 empty frames."""
    from tracker.commands.bench import render, track_frames
    from tracker.evaluation import evaluate

    cal, frames, gt, labels, fps = render("leave", "stereo", 300)
    rep = evaluate(gt, [r.frame_json() for r in track_frames(cal, frames, "default")], fps=fps)
    assert rep.phantom_heads == 0
    assert rep.joints["head"].accuracy >= 0.98 and rep.worst_acquisition <= 30
