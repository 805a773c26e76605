"""The headless gesture loop: track results -> recogniser -> profile -> injection (+ stream).

Used by ``bodydesk gestures run`` and ``bodydesk serve``. The input is any frame source (run
through the tracker) or a tracker-output JSONL file (the output contract's frame lines, e.g.
from ``bodydesk track``), which replays a track without the camera pipeline.
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Callable, Iterator

from ..errors import InputError
from ..types import JOINTS, JointEstimate, Status, TrackResult
from .actions import ActionDispatcher, Performed
from .options import GestureOptions
from .profiles import ProfileManager
from .recognizer import GestureRecognizer


def read_track_jsonl(path: str | Path) -> Iterator[TrackResult]:
    """TrackResults from the frame lines of a tracker-output JSONL file (gesture lines skipped)."""
    path = Path(path)
    try:
        fh = open(path, encoding="utf-8")
    except OSError as exc:
        raise InputError(f"{path}: cannot read the track file ({exc.strerror or exc})") from None
    with fh:
        for n, line in enumerate(fh, 1):
            line = line.strip()
            if not line:
                continue
            try:
                d = json.loads(line)
                if d.get("type") != "frame":
                    continue
                joints = {}
                for name in JOINTS:
                    j = (d.get("joints") or {}).get(name)
                    joints[name] = None if j is None else JointEstimate(
                        tuple(j.get("uv") or (0.0, 0.0)),
                        None if j.get("xyz") is None else tuple(float(v) for v in j["xyz"]),
                        float(j.get("confidence", 1.0)))
                yield TrackResult(int(d["frame"]), float(d["t"]), Status(d["status"]), joints)
            except (ValueError, KeyError, TypeError, AttributeError) as exc:
                raise InputError(f"{path}:{n}: not a tracker frame line ({exc}); expected the "
                                 "output of 'bodydesk track'") from None


def tracked_results(spec: str, kind: str | None = None, realtime: bool = False,
                    frames: int | None = None, seed: int = 0) -> Iterator[TrackResult]:
    """Run the tracker over a source spec (or replay a ``.jsonl`` track)."""
    p = Path(spec)
    if p.suffix == ".jsonl" and p.is_file():
        for i, r in enumerate(read_track_jsonl(p)):
            if frames is not None and i >= frames:
                return
            yield r
        return
    from ..pipeline import Tracker
    from ..sources import open_source

    if kind and spec.startswith("synthetic:") and "kind=" not in spec:
        spec += ("&" if "?" in spec else "?") + f"kind={kind}"
    src = open_source(spec, realtime=realtime)
    try:
        tracker = Tracker(src.calibration, seed=seed)
        n = 0
        while frames is None or n < frames:
            f = src.read()
            if f is None:
                return
            yield tracker.process(f)
            n += 1
    finally:
        src.close()


@dataclass
class GestureSession:
    """One recogniser + dispatcher following a profile manager; :meth:`step` per result."""

    profiles: ProfileManager
    dispatcher: ActionDispatcher
    base_options: GestureOptions = field(default_factory=GestureOptions)
    out: IO[str] | None = None
    publish: Callable[[dict], None] | None = None  # e.g. the event server's broadcast
    publish_pose: bool = False
    overrides: dict = field(default_factory=dict)  # e.g. the command line's engage mode

    def options(self) -> GestureOptions:
        return self.profiles.active.gesture_options(self.base_options).with_changes(
            **self.overrides)

    def __post_init__(self) -> None:
        self.recognizer = GestureRecognizer(self.options())
        self.dispatcher.control = self.recognizer
        self._profile_path = self.profiles.active.path
        self.events = 0
        self._emit({"type": "profile", "name": self.profiles.active.name,
                    "reason": self.profiles.reason})

    def _emit(self, d: dict) -> None:
        if self.out is not None:
            self.out.write(json.dumps(d, separators=(",", ":")) + "\n")
            self.out.flush()
        if self.publish is not None:
            self.publish(d)

    def step(self, result: TrackResult) -> list[Performed]:
        if self.profiles.poll() or self.profiles.active.path != self._profile_path:
            self._profile_path = self.profiles.active.path
            self.recognizer.set_options(self.options())
            self._emit({"type": "profile", "name": self.profiles.active.name,
                        "reason": self.profiles.reason})
        events = self.recognizer.process(result)
        for tr in self.recognizer.transitions:
            self._emit({"type": "engagement", "frame": result.frame_index,
                        "t": round(result.t, 4), "engaged": tr == "engaged",
                        "reason": self.recognizer.engagement.reason})
        if self.publish is not None and self.publish_pose:
            self.publish(result.frame_json())
        done: list[Performed] = []
        for e in events:
            self.events += 1
            self._emit(e.to_json())
            for p in self.dispatcher.handle([e]):
                done.append(p)
                if self.out is not None:  # what the action did: for the log, not the stream
                    self.out.write(json.dumps(p.to_json(), separators=(",", ":")) + "\n")
                    self.out.flush()
        self.dispatcher.follow_pointer(self.recognizer.pointer)
        return done


def pace(results: Iterator[TrackResult], speed: float = 1.0) -> Iterator[TrackResult]:
    """Yield results no faster than their timestamps (for replays that drive a desktop)."""
    t0 = None
    w0 = time.monotonic()
    for r in results:
        if t0 is None:
            t0 = r.t
        wait = (r.t - t0) / speed - (time.monotonic() - w0)
        if wait > 0:
            time.sleep(wait)
        yield r
