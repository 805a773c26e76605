"""Profile parsing, every rejection (file, line and field named), switching and reloading."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from tracker.errors import ConfigError
from tracker.gestures.foreground import ForegroundWindow, StaticForeground
from tracker.gestures.profiles import ProfileManager, load_profile, parse_profile

ROOT = Path(__file__).resolve().parents[2]
SHIPPED = sorted((ROOT / "resources" / "profiles").glob("*.toml"))

GOOD = """\
schema = 1
name = "Test"
allow_shell = true

[match]
wm_class = ["Firefox"]

[options]
engage_mode = "always"
disabled = ["wave"]

[options.sensitivity]
swipe_left = 1.5

[pointer]
hand = "left"
min_cutoff = 0.5

[[bindings]]
gesture = "swipe_left"
action = "key"
keys = "ctrl+shift+Tab"

[[bindings]]
gesture = "swipe_left"
hand = "left"
action = "text"
text = "hi"

[[bindings]]
gesture = "push_click"
action = "click"
button = "right"
count = 2

[[bindings]]
gesture = "swipe_up"
action = "scroll"
dy = -3

[[bindings]]
gesture = "raise_hand"
action = "pointer"
mode = "toggle"

[[bindings]]
gesture = "clap"
action = "lock"
mode = "on"

[[bindings]]
gesture = "wave"
action = "shell"
argv = ["notify-send", "hello; rm -rf /"]

[[bindings]]
gesture = "pull"
action = "move"
x = 0.5
y = 0.25
"""


def test_shipped_profiles_are_valid():
    assert {p.stem for p in SHIPPED} >= {"default", "slides", "media", "browser"}
    names = [load_profile(p).name for p in SHIPPED]
    assert len(set(names)) == len(names)


def test_a_good_profile_parses_completely(tmp_path):
    p = parse_profile(GOOD, tmp_path / "t.toml")
    assert p.name == "Test" and p.allow_shell and p.wm_class == ("Firefox",)
    assert p.lookup("swipe_left", "right").action.keys == ("ctrl", "shift", "tab")
    assert p.lookup("swipe_left", "left").action.text == "hi"  # the hand-specific one wins
    assert p.lookup("push_click", "right").action.count == 2
    assert p.lookup("wave", "left").action.argv == ("notify-send", "hello; rm -rf /")
    assert p.lookup("swipe_down", "left") is None
    opts = p.gesture_options()
    assert opts.engage_mode == "always" and "wave" in opts.disabled
    assert opts.gain("swipe_left") == 1.5 and opts.pointer_hand == "left"
    assert opts.pointer_filter.min_cutoff == 0.5
    assert p.matches(ForegroundWindow(("navigator", "firefox"), "x"))
    assert not p.matches(ForegroundWindow(("xterm", "XTerm"), "x"))


def _line(text: str, needle: str) -> int:
    return next(i + 1 for i, ln in enumerate(text.splitlines()) if needle in ln)


def _bad(tmp_path, text: str):
    f = tmp_path / "bad.toml"
    f.write_text(text)
    with pytest.raises(ConfigError) as ei:
        load_profile(f)
    msg = ei.value.message
    assert msg.startswith(str(f)), msg
    return msg


@pytest.mark.parametrize("change,needle,field", [
    (("keys = \"ctrl+shift+Tab\"", "keys = \"ctrl+hyper+Tab\""), "ctrl+hyper", "bindings[0].keys"),
    (("gesture = \"pull\"", "gesture = \"moonwalk\""), "moonwalk", "bindings[7].gesture"),
    (("action = \"text\"", "action = \"teleport\""), "teleport", "bindings[1].action"),
    (("button = \"right\"", "button = \"fourth\""), "fourth", "bindings[2].button"),
    (("count = 2", "count = 7"), "count = 7", "bindings[2].count"),
    (("mode = \"on\"", "mode = \"maybe\""), "maybe", "bindings[5].mode"),
    (("x = 0.5", "x = 1.5"), "x = 1.5", "bindings[7].x"),
    (("dy = -3", "dy = 0.5"), "dy = 0.5", "bindings[3].dy"),
    (("text = \"hi\"", "txt = \"hi\""), "txt", "bindings[1].txt"),
    (("engage_mode = \"always\"", "engage_mode = \"dance\""), "dance", "options.engage_mode"),
    (("disabled = [\"wave\"]", "disabled = [\"twirl\"]"), "twirl", "options.disabled"),
    (("swipe_left = 1.5", "swipe_left = 50"), "swipe_left = 50", "options.sensitivity.swipe_left"),
    (("min_cutoff = 0.5", "min_cutoff = -1"), "min_cutoff = -1", "pointer.min_cutoff"),
    (("hand = \"left\"\nmin", "hand = \"middle\"\nmin"), "middle", "pointer.hand"),
    (("wm_class = [\"Firefox\"]", "wm_class = []"), "wm_class", "match.wm_class"),
    (("allow_shell = true", "allow_shell = \"yes\""), "allow_shell", "allow_shell"),
    (("name = \"Test\"", "name = \"Test\"\ncolour = 3"), "colour", "colour"),
    (("schema = 1", "schema = 2"), "schema = 2", "schema"),
])
def test_every_wrong_field_is_named_with_its_line(tmp_path, change, needle, field):
    text = GOOD.replace(*change, 1)
    assert text != GOOD
    msg = _bad(tmp_path, text)
    assert f":{_line(text, needle)}:" in msg, msg
    assert f"'{field}'" in msg, msg


def test_missing_fields_and_bad_toml_are_rejected(tmp_path):
    msg = _bad(tmp_path, GOOD.replace("schema = 1\n", ""))
    assert "schema" in msg
    msg = _bad(tmp_path, GOOD.replace('name = "Test"\n', ""))
    assert "'name'" in msg
    text = GOOD.replace('action = "key"\nkeys = "ctrl+shift+Tab"\n', 'keys = "ctrl+t"\n')
    msg = _bad(tmp_path, text)
    assert "no 'action'" in msg and f":{_line(text, '[[bindings]]')}:" in msg
    msg = _bad(tmp_path, GOOD.replace('keys = "ctrl+shift+Tab"', ""))
    assert "needs keys" in msg
    text = GOOD.replace('name = "Test"', 'name = "Test"\nbroken = = 2')
    msg = _bad(tmp_path, text)
    assert "not valid TOML" in msg and f"bad.toml:{_line(text, 'broken')}" in msg
    msg = _bad(tmp_path, GOOD.replace("allow_shell = true\n", ""))
    assert "allow_shell = true" in msg and "bindings[6].action" in msg
    msg = _bad(tmp_path, GOOD.replace('argv = ["notify-send", "hello; rm -rf /"]',
                                      'argv = "notify-send hello"'))
    assert "list, never one shell string" in msg
    msg = _bad(tmp_path, GOOD.replace('gesture = "swipe_up"', 'gesture = "swipe_left"'))
    assert "already bound" in msg
    msg = _bad(tmp_path, GOOD.replace('gesture = "clap"', 'gesture = "clap"\nhand = "left"'))
    assert "bindings[5].hand" in msg
    with pytest.raises(ConfigError, match="cannot read"):
        load_profile(tmp_path / "missing.toml")


APP = 'schema = 1\nname = "{name}"\n{match}\n[[bindings]]\ngesture = "swipe_left"\n' \
      'action = "key"\nkeys = "{key}"\n'


def test_switching_by_the_foreground_window_and_reload(tmp_path):
    d = tmp_path / "profiles"
    d.mkdir()
    (d / "a_default.toml").write_text(APP.format(name="Default", match="", key="a"))
    (d / "slides.toml").write_text(APP.format(name="Slides", key="right",
                                              match='[match]\nwm_class = ["soffice"]\n'))
    (d / "web.toml").write_text(APP.format(name="Web", key="alt+left",
                                           match='[match]\ntitle = ["Mozilla"]\n'))
    fg = StaticForeground(None)
    errors = []
    t = [0.0]
    pm = ProfileManager([d], fg, poll_s=0.5, on_error=errors.append, clock=lambda: t[0])
    assert pm.active.name == "Default" and "unknown" in pm.reason
    fg.window = ForegroundWindow(("soffice", "libreoffice-impress"), "talk.odp - Impress")
    assert pm.poll() is True and pm.active.name == "Slides"
    assert "WM_CLASS is 'soffice'" in pm.reason
    fg.window = ForegroundWindow(("navigator", "firefox"), "News - Mozilla Firefox")
    t[0] += 0.1
    assert pm.poll() is False and pm.active.name == "Slides"  # polled at most every poll_s
    t[0] += 0.5
    assert pm.poll() is True and pm.active.name == "Web" and "title contains" in pm.reason
    fg.window = ForegroundWindow(("xterm", "XTerm"), "bash")
    t[0] += 1
    pm.poll()
    assert pm.active.name == "Default" and "no profile matches 'XTerm'" in pm.reason

    # a valid change is picked up; a broken one is reported and the previous stays in force
    f = d / "a_default.toml"
    f.write_text(APP.format(name="Default", match="", key="b"))
    os.utime(f, ns=(1, 10**18))
    t[0] += 1
    pm.poll()
    assert pm.active.lookup("swipe_left", "right").action.keys == ("b",)
    f.write_text(APP.format(name="Default", match="", key="nokey"))
    os.utime(f, ns=(1, 2 * 10**18))
    t[0] += 1
    pm.poll()
    assert pm.active.lookup("swipe_left", "right").action.keys == ("b",)
    assert len(errors) == 1 and "a_default.toml:7" in errors[0] and "previous" in errors[0]
    t[0] += 1
    pm.poll()
    assert len(errors) == 1  # reported once, not every poll


def test_the_default_flag_wins_and_missing_paths_are_named(tmp_path):
    (tmp_path / "x.toml").write_text(APP.format(name="X", match="", key="x"))
    (tmp_path / "y.toml").write_text(APP.format(name="Y", match="default = true", key="y")
                                     .replace('name = "Y"\ndefault = true', 'name = "Y"')
                                     .replace('schema = 1', 'schema = 1\ndefault = true'))
    pm = ProfileManager([tmp_path])
    assert pm.active.name == "Y"
    with pytest.raises(ConfigError, match="nothere.toml: profile not found"):
        ProfileManager([tmp_path / "nothere.toml"])
