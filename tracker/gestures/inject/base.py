"""The one interface every desktop-input backend implements (pynput-style layout).

Keys are the canonical names of :mod:`tracker.gestures.keys`; a combination is pressed in order
and released in reverse. Pointer positions are fractions of the screen (0..1, origin top-left).
Errors a user can fix are :class:`~tracker.errors.DeviceError` with a message saying how.
"""

from __future__ import annotations

import abc


class InputBackend(abc.ABC):
    name: str = "?"

    @abc.abstractmethod
    def key_combo(self, keys: tuple[str, ...]) -> None:
        """Press ``keys`` in order, then release them in reverse order."""

    @abc.abstractmethod
    def type_text(self, text: str) -> None: ...

    @abc.abstractmethod
    def move_to(self, x: float, y: float) -> None:
        """Move the pointer to screen fractions ``x``, ``y``."""

    @abc.abstractmethod
    def move_by(self, dx: float, dy: float) -> None:
        """Move the pointer by pixels."""

    @abc.abstractmethod
    def click(self, button: str = "left", count: int = 1) -> None: ...

    @abc.abstractmethod
    def scroll(self, dx: float, dy: float) -> None:
        """Scroll by steps; positive ``dy`` scrolls down, positive ``dx`` right."""

    def close(self) -> None:  # noqa: B027 - optional
        """Release devices."""

    def __enter__(self) -> "InputBackend":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
