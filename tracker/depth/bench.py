"""Speed and accuracy of the stereo depth stage (``python -m tracker.depth``).

:func:`bench_stereo` times one configuration on 640x480 frames already in memory (for
``bodydesk bench speed``); :func:`sweep` compares option variants on ray-cast rooms with exact
depth (the table in docs/stereo.md).
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time
from dataclasses import dataclass, replace
from typing import Sequence

import cv2
import numpy as np

from ..calib import Calibration
from ..types import Frame
from .stereo import StereoDepth, StereoOptions
from .synthetic import render_stereo, room_scene, synthetic_rig


@dataclass(frozen=True)
class Scene:
    calibration: Calibration
    frame: Frame
    depth: np.ndarray  # true depth at each raw left pixel (inf = nothing)


def make_scenes(n: int = 2, width: int = 640, height: int = 480, seed: int = 0) -> list[Scene]:
    """Rooms seen by rigs with 6-12 cm baselines, a small rotation and lens distortion."""
    scenes = []
    rng = np.random.default_rng(seed)
    for i in range(n):
        cal = synthetic_rig(width, height, baseline_m=float(rng.uniform(0.06, 0.12)),
                            rotation_deg=tuple(rng.uniform(-1.0, 1.0, 3)),
                            k1=float(rng.uniform(-0.15, -0.05)))
        planes, tex = room_scene(rng)
        left, right, depth = render_stereo(cal, planes, tex, rng=rng, noise_sigma=1.5)
        scenes.append(Scene(cal, Frame(i, 0.0, left, right=right), depth))
    return scenes


def cpu_description() -> str:
    model = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as f:
            for line in f:
                if line.startswith("model name"):
                    model = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    return f"{model}, {os.cpu_count()} cores"


def bench_stereo(options: StereoOptions | None = None, *, repeats: int = 30,
                 scenes: Sequence[Scene] | None = None, frames: Sequence[Frame] | None = None,
                 calibration: Calibration | None = None) -> dict[str, float]:
    """Median milliseconds per sub-stage and in total of :class:`StereoDepth.process`, and the
    median process CPU time per frame (``cpu_total``: less sensitive to other jobs' load).

    By default on a rendered 640x480 room; pass ``frames`` + ``calibration`` to time real input.
    """
    if frames is not None:
        if calibration is None:
            raise ValueError("bench_stereo: frames need their calibration")
        cases = [(calibration, list(frames))]
    else:
        scenes = list(scenes) if scenes is not None else make_scenes(1)
        cases = [(s.calibration, [s.frame]) for s in scenes]
    times: dict[str, list[float]] = {}
    for cal, fs in cases:
        stage = StereoDepth(cal, options)
        stage.process(fs[0])  # warm-up
        for k in range(repeats):
            c0, t0 = time.process_time(), time.perf_counter()
            r = stage.process(fs[k % len(fs)])
            total = (time.perf_counter() - t0) * 1e3
            for name, v in r.timings_ms.items():
                times.setdefault(name, []).append(v)
            times.setdefault("total", []).append(total)
            times.setdefault("cpu_total", []).append((time.process_time() - c0) * 1e3)
    return {k: float(np.median(v)) for k, v in times.items()}


def accuracy(options: StereoOptions | None, scenes: Sequence[Scene]) -> dict[str, float]:
    """Depth errors against the exact depth, pooled over ``scenes``."""
    valid_n = known_n = within_n = bad_n = 0
    rel_all: list[np.ndarray] = []
    bias: dict[str, list[float]] = {"torso": [], "face": [], "hand": [], "wall": []}
    dens: dict[str, list[float]] = {"face": [], "hand": []}
    for s in scenes:
        z = StereoDepth(s.calibration, options).process(s.frame).depth_m
        known = np.isfinite(s.depth)
        ok = known & np.isfinite(z)
        rel = np.abs(z[ok] - s.depth[ok]) / s.depth[ok]
        known_n += int(known.sum())
        valid_n += int(ok.sum())
        within_n += int((rel < 0.05).sum())
        bad_n += int((rel > 0.10).sum())
        rel_all.append(rel)
        for name, zt in (("torso", 1.6), ("face", 1.5), ("hand", 0.6), ("wall", 3.8)):
            on = np.isclose(s.depth, zt)
            m = on & ok
            if name in dens:
                dens[name].append(float(m.sum() / max(1, on.sum())))
            if m.sum() > 50:
                bias[name].append(float(np.median(z[m]) / zt - 1.0))
    rel = np.concatenate(rel_all)
    return {"valid": valid_n / known_n, "within5": within_n / known_n,
            "bad10": bad_n / max(1, valid_n), "median_rel": float(np.median(rel)),
            **{f"bias_{k}": float(np.mean(np.abs(v))) if v else float("nan")
               for k, v in bias.items()},
            **{f"valid_{k}": float(np.mean(v)) for k, v in dens.items()}}


VARIANTS: tuple[tuple[str, dict], ...] = (
    ("default (SGBM 3-way, block 5, scale 0.4, refine)", {}),
    ("scale 0.5", {"scale": 0.5}),
    ("no sub-pixel refinement", {"refine_window": 0}),
    ("SGBM 5-path (MODE_SGBM)", {"mode": "sgbm"}),
    ("SGBM HH4", {"mode": "hh4"}),
    ("SGBM block 3", {"block_size": 3}),
    ("SGBM block 7", {"block_size": 7}),
    ("BM block 9", {"matcher": "bm", "block_size": 9}),
    ("BM block 13", {"matcher": "bm", "block_size": 13}),
    ("full left-right check", {"lr_check": "full"}),
    ("no left-right check", {"lr_check": "off"}),
    ("no speckle filter", {"speckle_window": 0}),
    ("left border not padded", {"pad_left": False}),
    ("scale 0.75", {"scale": 0.75}),
    ("full resolution", {"scale": 1.0}),
    ("1 OpenCV thread", {"num_threads": 1}),
)


def sweep(repeats: int = 15, n_scenes: int = 2,
          variants: Sequence[tuple[str, dict]] = VARIANTS) -> list[dict]:
    """Accuracy per variant on ``n_scenes`` rooms, and timing on the first one.

    The variants are timed round-robin (one frame each in turn) so that load from other
    processes on the machine affects them all alike; ``ms_total`` is the median wall time,
    ``ms_best`` the fastest run (closest to an idle machine), ``cpu_ms`` the process CPU time.
    """
    scenes = make_scenes(n_scenes)
    opts = [replace(StereoOptions(), **kw) for _, kw in variants]
    stages = [StereoDepth(scenes[0].calibration, o) for o in opts]
    frame = scenes[0].frame
    wall: list[list[float]] = [[] for _ in stages]
    cpu: list[list[float]] = [[] for _ in stages]
    disp: list[list[float]] = [[] for _ in stages]
    for st in stages:
        st.process(frame)  # warm-up
    for _ in range(repeats):
        for i, st in enumerate(stages):
            c0, t0 = time.process_time(), time.perf_counter()
            r = st.process(frame)
            wall[i].append((time.perf_counter() - t0) * 1e3)
            cpu[i].append((time.process_time() - c0) * 1e3)
            disp[i].append(r.timings_ms["disparity"])
    rows = []
    for i, (label, _) in enumerate(variants):
        acc = accuracy(opts[i], scenes)
        rows.append({"variant": label, "ms_total": float(np.median(wall[i])),
                     "ms_best": float(np.min(wall[i])), "cpu_ms": float(np.median(cpu[i])),
                     "ms_disparity": float(np.median(disp[i])), **acc})
    return rows


STUDIO_VARIANTS: tuple[tuple[str, dict], ...] = (
    ("default", {}),
    ("no refinement", {"refine_window": 0}),
    ("refinement without the edge rule", {"refine_max_spread": float("inf")}),
    ("scale 0.5", {"scale": 0.5}),
    ("scale 0.5, no refinement", {"scale": 0.5, "refine_window": 0}),
    ("BM block 11, uniqueness 5", {"matcher": "bm", "block_size": 11, "uniqueness_ratio": 5}),
)


def studio_accuracy(scenarios: Sequence[str] = ("calm", "skin"), step: int = 6, seed: int = 0,
                    variants: Sequence[tuple[str, dict]] = STUDIO_VARIANTS,
                    face_behind_m: float = 0.08, skin_behind_m: float = 0.025) -> list[dict]:
    """Depth at the head and hands of the synthetic studio's stereo frames, per variant.

    Error = |median depth over the central half of the true box - (true centre depth - the
    surface-to-centre offset)|, pooled over the in-view frames ``45, 45 + step, ...``.
    """
    from ..evaluation import in_view
    from ..synth import SyntheticSource

    data = []
    for name in scenarios:
        src = SyntheticSource(name, kind="stereo", frames=300, seed=seed)
        cal = src.calibration
        for i in range(45, 300, step):
            f = src.render(i)
            g = src.ground_truth(i)
            if in_view(g, (cal.width, cal.height)):
                data.append((cal, f, g))
    rows = []
    for label, kw in variants:
        opts = replace(StereoOptions(), **kw)
        stages: dict[int, StereoDepth] = {}
        errs: dict[str, list[float]] = {"head": [], "hand": []}
        for cal, f, g in data:
            st = stages.setdefault(id(cal), StereoDepth(cal, opts))
            z = st.process(f).depth_m
            for j, off in (("head", face_behind_m), ("left_hand", skin_behind_m),
                           ("right_hand", skin_behind_m)):
                gj = g.joints.get(j)
                if gj is None or not gj.visible or gj.box is None:
                    continue
                x, y, w, h = gj.box
                cx, cy = x + w / 2, y + h / 2
                patch = z[int(max(0, cy - h / 4)):int(cy + h / 4) + 1,
                          int(max(0, cx - w / 4)):int(cx + w / 4) + 1]
                v = patch[np.isfinite(patch)]
                e = abs(float(np.median(v)) - (gj.xyz[2] - off)) if v.size else float("nan")
                errs["head" if j == "head" else "hand"].append(e)
        h, a = np.array(errs["head"]), np.array(errs["hand"])
        rows.append({"variant": label, "frames": len(data),
                     "head_median": float(np.nanmedian(h)), "head_p90": float(np.nanpercentile(h, 90)),
                     "hand_median": float(np.nanmedian(a)), "hand_p90": float(np.nanpercentile(a, 90)),
                     "hand_over_4cm": float(np.mean(a > 0.04)),
                     "hand_no_depth": float(np.mean(np.isnan(a)))})
    return rows


def format_studio(rows: Sequence[dict]) -> str:
    lines = ["| variant | head median cm | head p90 cm | hands median cm | hands p90 cm | "
             "hands > 4 cm | hands without depth |", "|" + "---|" * 7]
    for r in rows:
        lines.append(f"| {r['variant']} | {100 * r['head_median']:.1f} | {100 * r['head_p90']:.1f} | "
                     f"{100 * r['hand_median']:.1f} | {100 * r['hand_p90']:.1f} | "
                     f"{100 * r['hand_over_4cm']:.0f} % | {100 * r['hand_no_depth']:.0f} % |")
    return "\n".join(lines)


def format_rows(rows: Sequence[dict]) -> str:
    head = ("| variant | total ms (median) | best ms | CPU ms | disparity ms | valid | within 5 % | >10 % off | median rel. "
            "error | face valid | hand valid | torso 1.6 m bias | face 1.5 m bias | hand 0.6 m bias | "
            "wall 3.8 m bias |")
    lines = [head, "|" + "---|" * 15]
    for r in rows:
        lines.append(
            f"| {r['variant']} | {r['ms_total']:.1f} | {r['ms_best']:.1f} | {r['cpu_ms']:.1f} | "
            f"{r['ms_disparity']:.1f} | "
            f"{100 * r['valid']:.1f} % | {100 * r['within5']:.1f} % | {100 * r['bad10']:.1f} % | "
            f"{100 * r['median_rel']:.2f} % | {100 * r['valid_face']:.0f} % | "
            f"{100 * r['valid_hand']:.0f} % | {100 * r['bias_torso']:.2f} % | "
            f"{100 * r['bias_face']:.2f} % | "
            f"{100 * r['bias_hand']:.2f} % | {100 * r['bias_wall']:.2f} % |")
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m tracker.depth",
                                description="Stereo depth: time the default, or sweep the options.")
    p.add_argument("--sweep", action="store_true", help="compare the option variants (slow)")
    p.add_argument("--studio", action="store_true",
                   help="depth at the synthetic studio's heads and hands, per variant (slow)")
    p.add_argument("--repeats", type=int, default=30)
    a = p.parse_args(argv)
    print(f"CPU: {cpu_description()}; OpenCV {cv2.__version__}, {cv2.getNumThreads()} threads")
    if a.studio:
        print(format_studio(studio_accuracy()))
    if a.sweep:
        print(format_rows(sweep(repeats=a.repeats)))
    if not (a.sweep or a.studio):
        ms = bench_stereo(repeats=a.repeats)
        print("stereo depth at 640x480, median ms: "
              + ", ".join(f"{k} {v:.2f}" for k, v in ms.items()))
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
