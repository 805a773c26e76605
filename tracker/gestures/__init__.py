"""Gestures on the tracked 3D body, mapping profiles, desktop-input injection, an event stream.

The engine part (this package) never imports Qt. Entry points:

- :class:`GestureRecognizer` / :class:`GestureOptions`: TrackResult stream -> GestureEvent;
- :mod:`tracker.gestures.profiles`: TOML gesture -> action profiles, per-application switching;
- :mod:`tracker.gestures.inject`: injection backends (pynput, uinput, log);
- :mod:`tracker.gestures.server`: the local WebSocket event stream.
"""

from .body import BodySample
from .options import GESTURE_NAMES, GestureOptions, OneEuroParams
from .recognizer import EngagementState, GestureRecognizer, PointerState

__all__ = ["BodySample", "EngagementState", "GESTURE_NAMES", "GestureOptions",
           "GestureRecognizer", "OneEuroParams", "PointerState"]
