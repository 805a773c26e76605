"""Turn gesture events into desktop actions through the active profile and an input backend.

:class:`ActionDispatcher` is what ``bodydesk gestures run`` and the GUI's worker call once per
frame: :meth:`handle` with the frame's gesture events, :meth:`follow_pointer` with the
recogniser's pointer. ``pointer`` and ``lock`` actions change the recogniser (pointer mode, the
engagement lock) through the :class:`RecognizerControl` it was given, on the engine thread.
Shell actions run an argv list without a shell, only when the profile says ``allow_shell``.
"""

from __future__ import annotations

import subprocess
from dataclasses import dataclass
from typing import Callable, Protocol

from ..types import GestureEvent
from .inject.base import InputBackend
from .profiles import Action, Binding, Profile, ProfileManager


class RecognizerControl(Protocol):
    def set_pointer_mode(self, active: bool) -> None: ...
    def set_locked(self, locked: bool) -> None: ...

    @property
    def pointer(self): ...

    @property
    def engagement(self): ...


@dataclass(frozen=True)
class Performed:
    """What one event did (for logs and the GUI's event list)."""

    event: GestureEvent
    profile: str
    binding: Binding | None
    description: str
    error: str = ""

    def to_json(self) -> dict:
        d = {"type": "action", "frame": self.event.frame_index, "t": round(self.event.t, 4),
             "gesture": self.event.name, "hand": self.event.hand, "profile": self.profile,
             "action": self.description}
        if self.error:
            d["error"] = self.error
        return d


class ActionDispatcher:
    def __init__(self, backend: InputBackend, profiles: ProfileManager | Profile,
                 control: RecognizerControl | None = None,
                 spawn: Callable[[tuple[str, ...]], object] | None = None) -> None:
        self.backend = backend
        self.profiles = profiles
        self.control = control
        self.spawn = spawn or _spawn
        self._pointer_on = False
        self._locked = False
        self._last_move: tuple[float, float] | None = None
        self.performed: list[Performed] = []

    @property
    def profile(self) -> Profile:
        p = self.profiles
        return p.active if isinstance(p, ProfileManager) else p

    @property
    def pointer_on(self) -> bool:
        return self._pointer_on

    def handle(self, events: tuple[GestureEvent, ...] | list[GestureEvent]) -> list[Performed]:
        out = []
        for e in events:
            prof = self.profile
            b = prof.lookup(e.name, e.hand)
            if b is None:
                out.append(Performed(e, prof.name, None, "not bound"))
                continue
            try:
                desc = self.perform(b.action, e)
                out.append(Performed(e, prof.name, b, desc))
            except Exception as exc:  # noqa: BLE001 - one failed action must not stop tracking
                out.append(Performed(e, prof.name, b, b.action.describe(), error=str(exc)))
        self.performed += out
        return out

    def perform(self, a: Action, event: GestureEvent | None = None) -> str:
        """Do one action now (the GUI's "try it" button calls this too)."""
        be = self.backend
        if a.kind == "key":
            be.key_combo(a.keys)
        elif a.kind == "text":
            be.type_text(a.text)
        elif a.kind == "move":
            if a.x is not None and a.y is not None:
                be.move_to(a.x, a.y)
            else:
                be.move_by(a.dx, a.dy)
        elif a.kind == "click":
            if event is not None and "x" in event.params and "y" in event.params:
                be.move_to(float(event.params["x"]), float(event.params["y"]))
            be.click(a.button, a.count)
        elif a.kind == "scroll":
            be.scroll(a.dx, a.dy)
        elif a.kind == "pointer":
            on = {"on": True, "off": False}.get(a.mode, not self._pointer_on)
            self._pointer_on = on
            if self.control is not None:
                self.control.set_pointer_mode(on)
            return f"pointer {'on' if on else 'off'}"
        elif a.kind == "lock":
            locked = {"on": True, "off": False}.get(a.mode, not self._locked)
            self._locked = locked
            if self.control is not None:
                self.control.set_locked(locked)
            return "locked" if locked else "unlocked"
        elif a.kind == "shell":
            if not self.profile.allow_shell:
                raise PermissionError("shell commands are not allowed by this profile")
            self.spawn(a.argv)
        return a.describe()

    def follow_pointer(self, pointer) -> None:
        """Move the cursor to the recogniser's pointer while pointer mode is on."""
        if not self._pointer_on or pointer is None or pointer.x is None:
            return
        if not self.profile.pointer.get("move_cursor", True):
            return
        pos = (round(pointer.x, 4), round(pointer.y, 4))
        if pos != self._last_move:
            self._last_move = pos
            self.backend.move_to(*pos)


def _spawn(argv: tuple[str, ...]) -> subprocess.Popen:
    """Start a program without a shell and without waiting for it."""
    return subprocess.Popen(list(argv), shell=False, stdin=subprocess.DEVNULL,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)
