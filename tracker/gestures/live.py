"""A process-wide channel between the engine thread's recogniser and the GUI's gestures panel.

The GUI turns it on (:func:`enable`); every :class:`~tracker.gestures.GestureRecognizer` created
afterwards publishes an immutable :class:`LiveState` snapshot after each frame and, before each
frame, applies the commands the GUI queued (new options, lock, pointer mode, reset). Nothing is
shared but immutable snapshots and a queue, so no attribute is set across threads.
"""

from __future__ import annotations

import queue
import threading
from collections import deque
from dataclasses import dataclass
from typing import Any

from ..types import GestureEvent


@dataclass(frozen=True)
class LiveState:
    frame_index: int
    engagement: Any  # EngagementState
    pointer: Any  # PointerState
    options: Any  # GestureOptions in force


class LiveChannel:
    def __init__(self, max_events: int = 200) -> None:
        self._lock = threading.Lock()
        self._state: LiveState | None = None
        self._events: deque[GestureEvent] = deque(maxlen=max_events)
        self._seq = 0
        self.commands: queue.Queue = queue.Queue()
        self._desired: dict[str, Any] = {}  # the latest options/lock/pointer the GUI asked for

    # engine side
    def publish(self, state: LiveState, events: tuple[GestureEvent, ...]) -> None:
        with self._lock:
            self._state = state
            for e in events:
                self._events.append(e)
                self._seq += 1

    def drain(self) -> list[tuple[str, Any]]:
        out = []
        while True:
            try:
                out.append(self.commands.get_nowait())
            except queue.Empty:
                return out

    # GUI side
    def latest(self) -> LiveState | None:
        with self._lock:
            return self._state

    def events_since(self, seq: int) -> tuple[int, list[GestureEvent]]:
        """(new sequence number, events published after ``seq``)."""
        with self._lock:
            n = self._seq - seq
            evs = list(self._events)[-n:] if n > 0 else []
            return self._seq, evs

    def send(self, command: str, value: Any = None) -> None:
        with self._lock:
            if command in ("options", "lock", "pointer") and value is not None:
                self._desired[command] = value
        self.commands.put((command, value))

    def desired(self) -> list[tuple[str, Any]]:
        """What a recogniser created now should start with (the GUI's latest choices)."""
        with self._lock:
            return list(self._desired.items())


_channel: LiveChannel | None = None


def enable() -> LiveChannel:
    global _channel
    if _channel is None:
        _channel = LiveChannel()
    return _channel


def disable() -> None:
    global _channel
    _channel = None


def channel() -> LiveChannel | None:
    return _channel
