"""The head box's centre column from the silhouette's head outline at the head's depth
(tracker.head.outline_centre): a turned head's colour is not symmetric, its outline is
(synthetic ground truth; then a rendered studio scene)."""

import numpy as np
import pytest

from tracker.head import HeadBoxOptions, outline_centre


def _scene(cx=100.0, cy=80.0, a=16.0, b=21.0, h=200, w=220):
    """A head ellipse (half-axes a, b) on a neck and shoulders, at 1.5 m before a wall at 3 m."""
    yy, xx = np.mgrid[0:h, 0:w]
    head = (xx - cx) ** 2 / a ** 2 + (yy - cy) ** 2 / b ** 2 <= 1
    neck = (np.abs(xx - cx) <= 0.45 * a) & (yy >= cy) & (yy <= cy + 1.4 * b)
    body = (np.abs(xx - cx) <= 3 * a) & (yy >= cy + 1.3 * b)
    mask = head | neck | body
    depth = np.full((h, w), 3.0, np.float32)
    depth[mask] = 1.5
    return mask, depth, yy, xx


def test_outline_centre_finds_the_heads_middle_from_an_off_centre_box():
    mask, depth, _, _ = _scene()
    for off in (-6.0, -2.0, 0.0, 3.0, 7.0):  # the tracked box slid to one side
        got = outline_centre(mask, depth, 1.5, (100.0 + off, 80.0 + 0.3 * off), 34.0, 44.0, 0.15)
        assert got == pytest.approx(100.0, abs=0.75)


def test_outline_centre_ignores_a_hand_at_the_head_and_wall_at_another_depth():
    mask, depth, yy, xx = _scene()
    # a hand beside the head at its height and depth: those rows are too wide, left out
    hand = (np.abs(xx - 124) <= 8) & (np.abs(yy - 78) <= 4)
    m2, d2 = mask | hand, depth.copy()
    d2[hand] = 1.45
    assert outline_centre(m2, d2, 1.5, (96.0, 80.0), 34.0, 44.0, 0.15) == pytest.approx(100.0, abs=1.0)
    # the mask holds wall beside the head (stereo's smear) at the wall's depth: not the head
    wall = (xx >= 60) & (xx < 84) & (yy < 110)
    m3 = mask | wall
    assert outline_centre(m3, depth, 1.5, (96.0, 80.0), 34.0, 44.0, 0.15) == pytest.approx(100.0, abs=1.0)


def test_outline_centre_refuses_what_has_no_clear_head_outline():
    mask, depth, yy, xx = _scene()
    # a slab at the head's depth reaching above the window (a wall blob joined to the head)
    slab = (np.abs(xx - 100) <= 40) & (yy < 80)
    m2 = mask | slab
    d2 = depth.copy()
    d2[slab] = 1.5
    assert outline_centre(m2, d2, 1.5, (100.0, 80.0), 34.0, 44.0, 0.15) is None
    # nothing at the head's depth
    assert outline_centre(mask, depth, 2.2, (100.0, 80.0), 34.0, 44.0, 0.15) is None
    # both forearms raised beside the head at its depth: every upper row too wide
    arms = (np.abs(xx - 100) <= 34) & (yy >= 55) & (yy <= 90)
    m4, d4 = mask | arms, depth.copy()
    d4[arms] = 1.45
    assert outline_centre(m4, d4, 1.5, (100.0, 80.0), 34.0, 44.0, 0.15) is None


def test_outline_options_validate():
    with pytest.raises(ValueError):
        HeadBoxOptions(outline_gain=1.5)
    with pytest.raises(ValueError):
        HeadBoxOptions(outline_widths=(1.3, 0.4))
    with pytest.raises(ValueError):
        HeadBoxOptions(outline_kinds=("mono",))


def _kinect_head_column_offsets(root, options):
    """Per frame of the real Kinect recording (depth NOT registered to colour: its
    silhouette is offset), the tracked head's column minus the middle of the person mask's
    head (the mask's rows in the upper 60 % of a head height below its top)."""
    from dataclasses import replace

    from tracker.calib import Calibration
    from tracker.pipeline import Tracker

    from .test_pipeline_real import KINECT, _kinect_frames

    cal = Calibration.from_fov("rgbd", 640, 480, 60.0, depth_scale=0.001)
    cal = replace(cal, K=np.array([[525.0, 0, 320], [0, 525.0, 240], [0, 0, 1]]))
    tr = Tracker(cal, options, seed=0)
    out = []
    for frame, mask in _kinect_frames(root / KINECT, True):
        h = tr.process(frame).joints["head"]
        if h is None:
            continue
        top = int(np.nonzero(mask)[0].min())
        band = mask[top:int(top + 0.6 * tr.head.box()[3] / tr.scale)]
        mids = [(np.flatnonzero(r)[0] + np.flatnonzero(r)[-1]) / 2 for r in band if r.any()]
        out.append(h.uv[0] - float(np.median(mids)))
    return np.array(out)


@pytest.mark.slow
def test_real_kinect_head_column_follows_the_heads_outline(shared_data):
    """The real Kinect recording (the person turns round; unregistered depth): the head's
    column lies nearer the middle of the person's head with the outline than without
    (measured 3.4 vs 4.9 px mean, 97 frames tracked of 100)."""
    from dataclasses import replace

    from tracker.pipeline import TrackerOptions

    o = TrackerOptions()
    on = _kinect_head_column_offsets(shared_data, o)
    off = _kinect_head_column_offsets(
        shared_data, replace(o, head_box=replace(o.head_box, outline_gain=0.0)))
    assert len(on) >= 95
    assert np.mean(np.abs(on)) <= 4.0
    assert np.mean(np.abs(on)) < np.mean(np.abs(off))


@pytest.mark.slow
def test_studio_fast_head_nearer_the_head_with_the_outline_on_rgbd():
    """Rendered studio scene ``fast`` (RGB-D, seed 7): the head turns while the person moves
    and the colour box slid towards the face's side; the outline brings it back (bench
    renders from /work/cache: 3.28 -> 2.40 px mean)."""
    from dataclasses import replace

    from tracker.commands.bench import render
    from tracker.evaluation import evaluate
    from tracker.pipeline import Tracker, TrackerOptions

    cal, frames, gt, labels, fps = render("fast", "rgbd", 300)
    o = TrackerOptions()
    reps = []
    for opts in (o, replace(o, head_box=replace(o.head_box, outline_gain=0.0))):
        tr = Tracker(cal, opts, seed=0)
        reps.append(evaluate(gt, [tr.process(f).frame_json() for f in frames], fps=fps))
    on, off = (r.joints["head"] for r in reps)
    assert on.accuracy >= 0.98 and on.mean_px <= 3.2
    assert on.mean_px < off.mean_px - 0.2
    assert reps[0].worst_acquisition <= 30 and reps[0].phantom_heads == 0
