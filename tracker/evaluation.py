"""Score a tracker's output (the output contract, docs/output-contract.md) against ground truth.

Definitions (docs/evaluation.md has them with examples):

- a frame is **in view** when the ground truth has a person, the head is visible with its whole
  box inside the image, and both shoulders' points are inside the image;
- an **entry** is the first frame of a run of in-view frames (the person walking in, returning,
  or already there at frame 0);
- a frame is **scored** when it is in view and at least ``settle_s`` (0.5 s) after its run's
  entry;
- a joint's prediction is **correct** on a scored frame when it is not null and lies within
  ``radius_factor`` (0.5) times the larger side of the true box from the true point; a missing
  frame or a null joint counts as wrong. Accuracy = correct / scored frames where that joint is
  visible in the ground truth;
- **acquisition** of an entry = frames from the entry until the head is first correct (inside
  the same run); ``None`` when it never is;
- a **phantom head** is a frame without a person where a head is reported;
- **gestures**: a label and an event match when name and hand agree and the event's frame lies in
  ``[start - before, end + after]``; one event matches at most one label (greedy in time order).
  Precision = matched events / scored events, recall = matched labels / labels, latency = event
  frame - label end, in milliseconds.
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable, Mapping, Sequence

import numpy as np

from .errors import ConfigError, InputError
from .types import BOXED_JOINTS, JOINTS, GestureLabel, GroundTruthFrame, Status

STATUSES = tuple(s.value for s in Status)


# --------------------------------------------------------------------------- options
@dataclass(frozen=True)
class EvalOptions:
    settle_s: float = 0.5  # scoring starts this long after each entry
    radius_factor: float = 0.5  # correct within this times the larger side of the true box
    require_shoulders: bool = True  # "in view" needs both shoulders inside the image
    border_px: float = 1.0  # the head's box must keep this far from the image's edges (a box
    #                         clipped by the border touches it)
    gesture_before_s: float = 0.25  # an event may come this early before a label's end...
    gesture_after_s: float = 1.0  # ...and this late after it
    ignore_events: tuple[str, ...] = ("dwell_click", "push_click")  # pointer events: not scored

    def __post_init__(self) -> None:
        if not (self.settle_s >= 0 and math.isfinite(self.settle_s)):
            raise ConfigError(f"eval options: settle_s must be >= 0, got {self.settle_s}")
        if not self.border_px >= 0:
            raise ConfigError(f"eval options: border_px must be >= 0, got {self.border_px}")
        if not self.radius_factor > 0:
            raise ConfigError(f"eval options: radius_factor must be > 0, got {self.radius_factor}")
        if self.gesture_before_s < 0 or self.gesture_after_s < 0:
            raise ConfigError("eval options: the gesture window must not be negative")


# --------------------------------------------------------------------------- predictions
@dataclass(frozen=True)
class PredJoint:
    uv: tuple[float, float]
    xyz: tuple[float, float, float] | None
    confidence: float


@dataclass(frozen=True)
class PredFrame:
    frame: int
    t: float
    status: str
    joints: Mapping[str, PredJoint | None]


@dataclass(frozen=True)
class PredGesture:
    frame: int
    t: float
    name: str
    hand: str
    confidence: float = 1.0


@dataclass(frozen=True)
class Predictions:
    frames: Mapping[int, PredFrame]
    gestures: tuple[PredGesture, ...] = ()
    source: str = "predictions"

    @staticmethod
    def from_objects(objs: Iterable[Any], source: str = "predictions") -> "Predictions":
        """From output-contract dicts (or objects with ``frame_json()`` / ``to_json()``).

        ``TrackResult`` objects contribute their frame line and their gestures.
        """
        frames: dict[int, PredFrame] = {}
        gestures: list[PredGesture] = []
        for n, obj in enumerate(objs, start=1):
            items: list[Any]
            if hasattr(obj, "frame_json"):
                items = [obj.frame_json()] + [g.to_json() for g in getattr(obj, "gestures", ())]
            elif hasattr(obj, "to_json") and not isinstance(obj, Mapping):
                items = [obj.to_json()]
            else:
                items = [obj]
            for d in items:
                _collect(d, f"{source}: line {n}", frames, gestures)
        gestures.sort(key=lambda g: g.frame)
        return Predictions(frames=frames, gestures=tuple(gestures), source=source)


def _num(v: Any, what: str) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise ValueError(f"{what} must be a number, got {v!r}")
    return float(v)


def _vec(v: Any, n: int, what: str) -> tuple[float, ...]:
    if not isinstance(v, (list, tuple)) or len(v) != n:
        raise ValueError(f"{what} must be a list of {n} numbers, got {v!r}")
    out = tuple(_num(x, what) for x in v)
    if not all(math.isfinite(x) for x in out):
        raise ValueError(f"{what} contains a non-finite number")
    return out


def _frame_index(d: Mapping, what: str = "'frame'") -> int:
    f = d.get("frame")
    if isinstance(f, bool) or not isinstance(f, int) or f < 0:
        raise ValueError(f"{what} must be a non-negative whole number, got {f!r}")
    return f


def _collect(d, where: str, frames: dict, gestures: list) -> None:
    """Parse one output-contract object into ``frames`` (by frame index) or ``gestures``;
    ``where`` ("FILE: line N") starts the message of an InputError."""
    try:
        parsed = _parse_line(d)
    except ValueError as exc:
        raise InputError(f"{where}: {exc}") from None
    if isinstance(parsed, PredFrame):
        if parsed.frame in frames:
            raise InputError(f"{where}: frame {parsed.frame} appears twice")
        frames[parsed.frame] = parsed
    else:
        gestures.append(parsed)


def _parse_line(d: Any) -> PredFrame | PredGesture:
    if not isinstance(d, Mapping):
        raise ValueError("expected a JSON object")
    typ = d.get("type")
    if typ == "frame":
        frame = _frame_index(d)
        t = _num(d.get("t", 0.0), "'t'")
        status = d.get("status")
        if status not in STATUSES:
            raise ValueError(f"'status' must be one of {', '.join(STATUSES)}, got {status!r}")
        joints_in = d.get("joints")
        if not isinstance(joints_in, Mapping):
            raise ValueError("'joints' must be an object mapping joint names to estimates or null")
        joints: dict[str, PredJoint | None] = {}
        for name, j in joints_in.items():
            if name not in JOINTS:
                raise ValueError(f"unknown joint {name!r} (expected {', '.join(JOINTS)})")
            if j is None:
                joints[name] = None
                continue
            if not isinstance(j, Mapping):
                raise ValueError(f"joint {name!r} must be an object or null")
            uv = _vec(j.get("uv"), 2, f"{name}.uv")
            xyz_in = j.get("xyz")
            xyz = None if xyz_in is None else _vec(xyz_in, 3, f"{name}.xyz")
            conf = _num(j.get("confidence", 1.0), f"{name}.confidence")
            joints[name] = PredJoint(uv=uv, xyz=xyz, confidence=conf)  # type: ignore[arg-type]
        return PredFrame(frame=frame, t=t, status=status, joints=joints)
    if typ == "gesture":
        frame = _frame_index(d)
        name, hand = d.get("name"), d.get("hand")
        if not isinstance(name, str) or not name:
            raise ValueError(f"'name' must be a gesture name, got {name!r}")
        if hand not in ("left", "right", "both", "none"):
            raise ValueError(f"'hand' must be left, right, both or none, got {hand!r}")
        return PredGesture(frame=frame, t=_num(d.get("t", 0.0), "'t'"), name=name, hand=hand,
                           confidence=_num(d.get("confidence", 1.0), "'confidence'"))
    raise ValueError(f"'type' must be \"frame\" or \"gesture\", got {typ!r}")


def load_predictions(path: str | os.PathLike) -> Predictions:
    """Read a ``bodydesk track`` output (JSON lines). A bad line raises InputError with its number."""
    p = Path(path)
    if not p.is_file():
        raise InputError(f"{p}: predictions file not found")
    try:
        text = p.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"{p}: cannot read the predictions file ({exc})") from None
    frames: dict[int, PredFrame] = {}
    gestures: list[PredGesture] = []
    for n, line in enumerate(text.splitlines(), start=1):
        if not line.strip():
            continue
        try:
            d = json.loads(line)
        except json.JSONDecodeError as exc:
            raise InputError(f"{p}: line {n} is not valid JSON ({exc.msg})") from None
        _collect(d, f"{p}: line {n}", frames, gestures)
    if not frames and not gestures:
        raise InputError(f"{p}: no predictions in the file (expected JSON lines from "
                         f"'bodydesk track')")
    gestures.sort(key=lambda g: g.frame)
    return Predictions(frames=frames, gestures=tuple(gestures), source=str(p))


# --------------------------------------------------------------------------- report
@dataclass(frozen=True)
class JointScore:
    name: str
    scored: int  # scored frames where the joint is visible in the ground truth
    correct: int | None  # None for joints without a box
    missing: int  # scored frames with no prediction (null or absent)
    mean_px: float | None  # over scored frames with a prediction
    median_3d_m: float | None  # over scored frames with a 3D prediction
    with_3d: int = 0

    @property
    def accuracy(self) -> float | None:
        if self.correct is None or self.scored == 0:
            return None
        return self.correct / self.scored

    def to_dict(self) -> dict:
        return {"scored": self.scored, "correct": self.correct, "missing": self.missing,
                "accuracy": _r(self.accuracy, 4), "mean_px": _r(self.mean_px, 2),
                "median_3d_m": _r(self.median_3d_m, 4), "with_3d": self.with_3d}


@dataclass(frozen=True)
class Entry:
    frame: int  # first in-view frame of the run
    end: int  # last in-view frame of the run
    acquired_after: int | None  # frames until the head was first correct, None = never

    def to_dict(self) -> dict:
        return {"frame": self.frame, "end": self.end, "acquired_after": self.acquired_after}


@dataclass(frozen=True)
class GestureMatch:
    label: GestureLabel
    event_frame: int | None
    latency_ms: float | None


@dataclass(frozen=True)
class GestureScore:
    labels: int
    events: int  # scored events (pointer events excluded)
    matched: int
    matches: tuple[GestureMatch, ...] = ()
    false_events: tuple[PredGesture, ...] = ()

    @property
    def precision(self) -> float | None:
        return None if self.events == 0 else self.matched / self.events

    @property
    def recall(self) -> float | None:
        return None if self.labels == 0 else self.matched / self.labels

    @property
    def median_latency_ms(self) -> float | None:
        lat = [m.latency_ms for m in self.matches if m.latency_ms is not None]
        return float(np.median(lat)) if lat else None

    def to_dict(self) -> dict:
        return {"labels": self.labels, "events": self.events, "matched": self.matched,
                "precision": _r(self.precision, 4), "recall": _r(self.recall, 4),
                "median_latency_ms": _r(self.median_latency_ms, 1),
                "matches": [{"name": m.label.name, "hand": m.label.hand, "start": m.label.start,
                             "end": m.label.end, "event_frame": m.event_frame,
                             "latency_ms": _r(m.latency_ms, 1)} for m in self.matches],
                "false_events": [{"frame": g.frame, "name": g.name, "hand": g.hand}
                                 for g in self.false_events]}


def _r(v: float | None, nd: int) -> float | None:
    return None if v is None else round(float(v), nd)


@dataclass(frozen=True)
class EvalReport:
    frames: int
    in_view: int
    scored: int
    no_person: int
    joints: Mapping[str, JointScore]
    entries: tuple[Entry, ...]
    phantom_heads: int
    gestures: GestureScore | None
    predicted_frames: int
    fps: float
    options: EvalOptions = field(default_factory=EvalOptions)

    # convenience accessors
    def accuracy(self, joint: str) -> float | None:
        return self.joints[joint].accuracy

    def mean_px(self, joint: str) -> float | None:
        return self.joints[joint].mean_px

    def median_3d_m(self, joint: str) -> float | None:
        return self.joints[joint].median_3d_m

    @property
    def acquisition_frames(self) -> list[int | None]:
        return [e.acquired_after for e in self.entries]

    @property
    def worst_acquisition(self) -> int | None:
        """The slowest (re)acquisition in frames; None if there were no entries;
        -1 if some entry was never acquired."""
        if not self.entries:
            return None
        if any(e.acquired_after is None for e in self.entries):
            return -1
        return max(e.acquired_after for e in self.entries)  # type: ignore[type-var]

    def summary(self) -> dict:
        """One flat row (for tables over scenarios)."""
        row: dict[str, Any] = {}
        for j in BOXED_JOINTS:
            row[f"{j}_acc"] = self.accuracy(j)
            row[f"{j}_px"] = self.mean_px(j)
        for j in JOINTS:
            row[f"{j}_3d_m"] = self.median_3d_m(j)
        row["acquisition_max"] = self.worst_acquisition
        row["phantom_heads"] = self.phantom_heads
        if self.gestures is not None:
            row["gesture_precision"] = self.gestures.precision
            row["gesture_recall"] = self.gestures.recall
            row["gesture_latency_ms"] = self.gestures.median_latency_ms
        return row

    def to_dict(self) -> dict:
        return {
            "frames": self.frames, "in_view": self.in_view, "scored": self.scored,
            "no_person": self.no_person, "predicted_frames": self.predicted_frames,
            "fps": self.fps,
            "joints": {k: v.to_dict() for k, v in self.joints.items()},
            "entries": [e.to_dict() for e in self.entries],
            "phantom_heads": self.phantom_heads,
            "gestures": None if self.gestures is None else self.gestures.to_dict(),
            "options": {"settle_s": self.options.settle_s,
                        "radius_factor": self.options.radius_factor,
                        "gesture_window_s": [-self.options.gesture_before_s,
                                             self.options.gesture_after_s]},
        }

    def table(self) -> str:
        lines = [f"frames {self.frames}  in view {self.in_view}  scored {self.scored}  "
                 f"without a person {self.no_person}  predicted {self.predicted_frames}"]
        lines.append(f"{'joint':<15}{'accuracy':>10}{'mean px':>10}{'median 3D':>12}"
                     f"{'missing':>9}{'scored':>8}")
        for name in JOINTS:
            s = self.joints[name]
            acc = "-" if s.accuracy is None else f"{100 * s.accuracy:.1f}%"
            px = "-" if s.mean_px is None else f"{s.mean_px:.1f}"
            m3 = "-" if s.median_3d_m is None else f"{100 * s.median_3d_m:.1f} cm"
            lines.append(f"{name:<15}{acc:>10}{px:>10}{m3:>12}{s.missing:>9}{s.scored:>8}")
        if self.entries:
            acq = ", ".join(f"frame {e.frame}: " + ("never" if e.acquired_after is None
                                                     else f"{e.acquired_after}")
                            for e in self.entries)
            lines.append(f"head acquisition (frames after entry): {acq}")
        else:
            lines.append("head acquisition: the person is never fully in view")
        lines.append(f"phantom heads: {self.phantom_heads} of {self.no_person} frames "
                     f"without a person")
        g = self.gestures
        if g is not None:
            p = "-" if g.precision is None else f"{100 * g.precision:.0f}%"
            r = "-" if g.recall is None else f"{100 * g.recall:.0f}%"
            lat = "-" if g.median_latency_ms is None else f"{g.median_latency_ms:.0f} ms"
            lines.append(f"gestures: precision {p} ({g.matched}/{g.events} events), recall {r} "
                         f"({g.matched}/{g.labels} labels), median latency {lat} after the "
                         f"label's end")
        return "\n".join(lines)


def summary_table(reports: Mapping[str, EvalReport], title: str = "scenario") -> str:
    """One line per report: head/hand accuracy and pixel error, 3D errors, acquisition, phantoms."""
    def pct(v):
        return "-" if v is None else f"{100 * v:.1f}"

    def num(v, nd=1):
        return "-" if v is None else f"{v:.{nd}f}"

    def cm(v):
        return "-" if v is None else f"{100 * v:.1f}"

    w = max([len(title)] + [len(k) for k in reports]) + 2
    head = (f"{title:<{w}}{'head%':>7}{'lh%':>7}{'rh%':>7}{'head px':>9}{'lh px':>8}{'rh px':>8}"
            f"{'head cm':>9}{'lh cm':>7}{'rh cm':>7}{'elb cm':>8}{'acq':>6}{'phant':>7}"
            f"{'gP%':>6}{'gR%':>6}")
    lines = [head]
    for name, r in reports.items():
        elb = [r.median_3d_m(j) for j in ("left_elbow", "right_elbow")]
        elb_v = None if any(e is None for e in elb) else max(elb)  # type: ignore[type-var]
        acq = r.worst_acquisition
        g = r.gestures
        lines.append(
            f"{name:<{w}}{pct(r.accuracy('head')):>7}{pct(r.accuracy('left_hand')):>7}"
            f"{pct(r.accuracy('right_hand')):>7}{num(r.mean_px('head')):>9}"
            f"{num(r.mean_px('left_hand')):>8}{num(r.mean_px('right_hand')):>8}"
            f"{cm(r.median_3d_m('head')):>9}{cm(r.median_3d_m('left_hand')):>7}"
            f"{cm(r.median_3d_m('right_hand')):>7}{cm(elb_v):>8}"
            f"{('-' if acq is None else 'never' if acq < 0 else str(acq)):>6}"
            f"{r.phantom_heads:>7}"
            f"{(pct(g.precision) if g is not None else '-'):>6}"
            f"{(pct(g.recall) if g is not None else '-'):>6}")
    return "\n".join(lines)


# --------------------------------------------------------------------------- scoring
def _inside(uv: Sequence[float], size: tuple[int, int] | None) -> bool:
    if size is None:
        return True
    w, h = size
    return -0.5 <= uv[0] <= w - 0.5 and -0.5 <= uv[1] <= h - 0.5


def in_view(gt: GroundTruthFrame, image_size: tuple[int, int] | None,
            require_shoulders: bool = True, border_px: float = 1.0) -> bool:
    """The person is fully in view: present, head visible with its box inside the image at least
    ``border_px`` from its edges (the image spans -0.5 .. width - 0.5), and (by default) both
    shoulders' points inside the image (occluded or not: turning sideways or an arm in front of a
    shoulder is not leaving). ``image_size`` = (width, height); without it only
    visibility is checked."""
    if not gt.person:
        return False
    head = gt.joints.get("head")
    if head is None or not head.visible or head.box is None:
        return False
    if image_size is not None:
        x, y, w, h = head.box
        W, H = image_size
        b = border_px
        if not (x >= b - 0.5 and y >= b - 0.5 and x + w <= W - 0.5 - b and y + h <= H - 0.5 - b):
            return False
    if require_shoulders:  # inside the image; a shoulder hidden behind the body or an arm is
        for s in ("left_shoulder", "right_shoulder"):  # still in view
            j = gt.joints.get(s)
            if j is None or not _inside(j.uv, image_size):
                return False
    return True


def _as_predictions(predictions: Predictions | Sequence[Any]) -> Predictions:
    if isinstance(predictions, Predictions):
        return predictions
    return Predictions.from_objects(predictions)


def evaluate(ground_truth: Sequence[GroundTruthFrame], predictions: Predictions | Sequence[Any],
             *, fps: float, labels: Sequence[GestureLabel] | None = None,
             image_size: tuple[int, int] | None = None,
             options: EvalOptions | None = None) -> EvalReport:
    """Score ``predictions`` against ``ground_truth`` (one entry per frame, in order).

    ``image_size`` (width, height) enables the "box inside the image" part of *in view*; pass the
    recording's calibration size (:func:`evaluate_recording` does). ``labels`` (gestures.json)
    enables the gesture scores.
    """
    opts = options or EvalOptions()
    if not (fps > 0 and math.isfinite(fps)):
        raise ConfigError(f"evaluation needs a positive frame rate, got {fps}")
    preds = _as_predictions(predictions)
    gts = list(ground_truth)
    n = len(gts)
    view = np.array([in_view(g, image_size, opts.require_shoulders, opts.border_px) for g in gts],
                    dtype=bool)
    settle = int(math.ceil(opts.settle_s * fps - 1e-9))

    # runs of in-view frames -> entries; scored = in view and >= settle frames into the run
    entries_idx: list[tuple[int, int]] = []
    i = 0
    while i < n:
        if view[i]:
            j = i
            while j + 1 < n and view[j + 1]:
                j += 1
            entries_idx.append((i, j))
            i = j + 1
        else:
            i += 1
    scored = np.zeros(n, dtype=bool)
    for a, b in entries_idx:
        scored[a + settle:b + 1] = True

    def pred_joint(k: int, name: str) -> PredJoint | None:
        pf = preds.frames.get(gts[k].frame)
        return None if pf is None else pf.joints.get(name)

    def correct_at(k: int, name: str) -> bool:
        gj = gts[k].joints.get(name)
        pj = pred_joint(k, name)
        if gj is None or gj.box is None or pj is None:
            return False
        r = opts.radius_factor * max(gj.box[2], gj.box[3])
        return math.hypot(pj.uv[0] - gj.uv[0], pj.uv[1] - gj.uv[1]) <= r

    scores: dict[str, JointScore] = {}
    for name in JOINTS:
        boxed = name in BOXED_JOINTS
        n_scored = n_correct = n_missing = 0
        px: list[float] = []
        e3: list[float] = []
        for k in np.flatnonzero(scored):
            gj = gts[k].joints.get(name)
            if gj is None or not gj.visible or (boxed and gj.box is None):
                continue
            n_scored += 1
            pj = pred_joint(k, name)
            if pj is None:
                n_missing += 1
                continue
            px.append(math.hypot(pj.uv[0] - gj.uv[0], pj.uv[1] - gj.uv[1]))
            if boxed and correct_at(k, name):
                n_correct += 1
            if pj.xyz is not None:
                e3.append(float(np.linalg.norm(np.subtract(pj.xyz, gj.xyz))))
        scores[name] = JointScore(
            name=name, scored=n_scored, correct=n_correct if boxed else None, missing=n_missing,
            mean_px=float(np.mean(px)) if px else None,
            median_3d_m=float(np.median(e3)) if e3 else None, with_3d=len(e3))

    entries = []
    for a, b in entries_idx:
        acq = next((k - a for k in range(a, b + 1) if correct_at(k, "head")), None)
        entries.append(Entry(frame=gts[a].frame, end=gts[b].frame, acquired_after=acq))

    no_person = [k for k in range(n) if not gts[k].person]
    phantom = sum(1 for k in no_person if pred_joint(k, "head") is not None)

    gesture_score = None
    if labels is not None:
        gesture_score = score_gestures(labels, preds.gestures, fps, opts)

    return EvalReport(frames=n, in_view=int(view.sum()), scored=int(scored.sum()),
                      no_person=len(no_person), joints=scores, entries=tuple(entries),
                      phantom_heads=phantom, gestures=gesture_score,
                      predicted_frames=sum(1 for g in gts if g.frame in preds.frames),
                      fps=float(fps), options=opts)


def score_gestures(labels: Sequence[GestureLabel], events: Sequence[PredGesture], fps: float,
                   options: EvalOptions | None = None) -> GestureScore:
    """Match events to labels by name and hand within the tolerance window (greedy, in order)."""
    opts = options or EvalOptions()
    evs = sorted((e for e in events if e.name not in opts.ignore_events), key=lambda e: e.frame)
    used = [False] * len(evs)
    before = opts.gesture_before_s * fps
    after = opts.gesture_after_s * fps
    matches: list[GestureMatch] = []
    for lab in sorted(labels, key=lambda x: (x.end, x.start)):
        hit = None
        for idx, e in enumerate(evs):
            if used[idx] or e.name != lab.name or e.hand != lab.hand:
                continue
            if lab.start - before <= e.frame <= lab.end + after:
                hit = idx
                break
        if hit is None:
            matches.append(GestureMatch(label=lab, event_frame=None, latency_ms=None))
        else:
            used[hit] = True
            e = evs[hit]
            matches.append(GestureMatch(label=lab, event_frame=e.frame,
                                        latency_ms=(e.frame - lab.end) / fps * 1000.0))
    matched = sum(used)
    return GestureScore(labels=len(labels), events=len(evs), matched=matched,
                        matches=tuple(matches),
                        false_events=tuple(e for e, u in zip(evs, used) if not u))


def evaluate_recording(recording, predictions: Predictions | Sequence[Any],
                       options: EvalOptions | None = None) -> EvalReport:
    """Score predictions against a :class:`~tracker.recording.RecordingReader`'s ground truth."""
    gt = recording.ground_truth()
    if gt is None:
        raise InputError(f"{recording.path}: the recording has no groundtruth.jsonl, so there is "
                         f"nothing to score against")
    preds = _as_predictions(predictions)
    known = {g.frame for g in gt}
    extra = sorted(set(preds.frames) - known)
    if extra:
        raise InputError(f"{preds.source}: has frame {extra[0]} but the recording "
                         f"{recording.path} has frames 0..{len(gt) - 1}; is it the output for "
                         f"another recording?")
    cal = recording.calibration
    return evaluate(gt, preds, fps=float(recording.fps), labels=recording.gestures(),
                    image_size=(int(cal.width), int(cal.height)), options=options)
