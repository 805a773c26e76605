"""The body model with one camera: the person's distance from the head's silhouette breadth
and the face detection (synthetic masks of a known head at a known distance), the hands
within the arm's reach."""

import numpy as np
import pytest

from tracker.body import BodyImages, BodyModel, BodyOptions, PartObservation
from tracker.calib import Calibration

W, H = 640, 480
K = 0.5  # the pipeline's working scale (320 px wide)


def _cal() -> Calibration:
    return Calibration.from_fov("mono", W, H, 60.0)


def _mask(cal, z_head, breadth, x=0.0, y=-0.25, hand=None):
    """Working-size foreground of an upright person: an elliptical head of ``breadth`` (m)
    whose centre is at (x, y, z_head), a neck and a trunk below; ``hand``: (u, v, radius px)
    of a full-resolution disc added (a hand held at the head)."""
    h, w = int(H * K), int(W * K)
    vv, uu = np.mgrid[0:h, 0:w]
    (u, v), = cal.project(np.array([[x, y, z_head]]))
    u, v = u * K, v * K
    a = cal.fx * breadth / 2 / z_head * K  # half breadth, working px
    b = a * 1.3  # a head is taller than broad
    m = ((uu - u) / a) ** 2 + ((vv - v) / b) ** 2 <= 1.0
    neck = (np.abs(uu - u) <= 0.45 * a) & (vv >= v) & (vv <= v + 1.6 * b)
    s = cal.fx * 0.2 / z_head * K  # shoulders 0.4 m broad
    trunk = (np.abs(uu - u) <= s) & (vv >= v + 1.5 * b)
    m = m | neck | trunk
    if hand is not None:
        hu, hv, r = hand
        m |= (uu - hu * K) ** 2 + (vv - hv * K) ** 2 <= (r * K) ** 2
    return m


def _head(cal, z_head, x=0.0, y=-0.25, box=1.0):
    """The head point and a tracked face box ``box`` times the width a 0.155 m face has."""
    (u, v), = cal.project(np.array([[x, y, z_head]]))
    w = cal.fx * 0.155 / (z_head - BodyOptions().head_behind_m)
    return PartObservation((float(u), float(v)), None, 0.9, width_px=box * w)


def test_mono_distance_from_the_face_detection_not_the_drifting_box():
    """Without a silhouette the Haar face the head was started from gives the distance: the
    tracked box shrinking (it drifts without depth) does not move the person away."""
    cal = _cal()
    z = 2.0
    det = cal.fx * 0.155 / (z - 0.09)
    bm = BodyModel(cal)
    for box in (1.0, 0.9, 0.8, 0.7, 0.6):
        out = bm.process(_head(cal, z, box=box), None, None, face_px=det)
        assert out["head"][1][2] == pytest.approx(z, abs=1e-6)
    # the old behaviour, for contrast: the box alone
    out = BodyModel(cal).process(_head(cal, z, box=0.6), None, None)
    assert out["head"][1][2] > z + 0.6


@pytest.mark.parametrize("z", [1.2, 2.0, 3.0])
def test_mono_distance_from_the_head_silhouette(z):
    """A face framed 25 % narrower than assumed (a detector or a face unlike the average) and a
    shrinking tracked box: the silhouette's head breadth (0.17 m) still puts the head within
    5 % of its distance, and the confidence is the lowered one."""
    cal = _cal()
    o = BodyOptions()
    mask = _mask(cal, z, o.head_silhouette_m)
    det = 0.75 * cal.fx * 0.155 / (z - 0.09)  # Haar's box alone: 1.33 x too far
    bm = BodyModel(cal, o)
    out = None
    for i in range(20):
        out = bm.process(_head(cal, z, box=1.0 - 0.01 * i), None, None,
                         images=BodyImages(None, mask, K), face_px=det)
    hz = out["head"][1][2]
    assert abs(hz - z) <= 0.05 * z, hz
    assert out["head"][2] <= o.mono_confidence
    # the detection alone would have been far off
    blind = BodyModel(cal, o).process(_head(cal, z), None, None, face_px=det)
    assert blind["head"][1][2] > 1.25 * z


def test_mono_hand_at_the_head_does_not_pull_the_distance():
    """A hand held beside the face for a while widens the silhouette's head rows: those
    frames are outliers (jump gate), the distance stays."""
    cal = _cal()
    o = BodyOptions()
    z = 2.0
    det = cal.fx * 0.155 / (z - 0.09)
    plain = _mask(cal, z, o.head_silhouette_m)
    (u, v), = cal.project(np.array([[0.0, -0.25, z]]))
    a = cal.fx * o.head_silhouette_m / 2 / z
    hand = _mask(cal, z, o.head_silhouette_m, hand=(u + 1.3 * a, v - 0.2 * a, 0.6 * a))
    bm = BodyModel(cal, o)
    zs = []
    for i in range(60):
        m = hand if 10 <= i < 40 else plain
        out = bm.process(_head(cal, z), None, None, images=BodyImages(None, m, K), face_px=det)
        zs.append(out["head"][1][2])
    assert max(abs(np.array(zs[10:]) - z)) <= 0.05 * z
    # the hand's frames alone read the head nearer, by more than the jump gate allows but
    # within the face detection's own gate (so the jump gate is what keeps them out)
    w = bm._head_breadth_px(BodyImages(None, hand, K), (u, v), 2 * a)
    assert z / o.mono_gate < cal.fx * o.head_silhouette_m / w < (1 - o.mono_jump) * z


def test_mono_distance_follows_the_person_and_resets_on_a_new_acquisition():
    cal = _cal()
    o = BodyOptions()
    bm = BodyModel(cal, o)
    det = cal.fx * 0.155 / (1.5 - 0.09)
    out = None
    for z in np.linspace(1.5, 2.1, 120):  # stepping back 0.6 m in 4 s
        out = bm.process(_head(cal, z), None, None,
                         images=BodyImages(None, _mask(cal, z, o.head_silhouette_m), K),
                         face_px=det)
    assert abs(out["head"][1][2] - 2.1) <= 0.08 * 2.1
    # one detection far off the others is a turned face: ignored
    det2 = cal.fx * 0.155 / (3.0 - 0.09)
    out = bm.process(_head(cal, 3.0), None, None, face_px=det2)
    assert abs(out["head"][1][2] - 2.1) <= 0.08 * 2.1
    # a second one agreeing with it is a new acquisition: both histories start again
    out = bm.process(_head(cal, 3.0), None, None, face_px=det2 * 1.02)
    assert out["head"][1][2] == pytest.approx(3.0, rel=0.02)


def _distances(o, breadths, z=2.0, det=None):
    cal = _cal()
    det = cal.fx * 0.155 / (z - 0.09) if det is None else det
    bm = BodyModel(cal, o)
    zs = []
    for b in breadths:
        out = bm.process(_head(cal, z), None, None, face_px=det,
                         images=BodyImages(None, _mask(cal, z, b), K))
        zs.append(out["head"][1][2])
    return np.array(zs)


def test_mono_distance_moves_at_most_a_step_a_frame():
    """The silhouette reads 15 % narrower from frame 20 on (within the jump gate, so every
    frame is taken): the median of the last 30 flips once the new readings are the majority,
    by 17 % in one frame; the distance reported gets there in steps of at most
    ``mono_max_step``. With the limit off it jumps (so the bound is what this tests)."""
    o = BodyOptions()
    b = [o.head_silhouette_m * (1.0 if i < 20 else 0.85) for i in range(90)]
    zs = _distances(o, b)
    assert abs(zs[19] - 2.0) <= 0.05 * 2.0
    assert (np.abs(np.diff(zs)) / zs[:-1]).max() <= o.mono_max_step + 1e-9
    assert zs[-1] == pytest.approx(2.0 / 0.85, rel=0.03)
    free = _distances(BodyOptions(mono_max_step=0.0), b)
    assert (np.abs(np.diff(free)) / free[:-1]).max() > 1.5 * o.mono_max_step


def test_mono_silhouette_widening_alone_is_not_a_move():
    """The head's rows read 35 % wider for 80 frames (crossed hands held at the face: mono
    `cross` seed 7 read 64 -> 124 px for 80 frames) while the face detections stay: not the
    person stepping nearer, whatever its length; the distance stays."""
    o = BodyOptions()
    b = [o.head_silhouette_m * (1.35 if 20 <= i < 100 else 1.0) for i in range(120)]
    zs = _distances(o, b)
    assert np.abs(zs - 2.0).max() <= 0.05 * 2.0


def test_mono_hands_within_the_arms_reach():
    """Wherever a hand is seen, its 3D point lies within the arm's reach of its shoulder;
    a hand over the chest is in front of the trunk; the elbow keeps both bone lengths."""
    cal = _cal()
    o = BodyOptions()
    z = 2.0
    det = cal.fx * 0.155 / (z - 0.09)
    rng = np.random.default_rng(3)
    sh0 = np.asarray(BodyModel(cal, o).process(_head(cal, z), None, None,
                                               face_px=det)["left_shoulder"][1])
    (su, sv), = cal.project(sh0[None])
    r_px = cal.fx * sum(BodyModel(cal, o).arm_lengths()) / z
    for _ in range(60):  # hands around the shoulder, many near the edge of its reach
        bm = BodyModel(cal, o)
        ang, rad = rng.uniform(0, 2 * np.pi), r_px * np.sqrt(rng.uniform(0.5, 1.2))
        uv = (float(su + rad * np.cos(ang)), float(sv + rad * np.sin(ang)))
        out = bm.process(_head(cal, z), PartObservation(uv, None, 1.0), None, face_px=det)
        up, fo = bm.arm_lengths()
        hand, sh = np.asarray(out["left_hand"][1]), np.asarray(out["left_shoulder"][1])
        assert out["left_hand"][2] <= o.mono_confidence
        # the hand's point lies on its ray
        np.testing.assert_allclose(cal.project(hand[None])[0], uv, atol=1e-6)
        reach = np.linalg.norm(hand - sh)
        el = np.asarray(out["left_elbow"][1])
        d = cal.backproject(np.array([uv]), 1.0)[0]
        t = np.linspace(0.3, 5.0, 4000)
        nearest = np.linalg.norm(t[:, None] * d[None] - sh[None], axis=1).min()
        if nearest <= up + fo:  # the ray passes within reach: the hand is within reach
            assert reach <= up + fo + 1e-6
            assert np.linalg.norm(el - sh) == pytest.approx(up, abs=1e-6)
            assert np.linalg.norm(el - hand) == pytest.approx(fo, abs=1e-6)
        else:  # it does not: the ray's point nearest the shoulder
            assert reach <= nearest + 2e-3
    # a hand in front of the chest
    bm = BodyModel(cal, o)
    (u, v), = cal.project(np.array([[0.05, 0.0, z]]))
    out = bm.process(_head(cal, z), PartObservation((float(u), float(v)), None, 1.0), None,
                     face_px=det)
    assert out["left_hand"][1][2] <= out["torso"][1][2] - o.torso_behind_m


def test_mono_options_are_validated():
    with pytest.raises(ValueError):
        BodyOptions(mono_gate=0.5)
    with pytest.raises(ValueError):
        BodyOptions(head_silhouette_m=0.0)


def test_mono_redetections_are_smoothed():
    """Re-detections of the face (the detector's box varies by several per cent from one to
    the next) are combined by their median: without a silhouette the distance stays within
    2 % while single detections are up to 9 % off."""
    cal = _cal()
    z = 2.0
    w = cal.fx * 0.155 / (z - 0.09)
    bm = BodyModel(cal)
    zs = []
    for f in (1.0, 1.09, 0.93, 1.05, 0.96, 1.08, 0.99, 0.92, 1.03):
        for _ in range(5):  # a detection every few frames
            zs.append(bm.process(_head(cal, z), None, None, face_px=f * w)["head"][1][2])
    assert abs(zs[-1] - z) <= 0.02 * z
    single = [BodyModel(cal).process(_head(cal, z), None, None, face_px=f * w)["head"][1][2]
              for f in (1.09, 0.92)]
    assert max(abs(np.array(single) - z)) > 0.07 * z
