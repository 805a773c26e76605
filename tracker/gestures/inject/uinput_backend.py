"""Injection through a virtual input device (Linux uinput, via python-evdev).

Works on Wayland and X11 alike because the events come from a "keyboard" the kernel sees, but
needs write access to ``/dev/uinput`` (e.g. a udev rule giving the ``input`` group access and the
user in that group). Absolute pointer positions need a tablet-like device; this backend moves the
pointer relatively and clicks/scrolls like a mouse.
"""

from __future__ import annotations

import os

from ...errors import DeviceError
from .base import InputBackend

UINPUT_PATH = "/dev/uinput"


def uinput_problem(path: str = UINPUT_PATH) -> str | None:
    """Why uinput cannot be used here (one sentence with what to do), or ``None``."""
    if not os.path.exists(path):
        return (f"{path} does not exist: load the module (sudo modprobe uinput) or use "
                "--backend pynput under X11")
    if not os.access(path, os.W_OK):
        return (f"{path} is not writable by this user: add a udev rule such as "
                "KERNEL==\"uinput\", GROUP=\"input\", MODE=\"0660\" and add yourself to the "
                "'input' group (then log in again)")
    try:
        import evdev  # noqa: F401
    except ImportError:
        return "the uinput backend needs python-evdev: pip install 'bodydesk[uinput]' (evdev)"
    return None


_EV_KEYS = {
    "ctrl": "KEY_LEFTCTRL", "shift": "KEY_LEFTSHIFT", "alt": "KEY_LEFTALT",
    "super": "KEY_LEFTMETA", "enter": "KEY_ENTER", "tab": "KEY_TAB", "space": "KEY_SPACE",
    "escape": "KEY_ESC", "backspace": "KEY_BACKSPACE", "delete": "KEY_DELETE",
    "insert": "KEY_INSERT", "home": "KEY_HOME", "end": "KEY_END", "page_up": "KEY_PAGEUP",
    "page_down": "KEY_PAGEDOWN", "left": "KEY_LEFT", "right": "KEY_RIGHT", "up": "KEY_UP",
    "down": "KEY_DOWN", "caps_lock": "KEY_CAPSLOCK", "menu": "KEY_MENU",
    "print_screen": "KEY_SYSRQ", "pause": "KEY_PAUSE", "media_play_pause": "KEY_PLAYPAUSE",
    "media_next": "KEY_NEXTSONG", "media_previous": "KEY_PREVIOUSSONG",
    "volume_up": "KEY_VOLUMEUP", "volume_down": "KEY_VOLUMEDOWN", "volume_mute": "KEY_MUTE",
    "-": "KEY_MINUS", "=": "KEY_EQUAL", ",": "KEY_COMMA", ".": "KEY_DOT", "/": "KEY_SLASH",
    ";": "KEY_SEMICOLON", "'": "KEY_APOSTROPHE", "`": "KEY_GRAVE", "[": "KEY_LEFTBRACE",
    "]": "KEY_RIGHTBRACE", "\\": "KEY_BACKSLASH",
}
_SHIFTED = {"+": "=", "_": "-", "!": "1", "@": "2", "#": "3", "$": "4", "%": "5", "^": "6",
            "&": "7", "*": "8", "(": "9", ")": "0", ":": ";", '"': "'", "<": ",", ">": ".",
            "?": "/", "{": "[", "}": "]", "|": "\\", "~": "`"}


def ev_code_name(key: str) -> tuple[str, bool]:
    """(evdev KEY_* name, needs shift) for a canonical key name (US layout)."""
    if key in _SHIFTED:
        return ev_code_name(_SHIFTED[key])[0], True
    if key in _EV_KEYS:
        return _EV_KEYS[key], False
    if len(key) == 1 and key.isalnum():
        return f"KEY_{key.upper()}", False
    if key[0] == "f" and key[1:].isdigit():
        return f"KEY_{key.upper()}", False
    raise DeviceError(f"the uinput backend cannot type {key!r}")


class UinputBackend(InputBackend):  # pragma: no cover - needs a writable /dev/uinput
    name = "uinput"

    def __init__(self) -> None:
        problem = uinput_problem()
        if problem:
            raise DeviceError(f"the uinput backend cannot start: {problem}")
        from evdev import UInput, ecodes

        self._e = ecodes
        keys = [v for k, v in ecodes.ecodes.items() if k.startswith("KEY_")]
        caps = {ecodes.EV_KEY: keys + [ecodes.BTN_LEFT, ecodes.BTN_RIGHT, ecodes.BTN_MIDDLE],
                ecodes.EV_REL: [ecodes.REL_X, ecodes.REL_Y, ecodes.REL_WHEEL, ecodes.REL_HWHEEL]}
        try:
            self._ui = UInput(caps, name="bodydesk virtual input")
        except OSError as exc:
            raise DeviceError(f"cannot create a uinput device ({exc}); {uinput_problem()}") from None

    def _tap(self, codes: list[int]) -> None:
        for c in codes:
            self._ui.write(self._e.EV_KEY, c, 1)
        for c in reversed(codes):
            self._ui.write(self._e.EV_KEY, c, 0)
        self._ui.syn()

    def key_combo(self, keys: tuple[str, ...]) -> None:
        codes: list[int] = []
        for k in keys:
            name, shift = ev_code_name(k)
            if shift and self._e.KEY_LEFTSHIFT not in codes:
                codes.append(self._e.KEY_LEFTSHIFT)
            codes.append(self._e.ecodes[name])
        self._tap(codes)

    def type_text(self, text: str) -> None:
        for ch in text:
            k = {" ": "space", "\n": "enter", "\t": "tab"}.get(ch, ch)
            if ch.isupper():
                self.key_combo(("shift", ch.lower()))
            else:
                self.key_combo((k,))

    def move_to(self, x: float, y: float) -> None:
        raise DeviceError("the uinput backend moves the pointer only relatively; use "
                          "move with dx/dy, or the pynput backend for absolute positions")

    def move_by(self, dx: float, dy: float) -> None:
        self._ui.write(self._e.EV_REL, self._e.REL_X, int(round(dx)))
        self._ui.write(self._e.EV_REL, self._e.REL_Y, int(round(dy)))
        self._ui.syn()

    def click(self, button: str = "left", count: int = 1) -> None:
        code = {"left": self._e.BTN_LEFT, "right": self._e.BTN_RIGHT,
                "middle": self._e.BTN_MIDDLE}[button]
        for _ in range(count):
            self._tap([code])

    def scroll(self, dx: float, dy: float) -> None:
        if dy:
            self._ui.write(self._e.EV_REL, self._e.REL_WHEEL, -int(dy))
        if dx:
            self._ui.write(self._e.EV_REL, self._e.REL_HWHEEL, int(dx))
        self._ui.syn()

    def close(self) -> None:
        self._ui.close()
