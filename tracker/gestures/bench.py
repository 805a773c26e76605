"""``bodydesk bench gestures``: the recognisers on the studio's scenarios, through the tracker.

- the ``gestures`` scenario (scripted gestures with labels): precision, recall and median
  latency after each gesture's end (scored by :func:`tracker.evaluation.score_gestures`);
- ``calm``, ``fast``, ``cross``, ``sign`` (no scripted gestures): false events per five minutes;
- the pointer on the ``gestures`` scenario: jitter (cursor standard deviation while the true hand
  is held still) and lag (the delay, found by cross-correlation, between the cursor computed from
  the tracked and filtered hand and the cursor computed from the true hand without a filter),
  plus the One Euro filter's own lag estimate.

``--truth`` feeds the studio's ground-truth joints instead of the tracker (the recognisers alone);
``--script`` uses the scripted tracks of :mod:`tracker.gestures.synthetic` (no rendering).
"""

from __future__ import annotations

import json
import sys
import time
from dataclasses import dataclass

import numpy as np

from ..types import GestureLabel, TrackResult
from .body import BodySample
from .options import POINTER_EVENTS, GestureOptions
from .recognizer import GestureRecognizer

QUIET_SCENARIOS = ("calm", "fast", "cross", "sign")
SEED = 7
BARS = {"precision": 0.95, "recall": 0.95, "latency_ms": 150.0, "false_per_5min": 1.0}


def add_bench_arguments(p) -> None:
    p.add_argument("--kind", choices=("rgbd", "stereo"), default="rgbd",
                   help="which camera renders the scenes (default rgbd)")
    p.add_argument("--frames", type=int, default=None, metavar="N",
                   help="frames per quiet scenario (default: the studio's length)")
    p.add_argument("--truth", action="store_true",
                   help="feed the ground-truth joints instead of the tracker")
    p.add_argument("--script", action="store_true",
                   help="use the recognisers' own scripted 3D tracks (no rendering, no tracker)")
    p.add_argument("--noise", type=float, default=0.006, metavar="M",
                   help="with --script: joint noise in metres (default 0.006)")
    p.add_argument("--scenarios", default=",".join(QUIET_SCENARIOS),
                   help="quiet scenarios for the false-event rate (comma-separated)")
    p.add_argument("--seed", type=int, default=SEED)
    p.add_argument("--json", action="store_true", help="print the figures as one JSON object")


@dataclass
class Run:
    samples: list[BodySample]
    truth: list[BodySample]
    labels: list[GestureLabel]
    fps: float


def _studio(scenario: str, kind: str, frames: int | None, seed: int, truth: bool) -> Run:
    from ..synth import SyntheticSource

    src = SyntheticSource(scenario, kind=kind, seed=seed, frames=frames)
    fps = float(getattr(src.info, "fps", None) or 30.0)
    tracker = None
    if not truth:
        from ..pipeline import Tracker

        tracker = Tracker(src.calibration, seed=0)
    samples, gt = [], []
    opts = GestureOptions()
    try:
        n = len(src) if hasattr(src, "__len__") else None
        i = 0
        while True:
            if tracker is None and n is not None:  # the ground truth needs no rendering
                if i >= n:
                    break
                t = i / fps
            else:
                f = src.read()
                if f is None:
                    break
                t = f.t
            g = BodySample.from_ground_truth(src.ground_truth(i), t)
            gt.append(g)
            if tracker is not None:
                res: TrackResult = tracker.process(f)
                samples.append(BodySample.from_track_result(res, opts.min_confidence))
            else:
                samples.append(g)
            i += 1
        labels = list(src.gestures()) if hasattr(src, "gestures") else []
    finally:
        src.close()
    return Run(samples, gt, labels, fps)


def _scripted(scenario: str, seed: int, noise: float = 0.006) -> Run:
    from .synthetic import Script

    rng = np.random.default_rng(seed)
    s = Script()
    if scenario == "gestures":
        s.engage("right")
        for hand in ("right", "left"):
            if hand == "left":
                s.move(0.8, right=s.body.rest("right"), left=s.body.front("left")).hold(0.6)
            for name, d in (("swipe_left", 0.36), ("swipe_right", 0.36), ("swipe_up", 0.34),
                            ("swipe_down", 0.34), ("push", 0.25), ("pull", 0.24)):
                s.stroke(name, hand, d)
            s.raise_hand(hand).wave(hand)
        s.move(0.8, right=s.body.front("right")).hold(0.6)
        for name in ("spread", "pinch", "clap"):
            s.two_hands(name)
    else:  # ordinary movement, never engaged on purpose: reaching, scratching, gesturing low
        for k in range(12):
            hand = ("left", "right")[k % 2]
            target = s.body.rest(hand) + rng.normal(0, [0.12, 0.1, 0.12])
            target[1] = max(target[1], -0.05)
            s.move(float(rng.uniform(0.4, 1.2)), **{hand: target}).hold(float(rng.uniform(0.2, 1)))
    samples = s.samples(noise, rng)
    truth = s.samples(0.0, np.random.default_rng(0))
    return Run(samples, truth, list(s.labels), s.fps)


def recognise(samples: list[BodySample], options: GestureOptions | None = None,
              pointer: bool = False) -> tuple[list, GestureRecognizer, list]:
    rec = GestureRecognizer(options)
    if pointer:
        rec.set_pointer_mode(True)
    events, states = [], []
    for s in samples:
        events += rec.process_sample(s)
        states.append(rec.pointer)
    return events, rec, states


def pointer_figures(run: Run, fps: float) -> dict:
    """Jitter while the true hand is still, and lag against the unfiltered true cursor."""
    opts = GestureOptions(engage_mode="always")
    _, rec, tracked = recognise(run.samples, opts, pointer=True)
    _, _, true = recognise(run.truth, opts, pointer=True)
    hand = opts.pointer_hand + "_hand"
    pos = np.array([np.full(3, np.nan) if s.get(hand) is None else s.get(hand)
                    for s in run.truth])
    n = len(pos)
    w = max(2, int(round(0.5 * fps)))
    still = np.zeros(n, bool)
    for i in range(w, n):
        seg = pos[i - w:i + 1]
        if np.all(np.isfinite(seg)):
            still[i] = np.max(np.linalg.norm(seg - seg[-1], axis=1)) < 0.01
    cx = np.array([np.nan if p.x is None else p.x for p in tracked])
    cy = np.array([np.nan if p.y is None else p.y for p in tracked])
    tx = np.array([np.nan if p.raw_x is None else p.raw_x for p in true])
    ok = still & np.isfinite(cx)
    # jitter: std of the cursor around its mean within each still run
    runs, start = [], None
    for i in range(n + 1):
        if i < n and ok[i]:
            start = i if start is None else start
        elif start is not None:
            if i - start >= w:
                runs.append((start, i))
            start = None
    dev = []
    for a, b in runs:
        dev.append(np.stack([cx[a:b] - cx[a:b].mean(), cy[a:b] - cy[a:b].mean()], 1))
    jitter = float(np.sqrt(np.mean(np.concatenate(dev) ** 2)) * np.sqrt(2)) if dev else None
    # lag: the shift maximising the correlation of the velocities
    both = np.isfinite(cx) & np.isfinite(tx)
    lag_ms = None
    if both.sum() > 3 * fps:
        a = np.diff(np.where(both, cx, np.nan))
        b = np.diff(np.where(both, tx, np.nan))
        m = np.isfinite(a) & np.isfinite(b)
        a, b = np.where(m, a, 0.0), np.where(m, b, 0.0)
        best, best_k = -np.inf, 0
        for k in range(0, int(0.5 * fps) + 1):
            c = float(np.dot(a[k:], b[:len(b) - k]))
            if c > best:
                best, best_k = c, k
        lag_ms = 1000.0 * best_k / fps
    return {"jitter": jitter, "jitter_px_1080p": None if jitter is None else jitter * 1080,
            "still_frames": int(ok.sum()), "lag_ms": lag_ms,
            "filter_lag_ms": rec.pointer.latency_ms}


def run_bench(args) -> int:
    """precision, recall, latency, false events per 5 min and pointer jitter/lag"""
    from ..evaluation import PredGesture, score_gestures

    t0 = time.perf_counter()
    get = (lambda sc: _scripted(sc, args.seed, args.noise)) if args.script else (
        lambda sc: _studio(sc, args.kind, None if sc == "gestures" else args.frames, args.seed,
                           args.truth))
    source = f"scripted tracks, {args.noise * 1000:g} mm noise" if args.script else (
        f"studio {args.kind}, " + ("ground truth" if args.truth else "through the tracker"))
    out: dict = {"source": source}
    def progress(sc: str) -> None:
        print(f"bench gestures: {sc} ... ({time.perf_counter() - t0:.0f} s)", file=sys.stderr,
              flush=True)

    progress("gestures")
    g = get("gestures")
    events, _, _ = recognise(g.samples)
    scored = [e for e in events if e.name not in POINTER_EVENTS]
    preds = [PredGesture(frame=e.frame_index, t=e.t, name=e.name, hand=e.hand)
             for e in scored]
    score = score_gestures(g.labels, preds, g.fps)
    out["gestures"] = {"labels": score.labels, "events": score.events, "matched": score.matched,
                       "precision": score.precision, "recall": score.recall,
                       "median_latency_ms": score.median_latency_ms,
                       "missed": [f"{m.label.name}/{m.label.hand}@{m.label.start}"
                                  for m in score.matches if m.event_frame is None],
                       "false": [f"{e.name}/{e.hand}@{e.frame}" for e in score.false_events]}
    out["pointer"] = pointer_figures(g, g.fps)
    quiet = {}
    for sc in [s for s in args.scenarios.split(",") if s]:
        progress(sc)
        r = get(sc)
        ev, rec, _ = recognise(r.samples)
        ev = [e for e in ev if e.name not in POINTER_EVENTS]
        dur = len(r.samples) / r.fps
        quiet[sc] = {"events": len(ev), "seconds": round(dur, 1),
                     "per_5min": len(ev) / dur * 300.0,
                     "names": [f"{e.name}/{e.hand}@{e.frame_index}" for e in ev]}
    out["quiet"] = quiet
    total_ev = sum(q["events"] for q in quiet.values())
    total_s = sum(q["seconds"] for q in quiet.values())
    out["false_per_5min"] = total_ev / total_s * 300.0 if total_s else None
    out["seconds"] = round(time.perf_counter() - t0, 1)
    if args.json:
        print(json.dumps(out, indent=1, default=float))
        return 0
    gs = out["gestures"]

    def f(v, fmt="{:.3f}"):
        return "n/a" if v is None else fmt.format(v)

    def mark(ok):
        return "ok" if ok else "BELOW BAR"
    print(f"gesture bench ({source}; {out['seconds']} s)")
    print(f"  gestures scenario: {gs['labels']} labels, {gs['events']} events, {gs['matched']} "
          f"matched")
    print(f"  precision {f(gs['precision'])} [{mark((gs['precision'] or 0) >= 0.95)}]   "
          f"recall {f(gs['recall'])} [{mark((gs['recall'] or 0) >= 0.95)}]   "
          f"median latency {f(gs['median_latency_ms'], '{:.0f}')} ms after the end "
          f"[{mark(gs['median_latency_ms'] is not None and gs['median_latency_ms'] <= 150)}]")
    if gs["missed"]:
        print("  missed: " + ", ".join(gs["missed"]))
    if gs["false"]:
        print("  false: " + ", ".join(gs["false"]))
    for sc, q in quiet.items():
        print(f"  {sc:6s}: {q['events']} events in {q['seconds']} s = {q['per_5min']:.2f} per 5 min"
              + (f"  ({', '.join(q['names'])})" if q["names"] else ""))
    fp = out["false_per_5min"]
    if fp is not None:
        print(f"  false events: {fp:.2f} per 5 min overall [{mark(fp <= 1.0)}]")
    p = out["pointer"]
    print(f"  pointer: jitter {f(p['jitter'], '{:.4f}')} of the screen "
          f"({f(p['jitter_px_1080p'], '{:.1f}')} px at 1080p, {p['still_frames']} still frames), "
          f"lag {f(p['lag_ms'], '{:.0f}')} ms vs the true hand, "
          f"filter's own lag {p['filter_lag_ms']:.0f} ms")
    sys.stdout.flush()
    return 0
