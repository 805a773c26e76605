"""Desktop-input injection backends behind one interface, chosen automatically or by name.

``select_backend(name)``: ``name`` (the ``--backend`` option) wins, then the environment variable
``BODYDESK_INPUT_BACKEND``, then the automatic choice: pynput under X11, Windows and macOS;
uinput on a Wayland session (or with no display) when ``/dev/uinput`` is writable. When nothing can
work a :class:`~tracker.errors.DeviceError` says what to do.
"""

from __future__ import annotations

import os
import sys
from typing import Mapping

from ...errors import DeviceError
from .base import InputBackend
from .log import LogBackend
from .uinput_backend import uinput_problem

BACKENDS: tuple[str, ...] = ("pynput", "uinput", "log")
ENV_VAR = "BODYDESK_INPUT_BACKEND"


def choose_backend_name(name: str | None = None, env: Mapping[str, str] | None = None,
                        platform: str | None = None, uinput_path: str = "/dev/uinput"
                        ) -> tuple[str, str]:
    """(backend name, why) without opening anything; raises DeviceError when none can work."""
    env = os.environ if env is None else env
    platform = platform or sys.platform
    if name:
        if name not in BACKENDS:
            raise DeviceError(f"unknown input backend {name!r} (choose {', '.join(BACKENDS)})")
        return name, "chosen with --backend"
    if env.get(ENV_VAR):
        n = env[ENV_VAR].strip().lower()
        if n not in BACKENDS:
            raise DeviceError(f"{ENV_VAR}={env[ENV_VAR]!r} is not an input backend "
                              f"(choose {', '.join(BACKENDS)})")
        return n, f"chosen by {ENV_VAR}"
    if platform in ("win32", "darwin"):
        return "pynput", f"automatic: pynput on {platform}"
    wayland = bool(env.get("WAYLAND_DISPLAY")) or env.get("XDG_SESSION_TYPE") == "wayland"
    problem = uinput_problem(uinput_path)
    if wayland:
        if problem is None:
            return "uinput", "automatic: a Wayland session with a writable /dev/uinput"
        raise DeviceError("a Wayland session does not let programs send keys to other windows; "
                          f"bodydesk needs uinput there, but {problem}. Alternatively log in "
                          "to an X11 session, or use --backend log for a dry run")
    if env.get("DISPLAY"):
        return "pynput", "automatic: pynput on the X11 display " + repr(env["DISPLAY"])
    if problem is None:
        return "uinput", "automatic: no display, but /dev/uinput is writable"
    raise DeviceError("no way to send keys here: there is no X display (DISPLAY is not set) "
                      f"and {problem}. Run inside your desktop session, or use --backend log "
                      "for a dry run")


def open_backend(name: str) -> InputBackend:
    if name == "log":
        return LogBackend(sys.stdout)
    if name == "pynput":
        from .pynput_backend import PynputBackend

        return PynputBackend()
    from .uinput_backend import UinputBackend

    return UinputBackend()


def select_backend(name: str | None = None) -> tuple[InputBackend, str]:
    """Open the chosen backend; returns it and one sentence saying why it was chosen."""
    n, why = choose_backend_name(name)
    return open_backend(n), why


__all__ = ["BACKENDS", "ENV_VAR", "InputBackend", "LogBackend", "choose_backend_name",
           "open_backend", "select_backend"]
