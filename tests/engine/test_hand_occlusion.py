"""A hand in front of the face, chin or neck (occlusion by depth against the zone's learned
surface) and the hand point at the palm's centre (synthetic ground truth)."""

import numpy as np
import pytest

from tracker.hands import HandFinder, HandFinderOptions, palm_centre
from tracker.histogram import colour_index
from tracker.skin import SkinModel

from ._blobs import SHIRT, SKIN, background, draw_blob
from ._clips import hand_photos_with_faces

FACE = (142.0, 38.0, 36.0, 44.0)  # x, y, w, h (working pixels)
FAR_HANDS = [(60.0, 200.0), (260.0, 200.0)]  # both hands tracked, far from the face


def _person(rng, z_face=1.5):
    """A face whose surface is not flat (the nose 2 cm nearer, the cheeks' edges 2 cm farther)
    and a neck 5 cm behind it, as a depth camera sees a head."""
    img = background(rng)
    fg = np.zeros(img.shape[:2], bool)
    depth = np.full(img.shape[:2], 3.0)
    draw_blob(img, (160, 150), (60, 90), SHIRT, rng, fg, depth, z_face + 0.08)  # body
    face = draw_blob(img, (160, 60), (18, 22), SKIN, rng, fg, depth, z_face)
    yy, xx = np.mgrid[0:img.shape[0], 0:img.shape[1]]
    r = np.hypot((xx - 160) / 18.0, (yy - 60) / 22.0)
    depth[face] = z_face - 0.02 + 0.04 * r[face]  # a rounded face: nose nearest
    draw_blob(img, (160, 92), (9, 12), SKIN, rng, fg, depth, z_face + 0.05)  # the neck
    return img, fg, depth


def _mask(finder, img, fg, depth, head_depth, hands):
    skin = SkinModel.from_face(img, FACE)
    return finder.skin_mask(skin.lut(5), colour_index(img, 5), fg, FACE, depth=depth,
                            head_depth=head_depth, hands=hands)


def _learned(rng, img, fg, depth, frames=15):
    f = HandFinder()
    for _ in range(frames):
        m = _mask(f, img, fg, depth, 1.5, FAR_HANDS)
    assert not m[30:110, 130:190].any()  # learning: the face and neck are no hand
    return f


def test_a_hand_touching_the_chin_is_kept_once_the_face_surface_is_learned(rng):
    img, fg, depth = _person(rng)
    f = _learned(rng, img, fg, depth)
    assert f.zone_known.mean() > 0.5 and f.face_z == pytest.approx(1.5)
    # the hand in front of the chin, touching it: 4 cm nearer than the face's plane, 2 cm
    # nearer than the nose (measured in the studio: hand 1.39-1.40 m, head 1.42 m)
    hand = draw_blob(img, (160, 82), (9, 10), SKIN, rng, fg, depth, 1.46)
    m = _mask(f, img, fg, depth, 1.5, [(160.0, 82.0), FAR_HANDS[1]])
    assert m[hand].mean() > 0.8
    # the face around it stays removed
    face_only = np.zeros_like(hand)
    face_only[40:64, 145:175] = True
    face_only &= ~hand
    assert m[face_only].mean() < 0.05
    # without the learned surface (the old rule: 5 cm nearer than the head) it was removed
    old = HandFinder(HandFinderOptions(face_template=False))
    assert _mask(old, img, fg, depth, 1.5, [(160.0, 82.0)])[hand].mean() < 0.2


def test_a_hand_over_the_neck_is_nearer_than_the_neck_not_than_the_face(rng):
    img, fg, depth = _person(rng)
    f = _learned(rng, img, fg, depth)
    # a hand over the neck at the face's own depth: 5 cm in front of the neck
    hand = draw_blob(img, (160, 96), (8, 8), SKIN, rng, fg, depth, 1.5)
    m = _mask(f, img, fg, depth, 1.5, [(160.0, 96.0), FAR_HANDS[1]])
    assert m[hand].mean() > 0.8


def test_a_hand_covering_the_face_is_kept_when_the_head_depth_follows_it(rng):
    # sign language: the hand covers the face 30 cm in front of it; the head tracker's depth
    # (the nearer part of its box) is pulled onto the hand
    img, fg, depth = _person(rng, z_face=1.8)
    f = HandFinder()
    for _ in range(15):
        _mask(f, img, fg, depth, 1.8, FAR_HANDS)
    hand = draw_blob(img, (158, 62), (10, 12), SKIN, rng, fg, depth, 1.5)
    m = _mask(f, img, fg, depth, 1.5, [(158.0, 62.0), FAR_HANDS[1]])
    assert m[hand].mean() > 0.8
    assert f.face_z == pytest.approx(1.8)  # the face's depth of the clear moment


def test_the_zone_is_not_learned_while_a_hand_is_near_it_or_untracked(rng):
    img, fg, depth = _person(rng)
    hand = draw_blob(img, (160, 82), (9, 10), SKIN, rng, fg, depth, 1.485)
    f = HandFinder()
    for hands in ([(160.0, 82.0), FAR_HANDS[1]], [FAR_HANDS[0]]):  # near; only one tracked
        _mask(f, img, fg, depth, 1.5, hands)
        assert not f.zone_known.any() and f.face_z is None
    # once both are away it learns (and a hand then held there is the face's surface: why a
    # hand near the zone stops the learning)
    _mask(f, img, fg, depth, 1.5, FAR_HANDS)
    assert f.zone_known.any()
    f.reset()
    assert f.zone_known is None and f.face_z is None


def _mitten(h=240, w=320, c=(150, 120), palm=(14, 16), fingers=12, wrist=(8, 14)):
    """A palm (rectangle) with four 2-px fingers above it and a wrist below it; returns the
    mask and the palm's true centre."""
    m = np.zeros((h, w), bool)
    cx, cy = c
    pw, ph = palm
    m[cy - ph // 2:cy + ph // 2, cx - pw // 2:cx + pw // 2] = True
    for k in range(4):
        x = cx - pw // 2 + 1 + k * (pw // 4)
        m[cy - ph // 2 - fingers:cy - ph // 2, x:x + 2] = True
    ww, wl = wrist
    m[cy + ph // 2:cy + ph // 2 + wl, cx - ww // 2:cx + ww // 2] = True
    return m, (cx - 0.5, cy - 0.5)


def test_palm_centre_is_the_palm_not_the_centroid_of_hand_and_fingers():
    m, truth = _mitten()
    ys, xs = np.nonzero(m)
    centroid = (xs.mean(), ys.mean())
    p = palm_centre(m, (150.0, 118.0), 12.0)
    assert p is not None
    err = np.hypot(p[0] - truth[0], p[1] - truth[1])
    assert err < 1.5
    assert err < 0.5 * np.hypot(centroid[0] - truth[0], centroid[1] - truth[1]) + 1e-9 or \
        np.hypot(centroid[0] - truth[0], centroid[1] - truth[1]) < 1.5
    # pointing down (fingers below) gives the same palm
    p2 = palm_centre(m[::-1].copy(), (150.0, 240 - 1 - 118.0), 12.0)
    assert abs(p2[0] - p[0]) < 1.0 and abs(p2[1] - (239 - p[1])) < 1.0


def test_palm_centre_takes_the_region_under_the_box_and_none_without_skin():
    m, truth = _mitten()
    other, _ = _mitten(c=(175, 120))  # another hand beside it, outside the box's core
    both = m | other
    p = palm_centre(both, (150.0, 120.0), 10.0)
    assert abs(p[0] - truth[0]) < 1.5
    assert palm_centre(np.zeros((240, 320), bool), (150.0, 120.0), 10.0) is None
    assert palm_centre(m, (10.0, 10.0), 5.0) is None  # the box holds no skin
    # skin over the whole box (a hand nearer than the box is big): no edge, so no thickest
    # point; the distance transform is FLT_MAX there and its sum overflowed to a NaN point
    with np.errstate(over="raise", invalid="raise"):
        assert palm_centre(np.ones((240, 320), bool), (150.0, 120.0), 10.0) is None
    with pytest.raises(ValueError):
        HandFinderOptions(palm_top=0.0)
    with pytest.raises(ValueError):
        HandFinderOptions(template_gap_m=0.0)


def test_the_reference_follows_a_person_walking_but_not_a_jump_onto_a_hand(rng):
    # a person walking towards the camera with a hand near the face (no learning): the face
    # must not become "in front of itself"
    img, fg, depth = _person(rng)
    f = _learned(rng, img, fg, depth)
    near = [(160.0, 100.0), FAR_HANDS[1]]
    for step in range(1, 11):  # 2 cm a frame nearer, 20 cm in all
        z = 1.5 - 0.02 * step
        _, fg2, d2 = _person(np.random.default_rng(1), z_face=z)
        m = _mask(f, img, fg2, d2, z, near)
        assert m[40:80, 145:175].mean() < 0.05, step
    assert f.face_z == pytest.approx(1.3)
    # a jump of the head's depth (its box reads a hand covering the face) is not followed
    _mask(f, img, fg2, d2, 1.1, near)
    assert f.face_z == pytest.approx(1.3)


def test_the_hand_of_a_bent_bare_arm_is_its_far_end_along_the_arm():
    # short sleeves, the hand brought up to the face with the elbow out to the side: the arm's
    # skin runs from the shoulder (200, 95) out to the elbow (258, 128) and back up to the hand
    # at (215, 66); the elbow is farther from the shoulder than the hand is
    import cv2

    from tracker.hands import arm_tip

    m = np.zeros((240, 320), np.uint8)
    cv2.line(m, (203, 100), (258, 128), 1, 9)
    cv2.line(m, (258, 128), (215, 66), 1, 9)
    ys, xs = np.nonzero(m)
    pts = np.stack([xs, ys], 1).astype(float)
    sh = {"left": (200.0, 95.0), "right": (120.0, 95.0)}
    hand = np.array([220.0, 73.0])  # half a hand length back from the fingertips
    tip = arm_tip(pts, tuple(pts.mean(0)), 20.0, 1.4, sh, geodesic=True)
    assert np.hypot(*(np.asarray(tip) - hand)) < 14
    # along the main axis the far end from the shoulder is the elbow: that was the hand point
    axis = arm_tip(pts, tuple(pts.mean(0)), 20.0, 1.4, sh, geodesic=False)
    assert np.hypot(*(np.asarray(axis) - hand)) > 40


def test_palm_centre_lies_deeper_in_real_hands_than_the_centroid(shared_data):
    # real photos of raised open hands (mediapipe's gesture test data, class "four"): the skin
    # model from the Haar face, the largest skin region off the face and neck; the palm point
    # must lie on the hand, farther from its edge than the skin's centroid (which fingers and
    # wrist pull off the palm)
    import cv2

    n_photos, photos = hand_photos_with_faces(shared_data)
    assert n_photos >= 8
    deeper = total = 0
    for img, (x, y, w, h) in photos:
        m = SkinModel.from_face(img, (x, y, w, h)).mask(img)
        m[max(0, y - h // 2):y + int(1.8 * h), max(0, x - w // 3):x + w + w // 3] = False
        m = cv2.morphologyEx(m.view(np.uint8), cv2.MORPH_OPEN, np.ones((3, 3), np.uint8))
        n, lab, st, cen = cv2.connectedComponentsWithStats(m)
        if n < 2:
            continue
        i = 1 + int(np.argmax(st[1:, cv2.CC_STAT_AREA]))
        region = lab == i
        c = (float(cen[i][0]), float(cen[i][1]))
        p_ = palm_centre(region, c, 0.45 * w)
        assert p_ is not None
        dist = cv2.distanceTransform(region.view(np.uint8), cv2.DIST_L2, 5)
        at = lambda q: dist[int(round(q[1])), int(round(q[0]))]  # noqa: E731
        assert region[int(round(p_[1])), int(round(p_[0]))]  # on the hand's skin
        total += 1
        deeper += at(p_) > at(c) + 0.5  # at least half a pixel deeper
    assert total >= 6
    assert deeper >= 0.7 * total


def test_the_palm_point_is_only_taken_near_the_trackers_estimate():
    # the thickest skin near a hand's box can be another blob (a skin-coloured cushion beside
    # a small hand): then the tracker's own estimate is kept
    m, truth = _mitten()
    f = HandFinder()
    f.last_mask = m
    p = f.palm((150.0, 118.0), 12.0)
    assert p is not None and np.hypot(p[0] - truth[0], p[1] - truth[1]) < 1.5
    assert f.palm((150.0, 128.0), 12.0) is None  # the palm lies 10 px (0.8 half) away
    assert HandFinder(HandFinderOptions(palm_point=False)).palm((150.0, 118.0), 12.0) is None
