import numpy as np

from tracker.head import HeadTracker, head_options
from tracker.histogram import HistogramOptions, bin_image

from ._blobs import SKIN, background, draw_blob, trajectory


def _run(rng, opts, with_depth, distractor=False, n=80):
    hist = HistogramOptions()
    bg = background(rng)
    path = trajectory(n, (160, 110), (60, 30), 60)
    trk = HeadTracker(opts, hist, rng)
    errs = []
    for i, c in enumerate(path):
        img = bg.copy()
        fg = np.zeros(img.shape[:2], bool)
        depth = np.full(img.shape[:2], 3.0, np.float32) if with_depth else None
        if distractor:  # a same-coloured blob passes behind (farther away), crossing the path
            dc = (320 - 4 * i, 110.0)
            draw_blob(img, dc, (18, 22), SKIN, rng, fg, depth, 2.4)
        draw_blob(img, c, (18, 22), SKIN, rng, fg, depth, 1.5)
        draw_blob(img, (c[0] - 5, c[1] - 6), (3, 2), (40, 40, 40), rng)  # an eye
        bins = bin_image(img, hist, fg)
        if i == 0:
            assert trk.init(bins, tuple(c), (18.0, 22.0), depth)
            continue
        s = trk.process(bins, depth)
        errs.append(np.hypot(*(s.estimate[:2] - c)))
    return np.array(errs), trk


def test_head_follows_a_moving_face(rng):
    errs, trk = _run(rng, head_options(), with_depth=False)
    assert np.mean(errs) < 4.0 and np.max(errs) < 12.0
    assert not trk.lost and trk.state.score > 0.7


def test_depth_keeps_the_head_from_a_distractor_behind(rng):
    errs, trk = _run(rng, head_options(), with_depth=True, distractor=True)
    assert np.max(errs) < 12.0
    assert abs(trk.state.depth - 1.5) < 0.05


def test_head_is_lost_when_the_face_goes(rng):
    hist = HistogramOptions()
    bg = background(rng)
    trk = HeadTracker(head_options(), hist, rng)
    img = bg.copy()
    fg = np.zeros(img.shape[:2], bool)
    draw_blob(img, (160, 120), (18, 22), SKIN, rng, fg)
    assert trk.init(bin_image(img, hist, fg), (160.0, 120.0), (18.0, 22.0))
    empty = bin_image(bg, hist, np.zeros(bg.shape[:2], bool))  # person gone: no foreground
    for _ in range(head_options().lost_frames):
        trk.process(empty)
    assert trk.lost
