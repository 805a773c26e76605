"""``bodydesk track INPUT --output FILE.jsonl``: run the tracker over any source.

Writes the output contract (docs/recording-format.md, "tracker output"): one
``{"type": "frame", ...}`` line per frame, and ``{"type": "gesture", ...}`` lines for gesture
events. Lines are flushed as they are written, so the file is valid up to the last frame even
when the source fails mid-way or the run is interrupted.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

from ..errors import BodydeskError, InputError

HELP = "track a recording, video, camera or synthetic scene and write the 3D joints as JSONL"
DESCRIPTION = (HELP + ". INPUT is any source spec: a recording folder, video:PATH, camera:N, "
               "stereo:L,R, sbs:N, realsense or synthetic:SCENARIO.")


def add_arguments(p) -> None:
    p.add_argument("input", metavar="INPUT", help="source spec (recording folder, video:PATH, "
                                                  "camera:0, synthetic:calm, ...)")
    p.add_argument("--output", "-o", required=True, metavar="FILE.jsonl",
                   help="where the per-frame joints go (JSON lines)")
    p.add_argument("--realtime", action="store_true",
                   help="pace recordings and videos at their frame rate (default: as fast as "
                        "possible)")
    p.add_argument("--kind", choices=("rgbd", "stereo", "mono"),
                   help="for synthetic:SCENARIO, which camera renders it (default rgbd)")
    p.add_argument("--config", choices=("default", "paper"), default="default",
                   help="tracker configuration: ours, or the paper's algorithm as published")
    p.add_argument("--frames", type=int, metavar="N", help="stop after N frames")
    p.add_argument("--seed", type=int, default=0, help="random seed of the particle filters")
    p.add_argument("--quiet", action="store_true", help="no progress line")


def _spec(spec: str, kind: str | None) -> str:
    if kind and spec.startswith("synthetic:") and "kind=" not in spec:
        spec += ("&" if "?" in spec else "?") + f"kind={kind}"
    return spec


def make_gesture_hook(calibration):
    """The gesture recogniser's per-frame hook: TrackResult -> gesture events (metric 3D only)."""
    from ..gestures import GestureRecognizer

    return GestureRecognizer().process


def run(args) -> int:
    from ..pipeline import Tracker, TrackerOptions
    from ..sources import open_source

    out_path = Path(args.output)
    if out_path.is_dir():
        raise InputError(f"{out_path}: is a folder; give a file name such as out.jsonl")
    if args.frames is not None and args.frames <= 0:
        raise InputError(f"--frames must be positive, got {args.frames}")
    if out_path.parent and not out_path.parent.exists():
        raise InputError(f"{out_path}: the folder {out_path.parent} does not exist")
    src = open_source(_spec(args.input, args.kind), realtime=args.realtime)
    opts = TrackerOptions.paper() if args.config == "paper" else TrackerOptions()
    n_total = getattr(src.info, "frames", None)
    if args.frames:
        n_total = min(n_total, args.frames) if n_total else args.frames
    note = getattr(src, "calibration_note", None)
    if note and not args.quiet:
        print(f"bodydesk: {note}", file=sys.stderr)
    counts: dict[str, int] = {}
    n = 0
    gestures = 0
    err: BodydeskError | None = None
    t0 = time.perf_counter()
    last_print = 0.0
    try:
        tracker = Tracker(src.calibration, opts, seed=args.seed)
        gesture_hook = make_gesture_hook(src.calibration)
        with open(out_path, "w", encoding="utf-8") as fh:
            while args.frames is None or n < args.frames:
                try:
                    frame = src.read()
                except BodydeskError as exc:
                    err = exc
                    break
                if frame is None:
                    break
                res = tracker.process(frame)
                fh.write(json.dumps(res.frame_json(), separators=(",", ":")) + "\n")
                events = gesture_hook(res) if gesture_hook is not None else ()
                for ev in events or ():
                    fh.write(json.dumps(ev.to_json(), separators=(",", ":")) + "\n")
                    gestures += 1
                fh.flush()
                n += 1
                counts[res.status.value] = counts.get(res.status.value, 0) + 1
                now = time.perf_counter()
                if not args.quiet and now - last_print > 0.5:
                    last_print = now
                    fps = n / max(now - t0, 1e-9)
                    total = f"/{n_total}" if n_total else ""
                    bar = ""
                    if n_total:
                        k = int(30 * min(n, n_total) / n_total)
                        bar = "[" + "#" * k + "." * (30 - k) + "] "
                    print(f"\r{bar}frame {n}{total}  {fps:6.1f} fps  {res.status.value:12s}",
                          end="", file=sys.stderr, flush=True)
    finally:
        src.close()
    dt = time.perf_counter() - t0
    if not args.quiet:
        print("\r" + " " * 70 + "\r", end="", file=sys.stderr)
    share = ", ".join(f"{k} {v}" for k, v in sorted(counts.items()))
    print(f"tracked {n} frames in {dt:.1f} s ({n / max(dt, 1e-9):.1f} fps; {share}; "
          f"{gestures} gestures) -> {out_path}", file=sys.stderr)
    if err is not None:
        print(f"bodydesk: {err.message} (the output holds the {n} frames before it)",
              file=sys.stderr)
        return err.exit_code
    return 0
