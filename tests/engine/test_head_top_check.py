"""The head is the top of its person (HeadBoxOptions.top_check_*): a head box with the person's
foreground running on above it sits on the body, and a face found above restarts the head."""

import math
from dataclasses import replace

import numpy as np
import pytest

from tracker.face import FaceDetection
from tracker.head import HeadBoxOptions, foreground_above
from tracker.pipeline import Tracker, TrackerOptions
from tracker.synth import SyntheticSource


def _person(H=120, W=100):
    """A head (rows 10-30) on a torso (rows 36-120) at 1.0 m, a wall blob above the head's
    columns at 2.5 m (rows 0-6)."""
    m = np.zeros((H, W), bool)
    d = np.full((H, W), 2.5, np.float32)
    m[10:31, 40:60] = True   # head
    m[31:36, 45:55] = True   # neck
    m[36:, 20:80] = True     # torso
    d[m] = 1.0
    m[0:7, 30:70] = True     # wall the mask holds, far behind
    return m, d


def test_run_above_a_box_on_the_chest_reaches_the_top_of_the_head():
    m, d = _person()
    # a box on the chest (top edge at row 60): the person runs on up to row 10
    assert foreground_above(m, d, 1.0, (40, 60, 20, 20), 0.3) == pytest.approx(50)
    # a box on the head (top edge at row 10): nothing of the person above it
    assert foreground_above(m, d, 1.0, (40, 10, 20, 20), 0.3) == 0
    # without depth the wall blob joins: rows 0-6 are not connected to the head (gap 7-9)
    assert foreground_above(m, None, None, (40, 10, 20, 20), 0.3) == 0
    m2 = m.copy()
    m2[7:10, 30:70] = True  # the mask joins wall and head: depth alone keeps them apart
    assert foreground_above(m2, None, None, (40, 10, 20, 20), 0.3) == 10
    assert foreground_above(m2, d, 1.0, (40, 10, 20, 20), 0.3) == 0
    # depth holes on the person count as the person
    d2 = d.copy()
    d2[40:50, :] = np.nan
    assert foreground_above(m, d2, 1.0, (40, 60, 20, 20), 0.3) == pytest.approx(50)
    # a box at the image's top
    assert foreground_above(m, d, 1.0, (40, 0, 20, 20), 0.3) == 0


def test_options_are_validated():
    with pytest.raises(ValueError):
        HeadBoxOptions(top_check_every=-1)
    with pytest.raises(ValueError):
        HeadBoxOptions(top_check_sizes=(1.2, 1.6))
    with pytest.raises(ValueError):
        HeadBoxOptions(top_check_heads=0)
    with pytest.raises(ValueError):
        HeadBoxOptions(top_check_side=-1.0)


@pytest.fixture(scope="module")
def walk_in():
    """A person walking in and standing (the background learned first): frames and ground
    truth."""
    src = SyntheticSource("calm", kind="rgbd", frames=140, seed=0, width=320, height=240)
    frames = []
    while (f := src.read()) is not None:
        frames.append(f)
    gt = [src.ground_truth(i) for i in range(len(frames))]
    cal = src.calibration
    src.close()
    return cal, frames, gt


def _run(walk_in, every):
    """Track the clip with the first face detection replaced by a face-sized box on the chest
    (a pattern on the shirt): the head's distance from the truth in head widths, per frame."""
    cal, frames, gt = walk_in
    # the plain acquisition search (coarse_face_kinds=()): its first detection, replaced here,
    # comes 28 frames before the person faces the camera (the coarse one finds a turned face
    # sooner, and the check's search above the box needs the face frontal or in profile)
    # (and no head from the silhouette, session 11: the clip's first start is Haar's here)
    o = replace(TrackerOptions(), coarse_face_kinds=(), silhouette_start_frames=0)
    o = replace(o, head_box=replace(o.head_box, top_check_every=every))
    tr = Tracker(cal, o, seed=0)
    real = tr._start_head
    state = {"fooled": False, "i": 0}

    def fake(col, small, bins, depth_w, det):
        # the first start is on a face-sized box 1.6 head heights lower (the acquisition's
        # tests refuse such a box while the head is in view: a person walking in at the
        # image's edge, head still outside, passes them)
        if not state["fooled"]:
            state["fooled"] = True
            g = gt[state["i"]].joints["head"]
            w = det.box[2]
            det = FaceDetection((g.uv[0] - w / 2, g.uv[1] + 1.6 * g.box[3] - w / 2, w, w))
        return real(col, small, bins, depth_w, det)

    tr._start_head = fake
    errs = []
    for i, f in enumerate(frames):
        state["i"] = i
        r = tr.process(f)
        g = gt[i].joints.get("head")
        if g is None:
            continue
        e = r.joints.get("head")
        errs.append(math.inf if e is None else
                    math.hypot(e.uv[0] - g.uv[0], e.uv[1] - g.uv[1]) / g.box[2])
    assert state["fooled"]
    return np.array(errs)


@pytest.mark.slow
def test_a_head_started_on_the_chest_moves_to_the_face_above(walk_in):
    off = _run(walk_in, 0)
    on = _run(walk_in, HeadBoxOptions().top_check_every)
    start = int(np.argmax(np.isfinite(on)))  # the first frame with a head
    assert start == int(np.argmax(np.isfinite(off))) and len(on) - start > 40
    every = HeadBoxOptions().top_check_every
    # without the check the head stays on the chest: more than a head width off
    assert np.all(off[start + 3 * every:] > 1.0)
    # with it, the head is on the head (within a quarter head width) within ten checks and
    # stays there. Not sooner: the person walks in turned sideways and is started on a
    # profile face (TrackerOptions.profile_after_rejected); the check's Haar search above
    # the box finds the face only once they face the camera (frontal or profile cascade
    # alike), 28 frames after the start here
    late = start + 10 * every
    assert len(on) - late > 20
    assert np.all(on[late:] < 0.25)


def _shoulder_check(side):
    """The regions a top check searches for a head box on the shoulder of ``_person`` (head
    columns 40-59 over a neck of 45-54, torso 20-79 from row 36): the box's own columns have
    nothing of the person above them but the torso's top rows, the head rises beside it."""
    from tracker.calib import Calibration
    from tracker.target import TargetState

    m, d = _person(H=240, W=320)  # (the tracker's working size for 640x480)
    m[:, 100:] = False
    d[:, 100:] = 2.5
    cal = Calibration.from_fov("rgbd", 640, 480, 60.0, depth_scale=0.001)
    o = TrackerOptions()
    o = replace(o, head_box=replace(o.head_box, top_check_side=side))
    tr = Tracker(cal, o, seed=0)
    assert tr.scale == 0.5 and m.shape == (tr.wh, tr.ww)
    # on the left shoulder (columns 26-41, top edge at row 40), the neck (45-54) one box width
    # to its right
    n = tr.options.head.n_particles
    est = np.array([34.0, 50.0, 1.0, 1.0, 0.0, 0.0])
    tr.head.state = TargetState(np.tile(est, (n, 1)), np.full(n, 1.0 / n), np.array([8.0, 10.0]),
                                np.ones(4), np.ones(4), np.ones(4), 1.0, est, depth0=1.0)
    tr.head.state.age = 0
    searched = []
    tr.face.process_regions = lambda col, regions, *a, **k: searched.extend(regions) or []
    col = np.zeros((480, 640, 3), np.uint8)
    tr._top_check(col, None, None, d, None, m)
    return searched


def test_a_box_on_a_shoulder_has_the_head_searched_beside_it():
    # off: nothing runs on above the box's own columns, so there is no search
    assert _shoulder_check(0.0) == []
    # on: the head's columns, one box width to the side, are searched (full-size pixels)
    (reg,) = _shoulder_check(HeadBoxOptions().top_check_side)
    assert reg.x0 < 2 * 40 and reg.x1 > 2 * 60  # the head's columns 40-59
    assert reg.y0 <= 2 * 10 and reg.y1 <= 2 * 46  # from above the head to the box's top
