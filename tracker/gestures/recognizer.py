"""Gesture recognition on the tracked 3D body: strokes, raise, wave, two-hand gestures, a
pointer and engagement.

``GestureRecognizer(options).process(result)`` takes one :class:`~tracker.types.TrackResult` (or
:meth:`process_sample` one :class:`~tracker.gestures.body.BodySample`) per frame and returns the
:class:`~tracker.types.GestureEvent` objects recognised on that frame. Only the metric ``xyz`` of
the joints is used. Events are emitted only while the user is engaged (see :class:`Engagement`);
the recognisers keep running while disengaged so that a motion begun before engaging is consumed
and cannot fire later.

How each gesture is decided (thresholds are :class:`~tracker.gestures.options.GestureOptions`):

- strokes (swipes, push, pull): the hand's displacement from any sample of the last
  ``stroke_max_s`` reaches the distance along one user axis with the other axes below
  ``off_axis_ratio`` of it. It fires at that crossing (mid-motion: low latency), then the hand is
  "busy" until it settles; an opposite stroke within ``return_window_s`` of settling is the way
  back and is suppressed, as is a swipe_down that starts above the head (lowering a raised hand)
  and a lateral swipe while the other hand moves the opposite way (a two-hand gesture).
  ``swipe_up`` waits for the hand to settle: if it settled above the head it was a raise.
- raise_hand: the hand ``raise_height`` above the head's centre for ``raise_hold_s``;
- wave: a hand above the shoulder line reverses its lateral motion ``wave_reversals`` times,
  each swing at least ``wave_amplitude``, within ``wave_window_s``; lateral swipes of a waving
  hand are suppressed;
- spread / pinch: the distance between the hands changes by ``spread_distance`` within
  ``two_hand_max_s``, both hands contributing; a pinch waits for settling because it may be a
  clap;
- clap: the hands come within ``clap_distance`` from ``clap_from`` apart within ``clap_max_s``.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field

import numpy as np

from ..types import GestureEvent, TrackResult
from .body import UP, BodySample, to_user
from .filters import OneEuroFilter
from .options import HANDS, GestureOptions

# stroke name -> (user axis index, sign); axes: 0 = user's left, 1 = up, 2 = towards the camera
_STROKE_AXES: dict[str, tuple[int, int]] = {
    "swipe_left": (0, 1), "swipe_right": (0, -1), "swipe_up": (1, 1), "swipe_down": (1, -1),
    "push": (2, 1), "pull": (2, -1),
}
_OPPOSITE = {"swipe_left": "swipe_right", "swipe_right": "swipe_left", "swipe_up": "swipe_down",
             "swipe_down": "swipe_up", "push": "pull", "pull": "push", "spread": "pinch",
             "pinch": "spread", "clap": "spread"}
_LATERAL = ("swipe_left", "swipe_right")


# ----------------------------------------------------------------------------- pure functions
def best_stroke(times: np.ndarray, pos_user: np.ndarray, opts: GestureOptions
                ) -> tuple[str, float, float, int] | None:
    """The strongest stroke ending at the last sample: (name, distance, duration, start index).

    ``times`` (N,), ``pos_user`` (N, 3) in the user's axes (left, up, towards).
    """
    if len(times) < 2:
        return None
    first = int(np.searchsorted(times, times[-1] - opts.stroke_max_s, side="left"))
    d = pos_user[-1] - pos_user[first:-1]  # (M, 3) displacement from each start to now
    if len(d) == 0:
        return None
    best: tuple[str, float, float, int] | None = None
    best_score = 0.0
    for name, (axis, sign) in _STROKE_AXES.items():
        thr = (opts.swipe_distance if name.startswith("swipe") else opts.push_distance)
        thr /= opts.gain(name)
        comp = sign * d[:, axis]
        others = np.max(np.abs(np.delete(d, axis, axis=1)), axis=1)
        ok = (comp >= thr) & (others < opts.off_axis_ratio * comp)
        if not np.any(ok):
            continue
        k = latest_start(np.where(ok, comp, -np.inf), opts.settle_distance)
        score = float(comp[k] / thr)
        if score > best_score:
            best_score = score
            best = (name, float(comp[k]), float(times[-1] - times[first + k]), first + k)
    return best


def latest_start(change: np.ndarray, tolerance: float) -> int:
    """Where a motion began: the latest sample from which the change is within ``tolerance``
    of the largest (a hand resting before it moves gives many equally good starts)."""
    best = float(np.max(change))
    return int(np.flatnonzero(change >= best - tolerance)[-1])


def settled(times: np.ndarray, pos: np.ndarray, window: float, distance: float) -> bool:
    """True when every sample of the last ``window`` seconds is within ``distance`` of the last."""
    if len(times) < 2 or times[-1] - times[0] < window:
        return False
    first = int(np.searchsorted(times, times[-1] - window, side="left"))
    if first >= len(times) - 1:
        return False
    return bool(np.max(np.linalg.norm(pos[first:] - pos[-1], axis=-1)) < distance)


def shoulder_width(s: BodySample, opts: GestureOptions) -> float:
    """The person's shoulder width from the tracked shoulders, or the default when they are
    missing or implausible (the yardstick of the tracker-robustness guards)."""
    a, b = s.get("left_shoulder"), s.get("right_shoulder")
    if a is not None and b is not None:
        w = float(np.linalg.norm(a - b))
        if opts.min_shoulder_width <= w <= opts.max_shoulder_width:
            return w
    return opts.default_shoulder_width


def within_reach(hand: np.ndarray, shoulder: np.ndarray | None, torso: np.ndarray | None,
                 width: float, opts: GestureOptions) -> bool:
    """Whether a tracked hand can be the person's: within ``max_reach`` shoulder widths of its
    shoulder (of the torso's centre, half a width further, when the shoulder is unknown)."""
    if shoulder is not None:
        return float(np.linalg.norm(hand - shoulder)) <= opts.max_reach * width
    if torso is not None:
        return float(np.linalg.norm(hand - torso)) <= (opts.max_reach + 0.5) * width
    return True


def labels_swapped(prev: tuple[np.ndarray, np.ndarray], cur: tuple[np.ndarray, np.ndarray],
                   width: float, opts: GestureOptions) -> bool:
    """Whether the two hands' labels changed places between two observations: the crossed
    assignment is ``swap_ratio`` times cheaper than the kept one, which jumps at least
    ``swap_min_jump`` shoulder widths in total (a smooth motion never does)."""
    (pl, pr), (cl, cr) = prev, cur
    same = float(np.linalg.norm(cl - pl) + np.linalg.norm(cr - pr))
    cross = float(np.linalg.norm(cl - pr) + np.linalg.norm(cr - pl))
    return same >= opts.swap_min_jump * width and cross < opts.swap_ratio * same


def zigzag(x: np.ndarray, amplitude: float) -> tuple[int, int]:
    """Reversals of a 1-D motion with swings of at least ``amplitude`` (hysteresis: a turn counts
    once the motion came back that far from its extreme): (count, index of the first turn)."""
    direction, ext, k_ext = 0, float(x[0]), 0
    lo = hi = float(x[0])
    k_lo = k_hi = 0
    count, first = 0, -1
    for i in range(1, len(x)):
        v = float(x[i])
        if direction == 0:
            if v < lo:
                lo, k_lo = v, i
            if v > hi:
                hi, k_hi = v, i
            if v - lo >= amplitude:
                direction, ext, k_ext = 1, v, i
            elif hi - v >= amplitude:
                direction, ext, k_ext = -1, v, i
        elif direction * (v - ext) > 0:
            ext, k_ext = v, i
        elif abs(ext - v) >= amplitude:
            count += 1
            if first < 0:
                first = k_ext
            direction, ext, k_ext = -direction, v, i
    return count, first


def focus_wave(times: np.ndarray, pos_user: np.ndarray, shoulder_up: float, width: float,
               opts: GestureOptions) -> int:
    """The reversals of a focus wave ending at the last sample (0 when there is none).

    A focus wave: the hand at least ``focus_height`` shoulder widths above the shoulder line,
    swinging side to side by ``focus_amplitude`` widths, within ``focus_window_s``; from its
    first turn on, the hand's up/down and depth ranges stay below ``focus_flatness`` of its
    lateral range (a wave moves sideways, a reach goes somewhere). ``pos_user`` (N, 3) in the
    user's axes, smoothed; ``shoulder_up`` the shoulder line's height on the user's up axis."""
    if len(times) < 3:
        return 0
    first = int(np.searchsorted(times, times[-1] - opts.focus_window_s, side="left"))
    low = np.flatnonzero(pos_user[first:, 1] - shoulder_up < opts.focus_height * width)
    if len(low):
        first += int(low[-1]) + 1
    seg = pos_user[first:]
    if len(seg) < 3:
        return 0
    count, turn = zigzag(seg[:, 0], opts.focus_amplitude * width)
    if count < 1:
        return 0
    wave = seg[turn:]
    lateral = float(np.ptp(wave[:, 0]))
    across = max(float(np.ptp(wave[:, 1])), float(np.ptp(wave[:, 2])))
    return count if across <= opts.focus_flatness * lateral else 0


def _confidence(ratio: float) -> float:
    """1.0 well above threshold, 0.5 just at it."""
    return float(np.clip(0.5 + (ratio - 1.0), 0.5, 1.0))


# ----------------------------------------------------------------------------- state
@dataclass
class _Wave:
    direction: int = 0
    extremum: float = 0.0
    lo: float = np.inf
    hi: float = -np.inf
    reversals: deque = field(default_factory=deque)
    fired: bool = False

    def reset(self) -> None:
        self.direction, self.extremum, self.lo, self.hi = 0, 0.0, np.inf, -np.inf
        self.reversals.clear()


@dataclass
class _Hand:
    name: str
    filt: OneEuroFilter
    times: deque = field(default_factory=deque)
    pos: deque = field(default_factory=deque)  # smoothed camera-frame positions
    last_raw: np.ndarray | None = None
    last_t: float | None = None
    busy: bool = False
    pending: tuple[str, float, float, float, int] | None = None  # name, dist, dur, t, frame
    pending_top: float = -np.inf  # the highest the hand was since a pending swipe_up crossed
    last_stroke: str | None = None
    last_settle_t: float = -np.inf
    last_reversal_t: float = -np.inf  # the last wave reversal (lowering after a wave)
    last_raised_t: float = -np.inf  # the last time the hand was raised above the head
    raise_since: float | None = None
    raise_fired: bool = False
    wave: _Wave = field(default_factory=_Wave)
    forward_since: float | None = None
    low_since: float | None = None
    missed: bool = False  # missing in at least one frame since its last sample

    def clear(self) -> None:
        self.times.clear()
        self.pos.clear()
        self.filt.reset()
        self.last_raw = None
        self.busy = False
        self.pending = None
        self.wave.reset()
        self.forward_since = self.low_since = None
        self.raise_since, self.raise_fired = None, False

    def arrays(self) -> tuple[np.ndarray, np.ndarray]:
        return np.fromiter(self.times, float, len(self.times)), np.array(self.pos).reshape(-1, 3)

    @property
    def current(self) -> np.ndarray | None:
        return self.pos[-1] if self.pos else None


@dataclass(frozen=True)
class EngagementState:
    engaged: bool
    locked: bool
    mode: str
    reason: str  # one human sentence: why the state is what it is
    progress: float = 0.0  # 0..1 towards engaging (pose held this fraction of the hold time)


@dataclass(frozen=True)
class PointerState:
    """The continuous pointer: normalised screen coordinates (0..1, origin top-left)."""

    active: bool
    hand: str
    x: float | None = None
    y: float | None = None
    raw_x: float | None = None
    raw_y: float | None = None
    in_box: bool = False
    latency_ms: float = 0.0  # the lag the One Euro filter adds, measured while moving
    dwell_progress: float = 0.0


class GestureRecognizer:
    """Recognises gestures frame by frame; see the module documentation."""

    def __init__(self, options: GestureOptions | None = None) -> None:
        from . import live

        self.options = options or GestureOptions()
        self._live = live.channel()  # the GUI's panel, when it is on
        self._init_state()
        if self._live is not None:
            for cmd, value in self._live.desired():
                self._apply(cmd, value)

    def _init_state(self) -> None:
        self._hands = {h: _Hand(h, OneEuroFilter(self.options.smoothing)) for h in HANDS}
        self._pair: deque = deque()  # (t, left xyz, right xyz)
        self._two_busy = False
        self._two_pending: dict | None = None  # a settled spread/pinch waiting for its pair
        self._two_cur: dict | None = None  # the two-hand motion in progress
        self._two_last: str | None = None
        self._two_last_t = -np.inf
        self._engaged = self.options.engage_mode == "always"
        self._locked = False
        self._reason = ("always engaged (engage_mode = always)" if self._engaged
                        else f"not engaged yet: {self._engage_hint()}")
        self._progress = 0.0
        self._lost_since: float | None = None
        self._pointer_active = False
        self._pointer_filter = OneEuroFilter(self.options.pointer_filter)
        self._pointer = PointerState(False, self.options.pointer_hand)
        self._dwell_anchor: tuple[float, float, float] | None = None  # x, y, t
        self._dwell_fired = False
        self._click_armed = True
        self._cursor_hist: deque = deque()  # (t, x, y)
        self.transitions: list[str] = []  # engagement changes during the last process() call
        self._engage_hand: str | None = None
        self._swapped = False  # the tracker's hand labels are the other way round
        self._prev_hands: dict[str, tuple[float, np.ndarray] | None] = {h: None for h in HANDS}
        self._seen_since: dict[str, float | None] = {h: None for h in HANDS}  # seen without a gap
        self._reinit_t = -np.inf  # the last frame the tracker was not "tracking"
        self._torso_hist: deque = deque()  # (t, torso centre) over the last stroke_max_s
        self.swaps = 0  # label swaps undone (for the bench and tests)
        self.rejected = 0  # hand positions out of the person's reach

    # ------------------------------------------------------------------ control (engine thread)
    def reset(self) -> None:
        """Forget every motion and the engagement (e.g. after the tracker was reset)."""
        locked, pointer = self._locked, self._pointer_active
        self._init_state()
        self.set_locked(locked)
        self.set_pointer_mode(pointer)

    def set_options(self, options: GestureOptions) -> None:
        """Replace the thresholds; filters keep their state but use the new parameters."""
        self.options = options
        for h in self._hands.values():
            h.filt.params = options.smoothing
        self._pointer_filter.params = options.pointer_filter
        if options.engage_mode == "always" and not self._locked:
            self._set_engaged(True, "always engaged (engage_mode = always)")

    def set_locked(self, locked: bool) -> None:
        """The lock toggle: while locked nothing fires, whatever the pose."""
        self._locked = bool(locked)
        if locked:
            self._set_engaged(False, "locked: unlock to use gestures")
        elif self.options.engage_mode == "always":
            self._set_engaged(True, "always engaged (engage_mode = always)")
        else:
            self._reason = f"unlocked: {self._engage_hint()} to engage"

    def toggle_lock(self) -> bool:
        self.set_locked(not self._locked)
        return self._locked

    def set_pointer_mode(self, active: bool) -> None:
        self._pointer_active = bool(active)
        self._pointer_filter.reset()
        self._dwell_anchor = None
        self._pointer = PointerState(self._pointer_active, self.options.pointer_hand)

    # ------------------------------------------------------------------ state
    @property
    def engaged(self) -> bool:
        return self._engaged

    @property
    def engagement(self) -> EngagementState:
        return EngagementState(self._engaged, self._locked, self.options.engage_mode,
                               self._reason, self._progress)

    @property
    def pointer(self) -> PointerState:
        return self._pointer

    # ------------------------------------------------------------------ processing
    def process(self, result: TrackResult) -> tuple[GestureEvent, ...]:
        return self.process_sample(
            BodySample.from_track_result(result, self.options.min_confidence))

    def _apply_commands(self) -> None:
        for cmd, value in self._live.drain():  # type: ignore[union-attr]
            self._apply(cmd, value)

    def _apply(self, cmd: str, value) -> None:
        if cmd == "options":
            self.set_options(value)
        elif cmd == "lock":
            if value is None:
                self.toggle_lock()
            else:
                self.set_locked(bool(value))
        elif cmd == "pointer":
            self.set_pointer_mode(bool(value))
        elif cmd == "reset":
            self.reset()

    def process_sample(self, s: BodySample) -> tuple[GestureEvent, ...]:
        if self._live is None:
            return self._process(s)
        self._apply_commands()
        events = self._process(s)
        from .live import LiveState

        self._live.publish(LiveState(s.frame_index, self.engagement, self.pointer,
                                     self.options), events)
        return events

    def _process(self, s: BodySample) -> tuple[GestureEvent, ...]:
        o = self.options
        self.transitions = []
        torso, head = s.get("torso"), s.get("head")
        if torso is not None and head is not None and (
                float(to_user(head - torso)[1]) < o.torso_min_below_head):
            # implausibly close to the head (a tracker placing it at the neck): the torso's
            # centre is taken to be torso_below_head under the head, in line with the torso
            torso = torso.copy()
            torso[1] = head[1] - o.torso_below_head * UP[1]
            s = BodySample(s.frame_index, s.t, s.person, {**s.joints, "torso": torso},
                           s.tracking)
        if not s.person:
            if self._lost_since is None:
                self._lost_since = s.t
            if s.t - self._lost_since >= o.person_lost_s:
                for h in self._hands.values():
                    h.clear()
                self._pair.clear()
                self._two_busy, self._two_pending, self._two_cur = False, None, None
                if self._engaged and o.engage_mode != "always":
                    self._set_engaged(False, "disengaged: the person left the view")
            return ()
        self._lost_since = None
        if not s.tracking:
            self._reinit_t = s.t

        width = shoulder_width(s, o)
        if torso is not None:
            self._torso_hist.append((s.t, torso))
            while self._torso_hist and self._torso_hist[0][0] < s.t - o.stroke_max_s:
                self._torso_hist.popleft()
        hands = self._identify_hands(s, torso, width)
        for name in HANDS:
            self._update_hand(self._hands[name], hands[name], s.t, width)
        self._update_pair(s.t)

        candidates: list[tuple[GestureEvent, bool]] = []  # (event, is an engage gesture)
        for name in HANDS:
            candidates += [(e, False) for e in self._hand_gestures(self._hands[name], s, head)]
        candidates += [(e, False) for e in self._two_hand_gestures(s)]
        self._engage_hand = None
        if torso is not None:  # an unsure torso leaves the engagement as it is
            self._update_engagement(s, torso, candidates)
        if self._engage_hand is not None:
            # the motion that engaged (a focus wave is also a wave) is not also an action
            candidates = [(self._event(s, "engage", self._engage_hand, 1.5), True)]
        candidates += [(e, False) for e in self._update_pointer(s)]

        out = []
        for e, _ in candidates:
            if not self._engaged or not o.enabled(e.name):
                continue
            if e.name == o.engage_mode:  # the engage gesture itself is reported as "engage"
                continue
            out.append(e)
        return tuple(out)

    # ------------------------------------------------------------------ per hand
    def _identify_hands(self, s: BodySample, torso: np.ndarray | None, width: float
                        ) -> dict[str, np.ndarray | None]:
        """The tracker's two hands, made safe: labels that changed places between frames are
        swapped back, a newly found pair is named by side, and a position out of the person's
        reach is dropped (a mis-detection in the background or on the other person)."""
        o = self.options
        cur = {h: s.get(f"{h}_hand") for h in HANDS}
        if self._swapped:
            cur = {"left": cur["right"], "right": cur["left"]}
        for h in HANDS:
            p = cur[h]
            if p is not None and not within_reach(p, s.get(f"{h}_shoulder"), torso, width, o):
                cur[h] = None
                self.rejected += 1
        prev = {h: (None if (p := self._prev_hands[h]) is None or s.t - p[0] > o.max_gap_s
                    else p[1]) for h in HANDS}
        L, R = cur["left"], cur["right"]
        if L is not None and R is not None:
            settled_pair = all(
                (since := self._seen_since[h]) is not None
                and s.t - since >= o.swap_established_s for h in HANDS)
            if prev["left"] is not None and prev["right"] is not None:
                # only names held for a while are trusted: a hand just found again in the
                # wrong place is corrected by the tracker itself, not swapped back
                # (undoing our own swap needs no waiting: the tracker renaming its hands back
                # ends the transient we corrected, e.g. after naming a pair found afresh)
                # nor within swap_reinit_s of the tracker re-initialising: it renames its
                # hands itself while it sorts them out
                reinit = s.t - self._reinit_t < o.swap_reinit_s
                if (self._swapped or (settled_pair and not reinit)) and labels_swapped(
                        (prev["left"], prev["right"]), (L, R), width, o):
                    self._swapped = not self._swapped
                    self.swaps += 1
                    cur = {"left": R, "right": L}
            elif prev["left"] is None and prev["right"] is None:
                # a pair found afresh: the hand further to the user's left is the left one
                if float(to_user(L - R)[0]) < -o.swap_min_jump * width:
                    self._swapped = not self._swapped
                    self.swaps += 1
                    cur = {"left": R, "right": L}
        L, R = cur["left"], cur["right"]
        if L is not None and R is not None and torso is not None:
            # both hands hanging below the torso's centre are on their own sides (arms cross in
            # front of the chest, not at rest): names the other way round are wrong, whatever
            # the tracker's or our history says (it re-anchors the names after a muddled start)
            lu, ru = to_user(L - torso), to_user(R - torso)
            if lu[1] < 0.0 and ru[1] < 0.0 and float(lu[0] - ru[0]) < -o.swap_min_jump * width:
                self._swapped = not self._swapped
                self.swaps += 1
                cur = {"left": R, "right": L}
        for h in HANDS:
            if cur[h] is not None:
                if prev[h] is None or self._seen_since[h] is None:
                    self._seen_since[h] = s.t
                self._prev_hands[h] = (s.t, cur[h])
            else:
                self._seen_since[h] = None
        return cur

    def _update_hand(self, h: _Hand, raw: np.ndarray | None, t: float,
                     width: float | None = None) -> None:
        o = self.options
        if raw is None:
            h.missed = True
            if h.last_t is not None and t - h.last_t > o.max_gap_s:
                h.clear()
            return
        if h.last_raw is not None and h.last_t is not None and t > h.last_t:
            jump = float(np.linalg.norm(raw - h.last_raw))
            width = o.default_shoulder_width if width is None else width
            if jump / (t - h.last_t) > o.max_hand_speed or (
                    h.missed and jump > o.reacquire_jump * width):
                # a tracking glitch, or the hand found again elsewhere after a gap: nothing
                # may be measured across it
                h.clear()
        h.missed = False
        if h.last_t is not None and t <= h.last_t:
            return
        p = h.filt(raw, t)
        h.last_raw, h.last_t = raw, t
        h.times.append(t)
        h.pos.append(p)
        while h.times and h.times[0] < t - o.history_s:
            h.times.popleft()
            h.pos.popleft()

    def _event(self, s: BodySample, name: str, hand: str, ratio: float, **params: float
               ) -> GestureEvent:
        return GestureEvent(frame_index=s.frame_index, t=s.t, name=name, hand=hand,
                            confidence=_confidence(ratio),
                            params={k: float(v) for k, v in params.items()})

    def _above_head(self, p: np.ndarray, head: np.ndarray | None, frac: float = 1.0) -> bool:
        return head is not None and float(to_user(p - head)[1]) >= frac * self.options.raise_height

    def _hand_gestures(self, h: _Hand, s: BodySample, head: np.ndarray | None
                       ) -> list[GestureEvent]:
        o = self.options
        p = h.current
        if p is None or s.t != h.last_t:
            return []
        out: list[GestureEvent] = []
        times, pos = h.arrays()
        pu = to_user(pos)
        other = self._hands["right" if h.name == "left" else "left"]
        waving = self._update_wave(h, s, pu[-1], out)
        pointer_hand = (self._pointer_active and o.pointer_suppresses_gestures
                        and h.name == o.pointer_hand)

        # raise_hand
        if head is not None:
            height = float(to_user(p - head)[1])
            if height >= o.raise_height / o.gain("raise_hand"):
                h.last_raised_t = s.t
                if h.raise_since is None:
                    h.raise_since = s.t
                if not h.raise_fired and s.t - h.raise_since >= o.raise_hold_s:
                    h.raise_fired = True
                    if not pointer_hand:
                        out.append(self._event(s, "raise_hand", h.name,
                                               height * o.gain("raise_hand") / o.raise_height,
                                               height=height, held=s.t - h.raise_since))
            elif height < o.hysteresis * o.raise_height:
                h.raise_since, h.raise_fired = None, False

        # strokes; a deferred one (swipe_up, swipe_down) is decided first
        done = h.busy and settled(times, pos, o.settle_window_s, o.settle_distance)
        if h.pending is not None:
            name, dist, dur, t_cross, _ = h.pending
            if name == "swipe_up":
                # decided only after up_pending_max_s (unless above the head: a raise): a hand
                # raised into a wave or a raise may pause, and the wave shows only later
                # ... or the hand comes back down by twice settle_distance (a swipe's way back)
                above = self._above_head(p, head, o.hysteresis)
                h.pending_top = max(h.pending_top, float(pu[-1][1]))
                back = float(pu[-1][1]) <= h.pending_top - 2.0 * o.settle_distance
                decide = above or back or s.t - t_cross >= o.up_pending_max_s
                real = (not above and h.wave.direction == 0 and h.last_raised_t < t_cross)
            else:  # swipe_down: settled low at the body's side: the hand dropped to rest
                decide = done or s.t - t_cross >= o.pending_max_s
                real = decide and not self._dropped_to_rest(p, s)
            if decide:
                h.pending = None
                if real and not pointer_hand:
                    out.append(self._event(s, name, h.name, dist * o.gain(name) /
                                           o.swipe_distance, distance=dist, duration=dur,
                                           speed=dist / max(dur, 1e-3)))
        if h.busy:
            if done:
                h.busy = False
                h.last_settle_t = s.t
                keep = h.times[-1], h.pos[-1]
                h.times.clear(), h.pos.clear()
                h.times.append(keep[0]), h.pos.append(keep[1])
            return out
        st = best_stroke(times, pu, o)
        if st is None:
            return out
        name, dist, dur, k = st
        h.busy = True
        suppressed = (
            pointer_hand
            or self._two_busy
            or (h.last_stroke == _OPPOSITE[name]
                and times[k] - h.last_settle_t < o.return_window_s)
            or (name == "swipe_down" and self._above_head(pos[k], head, o.hysteresis))
            or (name == "swipe_down" and times[k] - h.last_reversal_t < o.return_window_s)
            or (name == "swipe_down" and times[k] - h.last_raised_t < o.return_window_s)
            or (name in _LATERAL and waving)
            or (name in _LATERAL and self._other_moves_opposite(other, times[k], pu[-1] - pu[k]))
            or self._body_moved(name, times[k], dist)
        )
        if not suppressed:
            h.last_stroke = name
        if suppressed:
            return out
        thr = (o.swipe_distance if name.startswith("swipe") else o.push_distance) / o.gain(name)
        if (name == "swipe_up" and head is not None) or (
                name == "swipe_down" and s.get("torso") is not None):
            h.pending = (name, dist, dur, s.t, s.frame_index)
            h.pending_top = float(pu[-1][1])
            return out
        out.append(self._event(s, name, h.name, dist / thr, distance=dist, duration=dur,
                               speed=dist / max(dur, 1e-3)))
        return out

    def _body_moved(self, name: str, t0: float, dist: float) -> bool:
        """The body (the torso's centre) carried the hand: it moved along the stroke's axis by at
        least ``body_motion_ratio`` of the stroke since it began (walking in, leaning)."""
        if len(self._torso_hist) < 2:
            return False
        times = np.fromiter((x[0] for x in self._torso_hist), float, len(self._torso_hist))
        k = int(np.searchsorted(times, t0, side="left"))
        if k >= len(times) - 1:
            return False
        axis, sign = _STROKE_AXES[name]
        moved = sign * float(to_user(self._torso_hist[-1][1] - self._torso_hist[k][1])[axis])
        return moved >= self.options.body_motion_ratio * dist

    def _dropped_to_rest(self, p: np.ndarray, s: BodySample,
                         torso: np.ndarray | None = None) -> bool:
        """A hand below the torso's centre and less than ``drop_forward`` shoulder widths in
        front of it: hanging at the side (a swipe down ends in front of the body)."""
        torso = s.get("torso") if torso is None else torso
        if torso is None:
            return False
        rel = to_user(p - torso)
        return bool(rel[1] < 0.0 and rel[2] < self.options.drop_forward * shoulder_width(
            s, self.options))

    def _other_moves_opposite(self, other: _Hand, t0: float, d: np.ndarray) -> bool:
        if len(other.times) < 2:
            return False
        times, pos = other.arrays()
        k = int(np.searchsorted(times, t0, side="left"))
        if k >= len(times) - 1:
            return False
        od = to_user(pos[-1] - pos[k])
        return bool(-od[0] * np.sign(d[0]) >= self.options.two_hand_ratio * abs(d[0]))

    def _update_wave(self, h: _Hand, s: BodySample, pu: np.ndarray, out: list) -> bool:
        """Track lateral reversals of a raised hand; return True while it is waving."""
        o = self.options
        w = h.wave
        sh = [s.get(n) for n in ("left_shoulder", "right_shoulder")]
        sh = [x for x in sh if x is not None]
        while w.reversals and w.reversals[0] < s.t - o.wave_window_s:
            w.reversals.popleft()
        if not w.reversals:
            w.fired = False
        if not sh or pu[1] < float(np.mean(to_user(np.array(sh))[:, 1])):
            w.reset()
            return False
        amp = o.wave_amplitude / o.gain("wave")
        x = float(pu[0])
        if w.direction == 0:
            w.lo, w.hi = min(w.lo, x), max(w.hi, x)
            if x - w.lo >= amp:
                w.direction, w.extremum = 1, x
            elif w.hi - x >= amp:
                w.direction, w.extremum = -1, x
        elif w.direction * (x - w.extremum) > 0:
            w.extremum = x
        elif abs(w.extremum - x) >= amp:
            w.reversals.append(s.t)
            h.last_reversal_t = s.t
            w.direction, w.extremum = -w.direction, x
        if len(w.reversals) >= o.wave_reversals and not w.fired:
            w.fired = True
            pointer_hand = self._pointer_active and h.name == o.pointer_hand
            if not pointer_hand:
                out.append(self._event(s, "wave", h.name, 1.0 + 0.5 * (
                    len(w.reversals) - o.wave_reversals), reversals=len(w.reversals)))
        return len(w.reversals) >= o.wave_suppress_reversals

    # ------------------------------------------------------------------ two hands
    def _update_pair(self, t: float) -> None:
        L, R = self._hands["left"], self._hands["right"]
        if L.last_t != t or R.last_t != t or L.current is None or R.current is None:
            if self._pair and t - self._pair[-1][0] > self.options.max_gap_s:
                self._pair.clear()
            return
        self._pair.append((t, L.current, R.current))
        while self._pair and self._pair[0][0] < t - self.options.history_s:
            self._pair.popleft()

    def _two_hand_gestures(self, s: BodySample) -> list[GestureEvent]:
        """Spread and pinch are decided when the hands settle, then held for
        ``two_hand_pair_s``: an opposite motion starting in that time that is clearly faster
        means the first was only the preparation (hands moved into place); a slower one is the
        way back. Claps fire at once."""
        o = self.options
        if not self._pair or self._pair[-1][0] != s.t:
            return []
        out: list[GestureEvent] = []
        times = np.fromiter((p[0] for p in self._pair), float, len(self._pair))
        Lp = np.array([p[1] for p in self._pair])
        Rp = np.array([p[2] for p in self._pair])
        d = np.linalg.norm(Lp - Rp, axis=1)
        out += self._two_hand_motion(s, times, Lp, Rp, d)
        pend = self._two_pending
        if pend is not None and s.t - pend["settled"] >= o.two_hand_pair_s:
            # unless an opposite motion is under way right now (it is decided when it crosses)
            k = max(0, len(d) - 3)
            rate = (d[-1] - d[k]) / max(float(times[-1] - times[k]), 1e-3)
            opposite = -rate if pend["name"] == "spread" else rate
            if not (opposite > pend["speed"] and s.t - pend["settled"] < 2 * o.two_hand_pair_s):
                out.append(self._fire_two(s, pend))
        return out

    def _two_hand_motion(self, s: BodySample, times, Lp, Rp, d) -> list[GestureEvent]:
        o = self.options
        out: list[GestureEvent] = []
        if self._two_busy:
            cur = self._two_cur
            if cur is not None and cur["name"] == "pinch" and not cur["suppressed"]:
                ev = self._clap(s, times, Lp, Rp, d)
                if ev is not None:
                    self._two_cur = None
                    out.append(ev)
            if settled(times, d[:, None], o.settle_window_s, o.settle_distance):
                self._two_busy = False
                self._two_last_t = s.t
                cur = self._two_cur
                self._two_cur = None
                if cur is not None and not cur["suppressed"]:
                    cur["settled"] = s.t
                    self._two_pending = cur
                keep = self._pair[-1]
                self._pair.clear()
                self._pair.append(keep)
            return out
        ev = self._clap(s, times, Lp, Rp, d)
        if ev is not None:
            if self._two_pending is not None:
                out.append(self._fire_two(s, self._two_pending))
            self._start_two(None)
            out.append(ev)
            return out
        first = int(np.searchsorted(times, s.t - o.two_hand_max_s, side="left"))
        if first >= len(times) - 1:
            return out
        u = Lp[first:-1] - Rp[first:-1]
        u /= np.maximum(np.linalg.norm(u, axis=1, keepdims=True), 1e-6)
        mL = np.einsum("ij,ij->i", Lp[-1] - Lp[first:-1], u)  # left hand's outward motion
        mR = -np.einsum("ij,ij->i", Rp[-1] - Rp[first:-1], u)
        change = d[-1] - d[first:-1]
        # each hand moves mainly along the line between the hands
        pL = np.linalg.norm(Lp[-1] - Lp[first:-1], axis=1) ** 2 - mL ** 2
        pR = np.linalg.norm(Rp[-1] - Rp[first:-1], axis=1) ** 2 - mR ** 2
        along = (np.sqrt(np.maximum(pL, 0)) <= o.two_hand_off_axis * np.abs(mL)) & (
            np.sqrt(np.maximum(pR, 0)) <= o.two_hand_off_axis * np.abs(mR))
        torso = s.get("torso")
        if torso is not None:  # both hands up in front of the body, at the start and now
            tu = to_user(torso)[1]
            hL = to_user(Lp[first:])[:, 1] - tu
            hR = to_user(Rp[first:])[:, 1] - tu
            now_ok = hL[-1] >= o.two_hand_min_height and hR[-1] >= o.two_hand_min_height
            along &= (hL[:-1] >= o.two_hand_min_height) & (hR[:-1] >= o.two_hand_min_height)
            along &= now_ok
        for name, sign in (("spread", 1.0), ("pinch", -1.0)):
            thr = o.spread_distance / o.gain(name)
            c = sign * change
            share = o.two_hand_min_share * c
            ok = (c >= thr) & (sign * mL >= share) & (sign * mR >= share) & along
            if not np.any(ok):
                continue
            k = latest_start(np.where(ok, c, -np.inf), o.settle_distance)
            seg_t, seg_d = times[first + k:], d[first + k:]
            speed = float(np.max(np.abs(np.diff(seg_d)) / np.maximum(np.diff(seg_t), 1e-3)))
            dur = float(s.t - times[first + k])
            cur = {"name": name, "ratio": float(c[k]) / thr, "speed": speed, "suppressed": False,
                   "params": {"distance_from": float(d[first + k]), "distance_to": float(d[-1]),
                              "change": float(c[k]), "duration": dur, "speed": speed}}
            pend = self._two_pending
            if pend is not None and pend["name"] == _OPPOSITE[name]:
                if speed > o.two_hand_prep_ratio * pend["speed"]:
                    self._two_pending = None  # that was the preparation of this one
                else:
                    out.append(self._fire_two(s, pend))
                    cur["suppressed"] = True  # the way back
            else:
                if pend is not None:
                    out.append(self._fire_two(s, pend))
                # when the distance last rested near its extreme: the motion's start
                seg = sign * d[first:-1]
                began = times[first + latest_start(-seg, o.settle_distance)]
                returning = (self._two_last == _OPPOSITE[name]
                             or (name == "spread" and self._two_last == "clap")) and (
                    began - self._two_last_t < o.return_window_s)
                cur["suppressed"] = bool(returning)
            self._two_cur = cur
            self._start_two(None)
            return out
        return out

    def _fire_two(self, s: BodySample, pend: dict) -> GestureEvent:
        self._two_pending = None
        self._two_last = pend["name"]
        self._two_last_t = pend.get("settled", s.t)
        return self._event(s, pend["name"], "both", pend["ratio"], **pend["params"])

    def _start_two(self, name: str | None) -> None:
        self._two_busy = True
        if name is not None:
            self._two_last = name
        for h in self._hands.values():  # a two-hand motion is not also a one-hand stroke
            if not h.busy:
                h.busy = True

    def _clap(self, s: BodySample, times, Lp, Rp, d) -> GestureEvent | None:
        o = self.options
        if d[-1] >= o.clap_distance * o.gain("clap"):
            return None
        first = int(np.searchsorted(times, s.t - o.clap_max_s, side="left"))
        if first >= len(times) - 1:
            return None
        start = d[first:-1]
        frm = o.clap_from / o.gain("clap")
        if not np.any(start >= frm):
            return None
        k = first + int(np.argmax(start))
        if self._two_busy and self._two_cur is None:
            return None
        u = (Lp[k] - Rp[k]) / max(float(d[k]), 1e-6)
        mL = -float(np.dot(Lp[-1] - Lp[k], u))
        mR = float(np.dot(Rp[-1] - Rp[k], u))
        change = float(d[k] - d[-1])
        if mL < o.two_hand_min_share * change or mR < o.two_hand_min_share * change:
            return None
        self._two_last = "clap"
        return self._event(s, "clap", "both", float(d[k]) / frm, distance_from=float(d[k]),
                           distance_to=float(d[-1]), duration=float(s.t - times[k]))

    # ------------------------------------------------------------------ engagement
    def _set_engaged(self, engaged: bool, reason: str, hand: str | None = None) -> None:
        if engaged != self._engaged:
            self.transitions.append("engaged" if engaged else "disengaged")
            if engaged and hand is not None:
                self._engage_hand = hand
        self._engaged, self._reason = engaged, reason

    def _update_engagement(self, s: BodySample, torso: np.ndarray,
                           candidates: list[tuple[GestureEvent, bool]]) -> None:
        o = self.options
        if self._locked:
            self._progress = 0.0
            return
        if o.engage_mode == "always":
            if not self._engaged:
                self._set_engaged(True, "always engaged (engage_mode = always)")
            return
        if not self._engaged:
            if o.engage_mode == "pose":
                best = 0.0
                for h in self._hands.values():
                    p = h.current if h.last_t == s.t else None
                    if p is None:
                        h.forward_since = None
                        continue
                    rel = to_user(p - torso)
                    sh = s.get(f"{h.name}_shoulder")
                    in_band = True  # in front of the chest: near the own shoulder, not above it
                    if sh is not None:
                        rs = to_user(p - sh)
                        in_band = (abs(float(rs[0])) <= o.engage_max_lateral
                                   and float(rs[1]) <= o.engage_max_height)
                    other = self._hands["right" if h.name == "left" else "left"]
                    # the other hand must be seen down (recently): a deliberate one-hand pose;
                    # a hand the tracker lost (or that was out of reach) may be anywhere
                    op = (other.current if other.last_t is not None
                          and s.t - other.last_t <= o.max_gap_s else None)
                    if op is None or float(to_user(op - torso)[1]) > o.engage_other_max_height:
                        in_band = False
                    times, pos = h.arrays()
                    recent = times >= s.t - min(o.engage_speed_window_s, o.engage_hold_s)
                    speed = (float(np.linalg.norm(pos[recent][-1] - pos[recent][0])) /
                             max(float(times[recent][-1] - times[recent][0]), 1e-3)
                             if recent.sum() >= 2 else 0.0)
                    if rel[2] >= o.engage_forward and rel[1] >= o.engage_min_height and (
                            speed <= o.engage_max_speed) and in_band:
                        if h.forward_since is None:
                            h.forward_since = s.t
                        held = s.t - h.forward_since
                        best = max(best, held / o.engage_hold_s)
                        if held >= o.engage_hold_s:
                            self._set_engaged(True, f"engaged: {h.name} hand held in front of "
                                                    f"the chest for {o.engage_hold_s:g} s",
                                              h.name)
                    else:
                        h.forward_since = None
                self._progress = min(best, 1.0)
            elif o.engage_mode == "focus_wave":
                self._progress = self._focus_engage(s)
            else:
                for e, _ in candidates:
                    if e.name == o.engage_mode:
                        self._set_engaged(True, f"engaged: {e.name.replace('_', ' ')} "
                                                f"({e.hand} hand)", e.hand)
            if self._engaged:
                for h in self._hands.values():
                    h.low_since = None
            return
        self._progress = 1.0
        low, unknown = [], False
        for h in self._hands.values():
            p = h.current if h.last_t == s.t else None
            if p is None:  # a hand the tracker lost is not known to be down until long gone
                unknown |= h.last_t is not None and s.t - h.last_t < o.disengage_lost_s
                low.append(True)
            else:  # hanging: below the torso's centre and at the body (not in front of it)
                low.append(self._dropped_to_rest(p, s, torso))
        if all(low):
            if self._hands["left"].low_since is None:
                self._hands["left"].low_since = s.t
            if not unknown and s.t - self._hands["left"].low_since >= o.disengage_drop_s:
                self._set_engaged(False, "disengaged: both hands dropped below the chest")
                for h in self._hands.values():
                    h.forward_since = None
                self._progress = 0.0
        else:
            self._hands["left"].low_since = None

    def _focus_engage(self, s: BodySample) -> float:
        """Engage on a focus wave of one hand while the other hangs; returns the progress."""
        o = self.options
        shoulders = {h: s.get(f"{h}_shoulder") for h in HANDS}
        known = [to_user(v)[1] for v in shoulders.values() if v is not None]
        if not known:
            return 0.0
        line = float(np.mean(known))
        width = shoulder_width(s, o)
        best = 0.0
        for h in self._hands.values():
            if h.current is None or h.last_t != s.t:
                continue
            other = self._hands["right" if h.name == "left" else "left"]
            # the other hand seen (recently) hanging: one hand waves on purpose (signing,
            # gesturing while talking and two-hand reaches raise both)
            op = (other.current if other.last_t is not None
                  and s.t - other.last_t <= o.max_gap_s else None)
            osh = shoulders[other.name]
            oline = line if osh is None else float(to_user(osh)[1])
            if op is None or float(to_user(op)[1]) - oline > -o.focus_other_low * width:
                continue
            times, pos = h.arrays()
            n = focus_wave(times, to_user(pos), line, width, o)
            best = max(best, n / o.focus_reversals)
            if n >= o.focus_reversals:
                h.wave.fired = True  # this wave engaged: it is not also a "wave" gesture
                self._set_engaged(True, f"engaged: {h.name} hand waved", h.name)
                break
        return min(best, 1.0)

    def _engage_hint(self) -> str:
        return {"focus_wave": "raise a hand and wave it side to side",
                "pose": "hold a hand in front of your chest",
                "raise_hand": "raise a hand above your head",
                "wave": "wave a raised hand"}.get(self.options.engage_mode, "")

    # ------------------------------------------------------------------ pointer
    def _update_pointer(self, s: BodySample) -> list[GestureEvent]:
        o = self.options
        if not self._pointer_active:
            return []
        hand = self._hands[o.pointer_hand]
        raw = hand.last_raw if hand.last_t == s.t else None
        sh = s.get(f"{o.pointer_hand}_shoulder")
        osh = s.get(("left" if o.pointer_hand == "right" else "right") + "_shoulder")
        if raw is None or sh is None:
            self._pointer = PointerState(True, o.pointer_hand, self._pointer.x, self._pointer.y,
                                         latency_ms=self._pointer.latency_ms)
            return []
        width_sh = (float(np.linalg.norm(sh - osh)) if osh is not None
                    else o.pointer_default_shoulder_width)
        W = o.pointer_box_width * width_sh
        H = W * o.pointer_box_aspect
        inward = 1.0 if o.pointer_hand == "right" else -1.0  # the midline is to the user's left
        centre = to_user(sh) + np.array([inward * o.pointer_box_inward, -o.pointer_box_down,
                                         o.pointer_box_forward])
        rel = to_user(raw) - centre
        rx, ry = 0.5 - rel[0] / W, 0.5 - rel[1] / H
        in_box = bool(0.0 <= rx <= 1.0 and 0.0 <= ry <= 1.0)
        cx, cy = np.clip(self._pointer_filter(np.array([rx, ry]), s.t), 0.0, 1.0)
        out: list[GestureEvent] = []
        self._cursor_hist.append((s.t, float(cx), float(cy)))
        while self._cursor_hist and self._cursor_hist[0][0] < s.t - o.push_click_max_s:
            self._cursor_hist.popleft()
        # dwell click (counted only while engaged)
        a = self._dwell_anchor
        if a is None or not self._engaged or np.hypot(cx - a[0], cy - a[1]) > o.dwell_radius / o.gain("dwell_click"):
            self._dwell_anchor, self._dwell_fired = (float(cx), float(cy), s.t), False
            progress = 0.0
        else:
            progress = min(1.0, (s.t - a[2]) / o.dwell_s)
            if progress >= 1.0 and not self._dwell_fired and in_box:
                self._dwell_fired = True
                out.append(self._event(s, "dwell_click", o.pointer_hand, 1.0, x=a[0], y=a[1]))
        # push to click
        times, pos = hand.arrays()
        first = int(np.searchsorted(times, s.t - o.push_click_max_s, side="left"))
        if len(times) - first >= 2:
            d = to_user(pos[-1] - pos[first:])
            fwd = d[:, 2]
            # mainly towards the screen: a hand lowered forwards (after the focus wave) is none
            straight = np.max(np.abs(d[:, :2]), axis=1) < o.off_axis_ratio * fwd
            thr = o.push_click_distance / o.gain("push_click")
            if self._click_armed and bool(np.any((fwd >= thr) & straight)):
                self._click_armed = False
                x0, y0 = self._cursor_hist[0][1], self._cursor_hist[0][2]
                out.append(self._event(s, "push_click", o.pointer_hand, float(np.max(fwd)) / thr,
                                       x=x0, y=y0, distance=float(np.max(fwd))))
                self._dwell_anchor = (x0, y0, s.t)
                self._dwell_fired = True
            elif not self._click_armed and float(np.max(np.abs(fwd))) < thr * o.hysteresis and settled(
                    times, pos, o.settle_window_s, o.settle_distance):
                self._click_armed = True
        self._pointer = PointerState(True, o.pointer_hand, float(cx), float(cy), float(rx),
                                     float(ry), in_box, 1000.0 * self._pointer_filter.lag_s,
                                     progress)
        return out
