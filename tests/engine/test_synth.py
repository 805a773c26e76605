"""The synthetic studio: ground truth that agrees with the rendered pixels, bone lengths, faces
a Haar detector finds, stereo that triangulates back, determinism, every scenario."""

from __future__ import annotations

import json
import re
from pathlib import Path

import cv2
import numpy as np
import pytest

from tracker.errors import InputError
from tracker.synth import SCENARIOS, SyntheticSource, render_recording
from tracker.types import JOINTS

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def calm() -> SyntheticSource:
    return SyntheticSource("calm", "rgbd", frames=300, seed=0)


def _frontal_frames(src: SyntheticSource, frames, max_yaw=0.2):
    """Frames where the head faces the camera and no hand is near the face (from the pose)."""
    ch = src.plan.main
    cam = src.views[0].cam
    out = []
    for i in frames:
        main, _ = src._skeletons(float(i))
        if main is None:
            continue
        if abs(ch["head_yaw"][i] + ch["yaw"][i]) > max_yaw or abs(ch["head_pitch"][i]) > 0.25:
            continue
        head = main.joints["head"]
        uv = cam.project(np.array([main.joints[k] for k in ("head", "left_hand", "right_hand")]))
        r_head = 0.16 * cam.fx / head[2]  # about the head's height in pixels, and a margin
        if not (r_head < uv[0, 0] < src.width - r_head and r_head < uv[0, 1] < src.height - r_head):
            continue
        if all(np.linalg.norm(uv[k] - uv[0]) > 2.2 * r_head for k in (1, 2)):
            out.append(i)
    return out


def test_unknown_scenario_and_kind_name_the_valid_ones():
    with pytest.raises(InputError, match="calm.*gestures"):
        SyntheticSource("dance")
    with pytest.raises(InputError, match="rgbd"):
        SyntheticSource("calm", kind="lidar")
    assert SCENARIOS == ("calm", "fast", "cross", "sign", "intruder", "lights", "leave", "skin",
                         "gestures")


def test_frame_format_and_calibration(calm):
    f = calm.render(100)
    assert f.color.shape == (480, 640, 3) and f.color.dtype == np.uint8
    assert f.depth.shape == (480, 640) and f.depth.dtype == np.uint16 and f.right is None
    assert not f.color.flags.writeable
    cal = calm.calibration
    assert cal.kind == "rgbd" and cal.depth_scale == 0.001 and cal.size == (640, 480)
    assert calm.info.frames == 300 and calm.seekable and calm.info.fps == 30.0
    assert f.t == pytest.approx(100 / 30.0)


def test_first_30_frames_show_the_room_only_then_the_person_walks_in(calm):
    for i in (0, 10, 29):
        gt = calm.ground_truth(i)
        assert not gt.person and dict(gt.joints) == {}
    present = [calm.ground_truth(i).person for i in range(30, 300, 20)]
    assert present[-1] and sum(present) >= len(present) - 3
    # the empty frames really are empty: they match each other up to noise
    a = calm.render(5).color.astype(np.int16)
    b = calm.render(25).color.astype(np.int16)
    assert np.abs(cv2.blur(a, (9, 9)) - cv2.blur(b, (9, 9))).max() < 12
    # walking in: the head enters from outside the view
    xs = [calm.ground_truth(i).joints["head"].uv[0] for i in range(31, 90, 6) if calm.ground_truth(i).person]
    assert min(xs[0], 640 - xs[0]) < 60 or not (0 <= xs[0] < 640)
    p = SyntheticSource("calm", "rgbd", frames=40, seed=0, present=True, width=320, height=240)
    assert p.ground_truth(0).person


def test_ground_truth_lies_on_the_rendered_body(calm):
    """Head uv on skin-coloured face pixels; the depth there is the face, ~9 cm before the centre."""
    frames = _frontal_frames(calm, range(60, 300, 10))[:5]
    assert len(frames) >= 4
    K = calm.calibration.K
    for i in frames:
        f = calm.render(i)
        gt = calm.ground_truth(i)
        h = gt.joints["head"]
        u, v = (int(round(c)) for c in h.uv)
        ycc = cv2.cvtColor(f.color, cv2.COLOR_BGR2YCrCb)[v - 2:v + 3, u - 2:u + 3].reshape(-1, 3).mean(0)
        assert 133 <= ycc[1] <= 180 and 77 <= ycc[2] <= 135, f"frame {i}: not skin at the head ({ycc})"
        d = f.depth[v - 3:v + 4, u - 3:u + 4].astype(float)
        d = np.median(d[d > 0]) / 1000.0
        z = h.xyz[2]
        assert z - 0.13 < d < z - 0.05, f"frame {i}: depth {d:.3f} at the face, head centre z {z:.3f}"
        # the projection agrees with the calibration
        xyz = np.array(h.xyz)
        uv = (K @ xyz)[:2] / xyz[2]
        assert np.allclose(uv, h.uv, atol=1e-6)
        # boxes contain their uv and fit the part's size
        x, y, w, hh = h.box
        assert x <= h.uv[0] <= x + w and y <= h.uv[1] <= y + hh
        assert 0.1 < w * xyz[2] / K[0, 0] < 0.22
    # hands: their centre lies about 3 cm behind the skin seen at their uv
    checked = 0
    for i in range(62, 300, 11):
        if checked >= 6:
            break
        gt = calm.ground_truth(i)
        f = None
        for name in ("left_hand", "right_hand"):
            j = gt.joints[name]
            if not j.visible or j.box is None or j.box[2] < 12:
                continue
            f = f or calm.render(i)
            u, v = (int(round(c)) for c in j.uv)
            if not (3 <= u < 637 and 3 <= v < 477):
                continue
            d = f.depth[v - 2:v + 3, u - 2:u + 3].astype(float)
            if (d > 0).sum() < 5:
                continue
            d = np.median(d[d > 0]) / 1000.0
            if abs(d - j.xyz[2]) < 0.12:  # not occluded by the other hand
                assert j.xyz[2] - 0.07 < d < j.xyz[2] - 0.005, (i, name, d, j.xyz)
                checked += 1
    assert checked >= 5


def test_elbows_keep_their_bone_lengths_every_frame():
    for scen in ("calm", "fast", "cross", "sign", "gestures"):
        src = SyntheticSource(scen, "mono", frames=None, seed=3, width=320, height=240)
        up, fo = src.dims.upper_arm, src.dims.forearm
        for i in range(30, src.n, 3):
            main, _ = src._skeletons(float(i))
            if main is None:
                continue
            j = main.joints
            for side in ("left", "right"):
                a = np.linalg.norm(j[f"{side}_elbow"] - j[f"{side}_shoulder"])
                b = np.linalg.norm(j[f"{side}_hand"] - j[f"{side}_elbow"])
                assert a == pytest.approx(up, abs=1e-9) and b == pytest.approx(fo, abs=1e-9)
        gt = src.ground_truth(src.n - 1)
        j = {k: np.array(v.xyz) for k, v in gt.joints.items()}
        assert np.linalg.norm(j["left_elbow"] - j["left_shoulder"]) == pytest.approx(up, abs=1e-6)
        assert set(gt.joints) == set(JOINTS)


def test_left_is_the_persons_own_left(calm):
    gt = calm.ground_truth(200)
    j = gt.joints
    assert j["left_shoulder"].uv[0] > j["right_shoulder"].uv[0]
    assert j["left_shoulder"].xyz[0] > j["right_shoulder"].xyz[0]


def test_person_distance_is_realistic():
    for seed in range(4):
        s = SyntheticSource("calm", "mono", frames=120, seed=seed, present=True, width=320, height=240)
        z = s.ground_truth(60).joints["torso"].xyz[2]
        assert 1.2 <= z <= 2.5


def test_haar_fires_on_frontal_frames_of_calm(calm):
    cascade = cv2.CascadeClassifier(cv2.data.haarcascades + "haarcascade_frontalface_default.xml")
    frames = _frontal_frames(calm, range(61, 300, 8))
    assert len(frames) >= 6
    hits = 0
    for i in frames:
        f = calm.render(i)
        gt = calm.ground_truth(i)
        gray = cv2.cvtColor(f.color, cv2.COLOR_BGR2GRAY)
        det = cascade.detectMultiScale(gray, 1.1, 3, minSize=(20, 20))
        u, v = gt.joints["head"].uv
        hits += any(x <= u <= x + w and y <= v <= y + h for x, y, w, h in det)
    assert hits >= 0.6 * len(frames), f"Haar found the face in {hits} of {len(frames)} frontal frames"


def test_stereo_pairs_triangulate_back_to_the_ground_truth():
    src = SyntheticSource("calm", "stereo", frames=300, seed=2)
    cal = src.calibration
    assert 0.06 <= cal.baseline <= 0.12
    assert np.any(cal.D != 0) and np.any(cal.D2 != 0)
    ang = np.degrees(np.linalg.norm(cv2.Rodrigues(np.asarray(cal.R))[0]))
    assert 0.3 < ang < 2.0
    size = cal.size
    R1, R2, P1, P2, Q, _, _ = cv2.stereoRectify(cal.K, cal.D, cal.K2, cal.D2, size, cal.R, cal.T,
                                                alpha=0)
    m1 = cv2.initUndistortRectifyMap(cal.K, cal.D, R1, P1, size, cv2.CV_32FC1)
    m2 = cv2.initUndistortRectifyMap(cal.K2, cal.D2, R2, P2, size, cv2.CV_32FC1)
    frames = _frontal_frames(src, range(60, 300, 20), max_yaw=0.35)[:4]
    assert len(frames) >= 3
    for i in frames:
        f = src.render(i)
        gt = src.ground_truth(i)
        L = cv2.remap(cv2.cvtColor(f.color, cv2.COLOR_BGR2GRAY), *m1, cv2.INTER_LINEAR)
        R = cv2.remap(cv2.cvtColor(f.right, cv2.COLOR_BGR2GRAY), *m2, cv2.INTER_LINEAR)
        h = gt.joints["head"]
        ur, vr = cv2.undistortPoints(np.array([[h.uv]], np.float64), cal.K, cal.D, R=R1, P=P1)[0, 0]
        r = 9
        ui, vi = int(round(ur)), int(round(vr))
        tpl = L[vi - r:vi + r + 1, ui - r:ui + r + 1]
        strip = R[vi - r:vi + r + 1, max(ui - r - 160, 0):ui + r + 1]
        res = cv2.matchTemplate(strip, tpl, cv2.TM_CCOEFF_NORMED)[0]
        k = int(np.argmax(res))
        if 0 < k < len(res) - 1:  # sub-pixel parabola
            a, b, c = res[k - 1], res[k], res[k + 1]
            k = k + 0.5 * (a - c) / (a - 2 * b + c)
        u_right = max(ui - r - 160, 0) + k + r
        disp = ur - u_right
        X = Q @ np.array([ur, vr, disp, 1.0])
        X = R1.T @ (X[:3] / X[3])  # back into the left camera's frame
        head = np.array(h.xyz)
        # the matched surface point lies on the ray through the head's centre, ~9 cm in front of it
        ray = head / np.linalg.norm(head)
        assert np.linalg.norm(np.cross(X, ray)) < 0.03, (i, X, head)
        depth_gap = head @ ray - X @ ray
        assert 0.04 < depth_gap < 0.14, (i, depth_gap)
    # the ground truth's uv uses the left camera's distortion
    xyz = np.array(gt.joints["torso"].xyz)
    uv, _ = cv2.projectPoints(xyz[None], np.zeros(3), np.zeros(3), cal.K, cal.D)
    assert np.allclose(uv.ravel(), gt.joints["torso"].uv, atol=1e-3)


def test_raw_stereo_and_mono_images_are_really_distorted():
    """Straight room edges bend in the raw image: undistorting with D changes the picture."""
    src = SyntheticSource("calm", "mono", frames=40, seed=1)
    f = src.render(5)
    cal = src.calibration
    und = cv2.undistort(f.color, cal.K, cal.D)
    assert np.any(cal.D != 0) and f.depth is None and f.right is None
    diff = np.abs(und.astype(int) - f.color.astype(int)).mean()
    assert diff > 2.0


def test_deterministic_per_seed_and_seekable():
    a = SyntheticSource("fast", "rgbd", frames=80, seed=5, width=320, height=240)
    b = SyntheticSource("fast", "rgbd", frames=80, seed=5, width=320, height=240)
    c = SyntheticSource("fast", "rgbd", frames=80, seed=6, width=320, height=240)
    fa = a.render(60)
    a.seek(10)
    first = a.read()
    assert first.index == 10
    fb = b.render(60)
    assert np.array_equal(fa.color, fb.color) and np.array_equal(fa.depth, fb.depth)
    assert a.ground_truth(60) == b.ground_truth(60)
    assert not np.array_equal(fa.color, c.render(60).color)
    # re-rendering after other frames gives the same image
    b.render(3)
    assert np.array_equal(b.render(60).color, fa.color)
    with pytest.raises(InputError):
        a.seek(80)


def test_read_to_the_end_and_loop():
    s = SyntheticSource("calm", "mono", frames=3, seed=0, width=160, height=120)
    assert [f.index for f in s] == [0, 1, 2]
    s2 = SyntheticSource("calm", "mono", frames=2, seed=0, loop=True, width=160, height=120)
    assert [s2.read().index for _ in range(5)] == [0, 1, 0, 1, 0]
    assert s2.info.frames is None


def test_depth_noise_holes_and_range():
    src = SyntheticSource("calm", "rgbd", frames=60, seed=4, width=320, height=240)
    f1, f2 = src.render(10), src.render(11)
    d1, d2 = f1.depth.astype(float), f2.depth.astype(float)
    both = (d1 > 0) & (d2 > 0)
    assert 0.001 < 1 - both.mean() < 0.3  # some holes, not mostly holes
    diff = (d1 - d2)[both] / 1000.0
    z = d1[both] / 1000.0
    # noise grows with distance, like sigma = 2.85e-3 z^2 (difference of two frames: sqrt(2) x)
    near, far = z < np.percentile(z, 30), z > np.percentile(z, 70)
    s_near = np.std(diff[near]) / np.sqrt(2) / np.mean(z[near] ** 2)
    s_far = np.std(diff[far]) / np.sqrt(2) / np.mean(z[far] ** 2)
    assert 1.5e-3 < s_near < 5e-3 and 1.5e-3 < s_far < 5e-3


@pytest.mark.filterwarnings("error::RuntimeWarning")
def test_every_scenario_renders_with_consistent_ground_truth():
    for scen in SCENARIOS:
        src = SyntheticSource(scen, "rgbd", frames=None, seed=7, width=320, height=240)
        assert src.n >= 300
        for i in (0, 29, src.n // 2, src.n - 1):
            f = src.render(i)
            gt = src.ground_truth(i)
            assert f.index == i and f.color.shape == (240, 320, 3)
            if i < 30:
                assert not gt.person
            if gt.person:
                assert set(gt.joints) == set(JOINTS)
                for name in ("head", "left_hand", "right_hand"):
                    j = gt.joints[name]
                    if j.visible:
                        assert j.box is not None and j.box[2] > 0 and j.box[3] > 0
        assert not src.ground_truth(0).person


def test_leave_and_intruder_and_lights_do_what_they_say():
    lv = SyntheticSource("leave", "mono", frames=None, seed=1, width=160, height=120)
    seen = [bool(lv.plan.main["present"][i]) for i in range(lv.n)]
    changes = sum(1 for a, b in zip(seen, seen[1:]) if a != b)
    assert changes >= 3  # in, out, in again
    it = SyntheticSource("intruder", "mono", frames=None, seed=1, width=160, height=120)
    assert it.plan.other is not None and it.plan.other["present"].sum() > 30
    assert np.all(it.plan.other["z"][it.plan.other["present"] > 0] > it.plan.main["z"].max())
    li = SyntheticSource("lights", "mono", frames=None, seed=1, width=160, height=120)
    assert li.plan.gain.max() / li.plan.gain.min() > 1.5
    assert np.ptp(li.plan.tint[:, 0] / li.plan.tint[:, 2]) > 0.2


def _vocabulary() -> set[str]:
    text = (ROOT / "docs" / "gesture-vocabulary.md").read_text(encoding="utf-8")
    names = set()
    for line in text.splitlines():
        m = re.match(r"\|\s*([a-z_ /]+?)\s*\|\s*(left|both)", line)
        if m:
            names.update(n.strip() for n in m.group(1).split("/"))
    return names


def test_gestures_scenario_labels_every_gesture_with_rests_and_clear_motion():
    src = SyntheticSource("gestures", "mono", frames=None, seed=0, width=320, height=240)
    labels = src.gestures()
    vocab = _vocabulary()
    assert len(vocab) == 11
    names = [g.name for g in labels]
    assert names[0] == "engage"
    assert vocab <= set(names)
    for a, b in zip(labels, labels[1:]):
        assert b.start - a.end >= 30, (a, b)  # >= 1 s of rest between gestures
    for g in labels:
        assert g.end < src.n and g.start < g.end
        s, e = src.ground_truth(g.start), src.ground_truth(g.end)
        if g.hand in ("left", "right"):
            h = g.hand + "_hand"
            d = np.array(e.joints[h].xyz) - np.array(s.joints[h].xyz)
            dur = (g.end - g.start) / 30.0
            if g.name.startswith("swipe"):
                axis, sign = {"swipe_left": (0, 1), "swipe_right": (0, -1), "swipe_up": (1, -1),
                              "swipe_down": (1, 1)}[g.name]
                assert sign * d[axis] >= 0.30 and dur <= 0.6, (g, d)
                others = [abs(d[k]) for k in range(3) if k != axis]
                assert max(others) < 0.5 * abs(d[axis]), (g, d)
            elif g.name in ("push", "pull"):
                assert (-d[2] if g.name == "push" else d[2]) >= 0.2 and dur <= 0.6, (g, d)
        elif g.name in ("spread", "pinch", "clap"):
            def gap(gt):
                return np.linalg.norm(np.array(gt.joints["left_hand"].xyz) - np.array(gt.joints["right_hand"].xyz))
            change = gap(e) - gap(s)
            if g.name == "spread":
                assert change >= 0.25
            elif g.name == "pinch":
                assert change <= -0.25
            else:
                assert gap(e) < 0.12 and gap(s) >= 0.30 and (g.end - g.start) / 30 <= 0.5
    raise_ = next(g for g in labels if g.name == "raise_hand")
    mid = src.ground_truth((raise_.start + raise_.end) // 2 + 5)
    assert mid.joints["head"].xyz[1] - mid.joints[raise_.hand + "_hand"].xyz[1] >= 0.10


def test_sign_needs_the_shared_tracks(monkeypatch, tmp_path, shared_data):
    monkeypatch.setenv("BODYDESK_SHARED_DATA", str(tmp_path))
    with pytest.raises(InputError, match="BODYDESK_SHARED_DATA"):
        SyntheticSource("sign", "mono", frames=40, width=160, height=120)
    monkeypatch.setenv("BODYDESK_SHARED_DATA", str(shared_data))
    s = SyntheticSource("sign", "mono", frames=200, seed=0, width=160, height=120)
    assert np.ptp(s.plan.main["rhy"][60:]) > 0.1  # the real hand moves


@pytest.mark.slow
def test_render_recording_writes_a_readable_recording(tmp_path):
    from tracker.recording import RecordingReader

    out = render_recording("calm", tmp_path / "rec", kind="stereo", frames=35, seed=1)
    assert out == tmp_path / "rec"
    meta = json.loads((out / "meta.json").read_text())
    assert meta["kind"] == "stereo" and meta["frames"] == 35
    rd = RecordingReader(out)
    gts = rd.ground_truth()
    src = SyntheticSource("calm", "stereo", frames=35, seed=1)
    assert len(gts) == 35 and not gts[0].person and gts[34] == src.ground_truth(34)
    f = rd.frame(34)
    assert f.kind == "stereo" and np.array_equal(f.color, src.render(34).color)
    assert np.allclose(rd.calibration.T, src.calibration.T)
    with pytest.raises(InputError):
        render_recording("calm", out, kind="rgbd", frames=2)  # exists: needs overwrite


def test_cli_synth(tmp_path, capsys):
    from app.cli import main

    assert main(["synth", "gestures", str(tmp_path / "g"), "--kind", "mono", "--frames", "32",
                 "--seed", "2"]) == 0
    assert (tmp_path / "g" / "groundtruth.jsonl").is_file()
    assert main(["synth", "nope", str(tmp_path / "x")]) == 2
    assert "calm" in capsys.readouterr().err


def test_gestures_scenario_moves_between_gestures_do_not_look_like_gestures():
    """Between labels (after engaging), no hand travels like a swipe, push or pull would."""
    src = SyntheticSource("gestures", "mono", frames=None, seed=1, width=160, height=120)
    labels = src.gestures()
    hands = {"left_hand": [], "right_hand": []}
    for i in range(src.n):
        main, _ = src._skeletons(float(i))
        for k in hands:
            hands[k].append(main.joints[k] if main is not None else np.full(3, np.nan))
    w = 18  # 0.6 s
    start = labels[0].end
    spurious = []
    for name, p in hands.items():
        p = np.array(p)
        d = p[w:] - p[:-w]
        for i in range(start, len(d)):
            if np.isnan(d[i]).any():
                continue
            a = np.abs(d[i])
            swipe = any(a[ax] >= 0.3 and max(a[k] for k in range(3) if k != ax) < 0.5 * a[ax]
                        for ax in (0, 1))
            if not (swipe or a[2] >= 0.2):
                continue
            # a window overlapping a labelled gesture is that gesture (or raising the hand)
            if not any(g.start - w <= i <= g.end for g in labels):
                spurious.append((name, i))
    assert not spurious, spurious[:5]


def test_spec_reopens_the_same_scene_and_realtime_paces():
    import time

    from tracker.sources.spec import parse_synthetic

    s = SyntheticSource("cross", "stereo", frames=50, seed=4, present=True, width=160, height=120)
    assert s.info.spec == "synthetic:cross?kind=stereo&seed=4&frames=50&present=1"
    name, kw = parse_synthetic(s.info.spec, s.info.spec.split(":", 1)[1])
    assert name == "cross" and kw == {"kind": "stereo", "seed": 4, "frames": 50, "present": True}
    assert SyntheticSource("calm").info.spec == "synthetic:calm"
    rt = SyntheticSource("calm", "mono", frames=6, seed=0, realtime=True, width=160, height=120)
    t0 = time.monotonic()
    n = sum(1 for _ in rt)
    assert n == 6 and time.monotonic() - t0 >= 5 / 30.0 - 1e-3


def test_region_only_colour_path_matches_the_plain_full_frame_pipeline():
    from tracker.synth.render import composite
    from tracker.synth.source import StudioOptions

    src = SyntheticSource("calm", "mono", frames=120, seed=3, present=True, width=320, height=240,
                          options=StudioOptions(shadow_strength=0.0))
    view = src.views[0]
    main, other = src._skeletons(60.0)
    layer = src._layer(view, 0, (main, other))
    assert layer.roi is not None
    fast = src._capture_color(view, [layer], view.sensor.noise.draw(np.random.default_rng(1)), 1.0,
                              None, None)
    full = view.bg_color.copy()
    composite(view.bg_color, view.bg_z, layer, full, None)
    plain = view.sensor.capture(view.cam.to_raw(full), np.random.default_rng(1))
    diff = np.abs(fast.astype(int) - plain.astype(int))
    assert diff.max() <= 2 and diff.mean() < 0.05


def test_fast_has_motion_blur_and_lights_change_the_image():
    fast = SyntheticSource("fast", "mono", frames=None, seed=2, width=320, height=240)
    blurred = [i for i in range(40, fast.n, 4)
               if len(fast._subsamples(i, fast._skeletons(float(i))[0])) > 1]
    assert len(blurred) >= 5
    li = SyntheticSource("lights", "rgbd", frames=None, seed=1, width=160, height=120)
    g = li.plan.gain
    dark, bright = int(np.argmin(g)), int(np.argmax(g))
    a = li.render(dark).color.astype(float)
    b = li.render(bright).color.astype(float)
    assert b.mean() > 1.3 * a.mean()
    ratio = lambda im: im[..., 0].mean() / im[..., 2].mean()  # blue / red
    assert abs(ratio(a) - ratio(b)) > 0.05


def test_primitive_boxes_contain_their_whole_outline(rng):
    from tracker.synth.camera import VirtualCamera
    from tracker.synth.geometry import ELLIPSOID, Prim, cast_ellipsoid
    from tracker.synth.render import prim_bbox

    cam = VirtualCamera(np.array([[500.0, 0, 160], [0, 500, 120], [0, 0, 1]]), np.zeros(5), 320, 240)
    for _ in range(40):
        R, _ = cv2.Rodrigues(rng.normal(size=3))
        c = np.array([rng.uniform(-0.4, 0.4), rng.uniform(-0.3, 0.3), rng.uniform(0.8, 2.5)])
        radii = rng.uniform(0.02, 0.25, 3)
        p = Prim(ELLIPSOID, "skin", "x", c=c, R=R, radii=radii)
        t = cast_ellipsoid(cam.xn, cam.yn, c, R, radii)
        rows, cols = np.nonzero(np.isfinite(t))
        b = prim_bbox(cam, p)
        if rows.size == 0:
            continue
        assert b is not None
        assert b[0] <= cols.min() and cols.max() < b[2] and b[1] <= rows.min() and rows.max() < b[3]
        # and it is tight: at most a few pixels of slack
        assert cols.min() - b[0] <= 3 and b[2] - cols.max() <= 4


def _reference_capsule(xn, yn, a, b, r):
    """Nearest hit of the rays (xn, yn, 1) on a capsule, in float64: cylinder part, both caps."""
    X, Y = np.meshgrid(np.asarray(xn, np.float64), np.asarray(yn, np.float64))
    d = np.stack([X, Y, np.ones_like(X)], axis=-1)
    best = np.full(X.shape, np.inf)
    for c in (a, b):  # caps: spheres at the ends
        bb = d @ c
        h = bb * bb - (d * d).sum(-1) * (c @ c - r * r)
        t = (bb - np.sqrt(np.maximum(h, 0))) / (d * d).sum(-1)
        best = np.where((h >= 0) & (t > 0), np.minimum(best, t), best)
    ax = (b - a) / np.linalg.norm(b - a)
    dp = d - (d @ ax)[..., None] * ax  # perpendicular parts
    op = -a - (-a @ ax) * ax
    A = (dp * dp).sum(-1)
    B = (dp * op).sum(-1)
    C = op @ op - r * r
    h = B * B - A * C
    with np.errstate(invalid="ignore", divide="ignore"):
        t = (-B - np.sqrt(np.maximum(h, 0))) / A
        s = (t[..., None] * d - a) @ ax
        ok = (h >= 0) & (A > 1e-12) & (s >= 0) & (s <= np.linalg.norm(b - a)) & (t > 0)
    return np.where(ok, np.minimum(best, t), best)


def test_casters_match_a_double_precision_reference(rng):
    from tracker.synth.geometry import cast_capsule, cast_ellipsoid

    xn = (np.arange(200) - 100) / 400.0
    yn = (np.arange(160) - 80) / 400.0
    hits = disagree = 0
    errs = []
    for k in range(60):
        a = np.array([rng.uniform(-0.2, 0.2), rng.uniform(-0.15, 0.15), rng.uniform(0.9, 2.5)])
        b = a * rng.uniform(1.05, 1.3) if k % 6 == 0 else a + rng.normal(size=3) * 0.2  # k % 6: along a ray
        if b[2] < 0.5:
            b[2] = 0.5
        r = rng.uniform(0.008, 0.08)
        ours = cast_capsule(xn, yn, a, b, r).astype(np.float64)
        ref = _reference_capsule(xn, yn, a, b, r)
        fo, fr = np.isfinite(ours), np.isfinite(ref)
        hits += int(fr.sum())
        disagree += int((fo != fr).sum())
        m = fo & fr
        errs.append(np.abs(ours[m] - ref[m]))
        if k % 6 == 0:  # seen end-on: the near cap is hit around the axis' image
            u = int(round(a[0] / a[2] * 400 + 100))
            v = int(round(a[1] / a[2] * 400 + 80))
            if 0 <= u < 200 and 0 <= v < 160:
                assert fo[v, u] and abs(ours[v, u] - ref[v, u]) < 1e-3
    for _ in range(30):
        R, _ = cv2.Rodrigues(rng.normal(size=3))
        c = np.array([rng.uniform(-0.2, 0.2), rng.uniform(-0.15, 0.15), rng.uniform(0.9, 2.5)])
        radii = rng.uniform(0.02, 0.2, 3)
        ours = cast_ellipsoid(xn, yn, c, R, radii).astype(np.float64)
        X, Y = np.meshgrid(xn, yn)
        d = np.stack([X, Y, np.ones_like(X)], axis=-1) @ R / radii  # rays in the unit-sphere frame
        o = (-c) @ R / radii
        A, B, C = (d * d).sum(-1), d @ o, o @ o - 1
        h = B * B - A * C
        ref = np.where(h >= 0, (-B - np.sqrt(np.maximum(h, 0))) / A, np.inf)
        fo, fr = np.isfinite(ours), np.isfinite(ref)
        hits += int(fr.sum())
        disagree += int((fo != fr).sum())
        m = fo & fr
        errs.append(np.abs(ours[m] - ref[m]))
    e = np.concatenate(errs)
    assert hits > 50000
    assert disagree < 2e-3 * hits  # only grazing pixels on the outline may flip
    assert np.quantile(e, 0.999) < 1e-3 and np.median(e) < 1e-5  # metres


def test_bench_against_a_revision_renders_both_and_names_a_bad_one(capsys):
    from tracker.synth.bench import compare, main

    r = compare("HEAD", "calm", "mono", 2, 0, 160, 120)
    assert r["fps_old"] > 0 and r["fps_new"] > 0 and r["speedup"] > 0
    assert r["diff_mean"] < 1.0  # the committed studio renders (nearly) the same images
    assert main(["--against", "no-such-revision", "--frames", "1"]) == 2
    assert "no-such-revision" in capsys.readouterr().err


def test_batched_casters_and_shadow_rays_give_the_same_numbers(rng):
    from tracker.synth.geometry import (Prim, CAPSULE, ELLIPSOID, cast_capsule, cast_capsules,
                                        segments_hit_capsule, segments_hit_ellipsoid,
                                        segments_hit_prims)

    xn = (np.arange(90) - 45) / 500.0
    yn = (np.arange(70) - 35) / 500.0
    a = np.array([rng.uniform(-0.05, 0.05, 5), rng.uniform(-0.05, 0.05, 5), rng.uniform(1.0, 2.0, 5)]).T
    b = a + rng.normal(size=(5, 3)) * 0.05
    r = rng.uniform(0.006, 0.02, 5)
    ts = cast_capsules(xn, yn, a, b, r)
    assert ts is not None and ts.shape == (5, 70, 90)
    for k in range(5):  # byte for byte what one call at a time gives
        assert np.array_equal(ts[k], cast_capsule(xn, yn, a[k], b[k], r[k]))
    assert np.isfinite(ts).any()
    # shadow segments against a mixed list of primitives, all pairs at once
    prims = [Prim(CAPSULE, "skin", "x", a=a[k], b=b[k], r=float(r[k])) for k in range(5)]
    for _ in range(3):
        R, _ = cv2.Rodrigues(rng.normal(size=3))
        prims.append(Prim(ELLIPSOID, "shirt", "y", c=np.array([rng.uniform(-0.1, 0.1), 0.0, 1.5]),
                          R=R, radii=rng.uniform(0.03, 0.15, 3)))
    L = np.array([0.3, -1.0, 0.2])
    D = (np.array([rng.uniform(-0.3, 0.3, 400), rng.uniform(-0.2, 0.2, 400), np.full(400, 2.0)]).T
         - L).astype(np.float32)
    ell = np.array([p.kind == ELLIPSOID for p in prims])
    kk = np.repeat(np.arange(len(prims)), len(D))
    jj = np.tile(np.arange(len(D)), len(prims))
    got = segments_hit_prims(L, D[jj], kk, prims, ell)
    want = np.concatenate([segments_hit_ellipsoid(L, D, p.c, p.R, p.radii) if p.kind == ELLIPSOID
                           else segments_hit_capsule(L, D, p.a, p.b, p.r) for p in prims])
    assert np.array_equal(got, want) and 0 < got.sum() < got.size


def test_shared_still_parts_render_like_the_whole_list():
    from tracker.synth.render import render_people, render_people_shared

    src = SyntheticSource("calm", "stereo", frames=120, seed=1, present=True, width=320, height=240)
    view = src.views[1]
    looks = {0: src.look, 1: src.other_look}
    a = src._prims(view, 1, src._skeletons(70.0))
    b = src._prims(view, 1, src._skeletons(70.5))
    still = [p for p in a if "hand" not in p.part and "forearm" not in p.part]
    moving = [[p for p in x if "hand" in p.part or "forearm" in p.part] for x in (a, b)]
    layers = render_people_shared(view.cam, still, moving, looks, view.light)
    for ly, mv in zip(layers, moving):
        ref = render_people(view.cam, still + mv, looks, view.light)
        u0, v0, u1, v1 = ref.roi
        lu, lv = u0 - ly.roi[0], v0 - ly.roi[1]
        z = ly.z[lv:lv + v1 - v0, lu:lu + u1 - u0]
        assert np.array_equal(z, ref.z)
        assert np.array_equal(ly.color[lv:lv + v1 - v0, lu:lu + u1 - u0], ref.color)
        assert np.array_equal(ly.pid[lv:lv + v1 - v0, lu:lu + u1 - u0], ref.pid)
        outside = np.ones(ly.z.shape, bool)
        outside[lv:lv + v1 - v0, lu:lu + u1 - u0] = False
        assert np.isinf(ly.z[outside]).all()
    assert not np.array_equal(layers[0].z, layers[1].z)  # the hands did move


def test_still_parts_and_two_threads_keep_frames_deterministic_and_truth_exact():
    from tracker.synth.source import StudioOptions

    kw = dict(frames=None, seed=2, width=320, height=240)
    base = SyntheticSource("fast", "stereo", **kw)
    blurred = [i for i in range(60, base.n, 3)
               if len(base._subsamples(i, base._skeletons(float(i))[0])) > 1][:6]
    assert len(blurred) >= 3
    one_thread = SyntheticSource("fast", "stereo", options=StudioOptions(parallel_views=False), **kw)
    exact = SyntheticSource("fast", "stereo", options=StudioOptions(still_px=0.0), **kw)
    shared = 0
    for i in blurred + [blurred[0] - 1]:
        f = base.render(i)
        g = one_thread.render(i)
        assert np.array_equal(f.color, g.color) and np.array_equal(f.right, g.right)
        e = exact.render(i)
        assert base.ground_truth(i) == exact.ground_truth(i)
        for x, y in ((f.color, e.color), (f.right, e.right)):
            d = np.abs(x.astype(int) - y.astype(int))
            assert d.mean() < 0.05 and np.mean(d > 4) < 1e-3
        times = base._subsamples(i, base._skeletons(float(i))[0])
        if len(times) > 1:
            prims = [base._prims(base.views[0], 0, base._skeletons(t)) for t in (times[0], times[-1])]
            st = base._still(base.views[0], prims[0], prims[1], prims[0])
            shared += int(st is not None and st.any() and not st.all())
    assert shared >= 1  # the shared path was taken
    again = SyntheticSource("fast", "stereo", **kw).render(blurred[1])
    assert np.array_equal(again.right, base.render(blurred[1]).right)
