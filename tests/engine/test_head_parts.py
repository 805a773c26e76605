"""A turned face's small Haar boxes (face parts): the head box the silhouette at the face's
depth holds round them, and the rules that keep a part from starting a head anywhere else
(synthetic silhouettes with known heads first, then the studio's three-quarter walk-in)."""

import numpy as np
import pytest

from tracker.face import FaceDetection
from tracker.head import silhouette_head

HEAD_W = 32.0  # working pixels
ASPECT = 1.3 / 1.05


def _person(cx=160.0, crown=40.0, z=1.5, wall=3.0, wall_mask=True, head_w=HEAD_W):
    """A bool mask and depth (240x320): an elliptic head (head_w wide, ASPECT tall) with its
    crown at ``crown``, a neck and shoulders below, all at depth ``z``; the wall at ``wall``,
    held by the mask round the head (stereo's smeared silhouettes) when ``wall_mask``."""
    H, W = 240, 320
    yy, xx = np.mgrid[0:H, 0:W].astype(float)
    a, b = head_w / 2, head_w * ASPECT / 2
    cy = crown + b
    head = ((xx - cx) / a) ** 2 + ((yy - cy) / b) ** 2 <= 1.0
    neck = (np.abs(xx - cx) <= 0.3 * head_w) & (yy >= cy) & (yy <= cy + 1.3 * b)
    body = (np.abs(xx - cx) <= 1.6 * head_w) & (yy >= cy + 1.2 * b)
    person = head | neck | body
    depth = np.full((H, W), wall, np.float32)
    depth[person] = z
    mask = person.copy()
    if wall_mask:
        mask |= (np.abs(xx - cx) <= 1.4 * head_w) & (yy >= crown - 25) & (yy <= cy + b)
    return mask, depth, (cx, cy)


def test_silhouette_head_frames_the_head_from_a_point_on_the_face():
    mask, depth, (cx, cy) = _person()
    for seed in ((cx - 8, cy - 2), (cx + 9, cy + 3), (cx, cy)):  # an eye, a cheek, the middle
        got = silhouette_head(mask, depth, 1.5, seed, HEAD_W, ASPECT, 0.35)
        assert got is not None
        gx, gy, hw, hh = got
        assert abs(gx - cx) <= 1.0 and abs(gy - cy) <= 1.0
        assert (2 * hw, 2 * hh) == pytest.approx((HEAD_W, HEAD_W * ASPECT))
    # without the depth gate the wall the mask holds would be the crown: it is not
    got = silhouette_head(mask, depth, 1.5, (cx - 8, cy), HEAD_W, ASPECT, 0.35)
    assert got[1] - got[3] == pytest.approx(40.0, abs=1.0)


def test_silhouette_head_refuses_what_is_no_head():
    mask, depth, (cx, cy) = _person()
    z, g = 1.5, 0.35
    # a face-like patch on the chest: the crown is more than a head height above it
    assert silhouette_head(mask, depth, z, (cx, cy + 2.2 * HEAD_W), HEAD_W, ASPECT, g) is None
    # nothing at the part's depth there (it was measured on the wall)
    assert silhouette_head(mask, depth, z, (40.0, 60.0), HEAD_W, ASPECT, g) is None
    # a blob of wall at the head's depth reaching far above: no crown in the window
    tall = depth.copy()
    tall[:int(cy), int(cx - 20):int(cx + 20)] = z
    m2 = mask.copy()
    m2[:int(cy), int(cx - 20):int(cx + 20)] = True
    assert silhouette_head(m2, tall, z, (cx, cy), HEAD_W, ASPECT, g) is None
    # an arm's narrow edge (a third of a head wide) or a wide slab (two heads) is no head
    for half_w in (0.15 * HEAD_W, 1.0 * HEAD_W):
        H, W = mask.shape
        yy, xx = np.mgrid[0:H, 0:W]
        slab = (np.abs(xx - 160) <= half_w) & (yy >= 60)
        d = np.where(slab, z, 3.0).astype(np.float32)
        assert silhouette_head(slab, d, z, (160.0, 75.0), HEAD_W, ASPECT, g) is None


def _tracker(**kw):
    from dataclasses import replace

    from tracker.calib import Calibration
    from tracker.pipeline import Tracker, TrackerOptions

    cal = Calibration.from_fov("rgbd", 640, 480, 60.0, depth_scale=0.001)
    return Tracker(cal, replace(TrackerOptions(), **kw), seed=0)


def test_a_face_part_gets_the_silhouettes_head_and_is_confirmed_by_its_sightings():
    tr = _tracker()
    o = tr.options
    assert o.face_part_m > 0  # parts are on by default
    # the head's width at 1.5 m in working pixels (the tracker's scale is 0.5)
    fxw = tr.calibration.fx * tr.scale
    z = 1.5
    head_w = o.head_box.head_width_m * fxw / (z + o.head_box.centre_behind_m)
    mask, depth, (cx, cy) = _person(z=z, head_w=head_w)  # a head of the metric width
    # a 0.05 m box on the left eye (full-resolution pixels)
    w = 0.05 * tr.calibration.fx / z
    eye = FaceDetection(box=(2 * (cx - 7) - w / 2, 2 * (cy - 3) - w / 2, w, w), profile=True)
    part = tr._frame_part(eye, mask, depth)
    assert part is not None and part.head is not None
    hx, hy, hw, hh = (v * tr.scale for v in part.head)
    assert abs(hx - cx) <= 1.0 and abs(hy - cy) <= 1.5 and 2 * hw == pytest.approx(head_w)
    # a face-sized box is a face, framed as before (no silhouette head)
    face = FaceDetection(box=(2 * cx - 40, 2 * cy - 40, 80.0, 80.0))
    assert tr._frame_part(face, mask, depth) is face
    # the same part on the chest is refused
    chest = FaceDetection(box=(eye.box[0], eye.box[1] + 2.5 * 2 * head_w, w, w))
    assert tr._frame_part(chest, mask, depth) is None
    # the default: one sighting starts the head (the silhouette, its depth and the skin
    # are the rest of the evidence); with two: a second part at the same head within the
    # window, not one far off or too late
    tr._frames = 50
    assert o.face_part_sightings == 1 and tr._part_confirmed(part)
    tr = _tracker(face_part_sightings=2)
    tr._frames = 100
    assert not tr._part_confirmed(part)
    tr._frames = 100 + o.face_part_window
    assert tr._part_confirmed(part)
    tr._parts = []
    tr._frames = 200
    assert not tr._part_confirmed(part)
    far = FaceDetection(box=eye.box, head=(part.head[0] + 2 * part.head[2], part.head[1],
                                           part.head[2], part.head[3]))
    tr._frames = 201
    assert not tr._part_confirmed(far)
    tr._frames = 200 + o.face_part_window + 2
    assert not tr._part_confirmed(part)  # the first sighting is too old: a new start


def test_the_part_search_reaches_below_a_face_s_smallest_size(shared_data):
    """``process_regions(parts=True)`` searches down to ``min_part_frac`` of the image width,
    the plain search only down to ``min_face_frac``: a face of 0.04 image widths is found only
    by the first (Haar frames it at about 1.1 x the reference detection's size)."""
    import cv2

    from tracker.face import FaceDetector, FaceOptions, Region

    img = cv2.imread(str(shared_data / "face_video_and_photos_face_recognition" / "obama.jpg"))
    fd = FaceDetector()
    big = cv2.resize(img, (640, int(round(img.shape[0] * 640 / img.shape[1]))))
    (ref,) = fd.process(big)[:1]
    s = 0.036 * 640 / ref.box[2]  # shrink the photo so that the face is 0.036 widths wide
    small = cv2.resize(big, None, fx=s, fy=s, interpolation=cv2.INTER_AREA)
    canvas = np.full((480, 640, 3), 127, np.uint8)
    h, w = min(480, small.shape[0]), min(640, small.shape[1])
    canvas[:h, :w] = small[:h, :w]
    everywhere = [Region(0, 0, 640, 480)]
    o = FaceOptions()
    assert o.min_part_frac < 0.036 < 1.2 * 0.036 < o.min_face_frac
    assert fd.process_regions(canvas, everywhere) == []
    got = fd.process_regions(canvas, everywhere, parts=True)
    assert len(got) >= 1 and abs(got[0].box[2] - 0.036 * 640) < 0.3 * 0.036 * 640
    with pytest.raises(ValueError):
        FaceOptions(min_part_frac=0.0)


@pytest.mark.slow
def test_studio_three_quarter_walk_in_is_acquired_within_30_frames():
    """RGB-D ``lights``: the person walks in with the face turned three-quarter; Haar finds a
    face-sized box only at frame 83 (acquisition 32 frames, bar 30), before that only boxes on
    the eye and cheek. With face parts framed by the silhouette it is acquired in time, the
    head box on the head, and no phantom head before the person is there."""
    from tracker.commands.bench import render, track_frames
    from tracker.evaluation import evaluate

    cal, frames, gt, labels, fps = render("lights", "rgbd", 300)
    res = track_frames(cal, frames, "default")
    rep = evaluate(gt, [r.frame_json() for r in res], fps=fps)
    assert rep.phantom_heads == 0
    assert 0 <= rep.worst_acquisition <= 30
    assert rep.joints["head"].accuracy >= 0.98


def test_a_search_that_found_nothing_is_not_repeated_on_the_same_image():
    """While nobody is tracked, a fruitless face search is repeated only when the image has
    changed (any cell of a 40x30 thumbnail by ``face_idle_change`` grey levels) or after
    ``face_idle_max`` frames; with ``face_idle_change`` 0 every ``detect_every`` frames."""
    from tracker.types import Frame

    rng = np.random.default_rng(3)
    colour = rng.integers(60, 200, (480, 640, 3)).astype(np.uint8)
    colour = np.repeat(np.repeat(colour[::16, ::16], 16, 0), 16, 1)  # a textured room
    depth = np.full((480, 640), 3000, np.uint16)
    depth[150:400, 200:400] = 1500  # a sofa within the working range: searched
    counts = {}
    for name, kw in (("idle", {}), ("always", dict(face_idle_change=0.0))):
        tr = _tracker(**kw)
        n = [0]
        orig = tr.face.process_regions

        def counting(*a, _orig=orig, _n=n, **k):
            _n[0] += 1
            return _orig(*a, **k)

        tr.face.process_regions = counting
        for i in range(24):  # before the background is learned (30 frames)
            c = colour.copy()
            if i == 20:  # something moves: the next search comes at once
                c[100:200, 100:200] = 255 - c[100:200, 100:200]
            tr.process(Frame(i, i / 30.0, c, depth))
        counts[name] = n[0]
    o = _tracker().options
    assert counts["always"] == len(range(0, 24, o.detect_every))
    # frame 0, 15 (face_idle_max), 20 (changed), 23 (changed back, detect_every later)
    assert counts["idle"] == 4


@pytest.mark.slow
def test_a_face_box_on_the_neck_and_chest_does_not_start_the_head():
    """RGB-D ``calm`` at seed 11: the person walks in with the (textured) face tilted and Haar's
    first box at frame 78 lies on the neck, chest and the picture behind, the whole face above
    it (0.95 box heights of foreground above its top). At the session-3 margin (1.0 face heights)
    that box started the head, which then tracked the chest for the rest of the clip (head 0 %);
    with ``face_top_margin`` (0.8) it is refused and the real face is taken."""
    from dataclasses import replace

    from tracker.commands.bench import render
    from tracker.pipeline import Tracker, TrackerOptions

    cal, frames, gt, labels, fps = render("calm", "rgbd", 300, seed=11)

    def on_head(options):
        tr = Tracker(cal, options, seed=0)
        hits = scored = 0
        for f, g in zip(frames[:140], gt[:140]):
            r = tr.process(f)
            j = g.joints.get("head")
            if f.index < 110 or j is None or not j.visible or j.box is None:
                continue
            scored += 1
            h = r.joints.get("head")
            x, y, w, hh = j.box
            hits += h is not None and abs(h.uv[0] - (x + w / 2)) < max(w, hh) / 2 \
                and abs(h.uv[1] - (y + hh / 2)) < max(w, hh) / 2
        return hits / max(scored, 1)

    # the plain acquisition search: the coarse one (RGB-D's default, coarse_face_kinds) finds
    # the real face before frame 78's box on the neck, so that box never comes first
    # (and no head from the silhouette, session 11: it starts this head before any face box)
    o = replace(TrackerOptions(), coarse_face_kinds=(), silhouette_start_frames=0)
    assert on_head(o) >= 0.95
    assert on_head(TrackerOptions()) >= 0.95
    # the old margin, and the head's top check off (HeadBoxOptions.top_check_every: the box
    # on the chest has the person running on above it), tracks the chest
    no_top = replace(o, head_box=replace(o.head_box, top_check_every=0))
    assert on_head(replace(no_top, face_top_margin=1.0)) <= 0.05
    # ...and the top check alone moves such a head up to the face
    assert on_head(replace(o, face_top_margin=1.0)) >= 0.95
