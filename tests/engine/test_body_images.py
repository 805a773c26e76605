"""The 3D body model with image evidence: synthetic ground truth (a known skeleton rendered into
a depth image and a mask), then the real Kinect depth frames of Skeltrack (no joint
coordinates: plausibility)."""

import math

import numpy as np
import pytest

from tracker.body import (BodyImages, BodyModel, BodyOptions, PartObservation, arm_support,
                          elbow_circle)
from tracker.calib import Calibration

W, H = 640, 480


def _cal() -> Calibration:
    return Calibration.from_fov("rgbd", W, H, 60.0, depth_scale=0.001)


def _capsule(depth, cal, a, b, r, n=60):
    """Z-buffer the camera-facing surface of a capsule (axis a->b, radius r) into ``depth``."""
    vv, uu = np.mgrid[0:H, 0:W]
    for t in np.linspace(0.0, 1.0, n):
        p = a + t * (b - a)
        (u, v), = cal.project(p[None])
        rp = cal.fx * r / p[2]
        x0, x1 = int(max(u - rp - 1, 0)), int(min(u + rp + 2, W))
        y0, y1 = int(max(v - rp - 1, 0)), int(min(v + rp + 2, H))
        if x1 <= x0 or y1 <= y0:
            continue
        d2 = ((uu[y0:y1, x0:x1] - u) ** 2 + (vv[y0:y1, x0:x1] - v) ** 2) / (rp * rp)
        z = np.where(d2 <= 1.0, p[2] - r * np.sqrt(np.clip(1.0 - d2, 0.0, 1.0)), np.inf)
        depth[y0:y1, x0:x1] = np.minimum(depth[y0:y1, x0:x1], z)


def _scene(cal, joints, trunk_half=0.15, trunk_depth=0.11):
    """Depth (m, NaN = background) and mask of a head, a trunk slab and two arms."""
    depth = np.full((H, W), np.inf)
    hd = joints["head"]
    _capsule(depth, cal, hd - [0, 0.03, 0], hd + [0, 0.03, 0], 0.085)
    ls, rs, t = joints["left_shoulder"], joints["right_shoulder"], joints["torso"]
    # neck, and the trapezius sloping from the neck's base to each shoulder
    base = np.array([t[0], (ls[1] + rs[1]) / 2 - 0.02, (ls[2] + rs[2]) / 2])
    _capsule(depth, cal, base, hd + [0, 0.06, 0.01], 0.055)
    for s in (ls, rs):
        _capsule(depth, cal, base, s + [0, -0.01, 0], 0.055)
    # trunk: vertical columns, thickest at the midline, starting below the shoulders' line
    # (at the shoulders themselves the silhouette is the deltoids, the arms' tops)
    # (a human chest: about 0.30 m broad, 0.22 m deep)
    for x in np.linspace(-trunk_half + 0.02, trunk_half - 0.02, 15):
        r = min(trunk_depth, trunk_half - abs(x))
        a = np.array([t[0] + x, (ls[1] + rs[1]) / 2 + 0.06 + r, t[2]])
        b = np.array([t[0] + x, t[1] + 0.25, t[2]])
        _capsule(depth, cal, a, b, r, n=40)
    for side in ("left", "right"):
        s, e, h = joints[f"{side}_shoulder"], joints[f"{side}_elbow"], joints[f"{side}_hand"]
        _capsule(depth, cal, s, e, 0.045)
        _capsule(depth, cal, e, h, 0.03)  # forearm and hand: the hand point 3 cm behind its surface
    mask = np.isfinite(depth)
    return np.where(mask, depth, np.nan).astype(np.float32), mask


def _skeleton(opt: BodyOptions, elbows: dict, lean_back=0.08, k=1.0):
    """A person 1.8 m away with the model's reference proportions (times ``k``); elbows at
    the given angle (radians) around their bone-length circle, measured from the model's
    prior point; the trunk ``lean_back`` metres behind the head's plane."""
    Hs = opt.stature_m * k
    head = np.array([0.02, -0.25, 1.80])
    sh_y = head[1] + opt.shoulder_drop_h * Hs
    z_tr = head[2] + lean_back
    J = {"head": head,
         "torso": np.array([head[0], head[1] + opt.torso_drop_h * Hs, z_tr]),
         "left_shoulder": np.array([head[0] + opt.shoulder_half_h * Hs, sh_y, z_tr]),
         "right_shoulder": np.array([head[0] - opt.shoulder_half_h * Hs, sh_y, z_tr])}
    up, fo = opt.upper_arm_h * Hs, opt.forearm_h * Hs
    hands = {"left": J["left_shoulder"] + [0.05, 0.30, -0.22],
             "right": J["right_shoulder"] + [-0.02, 0.25, -0.28]}
    for side, sign in (("left", 1.0), ("right", -1.0)):
        pref = np.array([sign * opt.elbow_prior[0], opt.elbow_prior[1], opt.elbow_prior[2]])
        c, r, e1, e2, straight = elbow_circle(J[f"{side}_shoulder"], hands[side], up, fo, pref)
        assert straight is None
        a = elbows[side]
        J[f"{side}_elbow"] = c + r * (math.cos(a) * e1 + math.sin(a) * e2)
        J[f"{side}_hand"] = hands[side]
    return J, (up, fo)


def _observe(cal, J, opt, depth):
    """Observations as the trackers give them: uv and the surface depth of each part."""
    def part(name, behind, width=0.0):
        (u, v), = cal.project(J[name][None])
        z = float(depth[int(v), int(u)])
        assert abs(z - (J[name][2] - behind)) < 0.03  # the part is visible in the render
        return PartObservation((float(u), float(v)), J[name][2] - behind, 1.0, width)
    head = part("head", opt.head_behind_m, cal.fx * 0.15 / (J["head"][2] - opt.head_behind_m))
    return head, part("left_hand", opt.hand_behind_m), part("right_hand", opt.hand_behind_m)


def _run(opt, J, images, frames=1):
    cal = _cal()
    bm = BodyModel(cal, opt)
    depth, mask = images
    head, lh, rh = _observe(cal, J, opt, depth)
    out = None
    for _ in range(frames):
        out = bm.process(head, lh, rh, images=BodyImages(depth, mask, 1.0))
    return bm, {k: np.asarray(v[1]) for k, v in out.items() if v is not None}


@pytest.fixture(scope="module")
def bent_out():
    """Elbows far from the prior: the left one swung forwards-up (120 degrees round the
    circle), the right one backwards (-100 degrees)."""
    opt = replace_arm_learning(BodyOptions(), False)
    J, lengths = _skeleton(opt, {"left": 2.1, "right": -1.75})
    return opt, J, lengths, _scene(_cal(), J)


def replace_arm_learning(opt, on):
    from dataclasses import replace
    return replace(opt, arm_learning=on)


def test_torso_depth_comes_from_the_chest_not_the_head(bent_out):
    opt, J, _, images = bent_out
    _, out = _run(opt, J, images)
    # the trunk is 8 cm behind the head's plane: found from the chest's surface
    assert abs(out["torso"][2] - J["torso"][2]) < 0.02
    assert np.linalg.norm(out["torso"] - J["torso"]) < 0.03
    for s in ("left_shoulder", "right_shoulder"):
        assert np.linalg.norm(out[s] - J[s]) < 0.04, s
    # without the images the trunk stays in the head's plane: the error is the lean
    bm = BodyModel(_cal(), opt)
    head, lh, rh = _observe(_cal(), J, opt, images[0])
    blind = bm.process(head, lh, rh)
    assert abs(blind["torso"][1][2] - J["torso"][2]) > 0.06


def test_elbow_found_where_the_arm_is(bent_out):
    opt, J, (up, fo), images = bent_out
    _, out = _run(opt, J, images)
    for side in ("left", "right"):
        e = out[f"{side}_elbow"]
        assert np.linalg.norm(e - J[f"{side}_elbow"]) < 0.05, side
        # the bone lengths are kept exactly
        assert np.linalg.norm(e - out[f"{side}_shoulder"]) == pytest.approx(up, abs=1e-6)
        assert np.linalg.norm(e - out[f"{side}_hand"]) == pytest.approx(fo, abs=1e-6)
    # the prior alone (no images) is far off for these elbows: the images did the work
    bm = BodyModel(_cal(), opt)
    head, lh, rh = _observe(_cal(), J, opt, images[0])
    blind = bm.process(head, lh, rh)
    assert np.linalg.norm(np.asarray(blind["left_elbow"][1]) - J["left_elbow"]) > 0.12


def test_elbow_images_off_gives_the_prior(bent_out):
    from dataclasses import replace
    opt, J, _, images = bent_out
    _, with_img = _run(replace(opt, elbow_images=False), J, images)
    bm = BodyModel(_cal(), opt)
    head, lh, rh = _observe(_cal(), J, opt, images[0])
    pref = np.array([opt.elbow_prior[0], opt.elbow_prior[1], opt.elbow_prior[2]])
    c, r, e1, _, _ = elbow_circle(with_img["left_shoulder"], with_img["left_hand"],
                                  *bm.arm_lengths(), pref)
    np.testing.assert_allclose(with_img["left_elbow"], c + r * e1, atol=1e-9)


def test_prior_elbow_is_kept_when_the_image_agrees():
    opt = replace_arm_learning(BodyOptions(), False)
    J, _ = _skeleton(opt, {"left": 0.0, "right": 0.0})  # elbows at the prior's point
    _, out = _run(opt, J, _scene(_cal(), J))
    for side in ("left", "right"):
        assert np.linalg.norm(out[f"{side}_elbow"] - J[f"{side}_elbow"]) < 0.05


def test_arm_support_scores():
    pts = np.array([[0, 0, 2.0]] * 5)
    surface = np.array([1.955, 1.70, 2.30, np.nan, 1.955])
    fg = np.array([True, True, True, True, False])
    inside = np.ones(5, bool)
    s = arm_support(pts, surface, fg, inside, 0.045, 0.08)
    # on the surface / hidden by something nearer / the camera sees behind it / unknown
    # depth on the person / background
    np.testing.assert_allclose(s, [1.0, 0.5, 0.0, 0.5, 0.0])
    assert arm_support(pts[:1], surface[:1], fg[:1], np.zeros(1, bool), 0.045, 0.08)[0] == 0.5


def test_arm_lengths_learned_from_reaches_within_bounds():
    """The person's arms, 6 % longer than the reference, are learned from the reaches seen
    (hands all over the reachable sphere); wrong hand estimates far away (one frame in ten)
    do not stretch the arm beyond its bound."""
    opt = BodyOptions()
    cal = _cal()
    rng = np.random.default_rng(3)
    k_true = 1.06
    up, fo = opt.upper_arm_h * opt.stature_m * k_true, opt.forearm_h * opt.stature_m * k_true
    bm = BodyModel(cal, opt)
    z_face = 1.8
    head = PartObservation((320.0, 150.0), z_face, 1.0, cal.fx * 0.15 / z_face)
    hx = cal.backproject(np.array([[320.0, 150.0]]), z_face + opt.head_behind_m)[0]
    sh = hx + [opt.shoulder_half_h * opt.stature_m, opt.shoulder_drop_h * opt.stature_m, 0]
    for i in range(600):
        d = rng.normal(size=3)
        d[2] = -abs(d[2])  # in front of the body
        d /= np.linalg.norm(d)
        # reach: uniform in the arm's range, so the upper 20 % are the nearly straight arm
        reach = (up + fo) * rng.uniform(0.35, 1.0)
        if i % 10 == 0:
            reach = 1.6  # a wrong hand (on the wall behind, say): 1.6 m from the shoulder
            d = np.array([0.3, 0.0, -0.1]) / np.linalg.norm([0.3, 0.0, -0.1])
        hand = sh + d * reach
        (u, v), = cal.project(hand[None])
        bm.process(head, PartObservation((float(u), float(v)), hand[2] - opt.hand_behind_m, 1.0),
                   None)
    k = bm.size_factor()
    assert opt.arm_min_factor <= k <= opt.arm_max_growth
    lu, lf = bm.arm_lengths()
    assert lu / lf == pytest.approx(opt.upper_arm_h / opt.forearm_h)
    # the 90th percentile of reaches uniform over 0.35-1 of the arm is 0.935 of it: within 8 %
    assert abs((lu + lf) - (up + fo)) < 0.08 * (up + fo)
    assert (lu + lf) > opt.arm_min_factor * (opt.upper_arm_h + opt.forearm_h) * opt.stature_m


def test_mono_gets_no_image_evidence_and_lower_confidence(bent_out):
    opt, J, _, images = bent_out
    cal = Calibration.from_fov("mono", W, H, 60.0)
    bm = BodyModel(cal, opt)
    head, lh, rh = _observe(cal, J, opt, images[0])
    mono = PartObservation(head.uv, None, 1.0, head.width_px)
    out = bm.process(mono, PartObservation(lh.uv, None, 1.0), None,
                     images=BodyImages(None, images[1], 1.0))
    assert out["head"][2] <= opt.mono_confidence
    assert out["torso"][2] < 0.6 * opt.mono_confidence + 1e-9
    # the head's distance from its apparent size (the face box is 0.15 m; the model's
    # face_width_m is 0.155): within 5 %
    assert out["head"][1][2] == pytest.approx(J["head"][2], rel=0.05)


def test_observe_images_are_used_once(bent_out):
    opt, J, _, images = bent_out
    cal = _cal()
    bm = BodyModel(cal, opt)
    head, lh, rh = _observe(cal, J, opt, images[0])
    bm.observe(images[0], images[1], 1.0)
    a = bm.process(head, lh, rh)
    b = bm.process(head, lh, rh)  # no new images: the prior's trunk at the head's depth
    assert abs(a["torso"][1][2] - J["torso"][2]) < 0.02
    assert abs(b["torso"][1][2] - J["torso"][2]) > 0.06


def test_working_resolution_images(bent_out):
    """The pipeline's images are at half resolution (scale 0.5): same answers."""
    opt, J, _, (depth, mask) = bent_out
    cal = _cal()
    bm = BodyModel(cal, opt)
    head, lh, rh = _observe(cal, J, opt, depth)
    out = bm.process(head, lh, rh, images=BodyImages(
        np.ascontiguousarray(depth[::2, ::2]), np.ascontiguousarray(mask[::2, ::2]), 0.5))
    assert np.linalg.norm(np.asarray(out["torso"][1]) - J["torso"]) < 0.03
    for side in ("left", "right"):
        assert np.linalg.norm(np.asarray(out[f"{side}_elbow"][1]) - J[f"{side}_elbow"]) < 0.06


def test_bad_images_do_not_crash(bent_out):
    opt, J, _, (depth, mask) = bent_out
    cal = _cal()
    bm = BodyModel(cal, opt)
    head, lh, rh = _observe(cal, J, opt, depth)
    for imgs in (BodyImages(np.full_like(depth, np.nan), np.zeros_like(mask), 1.0),
                 BodyImages(None, None, 1.0), BodyImages(depth, None, 1.0),
                 BodyImages(None, mask, 1.0),
                 BodyImages(depth, mask[::2, ::2], 1.0),  # sizes disagree: not used
                 BodyImages(depth[:0], mask[:0], 1.0)):
        out = bm.process(head, lh, rh, images=imgs)
        assert all(out[j] is not None for j in out)
        assert all(np.all(np.isfinite(out[j][1])) for j in out)


def _turned_person(opt: BodyOptions, yaw_deg: float):
    """Joints and images of a person turned ``yaw_deg`` about the vertical through the shoulders'
    midpoint (the left shoulder away from the camera), arms hanging; the trunk's silhouette
    narrows with the turn."""
    J, _ = _skeleton(opt, {"left": 0.0, "right": 0.0}, lean_back=0.0)
    yaw = math.radians(yaw_deg)
    c, s_ = math.cos(yaw), math.sin(yaw)
    mid = (J["left_shoulder"] + J["right_shoulder"]) / 2
    for side, sign in (("left", 1.0), ("right", -1.0)):
        half = np.linalg.norm(J[f"{side}_shoulder"] - mid)
        new = mid + np.array([sign * half * c, 0.0, sign * half * s_])
        d = new - J[f"{side}_shoulder"]
        for part in ("shoulder", "elbow", "hand"):
            J[f"{side}_{part}"] = J[f"{side}_{part}"] + d
    return J, _scene(_cal(), J, trunk_half=0.15 * c + 0.06)


def test_turned_person_shoulders_from_the_silhouette():
    """A person turned 50 degrees: the shoulders' projected spread shrinks to cos(50) of the
    frontal one and their depths differ by 0.27 m; the silhouette and the surface find them."""
    from dataclasses import replace
    opt = replace_arm_learning(BodyOptions(), False)
    J, images = _turned_person(opt, 50.0)
    _, seen = _run(opt, J, images)
    _, blind = _run(replace(opt, shoulder_width_from_silhouette=False), J, images)
    for sh in ("left_shoulder", "right_shoulder"):
        assert abs(seen[sh][0] - J[sh][0]) < 0.04, sh
        assert abs(blind[sh][0] - J[sh][0]) > 0.05, sh  # the proportions alone: too wide
    # the near shoulder (the right, turned towards the camera) is the nearer one
    assert seen["right_shoulder"][2] < seen["left_shoulder"][2]


def test_wrong_hand_out_of_reach_elbow_from_the_image(bent_out):
    """The left hand's tracker sits on something 0.5 m beyond the real hand (out of the arm's
    reach): the elbow is found on the upper arm's sphere where the arm is seen, not dragged
    straight towards the wrong hand."""
    opt, J, (up, fo), images = bent_out
    cal = _cal()
    head, lh, rh = _observe(cal, J, opt, images[0])
    wrong = J["left_hand"] + np.array([0.55, 0.2, 0.0])
    (u, v), = cal.project(wrong[None])
    bad = PartObservation((float(u), float(v)), float(wrong[2] - opt.hand_behind_m), 1.0)
    out = BodyModel(cal, opt).process(head, bad, rh, images=BodyImages(*images, 1.0))
    e, s = np.asarray(out["left_elbow"][1]), np.asarray(out["left_shoulder"][1])
    assert np.linalg.norm(e - s) == pytest.approx(up, abs=1e-6)  # the upper arm kept
    assert np.linalg.norm(e - J["left_elbow"]) < 0.08
    straight = s + up * (np.asarray(out["left_hand"][1]) - s) / np.linalg.norm(
        np.asarray(out["left_hand"][1]) - s)
    assert np.linalg.norm(straight - J["left_elbow"]) > 0.15


def test_vertex_found_at_the_top_of_the_head(bent_out):
    """The (optional, off by default) head-top finder: the rendered head's top is 0.115 m
    above its centre; with a hand held above the head there is no top to find."""
    opt, J, _, (depth, mask) = bent_out
    cal = _cal()
    bm = BodyModel(cal, opt)
    head, _, _ = _observe(cal, J, opt, depth)
    top = bm._vertex_y(BodyImages(depth, mask, 1.0), head.uv, head.depth, J["head"][2])
    assert top == pytest.approx(J["head"][1] - 0.115, abs=0.01)
    d = depth.astype(float).copy()
    d[d != d] = np.inf
    _capsule(d, cal, J["head"] - [0, 0.1, 0.05], J["head"] - [0, 0.45, 0.05], 0.04)
    m = np.isfinite(d)
    raised = BodyImages(np.where(m, d, np.nan).astype(np.float32), m, 1.0)
    assert bm._vertex_y(raised, head.uv, head.depth, J["head"][2]) is None


def test_run_extent():
    from tracker.body import run_extent
    layer = np.array([[0, 1, 1, 1, 0, 1],
                      [1, 1, 1, 1, 1, 1],
                      [0, 0, 0, 1, 0, 0],
                      [1, 1, 0, 0, 1, 1]], bool)
    le, re = run_extent(layer, 2)
    # exclusive ends of the run through column 2; a row where column 2 is off: (2, 2)
    np.testing.assert_array_equal(le, [0, -1, 2, 2])
    np.testing.assert_array_equal(re, [4, 6, 2, 2])


def test_shoulder_line_option(bent_out):
    """The (optional, off by default) shoulder height from where the silhouette widens."""
    from dataclasses import replace
    opt, J, _, images = bent_out
    _, on = _run(replace(opt, shoulder_silhouette=True), J, images)
    for sh in ("left_shoulder", "right_shoulder"):
        assert abs(on[sh][1] - J[sh][1]) < 0.05, sh


def test_refused_hand_depth_goes_on_its_ray_at_the_forearm(bent_out):
    """The left hand is seen in the right place but its depth is the wall's, 1.2 m behind
    (beyond the arm's reach): the elbow comes from the image (the upper arm's sphere) and
    the hand goes where its ray meets the forearm's sphere round that elbow, near the real
    hand; both bones keep their lengths."""
    opt, J, (up, fo), images = bent_out
    cal = _cal()
    head, lh, rh = _observe(cal, J, opt, images[0])
    walled = PartObservation(lh.uv, lh.depth + 1.2, 1.0)
    out = BodyModel(cal, opt).process(head, walled, rh, images=BodyImages(*images, 1.0))
    e, s, h = (np.asarray(out[f"left_{k}"][1]) for k in ("elbow", "shoulder", "hand"))
    assert np.linalg.norm(e - s) == pytest.approx(up, abs=1e-6)
    assert np.linalg.norm(e - h) == pytest.approx(fo, abs=1e-6)
    assert np.linalg.norm(e - J["left_elbow"]) < 0.08
    assert np.linalg.norm(h - J["left_hand"]) < 0.08
    assert out["left_hand"][2] < 1.0  # a guessed depth: a lower confidence
    (u, v), = cal.project(h[None])
    assert np.hypot(u - lh.uv[0], v - lh.uv[1]) < 1e-6  # on the hand's own ray

