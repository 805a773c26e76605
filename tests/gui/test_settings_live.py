"""The settings panel drives the real engine (tracker.pipeline.Tracker) while it runs."""

from __future__ import annotations

import dataclasses

import pytest

from app.settings_panel import SettingsPanel, options_from_dict, options_to_dict
from tests.gui.fakes import ScriptedSource
from tracker.pipeline import Tracker, TrackerOptions


class SpyTracker:
    """The real tracker, noting the options objects it was given (it is not a QObject)."""

    made: list["SpyTracker"] = []

    def __init__(self, calibration, options=None):
        self.tracker = Tracker(calibration, options=options)
        self.received: list[TrackerOptions] = []
        SpyTracker.made.append(self)

    def process(self, frame):
        return self.tracker.process(frame)

    def update_options(self, options):
        self.received.append(options)
        self.tracker.update_options(options)

    def reset(self):
        self.tracker.reset()

    def relearn_background(self):
        self.tracker.relearn_background()


def test_a_settings_change_reaches_the_running_engine(make_window, qtbot, user_dirs):
    SpyTracker.made = []
    w = make_window("fake:cam", source_factory=lambda s: ScriptedSource(s),
                    engine_factory=lambda c, o: SpyTracker(c, o))
    qtbot.waitUntil(lambda: w.display_frames > 3, timeout=8000)
    panel = w.settings_panel
    assert panel is not None
    n0 = TrackerOptions().hand.n_particles
    # the prominent settings are editors of their own: particle counts, noise, thresholds
    assert ("hand", "n_particles") in panel.editors and ("head", "n_particles") in panel.editors
    editor = panel.editors[("hand", "n_particles")]
    editor.setValue(n0 + 37)  # as the user would
    qtbot.waitUntil(lambda: bool(SpyTracker.made[0].received), timeout=3000)
    got = SpyTracker.made[0].received[-1]
    assert got.hand.n_particles == n0 + 37
    assert SpyTracker.made[0].tracker.options.hand.n_particles == n0 + 37
    qtbot.waitUntil(lambda: "settings applied" in w.event_log.toPlainText(), timeout=3000)
    n = w.display_frames
    qtbot.waitUntil(lambda: w.display_frames > n + 3, timeout=5000)  # still tracking
    # kept for the next run
    w.close()
    import json

    saved = json.loads((user_dirs[0] / "gui.json").read_text())
    assert saved["options"]["hand"]["n_particles"] == n0 + 37
    # the next run starts the engine with them
    SpyTracker.made = []
    w2 = make_window("fake:cam", source_factory=lambda s: ScriptedSource(s),
                     engine_factory=lambda c, o: SpyTracker(c, o))
    assert w2.settings_panel.editors[("hand", "n_particles")].value() == n0 + 37
    qtbot.waitUntil(lambda: bool(SpyTracker.made), timeout=5000)
    assert SpyTracker.made[0].tracker.options.hand.n_particles == n0 + 37


def test_an_invalid_value_is_refused_and_never_sent(qtbot):
    opts = TrackerOptions()
    panel = SettingsPanel(opts)
    qtbot.addWidget(panel)
    sent = []
    panel.changed.connect(sent.append)
    panel.set_value(("work_width",), 10)  # TrackerOptions refuses < 64
    assert panel.error.isVisibleTo(panel) and "work_width" in panel.error.text()
    panel.flush()
    assert sent == []
    panel.set_value(("work_width",), 256)
    panel.flush()
    assert len(sent) == 1 and sent[0].work_width == 256
    assert not panel.error.isVisibleTo(panel)


def test_saved_options_round_trip_and_ignore_what_no_longer_fits():
    opts = dataclasses.replace(TrackerOptions(), detect_every=5)
    d = options_to_dict(opts)
    assert options_from_dict(TrackerOptions(), d) == opts
    d["detect_every"] = "five"  # wrong type: ignored
    d["no_such_setting"] = 3
    d["work_width"] = 1  # fails validation: the defaults are kept
    assert options_from_dict(TrackerOptions(), d) == TrackerOptions()


@pytest.mark.parametrize("path", [("head", "n_particles"), ("foreground",)])
def test_every_stage_has_a_group(qtbot, path):
    panel = SettingsPanel(TrackerOptions())
    qtbot.addWidget(panel)
    assert any(p[:len(path)] == path for p in panel.editors)
