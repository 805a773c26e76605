"""``bodydesk`` with no subcommand: the application window.

``run(args)`` opens the window on ``args.source`` (or what :func:`app.window.startup_spec`
chooses), and with ``--screenshot FILE.png --quit-after SECONDS`` saves a picture of the whole
window (3D pane included) just before quitting and exits 0.
"""

from __future__ import annotations

import logging
import os
import sys
from pathlib import Path

log = logging.getLogger("bodydesk.gui")

#: How long ``--screenshot`` without ``--quit-after`` runs before taking the picture (s).
DEFAULT_SCREENSHOT_AFTER_S = 5.0
#: Python's thread switch interval while the window runs (the default is 5 ms).
GIL_SWITCH_INTERVAL_S = 0.001


def configure_pyqtgraph() -> None:
    """Global pyqtgraph settings, set once before any widget exists.

    No antialiasing by default: with it every image pane is scaled with smooth filtering in
    software, which cost 19 ms against 8 ms per repaint of all panes (measured); the plots'
    curves turn it on for themselves.
    """
    import pyqtgraph as pg

    pg.setConfigOptions(imageAxisOrder="row-major", antialias=False)


def _application():
    from PySide6 import QtWidgets

    from .scene import enable_shared_gl_contexts

    app = QtWidgets.QApplication.instance()
    if app is None:
        enable_shared_gl_contexts()
        app = QtWidgets.QApplication(sys.argv[:1])
    app.setApplicationName("bodydesk")
    app.setOrganizationName("bodydesk")
    return app


def grab_window(window):
    """The whole window as a QPixmap, the 3D pane's native GL surface painted in."""
    from PySide6 import QtCore, QtGui

    pix = window.grab()
    scene = getattr(window, "scene", None)
    if scene is not None and hasattr(scene, "grab_image") and scene.widget.isVisible():
        img = scene.grab_image()
        if not img.isNull():
            top_left = scene.widget.mapTo(window, QtCore.QPoint(0, 0))
            painter = QtGui.QPainter(pix)
            target = QtCore.QRect(top_left * pix.devicePixelRatio(), scene.widget.size()
                                  * pix.devicePixelRatio())
            painter.drawImage(target, img)
            painter.end()
    return pix


def save_screenshot(window, path: str | os.PathLike) -> Path:
    """Save the whole window (GL pane included) as an image."""
    from tracker.errors import InputError

    path = Path(path)
    if path.parent and not path.parent.is_dir():
        path.parent.mkdir(parents=True, exist_ok=True)
    if not grab_window(window).save(str(path)):
        raise InputError(f"{path}: cannot save the screenshot (is the folder writable and the "
                         "name ending in .png?)")
    return path


def _close_on_signals(window) -> None:
    """Ctrl-C and SIGTERM close the window the normal way (a recording is closed properly)."""
    import signal

    from PySide6 import QtCore

    def handler(signum, frame) -> None:  # noqa: ARG001
        log.info("signal %s: closing the window", signum)
        QtCore.QTimer.singleShot(0, window.close)

    for sig in (signal.SIGINT, signal.SIGTERM):
        try:
            signal.signal(sig, handler)
        except (ValueError, OSError):  # not the main thread, or not supported here
            pass
    # let the interpreter run its signal handlers while Qt's event loop waits
    timer = QtCore.QTimer(window)
    timer.setInterval(200)
    timer.timeout.connect(lambda: None)
    timer.start()


def run(args) -> int:
    from PySide6 import QtCore

    from tracker.errors import InputError

    from .worker import setup_logging

    quit_after = getattr(args, "quit_after", None)
    screenshot = getattr(args, "screenshot", None)
    if quit_after is not None and quit_after < 0:
        raise InputError("--quit-after must be a positive number of seconds")
    if screenshot is not None:
        if Path(screenshot).suffix.lower() not in (".png", ".jpg", ".jpeg", ".bmp"):
            raise InputError(f"{screenshot}: the screenshot's name must end in .png "
                             "(or .jpg, .bmp)")
        if quit_after is None:
            quit_after = DEFAULT_SCREENSHOT_AFTER_S
    # the engine threads hold the GIL in many short numpy steps; a short switch interval keeps
    # the GUI thread's many small Python calls (painting) from waiting 5 ms for each
    sys.setswitchinterval(GIL_SWITCH_INTERVAL_S)
    log_file = setup_logging()
    log.info("bodydesk window starting (source %s); details of any problem go to %s",
             getattr(args, "source", None) or "auto", log_file)
    configure_pyqtgraph()
    app = _application()
    from .window import MainWindow

    window = MainWindow(getattr(args, "source", None))
    window.show()
    result = {"code": 0}
    _close_on_signals(window)

    def finish() -> None:
        if screenshot:
            try:
                p = save_screenshot(window, screenshot)
                latest = window.worker.latest if window.worker is not None else None
                engine = latest.engine_fps if latest is not None else 0.0
                print(f"bodydesk: screenshot saved to {p} (display {window.display_fps:.1f} "
                      f"fps, engine {engine:.1f} fps)", file=sys.stderr)
            except InputError as exc:
                print(f"bodydesk: {exc.message}", file=sys.stderr)
                result["code"] = 2
        window.close()

    if quit_after is not None:
        QtCore.QTimer.singleShot(int(quit_after * 1000), finish)
    app.exec()
    return result["code"]
