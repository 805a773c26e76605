"""The calibration wizard driven end to end: capture -> calibrate -> inspect/drop -> save.

The XIMEA rig's real image pairs are the source (each pair held still for a few frames, as a
person would hold the board); the config folder is the test's temporary one (``user_dirs``).
"""

from __future__ import annotations

import queue

import numpy as np
import pytest
from PySide6 import QtCore

from app.calibration import CalibrationWizard, open_wizard
from tracker.calib import Calibration
from tracker.calibration import BoardSpec
from tracker.calibration.feed import StereoFrame
from tracker.calibration.synthetic import SyntheticRig, default_poses, render_stereo

XIMEA = "stereo_calib_ximea_rig_9x6"


@pytest.fixture
def make_wizard(qtbot):
    """Opens wizards; at teardown closes them (which joins their worker threads)."""
    made = []

    def make(*args, **kw):
        w = CalibrationWizard(*args, **kw)
        qtbot.addWidget(w)
        w.show()
        made.append(w)
        return w

    yield make
    for w in made:
        w.close()
        assert w.worker is None


class QueueFeed:
    """A feed the test pushes stereo frames into (None when nothing is queued)."""

    live = True
    description = "test feed"

    def __init__(self) -> None:
        self.q: queue.Queue = queue.Queue()

    def read(self):
        try:
            return self.q.get(timeout=0.05)
        except queue.Empty:
            return None

    def close(self) -> None:
        pass


@pytest.mark.slow
def test_capture_calibrate_drop_and_save(make_wizard, qtbot, shared_data, user_dirs):
    cfg, _ = user_dirs
    w = make_wizard(str(shared_data / XIMEA))
    reasons: set[str] = set()

    def ready():
        u = w.worker.latest() if w.worker else None
        if u is not None and u.verdict is not None:
            reasons.add(u.verdict.reason.value)
        return w.capture.calibrate_button.isEnabled()

    qtbot.waitUntil(ready, timeout=90_000)
    assert "captured" in reasons and "moving" in reasons
    u = w.worker.latest()
    assert u.n_views >= 10 and u.ready
    assert w.capture.count.text() == f"Views: {u.n_views}" or w.capture.count.text().startswith("Views: ")
    bars = w.capture.coverage.bars
    assert all(b.value() >= 60 for name in ("X", "Y", "size", "skew") for b in bars[name])
    assert w.capture.verdict.text()  # the verdict on the current frame is shown
    assert w.capture.hint.text()

    progress: list[float] = []
    w.worker.progress.connect(lambda f, m: progress.append(f))
    with qtbot.waitSignal(w.worker.solved, timeout=60_000) as blocker:
        qtbot.mouseClick(w.capture.calibrate_button, QtCore.Qt.MouseButton.LeftButton)
        assert w.capture.progress.isVisible()
    outcome = blocker.args[0]
    sol = outcome.solution
    assert progress and progress == sorted(progress) and progress[-1] == 1.0
    assert w.stack.currentWidget() is w.results
    assert sol.rms < 0.5 and sol.calibration.K[0, 0] == pytest.approx(518, rel=0.02)
    assert f"Stereo RMS {sol.rms:.3f} px" in w.results.summary.text()
    n = len(sol.view_names)
    assert len(w.results.bars.opts["height"]) == n

    # click the bar of the view with the largest error: it is shown and can be dropped
    worst = int(np.argmax(sol.view_rms))
    plot = w.results.plot
    pos = plot.mapFromScene(w.results.bar_scene_pos(worst))
    qtbot.mouseClick(plot.viewport(), QtCore.Qt.MouseButton.LeftButton, pos=pos)
    assert w.results.selected == worst
    assert sol.view_names[worst] in w.results.view_label.text()
    assert w.results.drop_button.isEnabled()
    with qtbot.waitSignal(w.worker.solved, timeout=60_000) as blocker:
        qtbot.mouseClick(w.results.drop_button, QtCore.Qt.MouseButton.LeftButton)
    again = blocker.args[0].solution
    assert len(again.view_names) == n - 1 and sol.view_names[worst] not in again.view_names

    # the live rectified pair and the depth check
    qtbot.waitUntil(lambda: "from stereo" in w.results.depth.text(), timeout=30_000)
    u = w.worker.latest()
    assert u.rectified is not None and u.rectified.shape[1] == 2 * 640
    assert u.depth.from_stereo == pytest.approx(u.depth.from_size, rel=0.05)

    assert w.results.save_button.isEnabled()
    with qtbot.waitSignal(w.saved, timeout=5_000):
        qtbot.mouseClick(w.results.save_button, QtCore.Qt.MouseButton.LeftButton)
    path = cfg / "rig" / "calib.yaml"
    assert path.is_file()
    cal = Calibration.load(path)
    assert cal.kind == "stereo" and cal.size == (640, 512)
    assert cal.meta["views"] == n - 1
    assert str(path) in w.results.saved.text()


def _synthetic_pair(rng, **kw):
    board = BoardSpec(9, 6, 0.025)
    rig = SyntheticRig()
    pose = default_poses(1, rng, board, rig, max_tilt_deg=20)[0]
    li, ri, _, _ = render_stereo(board, rig, *pose, rng, **kw)
    return li, ri


def test_rejections_are_shown_with_their_reason(make_wizard, qtbot):
    feed = QueueFeed()
    w = make_wizard("test:feed", feed_factory=lambda spec: feed)
    rng = np.random.default_rng(2)

    def push(pair, times):
        for k in range(times):
            feed.q.put(StereoFrame(pair[0], pair[1], "syn", k))

    blurred = _synthetic_pair(rng, blur_sigma=2.5)
    push(blurred, 4)
    qtbot.waitUntil(lambda: "Blurred" in w.capture.verdict.text(), timeout=20_000)
    sharp = _synthetic_pair(rng)
    push(sharp, 3)
    qtbot.waitUntil(lambda: w.capture.count.text() == "Views: 1", timeout=20_000)
    push(sharp, 2)
    qtbot.waitUntil(lambda: "Near-duplicate of view 1" in w.capture.verdict.text(), timeout=20_000)
    # the hint's target region is drawn on the left view (a closed dashed box)
    box = w.capture.views.targets[0]
    assert box.xData is not None and len(box.xData) == 5 and w.capture.hint.text().startswith("Move")
    blank = np.full_like(sharp[0], 128)
    push((sharp[0], blank), 2)
    qtbot.waitUntil(lambda: "right camera does not see" in w.capture.verdict.text(), timeout=20_000)
    assert not w.capture.calibrate_button.isEnabled()
    assert "too few views" in w.capture.missing.text()
    assert w.capture.hint.text()
    # another board clears the captured views
    w.cols.setValue(8)
    w.cols.editingFinished.emit()
    assert "8x6 chessboard" in w.status.text()
    push(sharp, 2)
    qtbot.waitUntil(lambda: w.worker.latest() is not None and w.worker.latest().n_views == 0
                    and w.capture.count.text() == "Views: 0", timeout=20_000)


def test_bad_source_is_reported_not_raised(make_wizard, qtbot, tmp_path):
    missing = tmp_path / "no-such-folder"
    w = make_wizard(str(missing))
    qtbot.waitUntil(lambda: "#c62828" in w.status.styleSheet(), timeout=10_000)  # an error
    assert str(missing) in w.status.text() and "Traceback" not in w.status.text()
    assert not w.capture.calibrate_button.isEnabled()


def test_open_wizard_from_a_menu(qtbot):
    w = open_wizard()
    qtbot.addWidget(w)
    assert w.isVisible() and "calibrate" in w.windowTitle()
    assert w.worker is None  # nothing opened until a source is chosen
    w.open_source()  # no source typed: a message, no crash
    assert "Type a source" in w.status.text()
    w.close()


def test_refused_calibration_needs_an_explicit_tick_to_save(make_wizard, qtbot, user_dirs):
    """The results page of a solution the checks refuse: Save stays off until the user ticks
    'save despite the problems', and the file then records why it was refused."""
    from app.calibration.worker import SolveOutcome
    from tracker.calibration import StereoView, detect, solve

    board = BoardSpec(9, 6, 0.025)
    rig = SyntheticRig()
    rng = np.random.default_rng(9)
    views = []
    for k, pose in enumerate(default_poses(8, rng, board, rig)):
        li, ri, _, _ = render_stereo(board, rig, *pose, rng)
        views.append(StereoView(f"v{k}", detect(li, board), detect(ri, board)))
    sol = solve(views, board)
    w = make_wizard()
    w._solved(SolveOutcome(sol, ("too few views: 8 with the board in both images, at least 10 "
                                 "needed",), ()))
    assert w.stack.currentWidget() is w.results
    assert "too few views" in w.results.problems.text()
    assert not w.results.save_button.isEnabled()
    assert w.results.force.isVisible()
    w.results.force.setChecked(True)
    assert w.results.save_button.isEnabled()
    with qtbot.waitSignal(w.saved, timeout=5_000) as blocker:
        qtbot.mouseClick(w.results.save_button, QtCore.Qt.MouseButton.LeftButton)
    cal = Calibration.load(blocker.args[0])
    assert "too few views" in cal.meta["forced"]
    assert blocker.args[0] == str(user_dirs[0] / "rig" / "calib.yaml")
    # Discard goes back to capturing
    qtbot.mouseClick(w.results.discard_button, QtCore.Qt.MouseButton.LeftButton)
    assert w.stack.currentWidget() is w.capture and "saved earlier stays" in w.status.text()


def test_wizard_opened_over_a_window_stops_with_it(qtbot, shared_data):
    from PySide6 import QtWidgets

    main = QtWidgets.QMainWindow()
    qtbot.addWidget(main)
    main.show()
    w = open_wizard(main, source_spec=str(shared_data / XIMEA))
    assert w.isWindow() and w.isVisible()
    qtbot.waitUntil(lambda: w.worker is not None and w.worker.latest() is not None, timeout=20_000)
    worker = w.worker
    main.close()
    assert not worker.running and w.worker is None


def test_webcam_rig_never_unlocks_calibrate(make_wizard, qtbot, shared_data):
    """The 14 near-identical real views: mostly near-duplicates, Calibrate stays disabled and
    the page says which coverage is missing."""
    w = make_wizard(str(shared_data / "stereo_calib_webcam_rig_person_7x5"),
                    board=BoardSpec(7, 5, 0.025))
    seen: set[str] = set()
    reasons: set[str] = set()

    def all_seen():
        u = w.worker.latest() if w.worker else None
        if u is not None and u.verdict is not None:
            seen.add(u.name)
            reasons.add(u.verdict.reason.value)
        return len(seen) == 14

    qtbot.waitUntil(all_seen, timeout=60_000)
    u = w.worker.latest()
    assert "near-duplicate" in reasons and u.n_views <= 3
    assert not w.capture.calibrate_button.isEnabled()
    qtbot.waitUntil(lambda: "coverage" in w.capture.missing.text(), timeout=5_000)
    assert "X" in w.capture.missing.text()
    assert w.capture.hint.text().startswith(("Move", "Tilt", "Bring"))
