"""Where a hand of this person can be, in 3D: within arm's reach of a shoulder, and an arm in
front of skin-coloured clothing is no clothing (synthetic ground truth)."""

import numpy as np
import pytest

from tracker.hands import HandFinder, HandFinderOptions, beyond_reach
from tracker.histogram import colour_index
from tracker.skin import SkinModel

from ._blobs import SKIN, background, draw_blob

FACE = (142.0, 38.0, 36.0, 44.0)  # x, y, w, h (working pixels)
SH = {"left": (190.0, 100.0), "right": (130.0, 100.0)}
CAM = (150.0, 160.0, 120.0)  # focal length, cx, cy (working pixels)
BEIGE = (105, 138, 196)  # a shirt of the skin's colours (BGR), a shade off the face's


def test_beyond_reach_is_the_3d_distance_from_the_nearer_shoulder():
    f, cx, cy = CAM
    z = 2.0
    m = np.zeros((240, 320), bool)
    depth = np.full(m.shape, z)
    # points straight below the right shoulder, at its depth: 3D distance = dv * z / f
    su, sv = SH["right"]
    for metres in (0.3, 0.7, 0.9, 1.2):
        m[int(round(sv + metres * f / z)), int(su)] = True
    out = beyond_reach(m, depth, z, SH, CAM, 0.8)
    rows = {0.3: False, 0.7: False, 0.9: True, 1.2: True}
    for metres, far in rows.items():
        assert out[int(round(sv + metres * f / z)), int(su)] == far, metres
    # in front of the shoulder, along the ray: 0.5 m nearer is within reach, 1 m is not
    p = np.zeros_like(m)
    p[int(sv), int(su)] = True
    for dz, far in ((0.5, False), (1.0, True)):
        d = np.full(m.shape, z - dz)
        assert beyond_reach(p, d, z, SH, CAM, 0.8)[int(sv), int(su)] == far
    # a pixel without depth is kept: its region's depth share judges it
    assert not beyond_reach(m, np.full(m.shape, np.nan), z, SH, CAM, 0.8).any()


def _scene(rng, z_head=1.5):
    img = background(rng)
    fg = np.zeros(img.shape[:2], bool)
    depth = np.full(img.shape[:2], 3.0)
    draw_blob(img, (160, 60), (18, 22), SKIN, rng, fg, depth, z_head)  # face
    return img, fg, depth


def test_skin_out_of_arms_reach_is_no_hand_of_this_person(rng):
    img, fg, depth = _scene(rng)
    # the person's hand 0.45 m below the left shoulder, a speck of skin colour by the feet
    # (1.3 m below, at the body's depth) and a second person's hand beside (1.1 m to the side)
    f = CAM[0]
    hand = draw_blob(img, (190, 100 + 0.45 * f / 1.5), (8, 10), SKIN, rng, fg, depth, 1.45)
    feet = draw_blob(img, (150, 100 + 1.3 * f / 1.5), (8, 6), SKIN, rng, fg, depth, 1.55)
    other = draw_blob(img, (190 + 1.1 * f / 1.5, 120), (8, 10), SKIN, rng, fg, depth, 1.5)
    skin = SkinModel.from_face(img, FACE)

    def mask(options=HandFinderOptions(reach_m=0.8)):
        return HandFinder(options).skin_mask(skin.lut(5), colour_index(img, 5), fg, FACE,
                                             depth=depth, head_depth=1.5, shoulders=SH,
                                             camera=CAM)

    m = mask()
    assert m[hand].mean() > 0.8
    assert m[feet].mean() < 0.05 and m[other].mean() < 0.05
    m = mask(HandFinderOptions())  # off (the default): they come back
    assert m[feet].mean() > 0.8 and m[other].mean() > 0.8


@pytest.mark.parametrize("z_arm_front", [0.15, 0.3])
def test_a_bare_arm_in_front_of_a_skin_coloured_shirt_is_kept(rng, z_arm_front):
    z_head, z_body = 1.5, 1.58
    img, fg, depth = _scene(rng, z_head)
    body = draw_blob(img, (160, 160), (60, 70), BEIGE, rng, fg, depth, z_body)
    draw_blob(img, (160, 60), (18, 22), SKIN, rng, fg, depth, z_head)  # the face on top
    arm = draw_blob(img, (145, 165), (7, 22), BEIGE, rng, fg, depth, z_body - z_arm_front)
    shirt = body & ~arm
    skin = SkinModel.from_face(img, FACE)
    lut, index = skin.lut(5), colour_index(img, 5)
    # the shirt's colours pass the face's skin model: only the clothing rule removes them
    assert lut[index][shirt].mean() > 0.5

    # (the clothing colour rule anywhere: torso_clothes off; the torso rule, by default on
    # a chest of the skin's colours like this one: tests/engine/test_clothes.py)
    def mask(options=HandFinderOptions(clothes_front_m=0.08, torso_clothes=False)):
        return HandFinder(options).skin_mask(lut, index, fg, FACE, depth=depth,
                                             head_depth=z_head)

    m = mask()
    assert m[shirt].mean() < 0.25  # the clothing is dropped (most of it)...
    assert m[arm].mean() > 0.6  # ...the arm in front of it kept
    m = mask(HandFinderOptions(torso_clothes=False))  # colour alone: the arm goes too
    assert m[arm].mean() < 0.2
    m = mask(HandFinderOptions(torso_clothes=True))  # the torso's surface: the arm stays
    assert m[arm].mean() > 0.6
    # without depth the arm is the shirt's colour and cannot be told from it
    m = HandFinder().skin_mask(lut, index, fg, FACE)
    assert m[arm].mean() < 0.2


def test_reach_and_clothes_options_are_validated():
    with pytest.raises(ValueError):
        HandFinderOptions(reach_m=-0.1)
    with pytest.raises(ValueError):
        HandFinderOptions(clothes_front_m=-0.01)


def test_without_depth_a_hand_at_the_chin_sticks_out_of_the_learned_face_and_neck(rng):
    from ._blobs import SHIRT

    img = background(rng)
    fg = np.zeros(img.shape[:2], bool)
    draw_blob(img, (160, 150), (60, 90), SHIRT, rng, fg)  # body
    face = draw_blob(img, (160, 60), (18, 22), SKIN, rng, fg)
    neck = draw_blob(img, (160, 92), (7, 12), SKIN, rng, fg)
    skin = SkinModel.from_face(img, FACE)
    lut = skin.lut(5)
    away = [(60.0, 200.0), (260.0, 200.0)]  # both hands tracked far from the face

    def run(options=None, frames=3):
        f = HandFinder(options)
        for _ in range(frames):  # the zone is clear: its skin shares are learned
            f.skin_mask(lut, colour_index(img, 5), fg, FACE, hands=away)
        return f

    learned = {o: run(HandFinderOptions(skin_template=o)) for o in (True, False)}
    # a hand raised to the chin, wider than the neck (one hand now tracked near the face)
    hand = draw_blob(img, (160, 96), (15, 13), SKIN, rng, fg)
    near = [(160.0, 96.0), (260.0, 200.0)]
    index = colour_index(img, 5)
    m = learned[True].skin_mask(lut, index, fg, FACE, hands=near)
    outside = hand & ~neck & ~face
    assert m[outside].mean() > 0.5  # the hand's sides beside the neck stay...
    assert not m[neck & ~hand].any() and m[face & ~hand].mean() < 0.02  # ...face, neck go
    # the old rule (the whole zone removed without depth) loses the hand
    m = learned[False].skin_mask(lut, index, fg, FACE, hands=near)
    assert m[outside].mean() < 0.05
    # nothing learned yet (the hands never left the face): the zone is removed as before
    f = HandFinder()
    m = f.skin_mask(lut, index, fg, FACE, hands=near)
    assert m[outside].mean() < 0.05
    with pytest.raises(ValueError):
        HandFinderOptions(skin_template_max=1.5)


class _FakeHand:
    def __init__(self, x, y, half=8.0):
        self.state = type("S", (), {"estimate": np.array([x, y, 1, 1, 0, 0]), "depth": None})()
        self._b = (x - half, y - half, 2 * half, 2 * half)

    def box(self):
        return self._b


def test_without_depth_a_hand_box_on_skin_sticking_out_of_the_face_is_not_merged(rng):
    from tracker.calib import Calibration
    from tracker.histogram import HistogramOptions, bin_image
    from tracker.pipeline import Tracker

    tr = Tracker(Calibration.from_fov("mono", 320, 240, 60.0))
    img = background(rng)
    draw_blob(img, (160, 60), (18, 22), SKIN, rng)
    bins = bin_image(img, HistogramOptions(), None, colour_index(img, 5))
    assert tr.head.init(bins, (160.0, 60.0), (20.0, 24.0))
    hb = (142.0, 38.0, 36.0, 44.0)
    hand = _FakeHand(160.0, 96.0)  # at the chin: within the face zone
    mask = np.zeros((240, 320), bool)
    tr.finder.last_mask = mask
    assert tr._on_face(hand, hb, None) == "merged"  # nothing learned, no skin: the face
    tr.finder.zone_skin = np.zeros((12, 8))  # the zone's skin was learned...
    assert tr._on_face(hand, hb, None) == "merged"  # ...but the box holds no skin
    mask[90:102, 150:158] = True  # skin sticking out of the face's shape in the box
    assert tr._on_face(hand, hb, None) == "front"
    far = _FakeHand(260.0, 200.0)
    assert tr._on_face(far, hb, None) == ""  # away from the face
