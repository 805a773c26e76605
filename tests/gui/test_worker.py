"""The worker on its own: newest wins from capture to display."""

from __future__ import annotations

import time

from PySide6 import QtWidgets

from app.worker import LatestSlot, Worker
from tests.gui.fakes import ScriptedSource, StandInEngine


def test_latest_slot_keeps_only_the_newest():
    slot = LatestSlot()
    for i in range(5):
        slot.put(i)
    assert slot.get(0.01) == 4 and slot.dropped == 4
    assert slot.get(0.01) is None
    assert slot.wait_taken(0.01)


def test_a_busy_gui_thread_gets_only_the_newest_update(qtbot):
    w = Worker("fake:fast", source_factory=lambda s: ScriptedSource(s, fps=200.0),
               engine_factory=lambda c, o: StandInEngine(c, o), gesture_factory=None,
               coalesce=True)
    got = []
    w.updated.connect(got.append)
    w.start()
    try:
        qtbot.waitUntil(lambda: len(got) > 3, timeout=5000)
        n = len(got)
        before = w._frames.dropped
        time.sleep(0.5)  # the GUI thread is busy; the engine goes on (about 100 frames)
        QtWidgets.QApplication.processEvents()  # what queued up meanwhile is delivered now
        assert len(got) - n <= 1  # one update, not one queued signal per frame
        assert got[-1].frame.index > got[n - 1].frame.index + 20  # and it is the newest
        assert w._frames.dropped >= before
        newest = got[-1].frame.index
        qtbot.waitUntil(lambda: w.latest.frame.index > newest + 5, timeout=3000)
        assert w.latest is got[-1]
    finally:
        assert w.stop(5.0)
