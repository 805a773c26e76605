"""Evaluation: crafted ground truth and predictions with known scores."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest

from app.cli import main
from tracker.calib import Calibration
from tracker.errors import InputError
from tracker.evaluation import (
    EvalOptions,
    Predictions,
    evaluate,
    in_view,
    load_predictions,
    score_gestures,
    summary_table,
)
from tracker.types import (
    JOINTS,
    Frame,
    GestureEvent,
    GestureLabel,
    GroundTruthFrame,
    GroundTruthJoint,
    JointEstimate,
    Status,
    TrackResult,
)

FPS = 30.0
SIZE = (640, 480)
BOX = 40.0  # head and hand boxes are 40x40 px -> correct within 20 px


def _person(frame: int, dx: float = 0.0, head_x: float = 320.0) -> GroundTruthFrame:
    joints = {}
    for k, name in enumerate(JOINTS):
        u, v = head_x + 10 * k - 40 + dx, 150.0 + 20 * k
        box = (u - BOX / 2, v - BOX / 2, BOX, BOX) if name in ("head", "left_hand",
                                                                "right_hand") else None
        joints[name] = GroundTruthJoint(xyz=(0.01 * k, 0.02 * k, 1.8), uv=(u, v), visible=True,
                                        box=box)
    return GroundTruthFrame(frame=frame, person=True, joints=joints)


def _empty(frame: int) -> GroundTruthFrame:
    return GroundTruthFrame(frame=frame, person=False, joints={})


def _scene() -> list[GroundTruthFrame]:
    """0-29 empty; 30-99 in view; 100-119 empty (left); 120-179 in view again."""
    gt = []
    for i in range(180):
        gt.append(_person(i) if 30 <= i < 100 or i >= 120 else _empty(i))
    return gt


def _perfect(gt, shift=(0.0, 0.0), shift3d=(0.0, 0.0, 0.0)) -> list[dict]:
    out = []
    for g in gt:
        joints = {}
        for name in JOINTS:
            j = g.joints.get(name)
            joints[name] = None if j is None else {
                "uv": [j.uv[0] + shift[0], j.uv[1] + shift[1]],
                "xyz": [a + b for a, b in zip(j.xyz, shift3d)], "confidence": 1.0}
        out.append({"type": "frame", "frame": g.frame, "t": g.frame / FPS,
                    "status": "tracking" if g.person else "no_person", "joints": joints})
    return out


def test_perfect_prediction_scores_100_percent_0_px_0_m():
    gt = _scene()
    r = evaluate(gt, _perfect(gt), fps=FPS, image_size=SIZE)
    assert r.in_view == 130
    assert r.scored == 130 - 2 * 15  # half a second (15 frames) after each entry
    for name in ("head", "left_hand", "right_hand"):
        assert r.accuracy(name) == 1.0
        assert r.mean_px(name) == 0.0
    for name in JOINTS:
        assert r.median_3d_m(name) == 0.0
        assert r.joints[name].scored == 100 and r.joints[name].missing == 0
    assert [e.frame for e in r.entries] == [30, 120]
    assert r.acquisition_frames == [0, 0]
    assert r.phantom_heads == 0 and r.no_person == 50
    assert r.gestures is None
    text = r.table()
    assert "100.0%" in text and "head" in text and "phantom heads: 0 of 50" in text
    json.dumps(r.to_dict())  # JSON-able


@pytest.mark.parametrize("shift,acc", [((12.0, 16.0), 1.0), ((16.0, 12.0), 1.0),
                                       ((0.0, 19.9), 1.0), ((15.0, 15.0), 0.0),
                                       ((25.0, 0.0), 0.0)])
def test_shifted_prediction_scores_as_expected(shift, acc):
    gt = _scene()
    r = evaluate(gt, _perfect(gt, shift=shift, shift3d=(0.03, 0.0, -0.04)), fps=FPS,
                 image_size=SIZE)
    dist = float(np.hypot(*shift))
    for name in ("head", "left_hand", "right_hand"):
        assert r.accuracy(name) == acc
        assert r.mean_px(name) == pytest.approx(dist)
    for name in JOINTS:
        assert r.median_3d_m(name) == pytest.approx(0.05)
    assert r.acquisition_frames == ([0, 0] if acc == 1.0 else [None, None])
    assert r.worst_acquisition == (0 if acc == 1.0 else -1)


def test_null_and_missing_predictions_count_as_wrong():
    gt = _scene()
    preds = _perfect(gt)
    for p in preds:
        if p["frame"] % 2:
            p["joints"]["left_hand"] = None
    preds = [p for p in preds if not (150 <= p["frame"] < 160)]  # ten frames not reported
    r = evaluate(gt, preds, fps=FPS, image_size=SIZE)
    lh = r.joints["left_hand"]
    assert lh.scored == 100
    odd_missing = sum(1 for f in list(range(45, 100)) + list(range(135, 180))
                      if f % 2 or 150 <= f < 160)
    assert lh.missing == odd_missing
    assert r.accuracy("left_hand") == pytest.approx((100 - odd_missing) / 100)
    assert r.mean_px("left_hand") == 0.0  # over the frames with a prediction
    assert r.accuracy("head") == pytest.approx(0.9)


def test_only_frames_half_a_second_after_each_entry_are_scored():
    gt = _scene()
    preds = _perfect(gt)
    for p in preds:  # wrong for the first 15 frames after each entry (frames 30-44, 120-134)
        if 30 <= p["frame"] < 45 or 120 <= p["frame"] < 135:
            p["joints"]["head"]["uv"][0] += 100
    r = evaluate(gt, preds, fps=FPS, image_size=SIZE)
    assert r.accuracy("head") == 1.0
    assert r.acquisition_frames == [15, 15]
    # one frame later and it is counted
    preds[45]["joints"]["head"]["uv"][0] += 100
    r2 = evaluate(gt, preds, fps=FPS, image_size=SIZE)
    assert r2.accuracy("head") == pytest.approx(99 / 100)
    assert r2.acquisition_frames == [16, 15]


def test_settle_time_follows_fps_and_options():
    gt = _scene()
    r = evaluate(gt, _perfect(gt), fps=10.0, image_size=SIZE)
    assert r.scored == 130 - 2 * 5
    r = evaluate(gt, _perfect(gt), fps=FPS, image_size=SIZE, options=EvalOptions(settle_s=0.0))
    assert r.scored == 130


def test_phantom_heads_on_frames_without_a_person():
    gt = _scene()
    preds = _perfect(gt)
    for p in preds:
        if p["frame"] in (3, 4, 5, 110):
            p["joints"]["head"] = {"uv": [10.0, 10.0], "xyz": None, "confidence": 0.2}
        if p["frame"] == 7:  # a hand without a head is not a phantom head
            p["joints"]["left_hand"] = {"uv": [10.0, 10.0], "xyz": None, "confidence": 0.2}
    r = evaluate(gt, preds, fps=FPS, image_size=SIZE)
    assert r.phantom_heads == 4
    assert r.accuracy("head") == 1.0


def test_fully_in_view_definition():
    g = _person(0)
    assert in_view(g, SIZE)
    assert not in_view(_empty(0), SIZE)
    # the head's box leaves the image on the left
    off = _person(0, head_x=45.0)
    assert off.joints["head"].box[0] < 0 and not in_view(off, SIZE)
    assert in_view(off, None)  # without an image size only visibility counts
    hidden = replace(g, joints={**g.joints, "left_shoulder": replace(g.joints["left_shoulder"],
                                                                     visible=False)})
    assert in_view(hidden, SIZE)  # occluded (an arm in front, turned sideways) is still in view
    outside = replace(g, joints={**g.joints, "right_shoulder": replace(g.joints["right_shoulder"],
                                                                       uv=(-3.0, 200.0))})
    assert not in_view(outside, SIZE)
    assert in_view(outside, SIZE, require_shoulders=False)
    no_head = replace(g, joints={**g.joints, "head": replace(g.joints["head"], visible=False)})
    assert not in_view(no_head, SIZE)


def test_walking_in_counts_from_when_fully_in_view():
    gt = _scene()
    for i in range(30, 40):  # entering: the head's box is still cut by the image border
        gt[i] = _person(i, head_x=float(i))
    r = evaluate(gt, _perfect(gt), fps=FPS, image_size=SIZE)
    assert r.entries[0].frame == 40
    assert r.scored == (100 - 40 - 15) + (60 - 15)


def test_acquisition_reports_never_for_a_missed_return():
    gt = _scene()
    preds = _perfect(gt)
    for p in preds:
        if p["frame"] >= 120:
            p["joints"]["head"] = None
    r = evaluate(gt, preds, fps=FPS, image_size=SIZE)
    assert r.acquisition_frames == [0, None]
    assert "never" in r.table()


def test_hidden_hand_frames_are_not_scored_for_that_hand():
    gt = _scene()
    for i in range(60, 70):
        gt[i] = replace(gt[i], joints={**gt[i].joints, "right_hand": replace(
            gt[i].joints["right_hand"], visible=False)})
    preds = _perfect(gt)
    for p in preds:
        if 60 <= p["frame"] < 70:
            p["joints"]["right_hand"] = None
    r = evaluate(gt, preds, fps=FPS, image_size=SIZE)
    assert r.joints["right_hand"].scored == 90 and r.accuracy("right_hand") == 1.0


# ------------------------------------------------------------------ gestures
LABELS = [GestureLabel("swipe_left", "right", 40, 55), GestureLabel("push", "left", 80, 90),
          GestureLabel("clap", "both", 120, 130), GestureLabel("wave", "right", 140, 170)]


def _ev(frame, name, hand):
    return {"type": "gesture", "frame": frame, "t": frame / FPS, "name": name, "hand": hand}


def test_gesture_precision_recall_and_latency():
    gt = _scene()
    preds = _perfect(gt) + [
        _ev(58, "swipe_left", "right"),  # +3 frames = 100 ms late: match
        _ev(60, "swipe_left", "right"),  # a second firing: false positive
        _ev(91, "push", "right"),  # wrong hand: false positive, push/left missed
        _ev(136, "clap", "both"),  # +6 frames = 200 ms: match
        _ev(100, "dwell_click", "right"),  # pointer events are not scored
        _ev(175, "wave", "right"),  # +5 frames: match
    ]
    r = evaluate(gt, preds, fps=FPS, labels=LABELS, image_size=SIZE)
    g = r.gestures
    assert g.labels == 4 and g.events == 5 and g.matched == 3
    assert g.precision == pytest.approx(3 / 5)
    assert g.recall == pytest.approx(3 / 4)
    assert g.median_latency_ms == pytest.approx(1000 * 5 / 30)
    assert [m.event_frame for m in g.matches] == [58, None, 136, 175]
    assert {(e.frame, e.name) for e in g.false_events} == {(60, "swipe_left"), (91, "push")}
    assert "precision 60%" in r.table()


def test_gesture_window_edges():
    lab = [GestureLabel("push", "left", 100, 110)]
    win_after = int(EvalOptions().gesture_after_s * FPS)
    ok = score_gestures(lab, Predictions.from_objects([_ev(110 + win_after, "push", "left")]).gestures,
                        FPS)
    late = score_gestures(lab, Predictions.from_objects(
        [_ev(111 + win_after, "push", "left")]).gestures, FPS)
    early = score_gestures(lab, Predictions.from_objects([_ev(95, "push", "left")]).gestures, FPS)
    assert ok.matched == 1 and ok.median_latency_ms == pytest.approx(1000.0)
    assert late.matched == 0 and late.precision == 0.0 and late.recall == 0.0
    assert early.matched == 1 and early.median_latency_ms < 0  # fired during the motion
    none = score_gestures(lab, (), FPS)
    assert none.precision is None and none.recall == 0.0


# ------------------------------------------------------------------ predictions files
def _track_result(i: int, head_uv=(100.0, 50.0)) -> TrackResult:
    joints = {n: None for n in JOINTS}
    joints["head"] = JointEstimate(uv=head_uv, xyz=(0.0, 0.1, 1.5), confidence=0.9)
    return TrackResult(frame_index=i, t=i / FPS, status=Status.TRACKING, joints=joints,
                       gestures=(GestureEvent(i, i / FPS, "push", "left"),) if i == 2 else ())


def test_output_contract_lines_load_back(tmp_path):
    p = tmp_path / "pred.jsonl"
    with p.open("w") as f:
        for i in range(4):
            r = _track_result(i)
            f.write(json.dumps(r.frame_json()) + "\n")
            for g in r.gestures:
                f.write(json.dumps(g.to_json()) + "\n")
        f.write("\n")  # a trailing blank line is fine
    preds = load_predictions(p)
    assert sorted(preds.frames) == [0, 1, 2, 3]
    assert preds.frames[1].joints["head"].uv == (100.0, 50.0)
    assert preds.frames[1].joints["left_hand"] is None
    assert preds.frames[1].status == "tracking"
    assert [(g.frame, g.name, g.hand) for g in preds.gestures] == [(2, "push", "left")]
    # TrackResult objects are accepted directly too
    direct = Predictions.from_objects([_track_result(i) for i in range(4)])
    assert direct.frames.keys() == preds.frames.keys() and len(direct.gestures) == 1


@pytest.mark.parametrize("line,needle", [
    ("{not json", "not valid JSON"),
    ('{"type": "frame", "frame": 1, "t": 0, "joints": {}}', "status"),
    ('{"type": "frame", "frame": -1, "t": 0, "status": "tracking", "joints": {}}', "frame"),
    ('{"type": "frame", "frame": 1, "t": 0, "status": "tracking", "joints": {"nose": null}}',
     "unknown joint"),
    ('{"type": "frame", "frame": 1, "t": 0, "status": "tracking", '
     '"joints": {"head": {"uv": [1], "xyz": null, "confidence": 1}}}', "head.uv"),
    ('{"type": "frame", "frame": 1, "t": 0, "status": "tracking", '
     '"joints": {"head": {"uv": [1, 2], "xyz": [0, 0, "x"], "confidence": 1}}}', "head.xyz"),
    ('{"type": "gesture", "frame": 1, "t": 0, "name": "push", "hand": "middle"}', "hand"),
    ('{"type": "pose", "frame": 1}', "type"),
    ('[1, 2]', "JSON object"),
])
def test_malformed_prediction_lines_name_file_and_line(tmp_path, line, needle):
    p = tmp_path / "pred.jsonl"
    good = json.dumps(_track_result(0).frame_json())
    p.write_text(good + "\n" + line + "\n")
    with pytest.raises(InputError) as exc:
        load_predictions(p)
    msg = exc.value.message
    assert str(p) in msg and "line 2" in msg and needle in msg


def test_duplicate_frames_empty_and_missing_files(tmp_path):
    p = tmp_path / "pred.jsonl"
    good = json.dumps(_track_result(0).frame_json())
    p.write_text(good + "\n" + good + "\n")
    with pytest.raises(InputError, match="line 2: frame 0 appears twice"):
        load_predictions(p)
    p.write_text("\n")
    with pytest.raises(InputError, match="no predictions"):
        load_predictions(p)
    with pytest.raises(InputError, match="not found"):
        load_predictions(tmp_path / "nope.jsonl")


def test_summary_table_has_one_line_per_report():
    gt = _scene()
    reports = {"perfect": evaluate(gt, _perfect(gt), fps=FPS, image_size=SIZE),
               "off": evaluate(gt, _perfect(gt, shift=(30.0, 0.0)), fps=FPS, image_size=SIZE)}
    t = summary_table(reports).splitlines()
    assert len(t) == 3 and t[1].startswith("perfect") and "100.0" in t[1]
    assert t[2].startswith("off") and "never" in t[2]


# ------------------------------------------------------------------ the command
@pytest.fixture
def small_recording(tmp_path):
    from tracker.recording import RecordingWriter

    cal = Calibration.from_fov("mono", 640, 480)
    rec = tmp_path / "rec"
    gt = _scene()[:60]
    with RecordingWriter(rec, "mono", cal, FPS) as w:
        img = np.zeros((480, 640, 3), np.uint8)
        for g in gt:
            w.write(Frame(g.frame, g.frame / FPS, img), g)
        w.write_gestures([GestureLabel("push", "left", 40, 50)])
    return rec, gt


def test_eval_command_prints_a_table_and_json(small_recording, tmp_path, capsys):
    rec, gt = small_recording
    p = tmp_path / "pred.jsonl"
    p.write_text("".join(json.dumps(d) + "\n" for d in _perfect(gt))
                 + json.dumps(_ev(52, "push", "left")) + "\n")
    assert main(["eval", str(rec), str(p)]) == 0
    out = capsys.readouterr().out
    assert "100.0%" in out and "recall 100%" in out
    assert main(["eval", str(rec), str(p), "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["joints"]["head"]["accuracy"] == 1.0 and d["scored"] == 15
    assert d["gestures"]["matched"] == 1 and d["gestures"]["median_latency_ms"] == pytest.approx(66.7)


def test_eval_command_bad_inputs(small_recording, tmp_path, capsys):
    rec, gt = small_recording
    p = tmp_path / "pred.jsonl"
    p.write_text(json.dumps(_perfect(_scene())[100]) + "\n")  # frame 100 of a 60-frame recording
    assert main(["eval", str(rec), str(p)]) != 0
    err = capsys.readouterr().err
    assert "frame 100" in err and "Traceback" not in err and len(err.strip().splitlines()) == 1
    p.write_text("garbage\n")
    assert main(["eval", str(rec), str(p)]) != 0
    assert "line 1" in capsys.readouterr().err
    assert main(["eval", str(tmp_path / "norec"), str(p)]) != 0
    assert "not found" in capsys.readouterr().err
    (rec / "groundtruth.jsonl").unlink()
    p.write_text(json.dumps(_perfect(gt)[0]) + "\n")
    assert main(["eval", str(rec), str(p)]) != 0
    assert "no groundtruth" in capsys.readouterr().err


def test_a_head_box_clipped_by_the_border_is_not_in_view():
    g = _person(0)
    head = g.joints["head"]
    for box, ok in (((-0.4, 100.0, 30.0, 40.0), False), ((2.0, 100.0, 30.0, 40.0), True),
                    ((600.0, 100.0, 39.5, 40.0), False), ((600.0, 100.0, 38.0, 40.0), True),
                    ((300.0, -0.5, 40.0, 40.0), False)):
        gg = replace(g, joints={**g.joints, "head": replace(head, box=box)})
        assert in_view(gg, SIZE) is ok, box
