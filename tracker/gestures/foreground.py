"""Which application has the keyboard focus, behind one interface.

- X11: EWMH ``_NET_ACTIVE_WINDOW`` on the root window, then that window's ``WM_CLASS`` and
  ``_NET_WM_NAME`` (python-xlib);
- Windows: ``GetForegroundWindow`` and the owning process's executable name (ctypes);
- macOS: ``NSWorkspace.frontmostApplication`` (needs pyobjc's AppKit);
- :class:`StaticForeground`: a value set by hand (tests, and the GUI's "pretend" switch).

:func:`default_provider` picks the one that can work here, or ``None`` (then only the default
profile is used, and the reason says so).
"""

from __future__ import annotations

import abc
import os
import sys
from dataclasses import dataclass


@dataclass(frozen=True)
class ForegroundWindow:
    wm_class: tuple[str, ...]  # X11: (instance, class); elsewhere: (executable/bundle name,)
    title: str = ""
    pid: int | None = None


class ForegroundProvider(abc.ABC):
    name: str = "?"

    @abc.abstractmethod
    def current(self) -> ForegroundWindow | None:
        """The focused window, or ``None`` when it cannot be told."""

    def close(self) -> None:  # noqa: B027 - optional
        pass


class StaticForeground(ForegroundProvider):
    name = "static"

    def __init__(self, window: ForegroundWindow | None = None) -> None:
        self.window = window

    def current(self) -> ForegroundWindow | None:
        return self.window


class X11Foreground(ForegroundProvider):
    name = "x11"

    def __init__(self, display: str | None = None) -> None:
        from Xlib import display as xdisplay  # python-xlib

        self._d: object | None = xdisplay.Display(display)
        self._root = self._d.screen().root
        self._active = self._d.intern_atom("_NET_ACTIVE_WINDOW")
        self._name = self._d.intern_atom("_NET_WM_NAME")
        self._utf8 = self._d.intern_atom("UTF8_STRING")

    def current(self) -> ForegroundWindow | None:
        from Xlib import X
        from Xlib.error import ConnectionClosedError, XError

        if self._d is None:
            return None
        try:
            prop = self._root.get_full_property(self._active, X.AnyPropertyType)
            if prop is None or not len(prop.value) or int(prop.value[0]) == 0:
                return None
            win = self._d.create_resource_object("window", int(prop.value[0]))
            cls = win.get_wm_class() or ()
            name = win.get_full_property(self._name, self._utf8)
            if name is not None:
                title = name.value.decode("utf-8", "replace") if isinstance(
                    name.value, bytes) else str(name.value)
            else:
                title = win.get_wm_name() or ""
                title = title.decode("latin-1") if isinstance(title, bytes) else str(title)
            return ForegroundWindow(tuple(str(c) for c in cls), title)
        except (XError, ConnectionClosedError, ValueError, TypeError):
            return None

    def close(self) -> None:
        if self._d is not None:
            d, self._d = self._d, None
            try:
                d.close()
            except Exception:  # noqa: BLE001 - already closed by the server
                pass


class WindowsForeground(ForegroundProvider):  # pragma: no cover - needs Windows
    name = "windows"

    def current(self) -> ForegroundWindow | None:
        import ctypes
        from ctypes import wintypes

        user32, kernel32 = ctypes.windll.user32, ctypes.windll.kernel32  # type: ignore[attr-defined]
        hwnd = user32.GetForegroundWindow()
        if not hwnd:
            return None
        n = user32.GetWindowTextLengthW(hwnd)
        buf = ctypes.create_unicode_buffer(n + 1)
        user32.GetWindowTextW(hwnd, buf, n + 1)
        pid = wintypes.DWORD()
        user32.GetWindowThreadProcessId(hwnd, ctypes.byref(pid))
        exe = ""
        h = kernel32.OpenProcess(0x1000, False, pid.value)  # PROCESS_QUERY_LIMITED_INFORMATION
        if h:
            size = wintypes.DWORD(1024)
            path = ctypes.create_unicode_buffer(1024)
            if kernel32.QueryFullProcessImageNameW(h, 0, path, ctypes.byref(size)):
                exe = os.path.basename(path.value)
            kernel32.CloseHandle(h)
        stem = exe[:-4] if exe.lower().endswith(".exe") else exe
        return ForegroundWindow((stem, exe) if exe else (), buf.value, int(pid.value))


class MacForeground(ForegroundProvider):  # pragma: no cover - needs macOS
    name = "macos"

    def __init__(self) -> None:
        from AppKit import NSWorkspace  # pyobjc

        self._ws = NSWorkspace.sharedWorkspace()

    def current(self) -> ForegroundWindow | None:
        app = self._ws.frontmostApplication()
        if app is None:
            return None
        return ForegroundWindow((str(app.localizedName()), str(app.bundleIdentifier() or "")),
                                str(app.localizedName()), int(app.processIdentifier()))


def default_provider() -> tuple[ForegroundProvider | None, str]:
    """The provider that works here, and one sentence saying which (or why none)."""
    if sys.platform == "win32":  # pragma: no cover
        return WindowsForeground(), "foreground window from Windows (GetForegroundWindow)"
    if sys.platform == "darwin":  # pragma: no cover
        try:
            return MacForeground(), "foreground application from macOS (NSWorkspace)"
        except ImportError:
            return None, ("per-application profiles need pyobjc on macOS "
                          "(pip install pyobjc-framework-Cocoa); using the default profile")
    if os.environ.get("DISPLAY"):
        try:
            return X11Foreground(), "foreground window from X11 (EWMH _NET_ACTIVE_WINDOW)"
        except Exception as exc:  # Xlib raises several unrelated types on a bad display
            return None, (f"cannot read the foreground window from X display "
                          f"{os.environ.get('DISPLAY')!r} ({exc}); using the default profile")
    if os.environ.get("WAYLAND_DISPLAY"):
        return None, ("Wayland does not tell other programs which window is focused; "
                      "per-application profiles work under X11 (or XWayland apps only); "
                      "using the default profile")
    return None, "no display: using the default profile"
