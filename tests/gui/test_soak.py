"""Soak of the GUI side: an hour of frames (30 fps x 3600 s = 108,000) through app.worker.Worker
at full speed, with a trivial engine stand-in, checking that nothing grows: threads, command
queues, the frame slot, the queued updates waiting for the GUI thread, and resident memory.
Also the window started as the user starts it with a source that cannot open."""

from __future__ import annotations

import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from app.worker import Worker
from tracker.calib import Calibration
from tracker.soak import rss_mb
from tracker.sources.base import Source, SourceInfo
from tracker.types import Frame

HOUR_FRAMES = 30 * 3600
W, H = 160, 120


class FastSource(Source):
    """``n`` pre-made frames (a handful of arrays reused) as fast as they are read."""

    def __init__(self, n: int) -> None:
        self.n, self.i = n, 0
        self.calibration = Calibration.from_fov("rgbd", W, H, 60.0, depth_scale=0.001)
        self.info = SourceInfo(spec="soak:fast", kind="rgbd", description="soak frames",
                               live=True, frames=None, fps=30.0)
        rng = np.random.default_rng(7)
        self._imgs = [(rng.integers(0, 255, (H, W, 3), dtype=np.uint8),
                       rng.integers(500, 4000, (H, W), dtype=np.uint16)) for _ in range(4)]
        self.closed = False

    def read(self) -> Frame | None:
        if self.i >= self.n:
            return None
        time.sleep(0)  # a real read releases the GIL while it waits in the driver
        c, d = self._imgs[self.i % 4]
        f = Frame(index=self.i, t=self.i / 30.0, color=c, depth=d)
        self.i += 1
        return f

    def close(self) -> None:
        self.closed = True


class CountingEngine:
    def __init__(self) -> None:
        self.processed = 0

    def process(self, frame: Frame):
        self.processed += 1
        return None

    def reset(self) -> None:
        pass


@pytest.mark.slow
def test_an_hour_of_frames_through_the_worker_grows_nothing(qtbot):
    src = FastSource(HOUR_FRAMES)
    engine = CountingEngine()
    threads_before = threading.active_count()
    w = Worker("soak:fast", source_factory=lambda spec: src,
               engine_factory=lambda cal, opts: engine, gesture_factory=None)
    received = [0]
    w.updated.connect(lambda upd: received.__setitem__(0, received[0] + 1))
    samples = []  # (frames read, RSS MB, threads, in-flight updates, command queue sizes)
    w.start()
    t0 = time.monotonic()
    try:
        while src.i < HOUR_FRAMES and time.monotonic() - t0 < 90:
            qtbot.wait(20)  # the GUI thread runs its event loop, as the window's does
            samples.append((src.i, rss_mb(), threading.active_count(),
                            engine.processed - received[0],
                            w._capture_cmds.qsize() + w._engine_cmds.qsize()))
        qtbot.waitUntil(lambda: received[0] >= engine.processed, timeout=10_000)
    finally:
        assert w.stop(timeout=10.0)
    dt = time.monotonic() - t0
    assert src.i == HOUR_FRAMES, f"only {src.i} frames in {dt:.0f} s"
    assert src.closed
    assert engine.processed > 1000  # the engine really ran (it drops frames it cannot keep up with)
    # threads: the worker's two, never more, and none left after stop
    assert max(s[2] for s in samples) <= threads_before + 2
    deadline = time.monotonic() + 5
    while threading.active_count() > threads_before and time.monotonic() < deadline:
        time.sleep(0.05)
    assert threading.active_count() == threads_before
    # queues: commands none; updates waiting for the GUI thread stay bounded
    assert max(s[4] for s in samples) == 0
    in_flight = max(s[3] for s in samples)
    assert in_flight < 2000, f"{in_flight} updates queued for the GUI thread"
    # memory: after the first quarter, flat
    later = [s for s in samples if s[0] >= HOUR_FRAMES // 4]
    growth = max(s[1] for s in later) - later[0][1]
    assert growth < 30.0, f"RSS grew {growth:.1f} MB over the hour"
    print(f"worker soak: {HOUR_FRAMES} frames in {dt:.1f} s, engine ran {engine.processed}, "
          f"dropped {w.latest.dropped if w.latest else '?'}, max in-flight {in_flight}, "
          f"RSS {later[0][1]:.1f} -> {later[-1][1]:.1f} MB")


@pytest.mark.slow
def test_window_with_a_bad_source_shows_the_fault_and_does_not_crash(tmp_path):
    """The window opens on a source that cannot open, says why (banner and log), exits 0."""
    import os

    bad = tmp_path
    env = dict(os.environ, BODYDESK_CONFIG_DIR=str(bad / "cfg"),
               BODYDESK_LOG_DIR=str(bad / "logs"))
    env.pop("BODYDESK_FAKE_DEVICES", None)
    res = subprocess.run(["xvfb-run", "-a", "-s", "-screen 0 1280x800x24", sys.executable,
                          "-m", "app", "--source", "bogus:thing", "--screenshot", str(bad / "gui.png"),
                          "--quit-after", "3"], cwd=bad, capture_output=True, text=True,
                         timeout=90, env=env)
    assert res.returncode == 0, res.stderr
    assert "Traceback" not in res.stderr, res.stderr
    assert (bad / "gui.png").stat().st_size > 10_000
    log = (bad / "logs" / "bodydesk-gui.log").read_text()
    assert "cannot open bogus:thing" in log and "unknown source type 'bogus'" in log, log
    assert "Traceback" not in log
