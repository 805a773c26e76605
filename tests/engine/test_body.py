import numpy as np
import pytest

from tracker.body import BodyModel, BodyOptions, PartObservation, elbow_position
from tracker.calib import Calibration


@pytest.mark.parametrize("hand", [(0.35, 0.3, 1.5), (0.1, 0.1, 1.3), (0.2, -0.2, 1.45),
                                  (0.3, 0.05, 1.6)])
def test_elbow_keeps_bone_lengths(hand):
    sh = np.array([0.2, 0.0, 1.5])
    h = np.array(hand)
    up, fo = 0.3, 0.27
    e = elbow_position(sh, h, up, fo, np.array([0.4, 1.0, 0.3]))
    assert np.linalg.norm(e - sh) == pytest.approx(up, abs=1e-9)
    assert np.linalg.norm(e - h) == pytest.approx(fo, abs=1e-9)


def test_elbow_prefers_down_and_out():
    sh = np.array([0.2, 0.0, 1.5])
    h = np.array([0.2, 0.0, 1.1])  # hand straight in front of the shoulder
    e = elbow_position(sh, h, 0.3, 0.27, np.array([0.4, 1.0, 0.3]))
    assert e[1] > 0.1 and e[0] > 0.2  # below (y down) and outside (left arm: +x)


def test_elbow_out_of_reach_is_straight():
    sh = np.zeros(3)
    h = np.array([1.0, 0, 0])
    e = elbow_position(sh, h, 0.3, 0.27, np.array([0, 1.0, 0]))
    np.testing.assert_allclose(e, [0.3, 0, 0])


def test_body_model_backprojects_head_behind_face():
    cal = Calibration.from_fov("rgbd", 640, 480, 60.0, depth_scale=0.001)
    bm = BodyModel(cal, BodyOptions())
    head = PartObservation((320.0, 200.0), 1.5, 0.9, width_px=cal.fx * 0.155 / 1.5)
    lh = PartObservation((420.0, 330.0), 1.3, 0.8)
    out = bm.process(head, lh, None)
    hx = np.array(out["head"][1])
    assert hx[2] == pytest.approx(1.59)
    assert out["left_hand"][1][2] == pytest.approx(1.33)
    assert out["right_hand"] is None and out["right_elbow"] is None
    ls, rs = np.array(out["left_shoulder"][1]), np.array(out["right_shoulder"][1])
    assert ls[0] > hx[0] > rs[0]  # person's left shoulder on the image's right
    el = np.array(out["left_elbow"][1])
    up, fo = bm.arm_lengths()
    assert np.linalg.norm(el - ls) == pytest.approx(up, abs=1e-6)


def test_body_model_mono_depth_from_face_size():
    cal = Calibration.from_fov("mono", 640, 480, 60.0)
    bm = BodyModel(cal, BodyOptions())
    w = cal.fx * 0.155 / 2.0  # a face 2 m away
    out = bm.process(PartObservation((320.0, 240.0), None, 1.0, width_px=w), None, None)
    assert out["head"][1][2] == pytest.approx(2.09)
    assert out["head"][2] <= BodyOptions().mono_confidence


def test_paper_model_is_the_face_size_one():
    """BodyOptions.paper(): the paper's proportions in face widths at the head's depth."""
    cal = Calibration.from_fov("rgbd", 640, 480, 60.0, depth_scale=0.001)
    o = BodyOptions.paper()
    bm = BodyModel(cal, o)
    z = 1.5
    w = cal.fx * 0.12 / z  # a 12 cm face box
    out = bm.process(PartObservation((320.0, 200.0), z, 1.0, width_px=w),
                     PartObservation((420.0, 330.0), 1.3, 0.8), None)
    hx, t = np.array(out["head"][1]), np.array(out["torso"][1])
    ls = np.array(out["left_shoulder"][1])
    assert t[1] - hx[1] == pytest.approx(o.torso_drop * 0.12, rel=1e-6)
    assert ls[1] - hx[1] == pytest.approx(o.shoulder_drop * 0.12, rel=1e-6)
    assert ls[0] - hx[0] == pytest.approx(o.shoulder_half_width * 0.12, rel=1e-6)
    assert t[2] == pytest.approx(hx[2]) and ls[2] == pytest.approx(hx[2])
    assert bm.arm_lengths() == pytest.approx((2.2 * 0.12, 1.9 * 0.12))
    # the default model: metric proportions, independent of the face box's size
    d = BodyModel(cal).process(PartObservation((320.0, 200.0), z, 1.0, width_px=w), None, None)
    dd = BodyModel(cal).process(PartObservation((320.0, 200.0), z, 1.0, width_px=2 * w),
                                None, None)
    np.testing.assert_allclose(d["torso"][1], dd["torso"][1])


@pytest.mark.parametrize("bad", [dict(arm_quantile=0.0), dict(arm_max_growth=0.9),
                                 dict(arm_min_factor=1.2), dict(chest_quantile=1.5),
                                 dict(elbow_prior_weight=0.7, elbow_smooth_weight=0.5),
                                 dict(out_of_reach=-1.0), dict(stature_m=0.0),
                                 dict(trunk_half_h_h=0.0), dict(trunk_front_m=-0.1),
                                 dict(silhouette_gap_m=-0.01), dict(frontal_width=0.0),
                                 dict(hand_reach_clamp=-1.0), dict(hand_reach_confidence=0.0)])
def test_options_validated(bad):
    with pytest.raises(ValueError):
        BodyOptions(**bad)
