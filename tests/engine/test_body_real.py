"""The 3D body model on real Kinect depth: Skeltrack's 12 frames of one person's upper body
(background removed, all seven upper-body joints in view, no joint coordinates). The head and
hands are found from the depth silhouette here (a stand-in for the trackers); the assertions
are plausibility: shoulders below the head and level, at the person's depth, elbows on the
person's surface, bone lengths kept."""

import math

import numpy as np
import pytest

from tracker.body import BodyImages, BodyModel, BodyOptions, PartObservation
from tracker.calib import Calibration

FOLDER = "kinect_depth_upper_body_skeltrack"
W, H = 640, 480


def _frames(shared_data):
    files = sorted((shared_data / FOLDER).glob("depth-data-*.u16le.raw"))
    assert len(files) == 12
    for f in files:
        d = np.fromfile(f, "<u2").reshape(H, W).astype(np.float32) / 1000.0
        yield f.name, np.where(d > 0, d, np.nan)


def _cal():
    # Kinect v1 depth camera: fx = fy = 525 px at 640x480 (62.7 degrees horizontal)
    return Calibration.from_fov("rgbd", W, H, math.degrees(2 * math.atan(320 / 525.0)),
                                depth_scale=0.001)


def _parts(cal, depth, opt):
    """Head: the top of the silhouette above the trunk's column; hands: the person's points
    farthest from the chest on each side of the trunk (the arms' ends)."""
    fg = np.isfinite(depth)
    rows = np.nonzero(fg.any(axis=1))[0]
    # the trunk's column: the median column of the lower half of the silhouette
    ys, xs = np.nonzero(fg[(rows[0] + rows[-1]) // 2:])
    col = int(np.median(xs))
    z0 = float(np.nanmedian(depth[fg]))
    band = max(3, int(cal.fx * 0.06 / z0))  # 6 cm either side of the trunk's column
    top = int(np.nonzero(fg[:, col - band:col + band + 1].any(axis=1))[0][0])
    hv = top + cal.fy * 0.11 / z0  # the head's centre about 11 cm below its top
    face = depth[int(hv) - band:int(hv) + band, col - band:col + band]
    head = PartObservation((float(col), float(hv)), float(np.nanmedian(face)), 1.0,
                           cal.fx * 0.15 / z0)
    vv, uu = np.nonzero(fg)
    pts = cal.backproject(np.stack([uu, vv], 1).astype(float), depth[vv, uu])
    chest = cal.backproject(np.array([[col, hv + cal.fy * 0.35 / z0]]), z0)[0]
    d = np.linalg.norm(pts - chest, axis=1)
    hands = {}
    for side, sel in (("left", uu > col + band), ("right", uu < col - band)):
        if sel.sum() < 50:
            hands[side] = None
            continue
        i = np.flatnonzero(sel)[np.argmax(d[sel])]
        hands[side] = PartObservation((float(uu[i]), float(vv[i])), float(depth[vv[i], uu[i]]),
                                      1.0)
    return head, hands["left"], hands["right"]


@pytest.fixture(scope="module")
def results(shared_data):
    cal = _cal()
    opt = BodyOptions()
    out = []
    for name, depth in _frames(shared_data):
        bm = BodyModel(cal, opt)
        head, lh, rh = _parts(cal, depth, opt)
        res = bm.process(head, lh, rh, images=BodyImages(depth, np.isfinite(depth), 1.0))
        out.append((name, depth, res, bm.arm_lengths(), (lh, rh)))
    return cal, opt, out


def test_shoulders_below_the_head_level_and_on_the_person(results):
    cal, opt, out = results
    shoulders_on = 0
    for name, depth, res, *_ in out:
        hd = np.asarray(res["head"][1])
        ls, rs = np.asarray(res["left_shoulder"][1]), np.asarray(res["right_shoulder"][1])
        assert ls[1] > hd[1] + 0.1 and rs[1] > hd[1] + 0.1, name  # y down
        assert abs(ls[1] - rs[1]) < 0.05, name
        assert ls[0] > hd[0] > rs[0], name
        assert abs((ls[0] - hd[0]) - (hd[0] - rs[0])) < 0.08, name
        # on the person's depth: the person's surface within 15 cm of each shoulder joint
        # (counted: this test's head finder is crude and is off the trunk's axis on a frame)
        for s in (ls, rs):
            (u, v), = cal.project(s[None])
            win = depth[int(v) - 6:int(v) + 7, int(u) - 6:int(u) + 7]
            on = np.isfinite(win).any() and abs(s[2] - np.nanmedian(win)) < 0.15
            shoulders_on += int(on)
        # the torso: behind the chest's surface, at the person's depth
        t = np.asarray(res["torso"][1])
        assert t[1] > ls[1], name
        assert abs(t[2] - float(np.nanmedian(depth))) < 0.25, name
    assert shoulders_on >= 20, shoulders_on  # of 24 (measured: 21)


def test_elbows_on_the_person_and_bone_lengths_kept(results):
    cal, opt, out = results
    on_surface = total = 0
    for name, depth, res, (up, fo), parts in out:
        for side, part in zip(("left", "right"), parts):
            if res[f"{side}_elbow"] is None:
                continue
            e = np.asarray(res[f"{side}_elbow"][1])
            s, h = np.asarray(res[f"{side}_shoulder"][1]), np.asarray(res[f"{side}_hand"][1])
            dist = np.linalg.norm(h - s)
            # a hand whose depth the model refused (beyond the reach: put on its ray, with a
            # lower confidence) is a wrong hand when its ray misses the forearm's sphere round
            # the elbow the image gave: the upper arm is kept, the forearm cannot be
            refused = res[f"{side}_hand"][2] < part.confidence - 1e-9
            if refused:
                assert np.linalg.norm(e - s) == pytest.approx(up, abs=1e-6), name
            elif dist < up + fo:  # a bent arm: both lengths exactly
                assert np.linalg.norm(e - s) == pytest.approx(up, abs=1e-6), name
                assert np.linalg.norm(e - h) == pytest.approx(fo, abs=1e-6), name
            (u, v), = cal.project(e[None])
            total += 1
            if 0 <= u < W and 0 <= v < H:
                win = depth[max(int(v) - 4, 0):int(v) + 5, max(int(u) - 4, 0):int(u) + 5]
                if np.isfinite(win).any() and abs(np.nanmedian(win) - e[2]) < 0.15:
                    on_surface += 1
    assert total >= 20
    # the hands here are the silhouette's far ends (the trunk's bottom on some frames: a wrong
    # hand, with a wrong elbow); measured 15 of 24
    assert on_surface >= 0.6 * total, (on_surface, total)


@pytest.mark.slow
def test_real_recording_shoulders_on_the_person_as_they_turn(shared_data):
    """The whole tracker on the real Kinect recording of a person turning round (their depth
    is not registered to the colour: the silhouette is offset). The shoulders must lie on the
    person's (colour) mask on most frames: with the frontal proportions alone they fell off
    it whenever the person was turned (measured 37 / 25 % of frames; with the silhouette's
    width around the face's column 73 / 62 % in session 2, 59 / 60 % since the head box is
    framed from the detection's size (6b1902d); session 4: centred on the silhouette's
    midline, and from the depth layer while no foreground is learned yet (the person is there
    from frame 0): 82 / 84 %; with the joints 1.8 cm below the acromion's height: 98 / 99 %);
    the torso on nearly all (96 %: the mask ends at row 463, above the torso on 4 frames)."""
    import cv2
    from dataclasses import replace

    from tracker.pipeline import Tracker, TrackerOptions
    from tracker.types import Frame

    root = shared_data / "rgbd_kinect_person_upper_body_uva_cv2"
    cal = Calibration.from_fov("rgbd", W, H, 60.0, depth_scale=0.001)
    cal = replace(cal, K=np.array([[525.0, 0, 320], [0, 525.0, 240], [0, 0, 1]]))
    tr = Tracker(cal, TrackerOptions(), seed=0)
    on = np.zeros(3)
    n = 0
    for i in range(100):
        c = cv2.imread(str(root / f"{i:010d}.jpg"))
        d = cv2.imread(str(root / f"{i:010d}_depth.png"), cv2.IMREAD_UNCHANGED)
        mask = cv2.imread(str(root / f"{i:010d}_mask.jpg"), cv2.IMREAD_GRAYSCALE) > 127
        j = tr.process(Frame(i, i / 30.0, c, d)).joints
        if j["head"] is None:
            continue
        n += 1
        for k, name in enumerate(("left_shoulder", "right_shoulder", "torso")):
            u, v = (int(round(x)) for x in j[name].uv)
            on[k] += 0 <= u < W and 0 <= v < H and bool(mask[v, u])
        hd, t = np.asarray(j["head"].xyz), np.asarray(j["torso"].xyz)
        assert 0.3 < t[1] - hd[1] < 0.6  # the torso under the head, metric
    assert n >= 90
    frac = on / n
    assert frac[0] >= 0.9 and frac[1] >= 0.9 and frac[2] >= 0.95, frac


def test_real_one_camera_head_distance_from_the_silhouette(shared_data):
    """One camera on real people: the head's distance from the breadth of the person's real
    (depth) silhouette, given no depth and a face detection framed 1.3 x wider than the
    model assumes. Against the depth of the head: within 15 % on at least 9 of the 12 frames
    (measured 10, at 0.85-0.90 x: this person's head silhouette is 0.20 m broad, the model
    takes 0.18 m), where the detection alone is 22 % near."""
    cal = _cal()
    opt = BodyOptions()
    good = 0
    for name, depth in _frames(shared_data):
        head, _, _ = _parts(cal, depth, opt)
        z_true = head.depth + opt.head_behind_m
        det = 1.3 * cal.fx * opt.face_width_m / head.depth
        mono = PartObservation(head.uv, None, 1.0, det)
        bm = BodyModel(cal, opt)
        for _ in range(opt.distance_min_samples + 1):
            out = bm.process(mono, None, None, images=BodyImages(None, np.isfinite(depth), 1.0),
                             face_px=det)
        z = out["head"][1][2]
        blind = BodyModel(cal, opt).process(mono, None, None, face_px=det)["head"][1][2]
        assert abs(blind / z_true - 1) > 0.2, name
        good += abs(z / z_true - 1) <= 0.15
    assert good >= 9, good


@pytest.mark.slow
def test_real_recording_one_camera_head_distance(shared_data):
    """The whole tracker with colour only on the real Kinect recording (the person is there
    from the first frame: the colour-only foreground floods 20-60 % of the image, the
    silhouette is refused by the gate and the face detections give the distance), against
    the tracker with depth: the median ratio within 25 % and three quarters of the frames
    within 30 % (measured: 1.20 and 79 % within 25 %; the person turns round, so the
    acquisition's and the re-checks' faces are turned and narrow: 79 and 70 px against 109 px
    frontal). A face width passed wrongly (the head box's factor) gives 1.47."""
    import cv2
    from dataclasses import replace

    from tracker.pipeline import Tracker, TrackerOptions
    from tracker.types import Frame

    root = shared_data / "rgbd_kinect_person_upper_body_uva_cv2"
    K = np.array([[525.0, 0, 320], [0, 525.0, 240], [0, 0, 1]])
    cal_d = replace(Calibration.from_fov("rgbd", W, H, 60.0, depth_scale=0.001), K=K)
    cal_m = replace(Calibration.from_fov("mono", W, H, 60.0), K=K)
    td, tm = Tracker(cal_d, TrackerOptions(), seed=0), Tracker(cal_m, TrackerOptions(), seed=0)
    ratio = []
    for i in range(100):
        c = cv2.imread(str(root / f"{i:010d}.jpg"))
        d = cv2.imread(str(root / f"{i:010d}_depth.png"), cv2.IMREAD_UNCHANGED)
        a = td.process(Frame(i, i / 30.0, c, d)).joints["head"]
        b = tm.process(Frame(i, i / 30.0, c)).joints["head"]
        if a is not None and b is not None and a.xyz is not None and b.xyz is not None:
            ratio.append(b.xyz[2] / a.xyz[2])
            assert b.confidence <= BodyOptions().mono_confidence
    ratio = np.array(ratio)
    assert ratio.size >= 80
    assert abs(np.median(ratio) - 1) <= 0.25, np.median(ratio)
    assert np.mean(np.abs(ratio - 1) <= 0.3) >= 0.75
