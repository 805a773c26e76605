"""The gesture commands' plumbing: the track hook, gestures check/list/run on files and on a
rendered recording through the real tracker."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np

from tracker.gestures.synthetic import Script
from tracker.types import JOINTS, JointEstimate, Status, TrackResult

ROOT = Path(__file__).resolve().parents[2]


def _results(script: Script, seed: int = 5):
    for smp in script.samples(0.005, np.random.default_rng(seed)):
        j = {n: JointEstimate((0.0, 0.0), tuple(smp.get(n)), 0.8) for n in JOINTS}
        yield TrackResult(smp.frame_index, smp.t, Status.TRACKING, j)


def test_track_hook_writes_gesture_lines():
    from tracker.commands.track import make_gesture_hook

    hook = make_gesture_hook(None)
    assert hook is not None
    lines = [e.to_json() for r in _results(Script().engage("right").stroke("push", "right", 0.26))
             for e in hook(r)]
    assert [(d["type"], d["name"], d["hand"]) for d in lines] == [
        ("gesture", "engage", "right"), ("gesture", "push", "right")]
    assert lines[1]["params"]["distance"] >= 0.2 and isinstance(lines[1]["frame"], int)


def _cli(*args, **kw):
    return subprocess.run([sys.executable, "-m", "app.cli", *args], cwd=ROOT,
                          capture_output=True, text=True, timeout=120, **kw)


def test_gestures_check_and_list(tmp_path):
    res = _cli("gestures", "check", str(ROOT / "resources" / "profiles"))
    assert res.returncode == 0 and res.stdout.count(": OK,") == 4, res.stdout + res.stderr
    bad = tmp_path / "bad.toml"
    bad.write_text('schema = 1\nname = "x"\n[[bindings]]\ngesture = "swipe_left"\n'
                   'action = "key"\nkeys = "ctrl+nokey"\n')
    res = _cli("gestures", "check", str(bad))
    assert res.returncode == 2 and "Traceback" not in res.stderr
    assert f"{bad}:6: field 'bindings[0].keys'" in res.stderr, res.stderr
    res = _cli("gestures", "list")
    assert res.returncode == 0 and "swipe_left" in res.stdout and "media_play_pause" in res.stdout


def test_gestures_run_dry_on_a_track_file(tmp_path):
    track = tmp_path / "t.jsonl"
    s = Script().engage("right").stroke("swipe_right", "right", 0.36).stroke(
        "swipe_up", "right", 0.34)
    with open(track, "w") as fh:
        for r in _results(s):
            fh.write(json.dumps(r.frame_json()) + "\n")
    res = _cli("gestures", "run", str(track), "--backend", "log", "--no-foreground")
    assert res.returncode == 0, res.stderr
    lines = [json.loads(x) for x in res.stdout.splitlines()]
    assert lines[0]["type"] == "profile" and lines[0]["name"] == "Default"
    inputs = [(d["op"], d["args"]) for d in lines if d["type"] == "input"]
    # the shipped default profile: swipe_right -> alt+tab, swipe_up -> scroll up 5
    assert inputs == [("key", ["alt+tab"]), ("scroll", [0.0, -5.0])], res.stdout
    assert any(d["type"] == "engagement" and d["engaged"] for d in lines)
    bad = tmp_path / "bad.jsonl"
    bad.write_text('{"type": "frame", "frame": "x"}\n')
    res = _cli("gestures", "run", str(bad), "--backend", "log", "--no-foreground")
    assert res.returncode == 2 and f"{bad}:1: not a tracker frame line" in res.stderr
    res = _cli("gestures", "run", str(track), "--backend", "uinput", "--no-foreground")
    assert res.returncode == 3 and "uinput" in res.stderr and "Traceback" not in res.stderr


def test_gestures_run_on_a_rendered_recording_through_the_tracker(tmp_path):
    from tracker.synth import render_recording

    rec = render_recording("gestures", tmp_path / "rec", kind="rgbd", frames=6, seed=1,
                           present=True)
    res = _cli("gestures", "run", str(rec), "--backend", "log", "--no-foreground")
    assert res.returncode == 0, res.stderr
    assert "bodydesk: 6 frames" in res.stderr
    assert json.loads(res.stdout.splitlines()[0])["type"] == "profile"
