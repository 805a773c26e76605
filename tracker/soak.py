"""Soak benchmark: many frames through the engine, watching resident memory.

``python -m tracker.soak --frames 20000`` renders a short synthetic clip once, then plays it in a
loop (forwards then backwards, so the motion is continuous; frame index and time keep increasing,
as a live source's do) through
:class:`tracker.pipeline.Tracker` and samples the process's resident set size (RSS) from
``/proc/self/statm``. It reports the RSS slope in MB per 1000 frames, fitted by least squares
over the samples after a warm-up (caches, the background model and the allocator settle in the
first few hundred frames). A leak of one 640x480 colour image a frame would show as ~920 MB per
1000 frames; the engine's target is well under 1 MB per 1000 frames.

Also usable as a function (:func:`soak`) from tests, which run a short version.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from dataclasses import asdict, dataclass, field

import numpy as np

from .errors import BodydeskError, InputError
from .commands._common import report_errors
from .types import Frame


@dataclass(frozen=True)
class SoakOptions:
    """What to run and how to measure it."""

    frames: int = 20_000  # frames through the engine
    clip: int = 60  # distinct pre-rendered frames, looped
    scenario: str = "calm"
    kind: str = "rgbd"
    width: int = 640
    height: int = 480
    seed: int = 0
    warmup: int = 300  # frames before the slope fit starts
    sample_every: int = 50  # frames between RSS samples
    config: str = "default"  # "default" or "paper" (TrackerOptions)
    pipelined: bool = False  # through tracker.pipelined (a worker thread) instead of process()

    def __post_init__(self) -> None:
        for name in ("frames", "clip", "sample_every", "width", "height"):
            if int(getattr(self, name)) < 1:
                raise InputError(f"soak: {name} must be positive, got {getattr(self, name)}")
        if self.warmup < 0:
            raise InputError(f"soak: warmup must be 0 or more, got {self.warmup}")
        if self.frames - self.warmup < 3 * self.sample_every:
            raise InputError(f"soak: {self.frames} frames leave too few samples after the "
                             f"{self.warmup}-frame warm-up; use more frames or a shorter warm-up")
        if self.config not in ("default", "paper"):
            raise InputError(f"soak: config must be 'default' or 'paper', got {self.config!r}")


@dataclass
class SoakReport:
    frames: int
    seconds: float
    fps: float
    rss_start_mb: float  # at the end of the warm-up
    rss_end_mb: float
    rss_peak_mb: float
    slope_mb_per_1000: float  # least-squares slope after the warm-up
    samples: list[tuple[int, float]] = field(default_factory=list)  # (frame, RSS MB)
    statuses: dict[str, int] = field(default_factory=dict)

    def to_dict(self) -> dict:
        d = asdict(self)
        d["samples"] = [list(s) for s in self.samples]
        return d

    def summary(self) -> str:
        share = ", ".join(f"{k} {v}" for k, v in sorted(self.statuses.items()))
        return (f"soak: {self.frames} frames in {self.seconds:.0f} s ({self.fps:.1f} fps; "
                f"{share}); RSS {self.rss_start_mb:.1f} MB after warm-up -> "
                f"{self.rss_end_mb:.1f} MB at the end (peak {self.rss_peak_mb:.1f} MB); slope "
                f"{self.slope_mb_per_1000:+.3f} MB per 1000 frames")


def rss_mb() -> float:
    """This process's resident set size in MB (``/proc/self/statm``; Linux)."""
    try:
        with open("/proc/self/statm", encoding="ascii") as fh:
            pages = int(fh.read().split()[1])
    except (OSError, ValueError, IndexError) as exc:
        raise BodydeskError(f"/proc/self/statm: cannot read the resident memory ({exc}); the "
                            f"soak benchmark needs Linux's /proc") from None
    return pages * os.sysconf("SC_PAGE_SIZE") / 1e6


def slope_per_1000(samples: list[tuple[int, float]]) -> float:
    """Least-squares slope of (frame, MB) samples, in MB per 1000 frames."""
    if len(samples) < 2:
        return 0.0
    x = np.array([s[0] for s in samples], dtype=np.float64)
    y = np.array([s[1] for s in samples], dtype=np.float64)
    x = x - x.mean()
    den = float(np.dot(x, x))
    return 0.0 if den == 0 else float(np.dot(x, y - y.mean()) / den) * 1000.0


def render_clip(opts: SoakOptions) -> tuple[list[Frame], object]:
    """``opts.clip`` frames of the scenario (person present) and the source's calibration."""
    from .synth import SyntheticSource

    src = SyntheticSource(opts.scenario, kind=opts.kind, frames=opts.clip, seed=opts.seed,
                          present=True, width=opts.width, height=opts.height)
    try:
        frames = list(src)
        cal = src.calibration
    finally:
        src.close()
    if not frames:
        raise InputError(f"soak: synthetic:{opts.scenario} rendered no frame")
    return frames, cal


def looped(clip: list[Frame], n: int, fps: float = 30.0):
    """``n`` frames playing ``clip`` forwards then backwards (so the motion never jumps and the
    tracker keeps tracking instead of re-acquiring at every loop), with increasing index and
    time; no copies: the clip's read-only arrays are reused."""
    period = max(2 * len(clip) - 2, 1)
    for i in range(n):
        k = i % period
        f = clip[k if k < len(clip) else period - k]
        yield Frame(index=i, t=i / fps, color=f.color, depth=f.depth, right=f.right)


def soak(opts: SoakOptions = SoakOptions(), progress=None, process=None, frames=None,
         calibration=None) -> SoakReport:
    """Run the soak; ``progress(i, rss_mb, samples)`` is called at every sample. ``process`` replaces the
    tracker's ``process`` (tests pass their own); ``frames``/``calibration`` a pre-rendered
    clip."""
    from .pipeline import Tracker, TrackerOptions

    if frames is None:
        frames, calibration = render_clip(opts)
    if process is None:
        topts = TrackerOptions.paper() if opts.config == "paper" else TrackerOptions()
        tracker = Tracker(calibration, topts, seed=opts.seed)
        if opts.pipelined:
            from .pipelined import track_pipelined

            stream = track_pipelined(tracker, looped(frames, opts.frames))
        else:
            stream = (tracker.process(f) for f in looped(frames, opts.frames))
    else:
        stream = (process(f) for f in looped(frames, opts.frames))
    samples: list[tuple[int, float]] = []
    statuses: dict[str, int] = {}
    peak = 0.0
    t0 = time.perf_counter()
    for i, res in enumerate(stream, start=1):
        st = getattr(getattr(res, "status", None), "value", None)
        if st is not None:
            statuses[st] = statuses.get(st, 0) + 1
        if i % opts.sample_every == 0 or i == opts.frames:
            m = rss_mb()
            peak = max(peak, m)
            if i >= opts.warmup:
                samples.append((i, m))
            if progress is not None:
                progress(i, m, samples)
        del res
    dt = time.perf_counter() - t0
    return SoakReport(frames=opts.frames, seconds=dt, fps=opts.frames / max(dt, 1e-9),
                      rss_start_mb=samples[0][1], rss_end_mb=samples[-1][1], rss_peak_mb=peak,
                      slope_mb_per_1000=slope_per_1000(samples), samples=samples,
                      statuses=statuses)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m tracker.soak", description=__doc__.split("\n\n")[0])
    p.add_argument("--frames", type=int, default=SoakOptions.frames)
    p.add_argument("--clip", type=int, default=SoakOptions.clip,
                   help="distinct pre-rendered frames, looped (default %(default)s)")
    p.add_argument("--scenario", default=SoakOptions.scenario)
    p.add_argument("--kind", choices=("rgbd", "stereo", "mono"), default=SoakOptions.kind)
    p.add_argument("--size", default=f"{SoakOptions.width}x{SoakOptions.height}", metavar="WxH")
    p.add_argument("--warmup", type=int, default=SoakOptions.warmup)
    p.add_argument("--sample-every", type=int, default=SoakOptions.sample_every)
    p.add_argument("--config", choices=("default", "paper"), default="default")
    p.add_argument("--pipelined", action="store_true",
                   help="track through tracker.pipelined (the runner `bodydesk track` uses)")
    p.add_argument("--json", metavar="FILE", help="also write the report (with every sample)")
    args = p.parse_args(argv)

    def run() -> int:
        try:
            w, h = (int(v) for v in args.size.lower().split("x"))
        except ValueError:
            raise InputError(f"--size {args.size!r}: expected WxH, e.g. 640x480") from None
        opts = SoakOptions(frames=args.frames, clip=args.clip, scenario=args.scenario,
                           kind=args.kind, width=w, height=h, warmup=args.warmup,
                           sample_every=args.sample_every, config=args.config,
                           pipelined=args.pipelined)

        t0 = time.perf_counter()

        def progress(i: int, m: float, samples) -> None:
            if i % max(opts.sample_every, 1000) == 0:
                # one line per 1000 frames, so an interrupted run still tells its slope
                fps = i / max(time.perf_counter() - t0, 1e-9)
                print(f"frame {i}/{opts.frames}  {fps:5.1f} fps  RSS {m:7.1f} MB  slope so far "
                      f"{slope_per_1000(samples):+.3f} MB/1000", file=sys.stderr, flush=True)

        rep = soak(opts, progress=progress)
        print(rep.summary())
        if args.json:
            with open(args.json, "w", encoding="utf-8") as fh:
                json.dump({"options": asdict(opts), **rep.to_dict()}, fh)
        return 0

    return report_errors(run)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
