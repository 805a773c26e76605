"""Injection: backend choice (option, env var, automatic, impossible) and actions via the log."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from tracker.errors import DeviceError
from tracker.gestures.actions import ActionDispatcher
from tracker.gestures.inject import LogBackend, choose_backend_name
from tracker.gestures.inject.uinput_backend import ev_code_name, uinput_problem
from tracker.gestures.profiles import parse_profile
from tracker.types import GestureEvent

ROOT = Path(__file__).resolve().parents[2]


def test_backend_choice_order(tmp_path):
    missing = str(tmp_path / "uinput")
    assert choose_backend_name("log", {}, "linux", missing)[0] == "log"
    assert choose_backend_name(None, {"BODYDESK_INPUT_BACKEND": "log", "DISPLAY": ":0"},
                               "linux", missing) == ("log", "chosen by BODYDESK_INPUT_BACKEND")
    name, why = choose_backend_name(None, {"DISPLAY": ":5"}, "linux", missing)
    assert name == "pynput" and "':5'" in why
    assert choose_backend_name(None, {}, "win32", missing)[0] == "pynput"
    assert choose_backend_name(None, {}, "darwin", missing)[0] == "pynput"
    with pytest.raises(DeviceError, match="unknown input backend 'xdo'"):
        choose_backend_name("xdo", {}, "linux", missing)
    with pytest.raises(DeviceError, match="BODYDESK_INPUT_BACKEND='nope'"):
        choose_backend_name(None, {"BODYDESK_INPUT_BACKEND": "nope"}, "linux", missing)


def test_wayland_without_uinput_says_what_to_do(tmp_path):
    missing = str(tmp_path / "uinput")
    with pytest.raises(DeviceError) as ei:
        choose_backend_name(None, {"WAYLAND_DISPLAY": "wayland-0", "DISPLAY": ":0"}, "linux",
                            missing)
    msg = ei.value.message
    assert "Wayland" in msg and "modprobe uinput" in msg and "--backend log" in msg
    with pytest.raises(DeviceError, match="no X display"):
        choose_backend_name(None, {}, "linux", missing)


def test_uinput_problems_are_specific(tmp_path):
    assert "does not exist" in uinput_problem(str(tmp_path / "nope"))
    f = tmp_path / "uinput"
    f.write_text("")
    f.chmod(0o444)
    import os
    if os.access(f, os.W_OK):  # running as root: writable anyway, so the next check is evdev
        assert uinput_problem(str(f)) is None or "evdev" in uinput_problem(str(f))
    else:
        assert "not writable" in uinput_problem(str(f)) and "udev" in uinput_problem(str(f))
    f.chmod(0o666)
    p = uinput_problem(str(f))
    try:
        import evdev  # noqa: F401
        assert p is None
    except ImportError:
        assert "python-evdev" in p
    # this machine has no /dev/uinput, so the automatic choice on Wayland must fail clearly
    assert not Path("/dev/uinput").exists()
    assert ev_code_name("a") == ("KEY_A", False) and ev_code_name("+") == ("KEY_EQUAL", True)
    assert ev_code_name("f5") == ("KEY_F5", False)


def test_pynput_without_a_display_is_a_clear_message():
    code = ("from tracker.gestures.inject import open_backend\n"
            "from tracker.errors import DeviceError\n"
            "try:\n    open_backend('pynput')\nexcept DeviceError as e:\n    print(e.message)\n")
    env = {"PATH": "/usr/bin:/bin"}
    res = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True,
                         text=True, env=env, timeout=60)
    assert "no X display" in res.stdout and "--backend log" in res.stdout, res.stdout + res.stderr


PROFILE = """\
schema = 1
name = "T"
allow_shell = true

[[bindings]]
gesture = "swipe_left"
action = "key"
keys = "ctrl+alt+right"

[[bindings]]
gesture = "swipe_right"
action = "text"
text = "hello"

[[bindings]]
gesture = "push_click"
action = "click"

[[bindings]]
gesture = "swipe_up"
action = "scroll"
dy = -4

[[bindings]]
gesture = "swipe_down"
action = "move"
dx = 10
dy = -5

[[bindings]]
gesture = "raise_hand"
action = "pointer"
mode = "toggle"

[[bindings]]
gesture = "clap"
action = "lock"
mode = "toggle"

[[bindings]]
gesture = "wave"
action = "shell"
argv = ["echo", "a b; c"]
"""


class FakeControl:
    def __init__(self):
        self.calls = []

    def set_pointer_mode(self, on):
        self.calls.append(("pointer", on))

    def set_locked(self, on):
        self.calls.append(("lock", on))


def ev(name, hand="right", **params):
    return GestureEvent(frame_index=1, t=0.1, name=name, hand=hand, params=params)


def test_actions_reach_the_log_backend(tmp_path):
    prof = parse_profile(PROFILE, tmp_path / "t.toml")
    log, ctl, spawned = LogBackend(), FakeControl(), []
    d = ActionDispatcher(log, prof, ctl, spawn=spawned.append)
    done = d.handle([ev("swipe_left"), ev("swipe_right"), ev("push_click", x=0.25, y=0.75),
                     ev("swipe_up"), ev("swipe_down"), ev("pull")])
    assert log.calls == [("key", ("ctrl+alt+right",)), ("text", ("hello",)),
                         ("move_to", (0.25, 0.75)), ("click", ("left", 1)),
                         ("scroll", (0.0, -4.0)), ("move_by", (10.0, -5.0))]
    assert done[-1].description == "not bound" and done[-1].binding is None
    d.handle([ev("raise_hand"), ev("clap", "both"), ev("raise_hand"), ev("wave")])
    assert ctl.calls == [("pointer", True), ("lock", True), ("pointer", False)]
    assert spawned == [("echo", "a b; c")]  # an argv list, never a shell string

    class P:
        x, y = 0.5, 0.5
    d.perform(prof.lookup("raise_hand", "right").action)  # pointer on again
    d.follow_pointer(P())
    d.follow_pointer(P())  # unchanged: no second move
    assert log.calls[-1] == ("move_to", (0.5, 0.5))
    assert sum(1 for c in log.calls if c == ("move_to", (0.5, 0.5))) == 1
    j = done[0].to_json()
    assert j["type"] == "action" and j["action"] == "key ctrl+alt+right"


def test_a_failing_backend_does_not_stop_the_others(tmp_path):
    prof = parse_profile(PROFILE, tmp_path / "t.toml")

    class Broken(LogBackend):
        def key_combo(self, keys):
            raise DeviceError("X went away")
    d = ActionDispatcher(Broken(), prof)
    done = d.handle([ev("swipe_left"), ev("swipe_right")])
    assert done[0].error == "X went away" and not done[1].error
