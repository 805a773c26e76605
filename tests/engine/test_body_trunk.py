"""The trunk and the hands' 3D from the images (session 4): a turned person's shoulders on the
trunk's silhouette (not under the face the head tracker follows), with and without a
foreground mask; the chest's depth when hands are held in front of it; a hand's depth that is
the wall's; the elbows from the true 2D hands on stereo-like noisy depth. Synthetic scenes with
known joints (tests/engine/test_body_images.py's renderer)."""

from dataclasses import replace

import numpy as np
import pytest

from tracker.body import BodyImages, BodyModel, BodyOptions, PartObservation
from tracker.calib import Calibration

from .test_body_images import (W, H, _cal, _capsule, _observe, _run, _scene, _skeleton,
                               _turned_person)

OPT = replace(BodyOptions(), arm_learning=False)


def _turned(yaw_deg: float, face_forward_m: float):
    """A person turned ``yaw_deg`` (the left shoulder away from the camera), the head's
    tracked point ``face_forward_m`` towards the image side the person faces (in profile the
    tracker follows the face, the front of the head, not the head over the trunk)."""
    J, images = _turned_person(OPT, yaw_deg)
    J["head"] = J["head"] + np.array([-face_forward_m, 0.0, 0.0])  # faces the image's left
    return J, images


def _hands(cal, J, opt, depth):
    out = []
    for name in ("left_hand", "right_hand"):
        (u, v), = cal.project(J[name][None])
        assert abs(depth[int(v), int(u)] - (J[name][2] - opt.hand_behind_m)) < 0.03
        out.append(PartObservation((float(u), float(v)), J[name][2] - opt.hand_behind_m, 1.0))
    return out


def _run_seen(opt, J, images):
    """The model on the scene with the head observed at its (face) point, at the depth the
    render shows there."""
    cal = _cal()
    depth, mask = images
    lh, rh = _hands(cal, J, opt, depth)
    (u, v), = cal.project(J["head"][None])
    zf = float(depth[int(v), int(u)])
    head = PartObservation((float(u), float(v)), zf, 1.0, cal.fx * 0.15 / zf)
    out = BodyModel(cal, opt).process(head, lh, rh, images=BodyImages(depth, mask, 1.0))
    return {k: np.asarray(v[1]) for k, v in out.items() if v is not None}


def _on_mask(cal, mask, p):
    (u, v), = cal.project(np.asarray(p)[None])
    u, v = int(round(u)), int(round(v))
    return 0 <= u < W and 0 <= v < H and bool(mask[v, u])


@pytest.mark.parametrize("yaw, tol", [(70.0, 0.02), (75.0, 0.02), (80.0, 0.025)])
def test_turned_person_shoulders_on_the_trunk_not_under_the_face(yaw, tol):
    """Nearly in profile with the face 7 cm ahead of the head's centre: the shoulders centred
    on the silhouette lie on it and their midpoint within 2 cm of the trunk's (2.5 at 80 degrees); centred on the
    face's column (session 3) the midpoint is the face's, and past 70 degrees a shoulder falls
    off the person."""
    cal = _cal()
    J, images = _turned(yaw, 0.07)
    depth, mask = images
    seen = _run_seen(OPT, J, images)
    face = _run_seen(replace(OPT, shoulder_midline=False, torso_on_midline=False), J, images)
    true_mid = (J["left_shoulder"][0] + J["right_shoulder"][0]) / 2
    err = abs((seen["left_shoulder"][0] + seen["right_shoulder"][0]) / 2 - true_mid)
    assert err < tol  # measured 1.2, 0.9, 2.1 cm (80 degrees: the side view's width floor)
    for s in ("left_shoulder", "right_shoulder"):
        assert _on_mask(cal, mask, seen[s]), s
    if yaw > 72:
        assert not all(_on_mask(cal, mask, face[s])
                       for s in ("left_shoulder", "right_shoulder"))
    assert abs((face["left_shoulder"][0] + face["right_shoulder"][0]) / 2 - true_mid) > err + 0.01
    # the torso point on the trunk's midline too
    assert abs(seen["torso"][0] - J["torso"][0]) < 0.03


def test_shoulders_from_the_depth_layer_before_the_foreground_is_learned():
    """The person is there from the first frame (no foreground mask yet): the depth layer
    around the chest's surface is the silhouette, and gives the shoulders as the mask does."""
    cal = _cal()
    J, (depth, mask) = _turned(70.0, 0.07)
    with_mask = _run_seen(OPT, J, (depth, mask))
    bm = BodyModel(cal, OPT)
    lh, rh = _hands(cal, J, OPT, depth)
    (u, v), = cal.project(J["head"][None])
    head = PartObservation((float(u), float(v)), float(depth[int(v), int(u)]), 1.0)
    # the background is a wall 1.5 m behind (depth everywhere, no mask)
    wall = np.where(np.isfinite(depth), depth, J["torso"][2] + 1.5).astype(np.float32)
    out = bm.process(head, lh, rh, images=BodyImages(wall, None, 1.0))
    for s in ("left_shoulder", "right_shoulder", "torso"):
        assert np.linalg.norm(np.asarray(out[s][1]) - with_mask[s]) < 0.01, s
        assert _on_mask(cal, mask, out[s][1]), s


def _hands_at_the_chest():
    """Both hands held together in front of the chest (signing): the hands and fingers cover
    the chest's middle (0.2 x 0.14 m) 20 cm in front of its surface, the forearms run to
    them from the elbows."""
    J, _ = _skeleton(OPT, {"left": 0.0, "right": 0.0}, lean_back=0.08)
    t = J["torso"]
    J["left_hand"] = t + np.array([0.03, -0.02, -0.24])
    J["right_hand"] = t + np.array([-0.03, 0.0, -0.24])
    for side, sign in (("left", 1.0), ("right", -1.0)):
        s = J[f"{side}_shoulder"]
        J[f"{side}_elbow"] = s + np.array([sign * 0.03, 0.27, -0.14])
    cal = _cal()
    depth, mask = _scene(cal, J)
    d = np.where(mask, depth, np.inf)
    for dy in (-0.04, 0.0, 0.04):  # the hands' palms and fingers over the chest's middle
        _capsule(d, cal, t + [-0.07, dy, -0.22], t + [0.07, dy, -0.22], 0.03)
    mask = np.isfinite(d)
    return J, (np.where(mask, d, np.nan).astype(np.float32), mask)


def test_hands_in_front_of_the_chest_do_not_set_its_depth():
    J, images = _hands_at_the_chest()
    _, out = _run(OPT, J, images)
    assert abs(out["torso"][2] - J["torso"][2]) < 0.03
    for s in ("left_shoulder", "right_shoulder"):
        assert np.linalg.norm(out[s] - J[s]) < 0.05, s
    # the chest box alone (session 3): its median is the hands', 20 cm in front
    small = replace(OPT, trunk_half_w_h=OPT.chest_half_w_h, trunk_half_h_h=OPT.chest_half_h_h)
    _, old = _run(small, J, images)
    assert J["torso"][2] - old["torso"][2] > 0.12


def test_a_hand_at_the_walls_depth_is_put_within_the_arms_reach():
    """The hand's 2D point is right but its depth is the wall's, 1 m behind it (a depth hole
    on the hand, its box on the wall): the hand goes on its ray within the arm's reach, not to
    the wall; the elbow is found from the image on the upper arm's sphere."""
    cal = _cal()
    J, _ = _skeleton(OPT, {"left": 0.5, "right": 0.0})
    depth, mask = _scene(cal, J)
    head, lh, rh = _observe(cal, J, OPT, depth)
    wall = PartObservation(lh.uv, lh.depth + 1.0, lh.confidence)
    bm = BodyModel(cal, OPT)
    out = bm.process(head, wall, rh, images=BodyImages(depth, mask, 1.0))
    up, fo = bm.arm_lengths()
    hand, sh = np.asarray(out["left_hand"][1]), np.asarray(out["left_shoulder"][1])
    assert np.linalg.norm(hand - sh) <= OPT.hand_reach_clamp * (up + fo) + 1e-6
    assert hand[2] < lh.depth + 0.5  # nowhere near the wall
    assert np.linalg.norm(hand - J["left_hand"]) < 0.35
    ray = cal.project(hand[None])[0]
    assert np.allclose(ray, lh.uv, atol=1e-6)  # on the hand's own ray
    assert out["left_hand"][2] < lh.confidence  # and trusted less
    # the hand's place is a guess: the elbow is sought on the upper arm's sphere from the
    # image (as for a hand out of reach), here where the rendered arm is
    el = np.asarray(out["left_elbow"][1])
    assert np.linalg.norm(el - sh) == pytest.approx(up, abs=1e-6)
    assert np.linalg.norm(el - J["left_elbow"]) < 0.08
    # switched off: the hand is put at the wall
    off = BodyModel(cal, replace(OPT, hand_reach_clamp=0.0)).process(
        head, wall, rh, images=BodyImages(depth, mask, 1.0))
    assert off["left_hand"][1][2] > lh.depth + 0.9


def test_a_hand_whose_ray_misses_the_reach_is_left_as_measured():
    """A tracked point far off the arm (its ray never comes within reach of the shoulder) is a
    wrong hand, not a wrong depth: it keeps its measured depth (the elbow logic handles it)."""
    cal = _cal()
    J, _ = _skeleton(OPT, {"left": 0.5, "right": 0.0})
    depth, mask = _scene(cal, J)
    head, lh, rh = _observe(cal, J, OPT, depth)
    far = PartObservation((W - 5.0, 30.0), lh.depth + 1.0, 1.0)  # the image's top corner
    out = BodyModel(cal, OPT).process(head, far, rh, images=BodyImages(depth, mask, 1.0))
    assert out["left_hand"][1][2] == pytest.approx(far.depth + OPT.hand_behind_m)
    assert out["left_hand"][2] == pytest.approx(1.0)


@pytest.mark.parametrize("seed", [0, 1])
def test_true_2d_elbows_within_the_bar_on_stereo_like_depth(seed):
    """Stereo-like depth (1.5 cm noise, 3 % speckles, 15 % holes, the silhouette fattened by
    3 px with the wall's depth) and the true 2D head and hands with the depth the stereo
    image gives there: over 20 frames of new noise, the elbows' median error is within the
    issue's 10 cm bar (measured 2-4 cm), the hands' within 4 cm, and both bone lengths are
    kept."""
    import cv2

    rng = np.random.default_rng(seed)
    cal = Calibration.from_fov("stereo", W, H, 60.0)
    opt = OPT
    J, (up, fo) = _skeleton(opt, {"left": 0.9, "right": -0.6})
    depth0, mask0 = _scene(_cal(), J)
    fat = cv2.dilate(mask0.astype(np.uint8), np.ones((7, 7), np.uint8)).astype(bool)
    wall = J["torso"][2] + 1.2
    bm = BodyModel(cal, opt)
    err = {k: [] for k in ("left_elbow", "right_elbow", "left_hand", "right_hand")}
    for _ in range(20):
        d = np.where(mask0, depth0, wall) + rng.normal(0.0, 0.015, depth0.shape)
        sp = rng.random(d.shape) < 0.03
        d[sp] = rng.uniform(0.5, 3.0, sp.sum())
        d[rng.random(d.shape) < 0.15] = np.nan
        d = d.astype(np.float32)

        def obs(name, behind):
            (u, v), = cal.project(J[name][None])
            win = d[int(v) - 2:int(v) + 3, int(u) - 2:int(u) + 3]
            return PartObservation((float(u), float(v)), float(np.nanmedian(win)), 1.0,
                                   cal.fx * 0.15 / (J[name][2] - behind))
        head = obs("head", opt.head_behind_m)
        out = bm.process(head, obs("left_hand", opt.hand_behind_m),
                         obs("right_hand", opt.hand_behind_m), images=BodyImages(d, fat, 1.0))
        for k in err:
            err[k].append(np.linalg.norm(np.asarray(out[k][1]) - J[k]))
        for side in ("left", "right"):
            s, e, h = (np.asarray(out[f"{side}_{p}"][1]) for p in ("shoulder", "elbow", "hand"))
            if np.linalg.norm(h - s) < up + fo:
                assert np.linalg.norm(e - s) == pytest.approx(up, abs=1e-6)
                assert np.linalg.norm(e - h) == pytest.approx(fo, abs=1e-6)
    med = {k: float(np.median(v)) for k, v in err.items()}
    assert med["left_elbow"] < 0.10 and med["right_elbow"] < 0.10, med
    assert med["left_hand"] < 0.04 and med["right_hand"] < 0.04, med
