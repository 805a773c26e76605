"""``bodydesk track INPUT --output FILE.jsonl``: run the tracker over any source.

Writes the output contract (docs/recording-format.md, "tracker output"): one
``{"type": "frame", ...}`` line per frame, and ``{"type": "gesture", ...}`` lines for gesture
events. Lines are flushed as they are written, so the file is valid up to the last frame even
when the source fails mid-way or the run is interrupted.
"""

from __future__ import annotations

import json
import signal
import sys
import threading
import time

from ..errors import BodydeskError
from ._common import (add_frames, add_kind, add_output_file, add_realtime, add_set,
                      cannot_write, check_output_file, check_positive)

HELP = "track a recording, video, camera or synthetic scene and write the 3D joints as JSONL"
DESCRIPTION = (HELP + ". INPUT is any source spec: a recording folder, video:PATH, camera:N, "
               "stereo:L,R, sbs:N, realsense or synthetic:SCENARIO.")


def add_arguments(p) -> None:
    p.add_argument("input", metavar="INPUT", help="source spec (recording folder, video:PATH, "
                                                  "camera:0, synthetic:calm, ...)")
    add_output_file(p, "FILE.jsonl", "where the per-frame joints go (JSON lines)")
    add_realtime(p)
    add_kind(p)
    p.add_argument("--config", choices=("default", "paper"), default="default",
                   help="tracker configuration: ours, or the paper's algorithm as published")
    add_frames(p)
    add_set(p)
    p.add_argument("--seed", type=int, default=0, help="random seed of the particle filters")
    p.add_argument("--quiet", action="store_true", help="no progress line")
    p.add_argument("--pipelined", action="store_true",
                   help="compute the next frame's depth and foreground in a worker thread while "
                        "this one is tracked (recordings and videos; the output is the same). "
                        "Off by default: on a 2-core machine it measured no faster than one "
                        "thread (OpenCV already uses both cores); try it with more cores")


def _spec(spec: str, kind: str | None) -> str:
    if kind and spec.startswith("synthetic:") and "kind=" not in spec:
        spec += ("&" if "?" in spec else "?") + f"kind={kind}"
    return spec


def make_gesture_hook(calibration):
    """The gesture recogniser's per-frame hook: TrackResult -> gesture events (metric 3D only)."""
    from ..gestures import GestureRecognizer

    return GestureRecognizer().process


def _write_whole_lines(fh, data: bytes) -> None:
    """Write ``data`` (whole lines) to the unbuffered file ``fh``; when the write fails part-way
    (a full disk), cut the file back to where it was, so it always ends with a whole line."""
    start = fh.tell()
    view = memoryview(data)
    try:
        while view:
            view = view[fh.write(view):]
    except BaseException:  # OSError, or Ctrl-C between two partial writes
        try:
            fh.truncate(start)
        except OSError:  # pragma: no cover - nothing more can be done
            pass
        raise


def run(args) -> int:
    from ..overrides import apply_overrides
    from ..pipeline import Tracker, TrackerOptions
    from ..sources import open_source

    out_path = check_output_file(args.output)
    check_positive(args.frames, "--frames")
    opts = apply_overrides(TrackerOptions.paper() if args.config == "paper"
                           else TrackerOptions(), args.overrides)
    src = open_source(_spec(args.input, args.kind), realtime=args.realtime)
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
    results = None
    # Ctrl-C stops the run after the frame in hand (the input is closed and the summary
    # printed, then "interrupted" and 130); a second Ctrl-C stops it at once. Before, the
    # KeyboardInterrupt was raised wherever the signal landed, and twice in full runs of the
    # suite (sessions 10 and 11; never alone) the interrupted run of a camera had not ended
    # 30 s later (tests/engine/test_reliability_faults.py). Not diagnosed; an interrupt
    # landing inside the capture thread's queue or a future's lock could explain it
    stop = threading.Event()

    def on_sigint(signum, frame):
        if stop.is_set():
            raise KeyboardInterrupt
        stop.set()

    try:
        old_handler = signal.signal(signal.SIGINT, on_sigint)
    except ValueError:  # not the main thread (an embedding program): its own handling
        old_handler = None
    try:
        tracker = Tracker(src.calibration, opts, seed=args.seed)
        gesture_hook = make_gesture_hook(src.calibration)
        try:  # unbuffered: every frame's lines reach the file at once, a failure is seen at once
            fh = open(out_path, "wb", buffering=0)
        except OSError as exc:
            raise cannot_write(out_path, exc) from None
        def frames():  # read here, in this thread; a read error ends the input
            nonlocal err
            k = 0
            while (args.frames is None or k < args.frames) and not stop.is_set():
                try:
                    frame = src.read()
                except BodydeskError as exc:
                    err = exc
                    return
                if frame is None:
                    return
                k += 1
                yield frame

        # the pipelined runner reads one frame ahead: from a camera (or --realtime) that would
        # hold each result back by a frame period, so live input is tracked on one thread
        if not args.pipelined or args.realtime or getattr(src.info, "live", False):
            results = (tracker.process(f) for f in frames())
        else:
            from ..pipelined import track_pipelined

            results = track_pipelined(tracker, frames())
        with fh:
            for res in results:
                lines = [json.dumps(res.frame_json(), separators=(",", ":"))]
                events = list((gesture_hook(res) if gesture_hook is not None else ()) or ())
                lines += [json.dumps(ev.to_json(), separators=(",", ":")) for ev in events]
                try:
                    _write_whole_lines(fh, ("\n".join(lines) + "\n").encode("utf-8"))
                except OSError as exc:  # the disk is full, or the file became unwritable
                    err = cannot_write(out_path, exc)
                    break
                gestures += len(events)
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
        try:
            if results is not None:
                results.close()  # the pipelined runner's worker thread ends here
            src.close()
        finally:
            if old_handler is not None:
                signal.signal(signal.SIGINT, old_handler)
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
    if stop.is_set():
        raise KeyboardInterrupt  # (after the summary: "interrupted", exit code 130)
    return 0
