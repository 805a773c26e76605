"""The window's persistent settings: a JSON file under the user's config directory.

``config_dir()/gui.json`` holds the window layout (Qt's geometry and dock state, base64), the last
source and recent recordings, the mirror switch and the engine options the user changed. A file
that cannot be read is set aside (renamed ``gui.json.bad``) and defaults are used; the GUI never
refuses to start because of it.
"""

from __future__ import annotations

import json
import logging
import os
from pathlib import Path
from typing import Any

from tracker.config import config_dir

log = logging.getLogger("bodydesk.gui")

#: How many recent recordings the source picker remembers.
RECENT_MAX = 8


def settings_path() -> Path:
    return config_dir() / "gui.json"


class SettingsStore:
    def __init__(self, path: Path | None = None) -> None:
        self.path = path or settings_path()
        self.data: dict[str, Any] = {}
        if self.path.is_file():
            try:
                data = json.loads(self.path.read_text(encoding="utf-8"))
                if not isinstance(data, dict):
                    raise ValueError("not a JSON object")
                self.data = data
            except (OSError, ValueError) as exc:
                log.warning("%s: unreadable settings (%s); using defaults", self.path, exc)
                try:
                    os.replace(self.path, self.path.with_name(self.path.name + ".bad"))
                except OSError:
                    pass

    def get(self, key: str, default: Any = None) -> Any:
        return self.data.get(key, default)

    def set(self, key: str, value: Any) -> None:
        self.data[key] = value

    def add_recent(self, spec: str) -> None:
        recent = [s for s in self.data.get("recent", []) if s != spec]
        self.data["recent"] = [spec, *recent][:RECENT_MAX]

    def save(self) -> None:
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            tmp = self.path.with_name(self.path.name + ".tmp")
            tmp.write_text(json.dumps(self.data, indent=1, sort_keys=True), encoding="utf-8")
            os.replace(tmp, self.path)
        except OSError as exc:
            log.warning("%s: cannot save settings (%s)", self.path, exc)
