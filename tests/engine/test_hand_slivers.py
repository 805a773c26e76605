"""A hand is a blob, not a line: skin-coloured lines 1-2 px wide along the person's outline
(colours mixed where a shirt meets the wall) are dropped from the skin mask, hands are kept
(synthetic ground truth, then real photos of hands); and a hand is at its region's hand point:
a tracker that stays away from it is lost."""

import numpy as np
import pytest

from tracker.hands import HandFinder, HandFinderOptions
from tracker.histogram import colour_index
from tracker.skin import SkinModel

from ._blobs import SHIRT, SKIN, background, draw_blob
from ._clips import hand_photos_with_faces

FACE = (142.0, 38.0, 36.0, 44.0)  # x, y, w, h (working pixels)


def _scene(rng, width):
    """A person (shirt, face) with a hand beside the body and a skin-coloured line ``width``
    px wide along the shirt's left outline, from the shoulder down."""
    img = background(rng)
    fg = np.zeros(img.shape[:2], bool)
    draw_blob(img, (160, 150), (60, 90), SHIRT, rng, fg)  # body
    draw_blob(img, (160, 60), (18, 22), SKIN, rng, fg)  # face
    hand = draw_blob(img, (250, 190), (9, 11), SKIN, rng, fg)
    line = np.zeros(fg.shape, bool)
    yy, xx = np.mgrid[0:img.shape[0], 0:img.shape[1]]
    edge = 160 - 60 * np.sqrt(np.clip(1 - ((yy - 150) / 90.0) ** 2, 0, 1))  # the outline's x
    line |= (xx >= np.floor(edge)) & (xx < np.floor(edge) + width) & (yy > 100) & (yy < 220)
    img[line] = np.clip(np.asarray(SKIN) + rng.integers(-8, 9, (int(line.sum()), 3)), 0, 255)
    fg |= line
    return img, fg, hand, line


def _mask(img, fg, options=None):
    skin = SkinModel.from_face(img, FACE)
    return HandFinder(options).skin_mask(skin.lut(5), colour_index(img, 5), fg, FACE)


@pytest.mark.parametrize("width", [1, 2])
def test_a_skin_coloured_line_along_the_outline_is_no_hand(rng, width):
    img, fg, hand, line = _scene(rng, width)
    off = _mask(img, fg, HandFinderOptions(sliver_px=0))
    assert off[line].mean() > 0.8  # the line is skin-coloured: only the shape rule drops it
    m = _mask(img, fg)
    assert m[line].mean() < 0.05
    assert m[hand].mean() > 0.85  # the hand (a blob) stays
    # ...and its hand points: the finder sees one region, the hand
    f = HandFinder()
    tips = f.tips(_mask(img, fg), 8.0, {"left": (200.0, 95.0), "right": (120.0, 95.0)})
    assert len(tips) == 1 and np.hypot(tips[0][0] - 250, tips[0][1] - 190) < 4
    f_off = HandFinder(HandFinderOptions(sliver_px=0))
    assert len(f_off.tips(off, 8.0, {"left": (200.0, 95.0), "right": (120.0, 95.0)})) == 2


def test_a_forearm_three_pixels_wide_is_kept():
    m = np.zeros((60, 80), bool)
    m[10:50, 30:33] = True  # a thin but real limb, 3 px wide
    m[5:15, 50:60] = True
    out = HandFinder()._no_slivers(m)
    assert out[10:50, 30:33].mean() > 0.6 and out[5:15, 50:60].mean() > 0.8
    m2 = np.zeros((60, 80), bool)
    m2[10:50, 30:32] = True  # 2 px: a sliver
    assert not HandFinder()._no_slivers(m2).any()


def test_sliver_px_and_tip_reach_are_validated():
    with pytest.raises(ValueError):
        HandFinderOptions(sliver_px=-1)
    with pytest.raises(ValueError):
        HandFinderOptions(tip_reach=-0.5)
    HandFinderOptions(sliver_px=0)  # off


def test_real_hands_keep_their_skin(shared_data):
    # real photos of raised open hands (mediapipe's gesture test data, class "four") at the
    # tracker's working width (320 px): the skin model from the Haar face; the largest skin
    # region off the face and neck (the hand) keeps most of its pixels after the rule
    import cv2

    n_photos, photos = hand_photos_with_faces(shared_data)
    assert n_photos >= 8
    kept = []
    for img, box in photos:
        x, y, w, h = (float(v) for v in box)
        lut = SkinModel.from_face(img, (x, y, w, h)).lut(5)
        index = colour_index(img, 5)
        raw = HandFinder(HandFinderOptions(sliver_px=0)).skin_mask(lut, index, None,
                                                                   (x, y, w, h))
        m = HandFinder().skin_mask(lut, index, None, (x, y, w, h))
        n, lab, st, _ = cv2.connectedComponentsWithStats(raw.view(np.uint8))
        if n < 2:
            continue
        hand = lab == 1 + int(np.argmax(st[1:, cv2.CC_STAT_AREA]))
        kept.append(m[hand].mean())
    assert len(kept) >= 6
    assert np.median(kept) > 0.85 and min(kept) > 0.6


def _stuck_hand(rng, tip_reach):
    """A hand tracker on a bare forearm's middle (skin under it), its arm's hand point 1.5
    hand sizes away (held by nothing the tracker could reach: a speck beside the arm)."""
    from tracker.calib import Calibration
    from tracker.histogram import HistogramOptions, bin_image
    from tracker.pipeline import Tracker, TrackerOptions

    cal = Calibration.from_fov("rgbd", 320, 240, 60.0, depth_scale=0.001)
    o = TrackerOptions()
    tr = Tracker(cal, TrackerOptions(hand_finder=HandFinderOptions(
        tip_reach=tip_reach, sliver_kinds=("rgbd", "stereo", "mono"))))
    tr._hand_half = lambda: 8.0
    img = background(rng)
    draw_blob(img, (160, 60), (18, 22), SKIN, rng)  # the face
    arm = draw_blob(img, (80, 170), (6, 40), SKIN, rng)  # a forearm, upright
    index = colour_index(img, 5)
    bins = bin_image(img, HistogramOptions(), None, index)
    assert tr.head.init(bins, (160.0, 60.0), (20.0, 24.0))
    tr.finder.last_mask = arm.copy()
    skin_bins = bin_image(img, HistogramOptions(), arm, index)
    tr.hands["left_hand"].init(skin_bins, (80.0, 170.0), (8.0, 8.0), None)
    tip = (80.0 + 24.0, 170.0)  # 1.5 hand sizes (16 px) to the side, off the skin
    alive = []
    for _ in range(o.notip_frames + 2):
        tr._track_hands(bins, None, [tip])
        alive.append(tr.hands["left_hand"].active)
    return alive


def test_a_tracker_that_stays_away_from_its_hand_point_is_lost(rng):
    alive = _stuck_hand(rng, 1.0)
    assert alive[0] and not alive[-1]  # lost after notip_frames, found again by the finder
    # ...while with any hand point within the gate counting (tip_reach 0) it stays there
    assert all(_stuck_hand(np.random.default_rng(12345), 0.0))


def test_the_sliver_and_tip_reach_rules_apply_to_the_sources_they_were_measured_on():
    """sliver_kinds: the finder of a source outside it is built without both rules (RGB-D by
    default: measured worse there), the others keep them; a bad kind is
    refused."""
    from tracker.calib import Calibration
    from tracker.pipeline import Tracker, TrackerOptions

    rgbd = Tracker(Calibration.from_fov("rgbd", 320, 240, 60.0, depth_scale=0.001))
    mono = Tracker(Calibration.from_fov("mono", 320, 240, 60.0))
    d = HandFinderOptions()
    assert d.sliver_px > 1 and d.tip_reach > 0 and "rgbd" not in d.sliver_kinds
    assert rgbd.finder.options.sliver_px == 0 and rgbd.finder.options.tip_reach == 0
    assert "stereo" in d.sliver_kinds and "mono" in d.sliver_kinds
    assert mono.finder.options.sliver_px == d.sliver_px
    assert mono.finder.options.tip_reach == d.tip_reach
    on = Tracker(Calibration.from_fov("rgbd", 320, 240, 60.0, depth_scale=0.001),
                 TrackerOptions(hand_finder=HandFinderOptions(sliver_kinds=("rgbd",))))
    assert on.finder.options.sliver_px == d.sliver_px and on.finder.options.tip_reach > 0
    with pytest.raises(ValueError):
        HandFinderOptions(sliver_kinds=("kinect",))
