"""Render speed of the synthetic studio: ``python -m tracker.synth.bench [SCENARIO ...]``.

Prints frames per second (wall clock, and CPU time of this process) per scenario and camera
kind, rendering frames in order as a source's ``read`` does. OpenCV runs on one thread
(``--threads`` to change). A stereo rig's right camera renders on a second thread
(``--one-thread``: one after the other), so for stereo the CPU figure (both threads' time) is
what one free core would deliver and the wall-clock figure, on an idle machine, what two do; on
a busy machine the wall-clock figure is lower.

``--against REV`` also loads the studio as it was at git revision ``REV`` (beside this one, in
the same process) and renders every frame with both, interleaved, so that a busy machine slows
both alike: the ratio of their CPU times is the speed-up, and the pixel differences are shown.
"""

from __future__ import annotations

import argparse
import atexit
import importlib.util
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from ..errors import InputError
from .scenarios import SCENARIOS
from .source import StudioOptions, SyntheticSource


def measure(scenario: str, kind: str, frames: int, seed: int, width: int, height: int,
            start: int = 60, parallel_views: bool = True) -> dict:
    """Render ``frames`` frames from ``start`` (``start=0``: the scenario from its beginning);
    ``parallel_views=False``: a stereo rig's cameras one after the other on one thread."""
    t0 = time.perf_counter()
    src = SyntheticSource(scenario, kind, frames=start + frames, seed=seed, width=width, height=height,
                          options=StudioOptions(parallel_views=parallel_views))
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


def load_revision(rev: str):
    """The ``tracker.synth`` package as it was at git revision ``rev`` (a module object)."""
    root = Path(__file__).resolve().parents[2]
    name = f"tracker._synth_at_{''.join(ch if ch.isalnum() else '_' for ch in rev)}"
    if name in sys.modules:
        return sys.modules[name]
    try:
        files = subprocess.run(["git", "-C", str(root), "ls-tree", "--name-only", rev, "tracker/synth/"],
                               check=True, capture_output=True, text=True).stdout.split()
        out = Path(tempfile.mkdtemp(prefix="bodydesk-synth-"))
        atexit.register(shutil.rmtree, out, True)
        for f in files:
            if f.endswith(".py"):
                text = subprocess.run(["git", "-C", str(root), "show", f"{rev}:{f}"], check=True,
                                      capture_output=True, text=True).stdout
                (out / Path(f).name).write_text(text, encoding="utf-8")
    except (OSError, subprocess.CalledProcessError) as exc:
        why = (getattr(exc, "stderr", None) or str(exc)).strip().splitlines()[-1:] or [""]
        raise InputError(f"--against {rev}: cannot read tracker/synth at that revision from git in "
                         f"{root} ({why[0]}); give a commit of this repository") from None
    if not (out / "__init__.py").exists():
        raise InputError(f"--against {rev}: that revision has no tracker/synth package")
    spec = importlib.util.spec_from_file_location(name, out / "__init__.py",
                                                  submodule_search_locations=[str(out)])
    mod = importlib.util.module_from_spec(spec)
    sys.modules[name] = mod  # its relative imports (..calib, ..types) resolve inside tracker
    spec.loader.exec_module(mod)
    return mod


def compare(rev: str, scenario: str, kind: str, frames: int, seed: int, width: int, height: int,
            start: int = 60) -> dict:
    """Old (``rev``) and current studio on the same frames, interleaved: CPU fps of each, the
    speed-up and the largest/mean absolute difference of the 8-bit images."""
    old_cls = load_revision(rev).SyntheticSource
    srcs = [cls(scenario, kind, frames=start + frames, seed=seed, width=width, height=height)
            for cls in (old_cls, SyntheticSource)]
    cpu = [0.0, 0.0]
    dmax, dsum, n = 0, 0.0, 0
    for i in range(start, start + frames):
        out = []
        for j, s in enumerate(srcs):
            c0 = time.process_time()
            out.append(s.render(i))
            cpu[j] += time.process_time() - c0
        for a, b in ((out[0].color, out[1].color), (out[0].right, out[1].right)):
            if a is not None:
                d = np.abs(a.astype(np.int16) - b.astype(np.int16))
                dmax, dsum, n = max(dmax, int(d.max())), dsum + float(d.mean()), n + 1
    return {"scenario": scenario, "kind": kind, "frames": frames, "fps_old": frames / cpu[0],
            "fps_new": frames / cpu[1], "speedup": cpu[0] / cpu[1], "diff_max": dmax,
            "diff_mean": dsum / max(n, 1)}


def main(argv=None) -> int:
    try:
        return _main(argv)
    except InputError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2


def _main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m tracker.synth.bench", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("scenarios", nargs="*", default=["calm"], help=f"any of {', '.join(SCENARIOS)}")
    p.add_argument("--kinds", nargs="+", default=["rgbd"], choices=("rgbd", "stereo", "mono"))
    p.add_argument("--frames", type=int, default=60)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--size", default="640x480")
    p.add_argument("--threads", type=int, default=1, help="OpenCV threads (default 1)")
    p.add_argument("--one-thread", action="store_true",
                   help="render a stereo rig's two cameras one after the other (by default the "
                        "right one renders on a second thread: the same images, less wall time "
                        "when a second core is free)")
    p.add_argument("--start", type=int, default=60,
                   help="first frame (default 60, when the person is in; 0: the whole scenario, "
                        "empty room and walking in included)")
    p.add_argument("--against", metavar="REV",
                   help="also render with tracker/synth at git revision REV, interleaved, and "
                        "print the CPU speed-up and the image differences")
    args = p.parse_args(argv)
    import cv2

    cv2.setNumThreads(args.threads)
    w, h = (int(x) for x in args.size.lower().split("x"))
    if args.against:
        print(f"{'scenario':<10} {'kind':<7} {'cpu fps ' + args.against[:10]:>20} {'cpu fps now':>12} "
              f"{'speed-up':>9} {'max diff':>9} {'mean diff':>10}")
        for s in args.scenarios:
            for k in args.kinds:
                r = compare(args.against, s, k, args.frames, args.seed, w, h, args.start)
                print(f"{s:<10} {k:<7} {r['fps_old']:20.1f} {r['fps_new']:12.1f} {r['speedup']:9.2f} "
                      f"{r['diff_max']:9d} {r['diff_mean']:10.4f}", flush=True)
        return 0
    print(f"{'scenario':<10} {'kind':<7} {'setup s':>8} {'fps wall':>9} {'fps cpu':>8}")
    for s in args.scenarios:
        for k in args.kinds:
            r = measure(s, k, args.frames, args.seed, w, h, args.start, not args.one_thread)
            print(f"{s:<10} {k:<7} {r['setup_s']:8.2f} {r['fps_wall']:9.1f} {r['fps_cpu']:8.1f}", flush=True)
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
