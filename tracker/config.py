"""Where bodydesk keeps the user's files (XDG base directories on Linux)."""

from __future__ import annotations

import os
import sys
from pathlib import Path


def config_dir() -> Path:
    """The user's bodydesk configuration folder (``BODYDESK_CONFIG_DIR`` overrides it)."""
    env = os.environ.get("BODYDESK_CONFIG_DIR")
    if env:
        return Path(env)
    if sys.platform == "win32":
        base = Path(os.environ.get("APPDATA", Path.home() / "AppData" / "Roaming"))
    elif sys.platform == "darwin":
        base = Path.home() / "Library" / "Application Support"
    else:
        base = Path(os.environ.get("XDG_CONFIG_HOME") or Path.home() / ".config")
    return base / "bodydesk"


def rig_calibration_path() -> Path:
    """The stereo rig's calibration that ``bodydesk calibrate`` saves and the tracker uses."""
    return config_dir() / "rig" / "calib.yaml"


def log_dir() -> Path:
    """Where error details go (the GUI's banner shows this path)."""
    env = os.environ.get("BODYDESK_LOG_DIR")
    if env:
        return Path(env)
    if sys.platform.startswith("linux"):
        base = Path(os.environ.get("XDG_STATE_HOME") or Path.home() / ".local" / "state")
        return base / "bodydesk"
    return config_dir() / "logs"
