"""Render speed of the synthetic studio: ``python -m tracker.synth.bench [SCENARIO ...]``.

Prints frames per second (wall clock, and CPU time of this process) per scenario and camera
kind, rendering frames in order as a source's ``read`` does. OpenCV runs on one thread
(``--threads`` to change), so the CPU figure is what one free core would deliver; on a busy
machine the wall-clock figure is lower.
"""

from __future__ import annotations

import argparse
import time

from .scenarios import SCENARIOS
from .source import SyntheticSource


def measure(scenario: str, kind: str, frames: int, seed: int, width: int, height: int,
            start: int = 60) -> dict:
    """Render ``frames`` frames from ``start`` (``start=0``: the scenario from its beginning)."""
    t0 = time.perf_counter()
    src = SyntheticSource(scenario, kind, frames=start + frames, seed=seed, width=width, height=height)
    setup = time.perf_counter() - t0
    if start:
        src.seek(start)
    w0, c0 = time.perf_counter(), time.process_time()
    for _ in src:
        pass
    wall = time.perf_counter() - w0
    cpu = time.process_time() - c0
    return {"scenario": scenario, "kind": kind, "frames": frames, "setup_s": setup,
            "fps_wall": frames / wall, "fps_cpu": frames / cpu}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m tracker.synth.bench", description=__doc__)
    p.add_argument("scenarios", nargs="*", default=["calm"], help=f"any of {', '.join(SCENARIOS)}")
    p.add_argument("--kinds", nargs="+", default=["rgbd"], choices=("rgbd", "stereo", "mono"))
    p.add_argument("--frames", type=int, default=60)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--size", default="640x480")
    p.add_argument("--threads", type=int, default=1, help="OpenCV threads (default 1)")
    p.add_argument("--start", type=int, default=60,
                   help="first frame (default 60, when the person is in; 0: the whole scenario, "
                        "empty room and walking in included)")
    args = p.parse_args(argv)
    import cv2

    cv2.setNumThreads(args.threads)
    w, h = (int(x) for x in args.size.lower().split("x"))
    print(f"{'scenario':<10} {'kind':<7} {'setup s':>8} {'fps wall':>9} {'fps cpu':>8}")
    for s in args.scenarios:
        for k in args.kinds:
            r = measure(s, k, args.frames, args.seed, w, h, args.start)
            print(f"{s:<10} {k:<7} {r['setup_s']:8.2f} {r['fps_wall']:9.1f} {r['fps_cpu']:8.1f}")
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
