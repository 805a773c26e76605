"""The head started from the silhouette while Haar finds no face (``TrackerOptions
.silhouette_start_frames``, docs/tracker.md Head).

A person walking in turned sideways is no Haar face for 20-30 frames (the studio's `calm`
seed 11 on RGB-D, seeds 11 and 0 on stereo: the frontal cascade fires only on the shirt's
chest, which the acquisition's tests refuse). With depth, the top of the person's silhouette
holds the head: a head's width at its depth, the crown below the image's top edge, a person's
size below it, skin's hues in the box. The skin colours wait for the first face the
acquisition's search finds round the tracked head; the head then restarts on that face as an
acquisition on it would have started it, and the hands follow."""

import math
from dataclasses import replace

import numpy as np
import pytest

from tracker.errors import ConfigError
from tracker.pipeline import Tracker, TrackerOptions

SKIN = (110, 140, 200)  # BGR
SHIRT = (160, 60, 20)
WALL = (150, 150, 150)


def _tracker(**kw):
    from tracker.synth import SyntheticSource

    cal = SyntheticSource("calm", kind="rgbd", frames=10, seed=7).calibration
    return Tracker(cal, replace(TrackerOptions(), **kw), seed=0)


def _person(tr, cx=160.0, crown=40.0, z=1.6, head=SKIN, body=True):
    """(colour image full px, foreground and depth at working px, the true head box
    (cx, cy, half_w, half_h) working px) of an upright person against a wall."""
    o = tr.options
    s = tr.scale
    H, W = tr.wh, tr.ww
    head_w = o.head_box.head_width_m * tr.calibration.fx * s / (z + o.head_box.centre_behind_m)
    hw, hh = head_w / 2, head_w / 2 * o.head_box_h / o.head_box_w
    cy = crown + hh
    yy, xx = np.mgrid[0:H, 0:W]
    head_m = ((xx - cx) / hw) ** 2 + ((yy - cy) / hh) ** 2 <= 1.0
    fg = head_m.copy()
    if body:
        neck = (np.abs(xx - cx) <= 0.35 * hw * 2 / 2) & (yy >= cy) & (yy <= cy + 1.4 * hh)
        torso = (np.abs(xx - cx) <= 1.6 * head_w) & (yy >= cy + 1.3 * hh)
        fg |= neck | torso
    depth = np.full((H, W), 3.0, np.float32)
    depth[fg] = z
    col = np.empty((tr.H, tr.W, 3), np.uint8)
    col[:] = WALL
    up = np.kron(fg, np.ones((round(1 / s), round(1 / s)), bool))[:tr.H, :tr.W]
    uph = np.kron(head_m, np.ones((round(1 / s), round(1 / s)), bool))[:tr.H, :tr.W]
    col[up] = SHIRT
    col[uph] = head
    return col, fg, depth, (cx, cy, hw, hh)


def test_the_silhouettes_head_is_found_at_its_place_and_size():
    tr = _tracker()
    col, fg, depth, truth = _person(tr)
    got = tr._silhouette_head(col, fg, depth)
    assert got is not None
    cx, cy, hw, hh = truth
    assert abs(got[0] - cx) <= 2 and abs(got[1] - cy) <= 3
    assert got[2] == pytest.approx(hw, rel=0.1) and got[3] == pytest.approx(hh, rel=0.1)


def test_no_head_from_a_silhouette_that_is_no_person_or_not_wholly_seen():
    tr = _tracker()
    # the back of a head (hair, no skin's hues)
    col, fg, depth, _ = _person(tr, head=(30, 30, 40))
    assert tr._silhouette_head(col, fg, depth) is None
    # a head-sized blob with no body below it (a lamp, a ball on a shelf)
    col, fg, depth, _ = _person(tr, body=False)
    assert tr._silhouette_head(col, fg, depth) is None
    # the crown above the image's top edge
    col, fg, depth, _ = _person(tr, crown=-10.0)
    assert tr._silhouette_head(col, fg, depth) is None
    # walking in at the image's left edge: half the head outside
    col, fg, depth, _ = _person(tr, cx=5.0)
    assert tr._silhouette_head(col, fg, depth) is None
    # no foreground
    assert tr._silhouette_head(col, np.zeros_like(fg), depth) is None


def test_silhouette_options_are_validated():
    assert TrackerOptions().silhouette_start_frames == 2
    assert TrackerOptions.paper().silhouette_start_frames == 0  # the paper starts on Haar
    with pytest.raises(ConfigError):
        TrackerOptions(silhouette_start_frames=-1)
    with pytest.raises(ConfigError):
        TrackerOptions(silhouette_min_skin=1.5)
    with pytest.raises(ConfigError):
        TrackerOptions(silhouette_start_kinds=("mono",))  # it needs depth


def _run(frames, gt, cal, options, n):
    """(first frame the head is tracked, frames with the head right / visible from the
    head's entry, first frame with skin colours, first frame with both hands)."""
    tr = Tracker(cal, options, seed=0)
    out = []
    entry = next(i for i in range(n) if gt[i].joints.get("head") is not None
                 and gt[i].joints["head"].box is not None and gt[i].joints["head"].visible)
    start = skin = hands = None
    right = seen = 0
    for i, f in enumerate(frames[:n]):
        r = tr.process(f)
        out.append({j: (None if e is None else tuple(e.uv)) for j, e in r.joints.items()})
        if start is None and tr.head.active:
            start = i
        if skin is None and tr.skin is not None:
            skin = i
        if hands is None and all(h.active for h in tr.hands.values()):
            hands = i
        t = gt[i].joints.get("head")
        if i < entry:
            assert r.joints.get("head") is None  # no phantom before the person
            continue
        if t is None or t.box is None or not t.visible:
            continue
        seen += 1
        e = r.joints.get("head")
        if e is not None and math.hypot(e.uv[0] - t.uv[0], e.uv[1] - t.uv[1]) <= \
                max(t.box[2], t.box[3]) / 2:
            right += 1
    return entry, start, right / seen, skin, hands, tr, out


@pytest.mark.slow
def test_a_face_walking_in_turned_sideways_is_tracked_from_its_silhouette():
    from ._clips import bench_clip

    # the bench's RGB-D `calm`, seed 11 (300 frames): the head enters at frame 51 turned
    # three-quarters; Haar first accepts a face at frame 75
    n = 110
    cal, frames, gt = bench_clip("calm", "rgbd", 11, n)
    on = replace(TrackerOptions(), silhouette_start_frames=2)
    off = replace(TrackerOptions(), silhouette_start_frames=0)
    entry, start, rate, skin, hands, tr, out = _run(frames, gt, cal, on, n)
    e2, start_off, rate_off, skin_off, hands_off, _, out_off = _run(frames, gt, cal, off, n)
    assert entry == e2
    # measured (640x480): started 4 frames after the entry (Haar alone: 24), the head right on
    # every frame from then on
    assert start - entry <= 8 < start_off - entry
    assert tr.silhouette_started == 1
    assert rate >= 0.9 and rate >= rate_off + 0.1
    # the first face the acquisition's search finds round the tracked head restarts the head
    # on it as Haar alone started it (measured: frame 75 both): the skin colours, the hands
    # and the head from then on are those of the run without the silhouette (not exactly:
    # the restart does not undo all of the silhouette's frames; measured, hands within 1.7
    # px, the head identical, elbows within 8 px)
    assert skin == start_off and hands == hands_off
    for a, b in zip(out[skin:], out_off[skin:]):
        assert a.keys() == b.keys()
        for j in a:
            assert (a[j] is None) == (b[j] is None)
            if a[j] is not None and j in ("head", "left_hand", "right_hand"):
                assert math.dist(a[j], b[j]) <= 3.0


@pytest.mark.slow
def test_the_first_face_restarts_the_head_wherever_it_is():
    """The silhouette's top may be no head (a hand raised above it, waving hello): the face
    the acquisition's search and choice would start a head on restarts it there, not only
    a face inside the tracked box."""
    from tracker.face import FaceDetection

    from ._clips import bench_clip

    cal, frames, gt = bench_clip("calm", "rgbd", 11, 60)
    tr = Tracker(cal, TrackerOptions(), seed=0)
    seen = {}
    real = tr._skin_wait

    def spy(*args):
        seen["args"] = args
        return real(*args)

    tr._skin_wait = spy
    for f in frames:
        tr.process(f)
    # measured: started from the silhouette at frame 55, no face found by frame 59
    assert tr.silhouette_started == 1 and tr.skin is None and "args" in seen
    # a face found 1.5 head heights below the tracked box, on the person (at its depth)
    x, y, w, h = (v / tr.scale for v in tr.head.box())
    face = (x + 0.1 * w, y + 1.5 * h + 0.1 * h, 0.8 * w, 0.8 * w)
    tr._search_faces = lambda *a, **k: [FaceDetection(face)]
    tr._skin_wait(*seen["args"])
    assert tr.skin is not None  # the skin colours from that face
    cx, cy = (v / tr.scale for v in tr.head.state.estimate[:2])
    # the new head box hangs round the face (tracker.head.head_box_from_face)
    assert abs(cx - (face[0] + face[2] / 2)) < 0.2 * face[2]
    assert abs(cy - (face[1] + face[3] / 2)) < 0.6 * face[3]
