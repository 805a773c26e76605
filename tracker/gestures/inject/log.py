"""A backend that only records what it would do: for dry runs (``--backend log``) and tests."""

from __future__ import annotations

import json
from typing import IO

from .base import InputBackend


class LogBackend(InputBackend):
    """Appends ``(operation, arguments)`` to :attr:`calls`; optionally writes JSON lines."""

    name = "log"

    def __init__(self, stream: IO[str] | None = None) -> None:
        self.calls: list[tuple[str, tuple]] = []
        self.stream = stream

    def _log(self, op: str, *args: object) -> None:
        self.calls.append((op, args))
        if self.stream is not None:
            self.stream.write(json.dumps({"type": "input", "op": op, "args": list(args)}) + "\n")
            self.stream.flush()

    def key_combo(self, keys: tuple[str, ...]) -> None:
        self._log("key", "+".join(keys))

    def type_text(self, text: str) -> None:
        self._log("text", text)

    def move_to(self, x: float, y: float) -> None:
        self._log("move_to", round(float(x), 4), round(float(y), 4))

    def move_by(self, dx: float, dy: float) -> None:
        self._log("move_by", float(dx), float(dy))

    def click(self, button: str = "left", count: int = 1) -> None:
        self._log("click", button, int(count))

    def scroll(self, dx: float, dy: float) -> None:
        self._log("scroll", float(dx), float(dy))
