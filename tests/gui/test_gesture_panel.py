"""The gestures panel: engagement shown from the live engine state, the mapping editor (set,
reject, try it), per-gesture enable/sensitivity and pointer filter reaching the recogniser, the
active profile and why, save and reload."""

from __future__ import annotations

import numpy as np
import pytest

from tracker.gestures import GestureRecognizer, live
from tracker.gestures.foreground import ForegroundWindow, StaticForeground
from tracker.gestures.inject import LogBackend
from tracker.gestures.profiles import load_profile
from tracker.gestures.synthetic import Script

DEFAULT = 'schema = 1\nname = "Desk"\n\n[[bindings]]\ngesture = "swipe_left"\naction = "key"\n' \
          'keys = "alt+tab"\n'
SLIDES = 'schema = 1\nname = "Slides"\n\n[match]\nwm_class = ["soffice"]\n\n[[bindings]]\n' \
         'gesture = "swipe_left"\naction = "key"\nkeys = "right"\n'


@pytest.fixture
def panel(qtbot, tmp_path):
    from app.gestures_panel import GesturesPanel

    d = tmp_path / "profiles"
    d.mkdir()
    (d / "a_desk.toml").write_text(DEFAULT)
    (d / "slides.toml").write_text(SLIDES)
    fg = StaticForeground(None)
    logs = {}

    def factory(name):
        logs[name] = LogBackend()
        return logs[name]
    p = GesturesPanel([str(d)], fg, backend_factory=factory, poll_ms=20)
    p.fg, p.logs = fg, logs
    qtbot.addWidget(p)
    p.show()
    yield p
    p.close()
    live.disable()


def test_engagement_is_shown_from_the_engine(panel, qtbot):
    assert panel.banner.text() == "NOT ENGAGED"
    rec = GestureRecognizer()  # created after the panel: it publishes to the panel
    for s in Script().engage("right").samples(0.004, np.random.default_rng(1)):
        rec.process_sample(s)
    qtbot.waitUntil(lambda: panel.banner.text() == "ENGAGED", timeout=3000)
    assert "right hand waved" in panel.reason.text()
    assert panel.progress.value() == 100
    panel.lock_button.click()
    rec.process_sample(Script().engage("right").samples(0.0)[-1])
    qtbot.waitUntil(lambda: panel.banner.text() == "LOCKED", timeout=3000)
    assert rec.engagement.locked


def test_mapping_editor_set_reject_and_try(panel):
    panel.gesture_box.setCurrentText("swipe_up")
    panel.hand_box.setCurrentText("left")
    panel.action_box.setCurrentText("key")
    panel.value_edit.setText("ctrl+shift+z")
    assert panel.apply_editor()
    from PySide6 import QtCore

    row = panel.table.findItems("swipe_up", QtCore.Qt.MatchFlag.MatchExactly)[0].row()
    assert panel.table.item(row, 3).text() == "left: key ctrl+shift+z"
    assert panel.edited.lookup("swipe_up", "left").action.keys == ("ctrl", "shift", "z")
    panel.value_edit.setText("ctrl+hyper")
    assert not panel.apply_editor()
    assert "unknown key name 'hyper'" in panel.editor_status.text()
    assert panel.edited.lookup("swipe_up", "left").action.keys == ("ctrl", "shift", "z")
    panel.action_box.setCurrentText("shell")
    panel.value_edit.setText("notify-send hi")
    assert not panel.apply_editor() and "allow_shell" in panel.editor_status.text()
    panel.action_box.setCurrentText("text")
    panel.value_edit.setText("hello")
    assert panel.try_editor() == "type 'hello'"
    assert panel.logs["log"].calls == [("text", ("hello",))]


def test_enable_sensitivity_and_pointer_filter_reach_the_recogniser(panel, qtbot):
    from PySide6 import QtCore

    rec = GestureRecognizer()
    r = panel.table.findItems("wave", QtCore.Qt.MatchFlag.MatchExactly)[0].row()
    panel.table.item(r, 0).setCheckState(QtCore.Qt.CheckState.Unchecked)
    panel._spins["swipe_left"].setValue(1.5)
    panel.beta.setValue(4.0)
    rec.process_sample(Script().samples(0.0)[0])
    assert "wave" in rec.options.disabled
    assert rec.options.gain("swipe_left") == 1.5
    assert rec.options.pointer_filter.beta == 4.0
    panel.pointer_check.setChecked(True)
    rec.process_sample(Script().samples(0.0)[0])
    assert rec.pointer.active


def test_active_profile_follows_the_foreground_window_and_saves(panel, qtbot, tmp_path):
    assert "Active: Desk" in panel.profile_label.text()
    panel.fg.window = ForegroundWindow(("soffice", "libreoffice-impress"), "talk - Impress")
    qtbot.waitUntil(lambda: "Active: Slides" in panel.profile_label.text(), timeout=3000)
    assert "WM_CLASS is 'soffice'" in panel.profile_label.text()
    panel.profile_box.setCurrentIndex(0)
    panel.gesture_box.setCurrentText("push")
    panel.action_box.setCurrentText("scroll")
    panel.value_edit.setText("-3")
    assert panel.apply_editor()
    panel._spins["push"].setValue(2.0)
    out = panel.save()
    p = load_profile(out)
    assert p.lookup("push", "right").action.dy == -3.0
    assert p.options["sensitivity"] == {"push": 2.0}
    assert p.lookup("swipe_left", "left").action.keys == ("alt", "tab")


def test_performing_actions_of_engine_events(panel, qtbot):
    rec = GestureRecognizer()
    panel.perform_check.setChecked(True)
    for s in Script().engage("right").stroke("swipe_left", "right", 0.36).samples(
            0.004, np.random.default_rng(2)):
        rec.process_sample(s)
    qtbot.waitUntil(lambda: "log" in panel.logs and ("key", ("alt+tab",))
                    in panel.logs["log"].calls, timeout=3000)
    texts = [panel.action_log.item(i).text() for i in range(panel.action_log.count())]
    assert "swipe_left (right) -> key alt+tab" in texts


def test_the_window_can_build_it_without_arguments(qtbot):
    from app.gestures_panel import GesturesPanel

    p = GesturesPanel()
    qtbot.addWidget(p)
    try:
        assert p.profiles.default.name == "Default"  # the shipped profiles
        assert "X11" in p.foreground_note  # pytest-xvfb's display: EWMH provider
        assert p.profile_box.count() >= 4
    finally:
        p.close()
        live.disable()


def test_x11_foreground_reads_ewmh_active_window_and_wm_class(qtbot):
    """No window manager under Xvfb, so set _NET_ACTIVE_WINDOW as one would, then read it."""
    from PySide6 import QtWidgets
    from Xlib import X, display

    from tracker.gestures.foreground import X11Foreground

    w = QtWidgets.QWidget()
    w.setWindowTitle("bodydesk ewmh test")
    qtbot.addWidget(w)
    w.show()
    qtbot.waitExposed(w)
    d = display.Display()
    try:
        root = d.screen().root
        atom = d.intern_atom("_NET_ACTIVE_WINDOW")
        root.change_property(atom, d.intern_atom("WINDOW"), 32, [int(w.winId())],
                             X.PropModeReplace)
        d.sync()
        fg = X11Foreground()
        try:
            win = fg.current()
        finally:
            fg.close()
        assert win is not None and win.title == "bodydesk ewmh test"
        assert len(win.wm_class) == 2 and all(win.wm_class)
        assert fg.current() is None  # closed: no error
        root.delete_property(atom)
        d.sync()
    finally:
        d.close()
