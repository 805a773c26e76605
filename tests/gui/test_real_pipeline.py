"""The whole system in the window: a real video, the real tracker, every pane.

The real face video of ../shared/data is played paced at its frame rate (as from a camera) into
the real :class:`tracker.pipeline.Tracker`. Where the head overlay goes is checked against an
independent witness: OpenCV's frontal face detector run by the test on the very frame drawn.
"""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from app.scene import GLSceneView, to_world
from tracker.sources import open_source

VIDEO = "face_video_and_photos_face_recognition/short_hamilton_clip.mp4"


def faces(bgr: np.ndarray) -> np.ndarray:
    det = cv2.CascadeClassifier(cv2.data.haarcascades + "haarcascade_frontalface_default.xml")
    grey = cv2.cvtColor(np.ascontiguousarray(bgr), cv2.COLOR_BGR2GRAY)
    return det.detectMultiScale(grey, 1.1, 6, minSize=(40, 40))


@pytest.mark.slow
def test_the_real_tracker_on_a_real_video(make_window, qtbot, shared_data):
    spec = f"video:{shared_data / VIDEO}"
    w = make_window(spec, source_factory=lambda s: open_source(s, realtime=True, loop=False))
    assert isinstance(w.scene, GLSceneView)
    checked = {"overlay": 0, "on_face": 0, "avatar": 0}
    seen = set()

    def check() -> bool:
        upd = w._drawn
        if upd is None or upd.result is None or upd.frame.index in seen:
            return False
        seen.add(upd.frame.index)
        res = upd.result
        for t in res.targets:
            assert w.color_pane.drawn_boxes[t.name] == pytest.approx(t.box)
            checked["overlay"] += 1
            if t.name == "head":
                x, y, bw, bh = t.box
                for fx, fy, fw, fh in faces(upd.frame.color):
                    u, v = fx + fw / 2, fy + fh / 2
                    if x <= u <= x + bw and y <= v <= y + bh:
                        checked["on_face"] += 1
        head = res.joints.get("head")
        if head is not None:
            assert w.color_pane.drawn_joints["head"] == pytest.approx(head.uv)
            if head.xyz is not None:
                T = w.scene.item_transform("head")
                assert T[:3, 3] == pytest.approx(to_world(np.array(head.xyz)), abs=1e-4)
                assert w.scene.item_visible("head")
                checked["avatar"] += 1
        return checked["on_face"] >= 5 and checked["avatar"] >= 5

    qtbot.waitUntil(check, timeout=40000)  # returns as soon as it holds (a few seconds)
    assert w.color_pane.updates > 20 and w.fg_pane.updates > 20 and w.depth_pane.updates > 20
    assert w.depth_pane.message.toPlainText() == "no depth for this source"  # a mono video
    assert "state tracking" in w.event_log.toPlainText()
    assert w.state_label.text().startswith("state: ")


def test_the_studio_scene_with_the_real_tracker_updates_every_pane(make_window, qtbot):
    """``synthetic:calm`` through the default source factory (the studio, looped, paced)."""
    w = make_window("synthetic:calm")
    qtbot.waitUntil(lambda: w._opened is not None, timeout=10000)
    assert w._opened.info.kind == "rgbd"
    qtbot.waitUntil(lambda: w.display_frames >= 6, timeout=20000)
    for pane in (w.color_pane, w.depth_pane, w.fg_pane):
        assert pane.updates >= 6
    upd = w._drawn
    assert upd.result is not None and upd.result.depth_m is not None
    assert w.depth_pane.message.toPlainText() == ""  # real depth shown, not the placeholder
    assert upd.result.depth_m.shape == upd.frame.color.shape[:2] == (480, 640)
    # the depth pane shows the scene's depth: nearer pixels take the colour map's near end
    img = w.depth_pane.image.image
    assert img.shape == (240, 320, 3) and img.reshape(-1, 3).std(axis=0).max() > 20
    qtbot.waitUntil(lambda: w.plots.updates >= 2, timeout=5000)
    assert "state" in w.state_label.text()
