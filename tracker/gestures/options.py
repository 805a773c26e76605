"""Every threshold of the gesture recognisers, in one frozen, validated dataclass.

All distances are metres on the tracked 3D joints, all times seconds. The defaults follow the
shared vocabulary (``docs/gesture-vocabulary.md``): the recognisers fire at or above the
thresholds the studio scripts its gestures clearly above, and the margins (settling, return
suppression, noise guards) were chosen by measurement with ``bodydesk bench gestures`` (see
``docs/gestures.md``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields, replace
from types import MappingProxyType
from typing import Any, Mapping

from ..errors import ConfigError

#: One-hand strokes (fire per hand).
STROKES: tuple[str, ...] = ("swipe_left", "swipe_right", "swipe_up", "swipe_down", "push", "pull")
#: Gestures of one hand.
HAND_GESTURES: tuple[str, ...] = STROKES + ("raise_hand", "wave")
#: Gestures of both hands (``hand == "both"``).
TWO_HAND_GESTURES: tuple[str, ...] = ("spread", "pinch", "clap")
#: Events of the continuous pointer (only while pointer mode is on).
POINTER_EVENTS: tuple[str, ...] = ("dwell_click", "push_click")
#: The user engaged (the engage pose or gesture was recognised); disengaging is a state change
#: reported by :attr:`GestureRecognizer.transitions`, not an event.
ENGAGE_EVENTS: tuple[str, ...] = ("engage",)
#: Every event name a profile may bind.
GESTURE_NAMES: tuple[str, ...] = HAND_GESTURES + TWO_HAND_GESTURES + POINTER_EVENTS + ENGAGE_EVENTS

ENGAGE_MODES: tuple[str, ...] = ("focus_wave", "pose", "raise_hand", "wave", "always")
HANDS: tuple[str, ...] = ("left", "right")


@dataclass(frozen=True)
class OneEuroParams:
    """Parameters of a One Euro filter (Casiez et al. 2012): cutoffs in Hz."""

    min_cutoff: float = 1.0
    beta: float = 0.5
    d_cutoff: float = 1.0

    def __post_init__(self) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            if not (isinstance(v, (int, float)) and math.isfinite(v)) or v < 0 or (
                    f.name != "beta" and v <= 0):
                raise ConfigError(f"one-euro filter: {f.name} must be a positive number, got {v!r}")


@dataclass(frozen=True)
class GestureOptions:
    """Thresholds of :class:`~tracker.gestures.GestureRecognizer`.

    Per-gesture ``sensitivity`` divides that gesture's distance threshold (2.0 = half the
    distance); ``disabled`` gestures never fire.
    """

    # --- input guards
    min_confidence: float = 0.3  # joints below this are treated as missing
    max_hand_speed: float = 6.0  # m/s; a faster jump between frames is a tracking glitch
    smoothing: OneEuroParams = OneEuroParams(min_cutoff=3.0, beta=1.0, d_cutoff=1.0)
    history_s: float = 2.5
    hysteresis: float = 0.5  # a state ends when its measure falls below this fraction
    max_gap_s: float = 0.3  # a hand missing longer than this starts afresh
    torso_min_below_head: float = 0.46  # a torso closer under the head than this ...
    torso_below_head: float = 0.46  # ... and is replaced by a point this far under the head
    # --- what a real tracker does to the hands (see docs/gestures.md, "Tracker robustness")
    max_reach: float = 2.2  # a hand farther than this many shoulder widths from its shoulder
    #                         (1.3 times the shoulder-to-fingertip length) is a mis-detection
    default_shoulder_width: float = 0.36  # when the tracked shoulders are missing or implausible
    min_shoulder_width: float = 0.25  # tracked shoulder widths outside this range ...
    max_shoulder_width: float = 0.55  # ... are not used (the default is)
    swap_ratio: float = 0.5  # the hands' labels swapped: the crossed assignment this much cheaper
    swap_established_s: float = 0.2  # ... both hands seen without a gap this long before
    swap_reinit_s: float = 0.5  # ... and the tracker not re-initialised in this long
    swap_min_jump: float = 0.5  # ... and the kept one jumping this many shoulder widths in total
    drop_forward: float = 0.5  # a swipe_down settling below the torso's centre and less than
    #                            this many shoulder widths in front of it: the hand dropped to rest
    reacquire_jump: float = 0.4  # a hand back after a gap this many shoulder widths from where
    #                              it was lost starts afresh (a jump is not a stroke)

    # --- strokes: swipes, push, pull
    swipe_distance: float = 0.30
    push_distance: float = 0.20
    stroke_max_s: float = 0.6
    off_axis_ratio: float = 0.5  # the other axes must move less than this fraction
    settle_window_s: float = 0.1  # a hand has settled when it moved less than ...
    settle_distance: float = 0.03  # ... this much during the settle window
    pending_max_s: float = 0.5  # a deferred stroke fires at the latest this long after crossing
    up_pending_max_s: float = 0.8  # ... a swipe_up this long (a hand raised into a wave may
    #                                not settle, with depth noise, before the wave shows)
    return_window_s: float = 0.8  # an opposite stroke starting this soon after settling is the way back
    body_motion_ratio: float = 0.5  # the torso moving along a stroke this much of it: the body
    #                                 carried the hand (walking in, leaning), no stroke
    two_hand_ratio: float = 0.5  # the other hand moving oppositely this much: a two-hand gesture

    # --- raise_hand and wave
    raise_height: float = 0.10  # above the head's centre
    raise_hold_s: float = 0.5
    wave_amplitude: float = 0.08  # each swing between reversals
    wave_reversals: int = 3
    wave_window_s: float = 2.0
    wave_suppress_reversals: int = 2  # lateral swipes of a hand waving this much do not fire

    # --- two hands
    spread_distance: float = 0.25
    two_hand_max_s: float = 0.8
    two_hand_min_share: float = 0.25  # each hand contributes at least this share of the change
    two_hand_off_axis: float = 1.0  # each hand's motion across the hands' line / along it
    two_hand_min_height: float = -0.10  # both hands no lower than this below the torso's centre
    two_hand_pair_s: float = 0.5  # a settled spread/pinch waits this long for its opposite
    two_hand_prep_ratio: float = 1.3  # an opposite this much faster: the first was preparation
    clap_distance: float = 0.12
    clap_from: float = 0.30
    clap_max_s: float = 0.5

    # --- engagement
    engage_mode: str = "focus_wave"
    # the focus wave (default engage, as PrimeSense NITE's focus gesture): one raised hand waved
    # side to side while the other hangs; lengths in shoulder widths (see docs/gestures.md)
    focus_amplitude: float = 0.25  # each swing between reversals, in shoulder widths
    focus_reversals: int = 3  # this many reversals ...
    focus_window_s: float = 2.0  # ... within this long
    focus_height: float = 0.15  # the hand this many shoulder widths above the shoulder line
    focus_flatness: float = 0.6  # its up/down and depth ranges below this share of the lateral
    focus_other_low: float = 0.5  # the other hand this many shoulder widths below its shoulder
    engage_forward: float = 0.25  # hand in front of the torso by this much ...
    engage_hold_s: float = 0.5  # ... for this long
    engage_min_height: float = -0.05  # and no lower than this below the torso's centre
    engage_max_speed: float = 0.6  # and roughly still (m/s over the hold)
    engage_speed_window_s: float = 0.2  # the speed is measured over this window
    engage_max_lateral: float = 0.20  # and within this of the own shoulder, sideways
    engage_max_height: float = 0.0  # and not above the shoulder line
    engage_other_max_height: float = -0.05  # while the other hand is this far below the torso
    disengage_drop_s: float = 1.0  # both hands below the torso's centre this long
    disengage_lost_s: float = 3.0  # a hand the tracker lost counts as dropped after this long
    person_lost_s: float = 0.3

    # --- pointer
    pointer_hand: str = "right"
    pointer_box_width: float = 1.6  # in shoulder widths
    pointer_box_aspect: float = 0.75  # height / width
    pointer_box_forward: float = 0.30  # box centre in front of the shoulder (m)
    pointer_box_down: float = 0.10  # box centre below the shoulder (m)
    pointer_box_inward: float = 0.10  # box centre towards the body's midline (m)
    pointer_default_shoulder_width: float = 0.35  # when only one shoulder is tracked
    pointer_filter: OneEuroParams = OneEuroParams(min_cutoff=1.0, beta=2.0, d_cutoff=1.0)
    dwell_radius: float = 0.03  # normalised screen units
    dwell_s: float = 1.0
    push_click_distance: float = 0.08
    push_click_max_s: float = 0.35
    pointer_suppresses_gestures: bool = True

    # --- per gesture
    disabled: frozenset[str] = frozenset()
    sensitivity: Mapping[str, float] = field(default_factory=dict)

    def __post_init__(self) -> None:
        object.__setattr__(self, "sensitivity", MappingProxyType(dict(self.sensitivity)))
        object.__setattr__(self, "disabled", frozenset(self.disabled))
        for f in fields(self):
            v = getattr(self, f.name)
            if isinstance(v, bool) or f.name in ("disabled", "sensitivity", "smoothing",
                                                  "pointer_filter", "engage_mode",
                                                  "pointer_hand"):
                continue
            if not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ConfigError(f"gesture options: {f.name} must be a finite number, got {v!r}")
            if f.name not in ("engage_min_height", "two_hand_min_height", "engage_max_height",
                              "engage_other_max_height", "focus_other_low", "focus_height") and v < 0:
                raise ConfigError(f"gesture options: {f.name} must not be negative, got {v!r}")
        if not (self.min_shoulder_width <= self.default_shoulder_width
                <= self.max_shoulder_width):
            raise ConfigError("gesture options: default_shoulder_width must lie between "
                              "min_shoulder_width and max_shoulder_width")
        if self.swap_ratio >= 1.0:
            raise ConfigError("gesture options: swap_ratio must be below 1")
        for name in ("stroke_max_s", "settle_window_s", "raise_hold_s", "wave_window_s",
                     "two_hand_max_s", "clap_max_s", "engage_hold_s", "swipe_distance",
                     "push_distance", "spread_distance", "max_hand_speed", "history_s",
                     "max_reach", "swap_min_jump", "reacquire_jump", "focus_amplitude",
                     "focus_reversals", "focus_window_s", "focus_flatness"):
            if getattr(self, name) <= 0:
                raise ConfigError(f"gesture options: {name} must be positive")
        if self.history_s < max(self.stroke_max_s, self.wave_window_s, self.two_hand_max_s,
                                self.focus_window_s):
            raise ConfigError("gesture options: history_s must cover the longest gesture window")
        if self.engage_mode not in ENGAGE_MODES:
            raise ConfigError(f"gesture options: engage_mode must be one of "
                              f"{', '.join(ENGAGE_MODES)}, got {self.engage_mode!r}")
        if self.pointer_hand not in HANDS:
            raise ConfigError(f"gesture options: pointer_hand must be left or right, "
                              f"got {self.pointer_hand!r}")
        for name in self.disabled:
            if name not in GESTURE_NAMES:
                raise ConfigError(f"gesture options: unknown gesture {name!r} in disabled")
        for name, s in self.sensitivity.items():
            if name not in GESTURE_NAMES:
                raise ConfigError(f"gesture options: unknown gesture {name!r} in sensitivity")
            if not isinstance(s, (int, float)) or not (0.1 <= s <= 10):
                raise ConfigError(f"gesture options: sensitivity of {name} must be between "
                                  f"0.1 and 10, got {s!r}")
        if self.clap_distance >= self.clap_from:
            raise ConfigError("gesture options: clap_distance must be below clap_from")

    def gain(self, name: str) -> float:
        """The sensitivity of ``name`` (1.0 unless set)."""
        return float(self.sensitivity.get(name, 1.0))

    def enabled(self, name: str) -> bool:
        return name not in self.disabled

    def with_changes(self, **changes: Any) -> "GestureOptions":
        """A validated copy with some fields replaced (e.g. from the GUI's sliders)."""
        return replace(self, **changes)
