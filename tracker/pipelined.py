"""Tracking on both cores: frame n+1's frame-only work and foreground run in a worker thread
while frame n is tracked. ``bodydesk track`` uses it for recordings and videos.

Per frame n, the worker thread (one job, one frame ahead):

1. frame n's foreground **learning** (:meth:`Foreground.learn <tracker.foreground.Foreground.learn>`)
   with frame n's person hint;
2. :meth:`Tracker.prepare(n+1) <tracker.pipeline.Tracker.prepare>`: depth (the RGB-D table
   look-up, or rectification, matching and registration for stereo), the working-size image
   and its shot-cut thumbnail, the depth at the working size, the foreground's inputs at its
   processing size and the histogram bins, none of which reads tracker state;
3. frame n+1's foreground **decision** (:meth:`Foreground.decide`) on the model step 1 left,
   its mask at the working size and the masked bins; only with depth: colour alone, the
   decision needs the hint of frame n+1 and is made in the calling thread.

The calling thread, in frame order: the shot-cut decision, the person hint (the boxes of the
targets tracked up to the previous frame, as in the sequential tracker: not a frame late),
then the particle filters, face and hand finding and the body model. Frame n's job is
submitted as soon as frame n's hint is known, at the top of frame n's tracking, and awaited
before frame n's result is handed out, so between two results the worker is idle and the
caller may send the tracker commands (``update_options``, ``relearn_background``, ``reset``).
A frame prepared with stages since replaced is prepared again in the calling thread; a
decision made on a model since relearned (a shot cut) is made again there.

So :func:`track_pipelined` yields the same :class:`~tracker.types.TrackResult` values as
``[tracker.process(f) for f in frames]`` (``tests/engine/test_pipelined.py`` compares every
field, with bad frames, a shot cut and an options change mid-run). Differences: the
``timings_ms`` (``depth``, ``prepare``, ``foreground`` and ``bins`` count the worker's time
for the frame, ``total`` only the calling thread's), and an internal failure of a frame's
foreground *learning*, which the sequential tracker reports on that frame and this runner on
the next one. OpenCV and numpy's array loops release the GIL, so the threads run on two
cores; ``bodydesk bench speed`` times both runners.
"""

from __future__ import annotations

import sys
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import replace
from typing import TYPE_CHECKING, Iterable, Iterator

from .pipeline import _work_mask, masked_bins
from .types import Frame, TrackResult

if TYPE_CHECKING:  # pragma: no cover
    from .pipeline import PreparedFrame, Tracker

__all__ = ["track_pipelined"]


def _ahead(tracker: "Tracker", frame: Frame | None, learn: tuple | None,
           stats: dict | None = None) -> "PreparedFrame | None":
    """The worker's job between two frames: the previous frame's foreground learning
    (``learn`` = (stage, decision, hint)), then ``frame``'s preparation and, when it has depth,
    its foreground decision on the model that learning left."""
    if stats is not None:
        c0 = time.thread_time()
        try:
            return _ahead(tracker, frame, learn)
        finally:
            stats["worker_cpu_s"] = stats.get("worker_cpu_s", 0.0) + time.thread_time() - c0
    learn_ms, learn_error = 0.0, ""
    if learn is not None:
        stage, decision, hint = learn
        t0 = time.perf_counter()
        try:
            stage.learn(decision, hint)
        except Exception as exc:  # reported on the next frame, as process() would
            learn_error = f"foreground failed: {exc}"
        learn_ms = (time.perf_counter() - t0) * 1e3
    if frame is None:
        return None
    p = tracker.prepare(frame)
    if p is None:
        return None
    fg = tracker.foreground
    decision = fg_w = bins = None
    if fg is not None and p.fg_input is not None and not fg.needs_hint(p.fg_input):
        try:
            decision = fg.decide(p.fg_input)
            if decision.ready:
                fg_w = _work_mask(decision.mask, tracker.ww, tracker.wh)
                bins = masked_bins(p.raw_bins, fg_w, tracker.options.histogram.void)
        except Exception:  # process() decides again and reports it
            decision = fg_w = bins = None
    return replace(p, fg_decision=decision, fg_w=fg_w, bins=bins, learn_ms=learn_ms,
                   learn_error=learn_error)


def track_pipelined(tracker: "Tracker", frames: Iterable[Frame | None],
                    stats: dict | None = None,
                    switch_interval: float | None = None) -> Iterator[TrackResult]:
    """Track ``frames`` in order with ``tracker``, the frame-only work and the foreground one
    frame ahead in a worker thread; stops at the end of ``frames`` or at a ``None`` (a source's
    end). Between two results the worker is idle, so the caller may send the tracker commands
    (``update_options``, ``relearn_background``, ``reset``) there. The worker is shut down when
    the generator is closed or exhausted.

    ``stats``: a dict that receives the CPU seconds of each thread's own work
    (``worker_cpu_s``, ``main_cpu_s``: ``time.thread_time``, without OpenCV's pool threads),
    for judging the overlap on a machine that other jobs keep busy: the pipelined frame rate
    of an idle machine is about ``1 / max(main, worker)`` a frame.

    ``switch_interval``: seconds, :func:`sys.setswitchinterval` while the generator runs (the
    previous value is restored when it ends; the setting is the interpreter's, not this
    thread's). A thread that wants the GIL while the other runs Python waits up to this long
    before the holder is made to hand it over (5 ms by default): with the calling thread's
    Python-heavy tracking, the worker can wait that long once or twice a frame (measured: ~1
    GIL wait a frame in each thread, from their voluntary context switches). ``None`` keeps
    the interpreter's value; ``bodydesk bench speed --switch-interval S`` times it."""
    if switch_interval is None:
        yield from _track_pipelined(tracker, frames, stats)
        return
    if not switch_interval > 0:
        raise ValueError("track_pipelined: switch_interval must be > 0 seconds")
    previous = sys.getswitchinterval()
    sys.setswitchinterval(switch_interval)
    try:
        yield from _track_pipelined(tracker, frames, stats)
    finally:
        sys.setswitchinterval(previous)


def _track_pipelined(tracker: "Tracker", frames: Iterable[Frame | None],
                     stats: dict | None) -> Iterator[TrackResult]:
    it = iter(frames)
    with ThreadPoolExecutor(max_workers=1, thread_name_prefix="bodydesk-ahead") as pool:
        frame = next(it, None)
        if frame is None:
            return
        prepared = pool.submit(_ahead, tracker, frame, None, stats).result()
        while frame is not None:
            nxt = next(it, None)
            if prepared is not None and not prepared.fits(tracker, frame):
                prepared = tracker.prepare(frame)  # the stages were replaced since
            jobs = []

            def learn_later(decision, hint, _nxt=nxt, _jobs=jobs):
                # frame n's hint is known: its learning and frame n+1's decision can start
                # while frame n is tracked
                _jobs.append(pool.submit(_ahead, tracker, _nxt,
                                         (tracker.foreground, decision, hint), stats))

            if prepared is not None:
                prepared = replace(prepared, learn_later=learn_later)
            c0 = time.thread_time()
            result = tracker.process(frame, prepared)
            if stats is not None:
                stats["main_cpu_s"] = stats.get("main_cpu_s", 0.0) + time.thread_time() - c0
            if not jobs:  # no foreground decision this frame: prepare the next one now
                jobs.append(pool.submit(_ahead, tracker, nxt, None, stats))
            prepared = jobs[0].result()  # the learning is done before the caller sees result
            yield result
            frame = nxt
