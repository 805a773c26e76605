"""The application window on a scripted scene: panes, overlays, avatar, controls, persistence."""

from __future__ import annotations

import json

import numpy as np
import pytest

from app.scene import GLSceneView, to_world
from tests.gui.fakes import CAL, ScriptedSource, StandInEngine, truth


def scripted(frames=None, **kw):
    return lambda spec: ScriptedSource(spec, frames=frames, **kw)


def standin(made=None):
    def factory(cal, options):
        e = StandInEngine(cal, options)
        if made is not None:
            made.append(e)
        return e
    return factory


def wait_frames(qtbot, w, n, timeout=10000):
    start = w.display_frames
    qtbot.waitUntil(lambda: w.display_frames >= start + n, timeout=timeout)


def test_every_pane_updates_and_overlays_sit_on_the_targets(make_window, qtbot):
    w = make_window("fake:scene", source_factory=scripted(), engine_factory=standin())
    wait_frames(qtbot, w, 20)
    assert w.color_pane.updates >= 20
    assert w.depth_pane.updates >= 20 and w.fg_pane.updates >= 20
    qtbot.waitUntil(lambda: w.plots.updates >= 3, timeout=5000)
    upd = w._drawn
    res = upd.result
    # overlays: boxes are the engine's target boxes, joints its uv, and both lie on the truth
    truth_uv = {n: CAL.project(p[None])[0] for n, p in truth(upd.frame.index).items()}
    for t in res.targets:
        x, y, bw, bh = w.color_pane.drawn_boxes[t.name]
        assert (x, y, bw, bh) == pytest.approx(t.box)
        rect = w.color_pane.boxes[t.name].rect()
        assert (rect.x(), rect.y(), rect.width(), rect.height()) == pytest.approx(t.box)
        u, v = truth_uv[t.name]
        assert x <= u <= x + bw and y <= v <= y + bh
    for name, (u, v) in w.color_pane.drawn_joints.items():
        assert (u, v) == pytest.approx(truth_uv[name], abs=1e-3)
    n_particles = sum(len(t.particles) for t in res.targets)
    assert len(w.color_pane.particles.data) == n_particles
    assert len(w.color_pane.clusters.data) == 2
    # the images shown are the frame's: colour (RGB of the BGR frame) and the depth colour map
    shown = w.color_pane.image.image
    assert shown.shape == upd.frame.color.shape
    assert np.array_equal(shown, upd.frame.color[:, :, ::-1])
    assert w.state_label.text() == "state: tracking"
    assert "fps" in w.fps_label.text() and "latency" in w.latency_label.text()


def test_avatar_meshes_follow_the_joints(make_window, qtbot):
    w = make_window("fake:scene", source_factory=scripted(), engine_factory=standin())
    assert isinstance(w.scene, GLSceneView), w.scene.reason
    wait_frames(qtbot, w, 5)
    seen = []
    for _ in range(2):
        wait_frames(qtbot, w, 3)
        idx = w._drawn.frame.index
        P = {n: to_world(p) for n, p in truth(idx).items()}
        T_head = w.scene.item_transform("head")
        assert T_head[:3, 3] == pytest.approx(P["head"], abs=1e-4)
        T = w.scene.item_transform("left_forearm")
        ends = T @ np.array([[0, 0, -0.5, 1], [0, 0, 0.5, 1]]).T
        assert ends[:3, 0] == pytest.approx(P["left_elbow"], abs=1e-4)
        assert ends[:3, 1] == pytest.approx(P["left_hand"], abs=1e-4)
        assert w.scene.item_visible("right_hand")
        seen.append(w.scene.item_transform("right_hand")[:3, 3].copy())
    assert np.linalg.norm(seen[0] - seen[1]) > 0.005  # the hand mesh moved
    assert len(w.scene._state.cloud_xyz) > 100  # the person's point cloud is drawn


def test_controls_pause_step_seek(make_window, qtbot):
    w = make_window("fake:rec", source_factory=scripted(frames=200, realtime=True),
                    engine_factory=standin())
    wait_frames(qtbot, w, 3)
    assert w.seek_slider.isEnabled() and w.seek_slider.maximum() == 199
    w.pause()
    qtbot.wait(300)
    idx = w._drawn.frame.index
    qtbot.wait(300)
    assert w._drawn.frame.index == idx  # paused
    w.step()
    qtbot.waitUntil(lambda: w._drawn.frame.index == idx + 1, timeout=3000)
    w.seek(150)
    qtbot.waitUntil(lambda: w._drawn.frame.index == 150, timeout=3000)
    assert w.seek_slider.value() == 150
    w.play()
    qtbot.waitUntil(lambda: w._drawn.frame.index > 152, timeout=3000)


def test_engine_commands_go_through_the_queue(make_window, qtbot):
    made = []
    w = make_window("fake:scene", source_factory=scripted(), engine_factory=standin(made))
    wait_frames(qtbot, w, 2)
    w.reset_tracker()
    w.relearn_background()
    qtbot.waitUntil(lambda: made[0].commands[:2] == ["reset", "relearn"], timeout=3000)
    qtbot.waitUntil(lambda: "tracker reset" in w.event_log.toPlainText(), timeout=3000)


def test_mirror_flips_image_and_overlays_together(make_window, qtbot):
    w = make_window("fake:scene", source_factory=scripted(), engine_factory=standin())
    wait_frames(qtbot, w, 3)
    w.mirror_box.setChecked(False)
    assert not w.color_pane.view.xInverted()
    w.mirror_box.setChecked(True)
    assert w.color_pane.view.xInverted() and w.depth_pane.view.xInverted()
    # overlays live in the image's coordinates, so they stay on the targets when mirrored
    wait_frames(qtbot, w, 2)
    head = w._drawn.result.targets[0]
    assert w.color_pane.drawn_boxes[head.name] == pytest.approx(head.box)


def test_settings_persist_between_runs(make_window, qtbot, user_dirs):
    w = make_window("fake:scene", source_factory=scripted(), engine_factory=standin())
    wait_frames(qtbot, w, 2)
    w.mirror_box.setChecked(False)
    w.close()
    data = json.loads((user_dirs[0] / "gui.json").read_text())
    assert data["last_source"] == "fake:scene"
    assert data["mirror"] is False and data["geometry"] and data["window_state"]
    w2 = make_window("fake:scene", source_factory=scripted(), engine_factory=standin())
    assert not w2.mirror_box.isChecked()


def test_export_avatar_and_cloud(make_window, qtbot, tmp_path):
    import open3d as o3d

    w = make_window("fake:scene", source_factory=scripted(), engine_factory=standin())
    wait_frames(qtbot, w, 3)
    paths = w.export_3d(tmp_path / "export")
    assert [p.name for p in paths] == ["avatar.ply", "avatar.obj", "cloud.ply"]
    mesh = o3d.io.read_triangle_mesh(str(paths[0]))
    assert len(mesh.triangles) > 500
    # the exported head sits where the head joint is
    head = to_world(truth(w._drawn.frame.index)["head"])
    v = np.asarray(mesh.vertices)
    assert np.min(np.linalg.norm(v - head, axis=1)) == pytest.approx(0.10, abs=0.02)
    cloud = o3d.io.read_point_cloud(str(paths[2]))
    assert len(cloud.points) > 100 and cloud.has_colors()


def test_state_changes_and_gestures_reach_the_event_log(make_window, qtbot):
    from tracker.types import GestureEvent

    class EveryTenth:
        def process(self, result):
            if result.frame_index % 10 == 0:
                return (GestureEvent(result.frame_index, result.t, "swipe_left", "right"),)
            return ()

    w = make_window("fake:scene", source_factory=scripted(), engine_factory=standin(),
                    gesture_factory=EveryTenth)
    qtbot.waitUntil(lambda: "gesture swipe_left (right)" in w.event_log.toPlainText(),
                    timeout=5000)
    assert "state tracking" in w.event_log.toPlainText()


def test_the_3d_view_orbits_and_zooms_with_the_mouse(make_window, qtbot):
    from PySide6 import QtCore, QtGui

    w = make_window("fake:scene", source_factory=scripted(), engine_factory=standin())
    view = w.scene.view
    d0, az0 = view.opts["distance"], view.opts["azimuth"]
    centre = QtCore.QPointF(view.width() / 2, view.height() / 2)
    wheel = QtGui.QWheelEvent(centre, centre, QtCore.QPoint(), QtCore.QPoint(0, 240),
                              QtCore.Qt.MouseButton.NoButton, QtCore.Qt.KeyboardModifier.NoModifier,
                              QtCore.Qt.ScrollPhase.NoScrollPhase, False)
    QtGui.QGuiApplication.sendEvent(view, wheel)
    assert view.opts["distance"] < d0  # zoomed in
    qtbot.mousePress(view, QtCore.Qt.MouseButton.LeftButton, pos=centre.toPoint())
    qtbot.mouseMove(view, pos=(centre + QtCore.QPointF(60, 0)).toPoint())
    qtbot.mouseRelease(view, QtCore.Qt.MouseButton.LeftButton,
                       pos=(centre + QtCore.QPointF(60, 0)).toPoint())
    assert view.opts["azimuth"] != az0  # orbited


def test_open_in_viewer_exports_and_starts_open3d_separately(make_window, qtbot, monkeypatch):
    import subprocess

    launched = []

    class FakePopen:
        def __init__(self, args, **kw):
            launched.append(list(args))

    monkeypatch.setattr(subprocess, "Popen", FakePopen)
    w = make_window("fake:scene", source_factory=scripted(), engine_factory=standin())
    wait_frames(qtbot, w, 3)
    w.open_viewer()  # exports on a thread, then launches the viewer
    qtbot.waitUntil(lambda: bool(launched), timeout=5000)
    assert "open3d" in launched[0][2]
    from pathlib import Path

    files = [Path(a) for a in launched[0][3:]]
    assert {f.name for f in files} == {"avatar.ply", "cloud.ply"} and all(f.is_file() for f in files)


def test_the_gestures_dock_sees_the_engine_threads_recogniser(make_window, qtbot):
    w = make_window("fake:scene", source_factory=scripted(), engine_factory=standin())
    assert w.gestures_dock is not None and w.gestures_panel is not None
    channel = w.gestures_panel.channel
    qtbot.waitUntil(lambda: channel.latest() is not None, timeout=5000)
    n = channel.latest().frame_index
    qtbot.waitUntil(lambda: channel.latest().frame_index > n, timeout=5000)


def test_the_calibration_wizard_opens_from_the_tools_menu(make_window, qtbot):
    w = make_window("fake:scene", source_factory=scripted(), engine_factory=standin())
    wait_frames(qtbot, w, 2)
    w.act_calibrate.trigger()
    wiz = w._wizard
    qtbot.waitUntil(wiz.isVisible, timeout=3000)
    assert wiz.isWindow()
    n = w.display_frames
    qtbot.waitUntil(lambda: w.display_frames > n + 2, timeout=5000)  # tracking goes on
    wiz.close()


def test_without_opengl_the_3d_pane_says_why_and_export_still_works(qtbot, monkeypatch, tmp_path):
    from PySide6 import QtGui

    from app.scene import NullSceneView, make_scene_view
    from tracker.types import JointEstimate, Status, TrackResult

    monkeypatch.setattr(QtGui.QGuiApplication, "platformName", staticmethod(lambda: "offscreen"))
    view = make_scene_view()
    assert isinstance(view, NullSceneView) and "offscreen" in view.widget.text()
    qtbot.addWidget(view.widget)
    joints = {n: JointEstimate(uv=(0.0, 0.0), xyz=tuple(p), confidence=1.0)
              for n, p in truth(0).items()}
    view.update_scene(TrackResult(0, 0.0, Status.TRACKING, joints), None, None)
    assert view.part_transforms()["head"] is not None
    paths = view.export(tmp_path)
    assert [p.name for p in paths] == ["avatar.ply", "avatar.obj"]  # no depth: no cloud
    assert all(p.is_file() and p.stat().st_size > 0 for p in paths)


def test_depth_colours_unknown_is_black_and_the_scale_is_monotonic():
    from app.panes import DEPTH_RANGE_M, colorize_depth

    lut = np.zeros((256, 3), np.uint8)
    lut[:, 0] = np.arange(256)  # red channel = index
    d = np.array([[np.nan, 0.0, -1.0, np.inf, 0.2, DEPTH_RANGE_M[0], 2.5, DEPTH_RANGE_M[1], 9.0]],
                 np.float32)
    red = colorize_depth(d, *DEPTH_RANGE_M, lut)[0, :, 0].astype(int)
    assert list(red[:4]) == [0, 0, 0, 0]  # unknown
    assert red[4] == red[5] == 1 and red[7] == red[8] == 255  # clamped to the range
    assert 1 < red[6] < 255 and red[6] == round((2.5 - 0.5) / 4.0 * 254 + 1)
