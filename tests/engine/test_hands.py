import cv2
import numpy as np

from tracker.hands import HandFinder, HandTracker, assign_candidates, hand_options
from tracker.head import head_options
from tracker.histogram import HistogramOptions, bin_image, colour_index
from tracker.skin import SkinModel

from ._blobs import SHIRT, SKIN, background, draw_blob, trajectory


def _scene(rng, hands, forearm=None):
    img = background(rng)
    fg = np.zeros(img.shape[:2], bool)
    draw_blob(img, (160, 110), (60, 90), SHIRT, rng, fg)  # body (not skin)
    draw_blob(img, (160, 60), (18, 22), SKIN, rng, fg)  # face
    if forearm is not None:  # a bare forearm: a skin capsule from the elbow to the hand
        a, b = forearm
        m = np.zeros(fg.shape, np.uint8)
        cv2.line(m, tuple(map(int, a)), tuple(map(int, b)), 1, 9)
        img[m > 0] = SKIN
        fg |= m > 0
    for c in hands:
        draw_blob(img, c, (9, 11), SKIN, rng, fg)
    return img, fg


def test_finder_finds_and_names_two_hands(rng):
    img, fg = _scene(rng, [(110, 170), (215, 160)])
    skin = SkinModel.from_face(img, (142, 38, 36, 44))
    hb = (142.0, 38.0, 36.0, 44.0)
    f = HandFinder()
    m = f.skin_mask(skin.lut(5), colour_index(img, 5), fg, hb)
    cands = f.process(m, 9.0, {"left": (200, 95), "right": (120, 95)}, rng)
    assert len(cands) == 2
    got = assign_candidates([c.centre for c in cands], 160.0, ["left_hand", "right_hand"],
                            {"left_hand": None, "right_hand": None}, [], 18.0)
    left = cands[got["left_hand"]].centre
    right = cands[got["right_hand"]].centre
    assert np.hypot(left[0] - 215, left[1] - 160) < 3  # person's left = image right
    assert np.hypot(right[0] - 110, right[1] - 170) < 3
    assert not f.last_mask[40:80, 145:175].any()  # the face is not a hand


def test_finder_puts_the_hand_at_the_far_end_of_a_bare_forearm(rng):
    img, fg = _scene(rng, [(240, 200)], forearm=((205, 120), (240, 200)))
    skin = SkinModel.from_face(img, (142, 38, 36, 44))
    f = HandFinder()
    m = f.skin_mask(skin.lut(5), colour_index(img, 5), fg, (142.0, 38.0, 36.0, 44.0))
    sh = {"left": (200, 95), "right": (120, 95)}
    cands = f.process(m, 9.0, sh, rng)
    assert len(cands) == 1
    c = cands[0].centre
    assert np.hypot(c[0] - 240, c[1] - 200) < 10
    tips = f.tips(m, 9.0, sh)  # the per-frame version agrees
    assert len(tips) == 1 and np.hypot(tips[0][0] - 240, tips[0][1] - 200) < 10


def test_guided_redetection_follows_the_last_position():
    cands = [(100.0, 150.0), (220.0, 150.0)]
    # hands crossed: the person's left hand was last seen on the image's left
    got = assign_candidates(cands, 160.0, ["left_hand", "right_hand"],
                            {"left_hand": (105.0, 148.0), "right_hand": (215.0, 152.0)}, [], 10)
    assert got == {"left_hand": 0, "right_hand": 1}
    # one hand still tracked: its candidate is not taken again
    got = assign_candidates(cands, 160.0, ["right_hand"], {"right_hand": None},
                            [(221.0, 151.0)], 10)
    assert got == {"right_hand": 0}


def test_hand_tracker_is_faster_than_head(rng):
    hist = HistogramOptions()
    bg = background(rng)
    path = trajectory(60, (160, 120), (90, 50), 30)  # up to ~19 px per frame
    errs = {}
    for name, opts in (("hand", hand_options()), ("head", head_options())):
        r = np.random.default_rng(3)
        trk = HandTracker("left", opts, hist, r)
        e = []
        for i, c in enumerate(path):
            img = bg.copy()
            fg = np.zeros(img.shape[:2], bool)
            draw_blob(img, c, (9, 11), SKIN, r, fg)
            bins = bin_image(img, hist, fg)
            if i == 0:
                trk.init(bins, tuple(c), (9.0, 11.0))
                continue
            e.append(np.hypot(*(trk.process(bins).estimate[:2] - c)))
        errs[name] = np.median(e)
    assert errs["hand"] < 5.0
    assert errs["hand"] < errs["head"]
