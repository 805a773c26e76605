"""How the GUI tests get Qt, and fixtures that own teardown.

All GUI tests run on Qt's ``xcb`` platform under the Xvfb display that pytest-xvfb starts by
itself (one mode for every test: the 3D pane needs OpenGL, which ``offscreen`` lacks). Run them
with ``python -m pytest tests/gui``; no display or window manager is needed.

Fixtures every GUI test gets (autouse):

- ``user_dirs``: the user's config and log folders point into the test's ``tmp_path``
  (``BODYDESK_CONFIG_DIR``, ``BODYDESK_LOG_DIR``), so no test reads or writes real settings;
- ``no_leaks``: fails the test when a thread it started is still alive after teardown (after a
  grace period of :data:`THREAD_GRACE_S`), or when a top-level window is still visible.

And on request:

- ``make_window(**kw)``: opens an :class:`app.window.MainWindow`, shows it, and at teardown
  closes it and checks that every worker thread stopped.
"""

from __future__ import annotations

import os
import threading
import time

import pytest

# Before Qt is imported anywhere: xcb under pytest-xvfb's display (never offscreen: no OpenGL).
if os.environ.get("DISPLAY"):
    os.environ["QT_QPA_PLATFORM"] = "xcb"
os.environ.setdefault("QT_OPENGL", "desktop")

#: How long a thread may take to finish after its test (seconds).
THREAD_GRACE_S = 5.0


def pytest_collection_modifyitems(config, items):
    for item in items:
        if "tests/gui" in str(item.fspath).replace("\\", "/"):
            item.add_marker(pytest.mark.gui)


@pytest.fixture(scope="session", autouse=True)
def _qt_config():
    """Process-wide Qt/pyqtgraph settings that must precede the QApplication (pytest-qt's)."""
    from app.main import configure_pyqtgraph
    from app.scene import enable_shared_gl_contexts

    enable_shared_gl_contexts()
    configure_pyqtgraph()


@pytest.fixture(autouse=True)
def user_dirs(tmp_path, monkeypatch):
    cfg, logs = tmp_path / "config", tmp_path / "logs"
    monkeypatch.setenv("BODYDESK_CONFIG_DIR", str(cfg))
    monkeypatch.setenv("BODYDESK_LOG_DIR", str(logs))
    return cfg, logs


@pytest.fixture(autouse=True)
def no_leaks(request):
    before = set(threading.enumerate())
    yield
    # runs after qtbot's teardown (autouse fixtures are set up first, torn down last)
    deadline = time.monotonic() + THREAD_GRACE_S
    leaked = []
    while True:
        try:
            from PySide6 import QtWidgets

            app = QtWidgets.QApplication.instance()
            if app is not None:
                app.processEvents()
        except ImportError:
            app = None
        leaked = [t for t in threading.enumerate() if t not in before and t.is_alive()]
        if not leaked or time.monotonic() > deadline:
            break
        time.sleep(0.05)
    windows = []
    if app is not None:
        windows = [w for w in QtWidgets.QApplication.topLevelWidgets()
                   if w.isVisible() and w.isWindow()]
        for w in windows:
            w.close()
    problems = []
    if leaked:
        problems.append("threads still running after the test: "
                        + ", ".join(t.name for t in leaked))
    if windows:
        problems.append("windows left open: "
                        + ", ".join(f"{type(w).__name__}({w.windowTitle()!r})" for w in windows))
    if problems:
        pytest.fail("; ".join(problems), pytrace=False)


@pytest.fixture
def make_window(qtbot):
    """``make_window(spec, **MainWindow kwargs)`` -> a shown window, closed at teardown."""
    from app.window import MainWindow

    made = []

    def make(spec=None, **kw):
        kw.setdefault("probe_cameras", False)
        w = MainWindow(spec, **kw)
        qtbot.addWidget(w)
        w.show()
        qtbot.waitExposed(w)
        made.append(w)
        return w

    yield make
    for w in made:
        workers = [*w._retiring, *([w.worker] if w.worker else [])]
        w.close()
        for wk in workers:
            assert not wk.running, f"worker for {wk.spec} still running after close"
