"""Tracking on both cores: frame n+1's frame-only work runs in a worker thread while frame n
is tracked.

:meth:`Tracker.prepare <tracker.pipeline.Tracker.prepare>` is the part of a frame's work that
needs the frame alone: depth (the RGB-D pass-through, or for stereo rectification, matching and
registration), the working-size image and its shot-cut thumbnail, the depth at the working
size, the foreground stage's inputs at its processing size
(:meth:`Foreground.prepare <tracker.foreground.Foreground.prepare>`) and the colour index. It
reads no tracker state, so it can run one frame ahead; OpenCV and numpy's array loops release
the GIL, so the two threads really do run on two cores.

Everything that depends on the tracker's state stays in the calling thread, in frame order:
the shot-cut decision, the foreground model (its decision and its learning, which uses the
*person hint*: the boxes of the targets tracked up to the previous frame), the particle
filters, face and hand finding and the body model. The hint is therefore exactly the
sequential one (not a frame late), and :func:`track_pipelined` yields the same
:class:`~tracker.types.TrackResult` values as ``[tracker.process(f) for f in frames]``
(``tests/engine/test_pipelined.py`` checks it field by field); only the ``timings_ms`` differ:
``depth``, ``prepare``, ``bins`` and ``foreground`` still count the prepared part, measured in
the worker, while ``total`` is the calling thread's own time.

Commands between frames (``tracker.update_options``, ``relearn_background``, ``reset``) are
safe: a frame prepared with stages that have since been replaced is prepared again, in the
calling thread, before the next frame is handed to the worker (the stereo matcher is never used
by two threads at once).
"""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor
from typing import TYPE_CHECKING, Iterable, Iterator

from .types import Frame, TrackResult

if TYPE_CHECKING:  # pragma: no cover
    from .pipeline import Tracker

__all__ = ["track_pipelined"]


def track_pipelined(tracker: "Tracker", frames: Iterable[Frame | None]) -> Iterator[TrackResult]:
    """Track ``frames`` in order, preparing each next frame in a worker thread; stops at the
    end of ``frames`` or at a ``None`` (a source's end). The worker is shut down when the
    generator is closed or exhausted."""
    it = iter(frames)
    with ThreadPoolExecutor(max_workers=1, thread_name_prefix="bodydesk-prepare") as pool:
        frame = next(it, None)
        pending = pool.submit(tracker.prepare, frame) if frame is not None else None
        while pending is not None:
            prepared = pending.result()
            if prepared is not None and not prepared.fits(tracker, frame):
                prepared = tracker.prepare(frame)  # options changed: the worker is idle now
            nxt = next(it, None)
            pending = pool.submit(tracker.prepare, nxt) if nxt is not None else None
            yield tracker.process(frame, prepared)
            frame = nxt
