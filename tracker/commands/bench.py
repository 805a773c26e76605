"""``bodydesk bench accuracy|speed``: the tracker's accuracy on the synthetic scenarios and its
speed at 640x480, each beside the paper's configuration (:meth:`TrackerOptions.paper`).

- ``accuracy``: renders every scenario (300 frames, fixed seeds), tracks it with the default and
  the ``paper`` configuration in the same run, and prints the evaluation tables.
- ``speed``: per-stage median milliseconds and end-to-end frames per second with the frames
  already decoded in memory, the CPU model and core count, and the resident memory.

Each subcommand is a pair ``(add_arguments, run)`` in :data:`SUBCOMMANDS`, so further benches
(e.g. gestures) are one entry more.
"""

from __future__ import annotations

import os
import platform
import sys
import time
from typing import Callable

import numpy as np

from ._common import add_set

HELP = "measure the tracker: accuracy on the synthetic scenarios, or speed"
DESCRIPTION = HELP + " (each beside the paper's configuration)"

#: fixed seed per scenario, so that every run renders the same scenes
SEED = 7
CONFIGS = ("default", "paper")


def cpu_model() -> str:
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as fh:
            for line in fh:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def resident_mb() -> float:
    """Current resident set size in MB (Linux /proc; else the peak from getrusage)."""
    try:
        with open("/proc/self/status", encoding="utf-8") as fh:
            for line in fh:
                if line.startswith("VmRSS:"):
                    return int(line.split()[1]) / 1024.0
    except OSError:
        pass
    import resource

    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def options_for(config: str, overrides=None):
    """The tracker options of a configuration (``default``, ``paper``), with ``overrides``
    (``["hand_finder.tip_front_m=0", ...]``: tracker.overrides) applied."""
    from ..overrides import apply_overrides
    from ..pipeline import TrackerOptions

    base = TrackerOptions.paper() if config == "paper" else TrackerOptions()
    return apply_overrides(base, overrides)


def render(scenario: str, kind: str, frames: int, seed: int = SEED, present: bool = False,
           cache: str | None = None):
    """Frames and ground truth of one synthetic scenario, in memory.

    With ``cache`` (a folder), a rendering is kept there as a recording folder (the project's own
    validated format: no pickle) and reused by later runs (renders are deterministic for a
    scenario, kind, frame count and seed)."""
    from pathlib import Path

    from ..recording import RecordingReader, RecordingWriter
    from ..synth import SyntheticSource

    path = None
    if cache:
        path = Path(cache) / f"{scenario}{'_p' if present else ''}_{kind}_{frames}_{seed}"
        if (path / "meta.json").is_file() and (path / ".complete").is_file():
            rec = RecordingReader(path)
            out = [rec.frame(i) for i in range(len(rec))]
            gt = rec.ground_truth() or []
            return rec.calibration, out, gt, rec.gestures(), float(rec.fps)

    src = SyntheticSource(scenario, kind=kind, frames=frames, seed=seed, present=present)
    out = []
    while True:
        f = src.read()
        if f is None:
            break
        out.append(f)
    gt = [src.ground_truth(i) for i in range(len(out))]
    labels = src.gestures() if hasattr(src, "gestures") else None
    cal = src.calibration
    fps = float(getattr(src.info, "fps", None) or 30.0)
    src.close()
    if path is not None:
        path.parent.mkdir(parents=True, exist_ok=True)
        with RecordingWriter(path, kind, cal, fps, overwrite=True) as w:
            for f, g in zip(out, gt):
                w.write(f, g)
            if labels:
                w.write_gestures(labels)
        (path / ".complete").touch()
    return cal, out, gt, labels, fps


def track_frames(cal, frames, config: str, seed: int = 0, overrides=None):
    from ..pipeline import Tracker

    tr = Tracker(cal, options_for(config, overrides), seed=seed)
    results = [tr.process(f) for f in frames]
    return results


# ------------------------------------------------------------------------------ accuracy
def add_accuracy(p) -> None:
    p.add_argument("--kind", choices=("rgbd", "stereo", "mono"), default="rgbd")
    p.add_argument("--frames", type=int, default=300)
    p.add_argument("--scenarios", nargs="+", metavar="NAME",
                   help="which scenarios (default: all, plus calm with the person present "
                        "from frame 0)")
    p.add_argument("--configs", nargs="+", choices=CONFIGS, default=list(CONFIGS))
    p.add_argument("--json", action="store_true", help="also print one JSON object per run")
    p.add_argument("--cache", metavar="DIR", nargs="+",
                   help="keep the renderings in DIR and reuse them in later runs (with --seeds: "
                        "one DIR for all seeds, or one per seed in the order of --seeds)")
    seeds = p.add_mutually_exclusive_group()
    seeds.add_argument("--seed", type=int, default=SEED,
                       help=f"the studio's seed for every scenario (default {SEED}, the tables' "
                            "seed): other seeds render other people, clothes, rooms and motion, "
                            "to check that a change is not tuned to one set of scenes")
    seeds.add_argument("--seeds", type=int, nargs="+", metavar="SEED",
                       help="run every seed in turn: the tables of each and the mean over seeds "
                            "(a change judged on several sets of scenes in one command)")
    add_set(p)
    _add_against(p)


def _add_against(p) -> None:
    """``--against REV`` and ``--repo DIR`` (tracker/commands/ab.py)."""
    p.add_argument("--against", metavar="REV",
                   help="also run the bench with the code of git revision REV (exported with "
                        "git archive into a temporary folder, run in a subprocess) and print "
                        "REV beside the current code, with the differences")
    p.add_argument("--repo", metavar="DIR",
                   help="the git checkout whose working tree is the current code and whose "
                        "history REV names (default: the checkout bodydesk runs from)")


def scenario_list(names):
    from ..synth import SCENARIOS

    allnames = list(SCENARIOS() if callable(SCENARIOS) else SCENARIOS)
    if not names:
        return [(n, False) for n in allnames] + [("calm", True)]
    out = []
    for n in names:
        present = n.endswith("+present")
        base = n[: -len("+present")] if present else n
        if base not in allnames:
            from ..errors import InputError

            raise InputError(f"unknown scenario {base!r}; the scenarios are "
                             f"{', '.join(allnames)} (append +present for the variant with "
                             f"the person there from frame 0)")
        out.append((base, present))
    return out


def run_accuracy(args) -> int:
    from . import ab

    overrides = getattr(args, "overrides", None) or []
    if overrides:
        from ..errors import InputError

        if getattr(args, "against", None):
            raise InputError("--set changes this checkout's options only; run the bench once "
                             "with --set and once without it instead of --against")
        for config in args.configs:
            options_for(config, overrides)  # a wrong override stops before any rendering
    if getattr(args, "against", None):
        return ab.run_accuracy_ab(args)
    if getattr(args, "repo", None):
        from ..errors import InputError

        raise InputError("--repo names the checkout of --against REV; give --against too")
    seeds = list(getattr(args, "seeds", None) or [args.seed])
    per_seed = {}
    for seed, cache in zip(seeds, ab.caches_for(args.cache, seeds)):
        summary = _run_accuracy_seed(args, seed, cache)
        per_seed[seed] = {(label, config): ab.metrics(rep.to_dict())
                          for label, config, rep in summary}
    if len(seeds) > 1:
        print(f"\n== mean over seeds {', '.join(map(str, seeds))} ({args.kind}): accuracy %, "
              f"mean pixel error, median 3D error (cm), worst acquisition (frames), phantom "
              f"heads")
        print(ab.metrics_table(ab.seed_means(per_seed)))
    return 0


def _run_accuracy_seed(args, seed: int, cache: str | None) -> list:
    """One seed's accuracy runs (their tables printed): [(label, config, EvalReport)]."""
    import json

    import cv2

    from ..evaluation import evaluate

    # the libraries' versions: the same tree and renders score differently under others
    overrides = getattr(args, "overrides", None) or []
    print(f"bodydesk bench accuracy: kind {args.kind}, {args.frames} frames per scenario, "
          f"seed {seed}, configurations {', '.join(args.configs)}; OpenCV {cv2.__version__}, "
          f"numpy {np.__version__}"
          + (f"; options changed: {' '.join(overrides)}" if overrides else ""))
    summary = []
    for scenario, present in scenario_list(args.scenarios):
        label = scenario + (" (present from frame 0)" if present else "")
        t0 = time.perf_counter()
        cal, frames, gt, labels, fps = render(scenario, args.kind, args.frames, seed=seed,
                                              present=present, cache=cache)
        t_render = time.perf_counter() - t0
        for config in args.configs:
            t1 = time.perf_counter()
            res = track_frames(cal, frames, config, overrides=overrides)
            dt = time.perf_counter() - t1
            preds = [r.frame_json() for r in res]
            # no gesture recogniser runs here (`bodydesk bench gestures` scores them): scoring
            # the labels against no events would print a recall of 0 for `gestures`
            rep = evaluate(gt, preds, fps=fps, labels=None)
            print(f"\n== {label} / {args.kind} / {config}  ({len(frames)} frames, render "
                  f"{t_render:.1f} s, track {dt:.1f} s = {len(frames) / max(dt, 1e-9):.0f} fps)")
            print(rep.table())
            summary.append((label, config, rep))
            if args.json:
                print(json.dumps({"scenario": label, "kind": args.kind, "config": config,
                                  **rep.to_dict()}))
        del frames
        sys.stdout.flush()
    _print_summary(summary, args.kind)
    return summary


def _print_summary(summary, kind: str) -> None:
    from ..evaluation import summary_table

    print(f"\n== summary ({kind}): accuracy %, mean pixel error, median 3D error (cm), worst "
          f"acquisition (frames), phantom heads")
    print(summary_table({f"{label} [{config}]": rep for label, config, rep in summary}))


# ------------------------------------------------------------------------------ speed
#: issue #3's speed bars (frames/s at 640x480 on the 2-core machine), by source kind
SPEED_BARS = {"rgbd": 150, "stereo": 45}

def add_speed(p) -> None:
    p.add_argument("--kind", choices=("rgbd", "stereo", "mono"), default="rgbd")
    p.add_argument("--frames", type=int, default=300)
    p.add_argument("--scenario", default="calm")
    p.add_argument("--configs", nargs="+", choices=CONFIGS, default=list(CONFIGS))
    p.add_argument("--cache", metavar="DIR",
                   help="keep the rendering in DIR and reuse it in later runs")
    p.add_argument("--runner", choices=("both", "sequential", "pipelined"), default="both",
                   help="sequential: Tracker.process frame after frame on one thread; "
                        "pipelined: tracker.pipelined (the next frame's depth, preparation and "
                        "foreground in a worker thread; the same results); both (default): "
                        "each in turn on the same frames")
    p.add_argument("--opencv-threads", type=int, metavar="N",
                   help="cv2.setNumThreads(N) before timing (default: OpenCV's own choice, "
                        "one per core); 1 leaves each of the pipelined runner's two threads "
                        "one core")
    p.add_argument("--switch-interval", type=float, metavar="S",
                   help="the pipelined runner with sys.setswitchinterval(S) (seconds; Python's "
                        "default 0.005): how long a thread waiting for the GIL waits before the "
                        "running one is made to hand it over")
    p.add_argument("--json", action="store_true",
                   help="also print one JSON object with the figures (per configuration: stage "
                        "medians and means, fps, ms and CPU ms a frame, the pipelined runner's)")
    _add_against(p)
    p.add_argument("--rounds", type=int, metavar="N",
                   help="with --against: N runs of each tree, alternating old, new, old, new, "
                        "... each in its own process (default 3)")


def run_speed_cli(args) -> int:
    """``bench speed``: :func:`run_speed`, or with --against the old tree and the current code
    alternately in subprocesses (tracker/commands/ab.py)."""
    if getattr(args, "against", None):
        from .ab import run_speed_ab

        return run_speed_ab(args)
    from ..errors import InputError

    for opt in ("rounds", "repo"):
        if getattr(args, opt, None) is not None:
            raise InputError(f"--{opt} goes with --against REV")
    return run_speed(args)


def _speed_record(args, rows: dict, piped: dict) -> dict:
    """The machine-readable figures of :func:`run_speed` (``--json``), read by --against."""
    out = {"kind": args.kind, "scenario": args.scenario, "frames": args.frames,
           "cpu": cpu_model(), "cores": os.cpu_count(), "load": _load(), "configs": {}}
    for c, r in rows.items():
        out["configs"][c] = {"stages_median_ms": r[0], "fps": r[1], "ms_per_frame": r[2],
                             "stages_mean_ms": r[3], "cpu_ms_per_frame": r[4],
                             "pipelined_fps": piped[c][0] if c in piped else None}
    return out


def _timed_run(cal, frames, config: str, pipelined: bool, switch_interval: float | None = None):
    """(per-stage timings lists, wall s, CPU s) of one tracker over ``frames``."""
    from ..pipeline import Tracker
    from ..pipelined import track_pipelined

    tr = Tracker(cal, options_for(config), seed=0)
    per: dict[str, list[float]] = {}
    stats: dict[str, float] = {}
    t0, c0 = time.perf_counter(), time.process_time()
    results = (track_pipelined(tr, frames, stats, switch_interval=switch_interval) if pipelined
               else (tr.process(f) for f in frames))
    for r in results:
        for k, v in r.timings_ms.items():
            per.setdefault(k, []).append(v)
    return per, time.perf_counter() - t0, time.process_time() - c0, stats


def run_speed(args) -> int:
    import cv2

    switch = getattr(args, "switch_interval", None)
    if switch is not None and not switch > 0:
        from ..errors import InputError

        raise InputError(f"bench speed: --switch-interval must be > 0 seconds, got {switch}")
    if getattr(args, "opencv_threads", None) is not None:
        cv2.setNumThreads(max(0, int(args.opencv_threads)))
    print(f"bodydesk bench speed: kind {args.kind}, scenario {args.scenario}, {args.frames} "
          f"frames at 640x480 pre-decoded in memory")
    print(f"CPU: {cpu_model()}, {os.cpu_count()} cores; OpenCV {cv2.__version__}, threads "
          f"{cv2.getNumThreads()}; numpy {np.__version__}; load average {_load():.2f}")
    cal, frames, gt, _, _ = render(args.scenario, args.kind, args.frames, cache=args.cache)
    if cal.size != (640, 480):
        print(f"note: the scene renders at {cal.width}x{cal.height}")
    rows = {}
    piped = {}
    runner = getattr(args, "runner", "both")
    n = len(frames)
    for config in args.configs:
        from ..pipeline import Tracker

        tr = Tracker(cal, options_for(config), seed=0)
        for f in frames[:10]:  # warm-up (caches, lazy imports)
            tr.process(f)
        if runner in ("both", "sequential"):
            per, wall, cpu, _ = _timed_run(cal, frames, config, pipelined=False)
        if runner in ("both", "pipelined"):
            pper, pwall, pcpu, st = _timed_run(cal, frames, config, pipelined=True,
                                               switch_interval=switch)
            piped[config] = (n / pwall, pwall / n * 1e3, pcpu / n * 1e3,
                             st.get("main_cpu_s", 0.0) / n * 1e3,
                             st.get("worker_cpu_s", 0.0) / n * 1e3)
            if runner == "pipelined":  # the stage table from the pipelined run (worker times)
                per, wall, cpu = pper, pwall, pcpu
        rows[config] = ({k: float(np.median(v)) for k, v in per.items()},
                        n / wall, wall / n * 1e3,
                        {k: float(np.mean(v)) for k, v in per.items()},
                        cpu / n * 1e3)
    stages = list(dict.fromkeys(k for r in rows.values() for k in r[0]))
    print(f"\n{'stage (median ms)':20s}" + "".join(f"{c:>12s}" for c in rows))
    for s in stages:
        print(f"{s:20s}" + "".join(f"{rows[c][0].get(s, float('nan')):12.2f}" for c in rows))
    # the mean counts the rare expensive frames (face searches) that a median hides
    print(f"\n{'stage (mean ms)':20s}" + "".join(f"{c:>12s}" for c in rows))
    for s in stages:
        print(f"{s:20s}" + "".join(f"{rows[c][3].get(s, float('nan')):12.2f}" for c in rows))
    print(f"{'mean ms/frame':20s}" + "".join(f"{rows[c][2]:12.2f}" for c in rows))
    # process CPU time (all threads): less sensitive than wall time to other jobs' load
    print(f"{'CPU ms/frame':20s}" + "".join(f"{rows[c][4]:12.2f}" for c in rows))
    seq_label = "pipelined" if runner == "pipelined" else "sequential"
    print(f"{'end-to-end fps':20s}" + "".join(f"{rows[c][1]:12.1f}" for c in rows)
          + f"   ({seq_label}: the table above)")
    if piped and runner == "both":
        # tracker.pipelined: frame n+1's depth, preparation and foreground in a worker thread
        # while frame n is tracked (identical results); what `bodydesk track` runs
        print(f"{'pipelined ms/frame':20s}" + "".join(f"{piped[c][1]:12.2f}" for c in rows))
        print(f"{'pipelined CPU ms':20s}" + "".join(f"{piped[c][2]:12.2f}" for c in rows))
        print(f"{'pipelined fps':20s}" + "".join(f"{piped[c][0]:12.1f}" for c in rows)
              + "   (tracker.pipelined, two threads"
              + ("" if switch is None else f", switch interval {switch * 1e3:g} ms") + ")")
        print(f"{'pipelined/sequential':20s}"
              + "".join(f"{piped[c][0] / rows[c][1]:12.2f}" for c in rows))
        # each thread's own CPU time: the pipelined rate an idle machine allows is about
        # 1000 / max(main, worker) frames/s, whatever other jobs do to the wall time here
        print(f"{'  main thread CPU':20s}" + "".join(f"{piped[c][3]:12.2f}" for c in rows))
        print(f"{'  worker thread CPU':20s}" + "".join(f"{piped[c][4]:12.2f}" for c in rows))
        print(f"{'  idle-machine bound':20s}"
              + "".join(f"{1e3 / max(piped[c][3], piped[c][4], 1e-6):12.1f}" for c in rows)
              + "   (fps = 1000 / max(main, worker) ms)")
    if runner in ("both", "sequential") and "default" in rows:
        # the rate the bar counts: what the user runs (`bodydesk track` without --pipelined
        # and the GUI worker call Tracker.process frame after frame)
        bar = SPEED_BARS.get(args.kind)
        print(f"user's runner (bodydesk track, GUI): sequential, {rows['default'][1]:.1f} "
              f"frames/s, {rows['default'][2]:.2f} ms a frame"
              + (f" (bar: {bar} frames/s = {1e3 / bar:.2f} ms)" if bar else ""))
    print(f"load average at the end: {_load():.2f} (on {os.cpu_count()} cores; above ~1.5 "
          f"the wall times include other jobs)")
    print(f"\nresident memory: {resident_mb():.0f} MB (includes the {len(frames)} decoded "
          f"frames held in memory, about "
          f"{sum(f.color.nbytes + (0 if f.depth is None else f.depth.nbytes) + (0 if f.right is None else f.right.nbytes) for f in frames) / 2**20:.0f} MB)")
    if getattr(args, "json", False):  # the figures for `bench speed --against` (ab.py)
        import json

        print(json.dumps(_speed_record(args, rows, piped)))
    return 0


def _load() -> float:
    return os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")


#: name -> (add_arguments, run)
SUBCOMMANDS: dict[str, tuple[Callable, Callable]] = {
    "accuracy": (add_accuracy, run_accuracy),
    "speed": (add_speed, run_speed_cli),
}
try:  # the gesture stage's bench (tracker/gestures/bench.py)
    from ..gestures.bench import add_bench_arguments as _add_gestures, run_bench as _run_gestures

    SUBCOMMANDS["gestures"] = (_add_gestures, _run_gestures)
except ImportError:  # pragma: no cover - a build without the gesture stage
    pass


def add_arguments(p) -> None:
    sub = p.add_subparsers(dest="bench", metavar="WHAT", required=True)
    for name, (add, fn) in SUBCOMMANDS.items():
        sp = sub.add_parser(name, help=(fn.__doc__ or name).strip().splitlines()[0])
        add(sp)
        sp.set_defaults(_bench=fn)


def run(args) -> int:
    return int(args._bench(args) or 0)


run_accuracy.__doc__ = "accuracy on every synthetic scenario, default beside paper"
run_speed.__doc__ = "per-stage milliseconds and frames per second at 640x480"
run_speed_cli.__doc__ = run_speed.__doc__
