"""End to end under Xvfb: a recorded swipe, run through ``bodydesk gestures run`` with the pynput
backend and a test profile, makes a real key press reach a focused Qt window.

Path exercised: a track recording (the tracker's output contract, JSONL frame lines with metric
3D joints: an engage pose and a 0.36 m swipe to the user's left, scripted by
``tracker.gestures.synthetic`` with 6 mm noise) -> ``bodydesk gestures run`` in a subprocess ->
JSONL replay -> GestureRecognizer -> the profile's binding -> ActionDispatcher -> PynputBackend
(XTest) -> the X server (pytest-xvfb's display) -> the Qt window's line edit. The camera pipeline
(tracker) is not part of this path; its output format is.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np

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


def test_a_recorded_swipe_types_a_key_into_a_qt_window(qtbot, tmp_path):
    from PySide6 import QtWidgets

    assert os.environ.get("DISPLAY"), "pytest-xvfb provides the display"
    track, profile = tmp_path / "swipe.jsonl", tmp_path / "test.toml"
    write_track(track)
    profile.write_text(PROFILE)

    edit = QtWidgets.QLineEdit()
    qtbot.addWidget(edit)
    edit.setWindowTitle("bodydesk e2e target")
    edit.resize(300, 40)
    edit.show()
    qtbot.waitExposed(edit)
    edit.activateWindow()
    edit.setFocus()
    qtbot.waitUntil(lambda: edit.hasFocus(), timeout=5000)

    env = dict(os.environ, BODYDESK_INPUT_BACKEND="")
    proc = subprocess.Popen(
        [sys.executable, "-m", "app.cli", "gestures", "run", str(track), "--profile", str(profile),
         "--backend", "pynput", "--no-foreground"],
        cwd=ROOT, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        qtbot.waitUntil(lambda: proc.poll() is not None, timeout=60000)
    finally:
        if proc.poll() is None:
            proc.kill()
    out, err = proc.communicate(timeout=10)
    assert proc.returncode == 0, err
    lines = [json.loads(x) for x in out.splitlines() if x.strip()]
    gestures = [(d["name"], d["hand"]) for d in lines if d["type"] == "gesture"]
    assert gestures == [("engage", "right"), ("swipe_left", "right")], out
    acts = [d for d in lines if d["type"] == "action" and d["gesture"] == "swipe_left"]
    assert acts and acts[0]["action"] == "key shift+b" and "error" not in acts[0], out
    assert "input backend pynput" in err
    qtbot.waitUntil(lambda: edit.text() == "B", timeout=5000)  # shift+b: a real key press
