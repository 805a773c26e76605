"""Injection through pynput: X11 (XTest), Windows (SendInput) and macOS (Quartz events)."""

from __future__ import annotations

import os
import sys

from ...errors import DeviceError
from .base import InputBackend

_SPECIAL = {  # canonical name -> pynput.keyboard.Key attribute
    "ctrl": "ctrl", "shift": "shift", "alt": "alt", "super": "cmd", "enter": "enter",
    "tab": "tab", "space": "space", "escape": "esc", "backspace": "backspace",
    "delete": "delete", "insert": "insert", "home": "home", "end": "end",
    "page_up": "page_up", "page_down": "page_down", "left": "left", "right": "right",
    "up": "up", "down": "down", "caps_lock": "caps_lock", "menu": "menu",
    "print_screen": "print_screen", "pause": "pause", "media_play_pause": "media_play_pause",
    "media_next": "media_next", "media_previous": "media_previous",
    "volume_up": "media_volume_up", "volume_down": "media_volume_down",
    "volume_mute": "media_volume_mute",
}


def _import_pynput():
    try:
        from pynput import keyboard, mouse
    except ImportError as exc:
        text = str(exc)
        if (getattr(exc, "name", None) or "").startswith("pynput") or "No module named" in text:
            raise DeviceError("the pynput backend needs the Python package pynput: "
                              "pip install pynput (or run make setup)") from None
        where = os.environ.get("DISPLAY")
        hint = (f"cannot connect to the X display {where!r}" if where else
                "no X display (DISPLAY is not set)")
        raise DeviceError(f"the pynput backend cannot start: {hint}. Run bodydesk inside your "
                          "desktop session, use --backend uinput on Wayland, or --backend log "
                          "for a dry run") from None
    return keyboard, mouse


class PynputBackend(InputBackend):
    name = "pynput"

    def __init__(self, screen_size: tuple[int, int] | None = None) -> None:
        keyboard, mouse = _import_pynput()
        self._kb = keyboard.Controller()
        self._mouse = mouse.Controller()
        self._Key, self._KeyCode, self._Button = keyboard.Key, keyboard.KeyCode, mouse.Button
        self._size = screen_size or _screen_size()

    def _key(self, name: str):
        if name in _SPECIAL:
            return getattr(self._Key, _SPECIAL[name])
        if len(name) > 1 and name[0] == "f" and name[1:].isdigit():
            k = getattr(self._Key, name, None)
            if k is None:
                raise DeviceError(f"the pynput backend has no key {name} on this platform")
            return k
        return self._KeyCode.from_char(name)

    def key_combo(self, keys: tuple[str, ...]) -> None:
        codes = [self._key(k) for k in keys]
        for c in codes:
            self._kb.press(c)
        for c in reversed(codes):
            self._kb.release(c)

    def type_text(self, text: str) -> None:
        self._kb.type(text)

    def move_to(self, x: float, y: float) -> None:
        w, h = self._size
        self._mouse.position = (int(round(x * (w - 1))), int(round(y * (h - 1))))

    def move_by(self, dx: float, dy: float) -> None:
        self._mouse.move(int(round(dx)), int(round(dy)))

    def click(self, button: str = "left", count: int = 1) -> None:
        self._mouse.click(getattr(self._Button, button), count)

    def scroll(self, dx: float, dy: float) -> None:
        self._mouse.scroll(int(dx), -int(dy))  # pynput: positive dy scrolls up


def _screen_size() -> tuple[int, int]:
    if sys.platform.startswith("linux") or os.environ.get("DISPLAY"):
        try:
            from Xlib import display

            d = display.Display()
            s = d.screen()
            size = (int(s.width_in_pixels), int(s.height_in_pixels))
            d.close()
            return size
        except Exception:  # noqa: BLE001 - any Xlib failure: fall back below
            pass
    if sys.platform == "win32":  # pragma: no cover
        import ctypes

        u = ctypes.windll.user32  # type: ignore[attr-defined]
        return int(u.GetSystemMetrics(0)), int(u.GetSystemMetrics(1))
    return 1920, 1080
