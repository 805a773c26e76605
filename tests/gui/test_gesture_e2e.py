"""End to end under Xvfb: a recorded swipe, run through ``bodydesk gestures run`` with the pynput
backend and a test profile, makes a real key press reach a focused Qt window.

Path exercised: a track recording (the tracker's output contract, JSONL frame lines with metric
3D joints: an engaging focus wave and a 0.36 m swipe to the user's left, scripted by
``tracker.gestures.synthetic`` with 6 mm noise) -> ``bodydesk gestures run`` in a subprocess ->
JSONL replay -> GestureRecognizer -> the profile's binding -> ActionDispatcher -> PynputBackend
(XTest) -> the X server (pytest-xvfb's display) -> the Qt window's line edit. The camera pipeline
(tracker) is not part of this path; its output format is.

The second test is the whole product path: a short studio recording (rendered in the test,
44 frames of RGB-D with the right hand's swipe to the user's left) -> ``bodydesk gestures run``
on the recording folder, i.e. the camera tracker -> the same profile, pynput and Qt window.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from tracker.gestures.synthetic import Script
from tracker.types import JOINTS, JointEstimate, Status, TrackResult

ROOT = Path(__file__).resolve().parents[2]

PROFILE = """\
schema = 1
name = "E2E test"

[[bindings]]
gesture = "swipe_left"
hand = "right"
action = "key"
keys = "shift+b"

[[bindings]]
gesture = "swipe_right"
action = "text"
text = "wrong"
"""


def write_track(path: Path) -> None:
    s = Script().engage("right").stroke("swipe_left", "right", 0.36)
    with open(path, "w", encoding="utf-8") as fh:
        for smp in s.samples(0.006, np.random.default_rng(11)):
            joints = {n: JointEstimate((0.0, 0.0), tuple(smp.get(n)), 0.9) for n in JOINTS}
            fh.write(json.dumps(TrackResult(smp.frame_index, smp.t, Status.TRACKING,
                                            joints).frame_json()) + "\n")


def focused_line_edit(qtbot, title: str):
    """A shown Qt line edit that has the keyboard focus (where the injected key must land)."""
    from PySide6 import QtWidgets

    edit = QtWidgets.QLineEdit()
    qtbot.addWidget(edit)
    edit.setWindowTitle(title)
    edit.resize(300, 40)
    edit.show()
    qtbot.waitExposed(edit)
    edit.activateWindow()
    edit.setFocus()
    qtbot.waitUntil(lambda: edit.hasFocus(), timeout=5000)
    return edit


def run_gestures(source, profile, *extra: str) -> subprocess.Popen:
    """``bodydesk gestures run SOURCE`` with the pynput backend and the test profile."""
    env = dict(os.environ, BODYDESK_INPUT_BACKEND="")
    return subprocess.Popen(
        [sys.executable, "-m", "app.cli", "gestures", "run", str(source), "--profile",
         str(profile), "--backend", "pynput", "--no-foreground", *extra],
        cwd=ROOT, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def finish(qtbot, proc: subprocess.Popen, timeout_ms: int):
    """Wait for the command (killed after ``timeout_ms``); it must exit 0. Returns its stdout,
    stderr and stdout's JSON lines."""
    try:
        qtbot.waitUntil(lambda: proc.poll() is not None, timeout=timeout_ms)
    finally:
        if proc.poll() is None:
            proc.kill()
    out, err = proc.communicate(timeout=10)
    assert proc.returncode == 0, err
    return out, err, [json.loads(x) for x in out.splitlines() if x.strip()]


def test_a_recorded_swipe_types_a_key_into_a_qt_window(qtbot, tmp_path):
    assert os.environ.get("DISPLAY"), "pytest-xvfb provides the display"
    track, profile = tmp_path / "swipe.jsonl", tmp_path / "test.toml"
    write_track(track)
    profile.write_text(PROFILE)

    edit = focused_line_edit(qtbot, "bodydesk e2e target")
    proc = run_gestures(track, profile)
    out, err, lines = finish(qtbot, proc, 60000)
    gestures = [(d["name"], d["hand"]) for d in lines if d["type"] == "gesture"]
    assert gestures == [("engage", "right"), ("swipe_left", "right")], out
    acts = [d for d in lines if d["type"] == "action" and d["gesture"] == "swipe_left"]
    assert acts and acts[0]["action"] == "key shift+b" and "error" not in acts[0], out
    assert "input backend pynput" in err
    qtbot.waitUntil(lambda: edit.text() == "B", timeout=5000)  # shift+b: a real key press


# ------------------------------------------------------------ through the camera tracker
#: the studio's gesture script (seed 7, the person in view from the first frame, RGB-D): frames
#: 150-245 hold the right hand's first swipe to the user's left (labelled 226-240), after it
#: has been brought into place; the clip starts mid-script, so the tracker finds the person in
#: its first frames and the test engages with --engage always
CLIP = {"scenario": "gestures", "seed": 7, "kind": "rgbd", "first": 150, "end": 246}


def render_clip(path: Path) -> Path:
    """A short studio recording with a swipe, rendered here (no data files in the repo)."""
    from tracker.recording import RecordingWriter
    from tracker.synth import SyntheticSource
    from tracker.types import Frame

    src = SyntheticSource(CLIP["scenario"], kind=CLIP["kind"], frames=None, seed=CLIP["seed"],
                          present=True)
    labels = [g for g in src.gestures() if CLIP["first"] <= g.start and g.end < CLIP["end"]]
    assert [(g.name, g.hand) for g in labels] == [("swipe_left", "right")]
    with RecordingWriter(path, CLIP["kind"], src.calibration, 30.0) as w:
        for k, i in enumerate(range(CLIP["first"], CLIP["end"])):
            f = src.render(i)
            w.write(Frame(index=k, t=k / 30.0, color=f.color, depth=f.depth, right=f.right))
    src.close()
    return path


@pytest.mark.slow
def test_a_studio_recording_through_the_tracker_types_a_key_into_a_qt_window(qtbot, tmp_path):
    """The product path end to end: a rendered RGB-D recording -> ``bodydesk gestures run``
    (the camera tracker: depth, foreground, face, skin, particle filters, 3D body) -> the
    recogniser -> the profile -> pynput (XTest) -> a focused Qt line edit."""
    assert os.environ.get("DISPLAY"), "pytest-xvfb provides the display"
    rec = render_clip(tmp_path / "swipe_rec")
    profile = tmp_path / "test.toml"
    profile.write_text(PROFILE)

    edit = focused_line_edit(qtbot, "bodydesk e2e target (tracker)")
    proc = run_gestures(rec, profile, "--engage", "always")
    out, err, lines = finish(qtbot, proc, 90000)
    gestures = [(d["name"], d["hand"]) for d in lines if d["type"] == "gesture"]
    assert gestures == [("swipe_left", "right")], out
    fired = next(d for d in lines if d["type"] == "gesture")
    assert 226 - CLIP["first"] <= fired["frame"] <= 240 - CLIP["first"] + 5  # during the swipe
    acts = [d for d in lines if d["type"] == "action" and d["gesture"] == "swipe_left"]
    assert acts and acts[0]["action"] == "key shift+b" and "error" not in acts[0], out
    assert "input backend pynput" in err and f"{CLIP['end'] - CLIP['first']} frames" in err
    qtbot.waitUntil(lambda: edit.text() == "B", timeout=5000)  # shift+b: a real key press
