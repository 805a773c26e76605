"""``bodydesk --source SPEC --screenshot FILE.png --quit-after S`` and the window grab."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from PySide6 import QtGui

from app.main import grab_window
from tests.gui.fakes import ScriptedSource, StandInEngine

ROOT = Path(__file__).resolve().parents[2]


def qimage_to_array(img: QtGui.QImage) -> np.ndarray:
    img = img.convertToFormat(QtGui.QImage.Format.Format_RGB888)
    w, h, bpl = img.width(), img.height(), img.bytesPerLine()
    buf = np.frombuffer(img.constBits(), np.uint8, count=bpl * h).reshape(h, bpl)
    return buf[:, : w * 3].reshape(h, w, 3).copy()


def test_the_window_grab_includes_the_3d_pane(make_window, qtbot):
    w = make_window("fake:scene", source_factory=lambda s: ScriptedSource(s),
                    engine_factory=lambda c, o: StandInEngine(c, o))
    qtbot.waitUntil(lambda: w.display_frames > 5, timeout=8000)
    qtbot.wait(100)
    shot = qimage_to_array(grab_window(w).toImage())
    gl = qimage_to_array(w.scene.grab_image())
    pos = w.scene.widget.mapTo(w, w.scene.widget.rect().topLeft())
    h, wd = gl.shape[:2]
    region = shot[pos.y():pos.y() + h, pos.x():pos.x() + wd]
    assert region.shape == gl.shape
    assert np.array_equal(region, gl)  # the GL picture is painted into the screenshot
    # and it shows something: the avatar's colours on the dark background, not a blank pane
    assert gl.reshape(-1, 3).std(axis=0).max() > 10
    assert len(np.unique(gl.reshape(-1, 3)[::7], axis=0)) > 50


@pytest.mark.slow
def test_the_command_saves_a_screenshot_and_exits_0(tmp_path):
    out = tmp_path / "shot.png"
    env = dict(os.environ, BODYDESK_CONFIG_DIR=str(tmp_path / "cfg"),
               BODYDESK_LOG_DIR=str(tmp_path / "log"), QT_QPA_PLATFORM="xcb")
    res = subprocess.run([sys.executable, "-m", "app", "--source", "synthetic:calm",
                          "--screenshot", str(out), "--quit-after", "4"],
                         cwd=ROOT, env=env, capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr
    img = QtGui.QImage(str(out))
    assert not img.isNull() and img.width() >= 700 and img.height() >= 500  # 95% of the screen
    arr = qimage_to_array(img)
    assert arr.reshape(-1, 3).std(axis=0).max() > 20
    assert "screenshot saved" in res.stderr
    assert (tmp_path / "cfg" / "gui.json").is_file()  # settings saved on the way out


@pytest.mark.slow
def test_sigterm_while_recording_closes_the_recording(tmp_path):
    """A window killed politely (SIGTERM) stops its worker and closes the recording."""
    import signal
    import time

    from tracker.recording import open_recording

    env = dict(os.environ, BODYDESK_CONFIG_DIR=str(tmp_path / "cfg"),
               BODYDESK_LOG_DIR=str(tmp_path / "log"), QT_QPA_PLATFORM="xcb",
               BODYDESK_FAKE_DEVICES="0:size=320x240,fps=30")
    out = tmp_path / "rec"
    code = ("import sys; from app.cli import main; import app.window as w; "
            "orig = w.MainWindow._on_opened\n"
            "def opened(self, o):\n"
            f"    orig(self, o); self.start_recording(__import__('pathlib').Path({str(out)!r}))\n"
            "w.MainWindow._on_opened = opened\n"
            "sys.exit(main(['--source', 'camera:0']))\n")
    proc = subprocess.Popen([sys.executable, "-c", code], cwd=ROOT, env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            try:
                if open_recording(out).meta.frames >= 20:
                    break
            except Exception:  # noqa: BLE001 - not written yet
                pass
            time.sleep(0.2)
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    assert proc.returncode == 0, err
    rec = open_recording(out)
    assert rec.meta.frames >= 20 and len(list(rec)) == rec.meta.frames
