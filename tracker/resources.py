"""Locate files bodydesk ships in ``resources/`` (faces, profiles, icons).

In a source checkout or an editable install they are read from the repository's ``resources/``;
an installed wheel carries them under ``<prefix>/share/bodydesk/``; a PyInstaller bundle under
``sys._MEIPASS/resources``. ``BODYDESK_RESOURCES`` overrides all of these.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

from .errors import InputError


def resources_dir() -> Path:
    env = os.environ.get("BODYDESK_RESOURCES")
    candidates = []
    if env:
        candidates.append(Path(env))
    meipass = getattr(sys, "_MEIPASS", None)
    if meipass:
        candidates.append(Path(meipass) / "resources")
    candidates.append(Path(__file__).resolve().parents[1] / "resources")
    candidates.append(Path(sys.prefix) / "share" / "bodydesk")
    for c in candidates:
        if c.is_dir():
            return c
    raise InputError("bodydesk's resources folder is missing (looked in "
                     + ", ".join(str(c) for c in candidates)
                     + "); reinstall bodydesk or set BODYDESK_RESOURCES")


def resource(*parts: str) -> Path:
    """Path of a shipped file, e.g. ``resource("profiles", "slides.toml")``."""
    p = resources_dir().joinpath(*parts)
    if not p.exists():
        raise InputError(f"{p}: a file bodydesk ships is missing; reinstall bodydesk")
    return p
