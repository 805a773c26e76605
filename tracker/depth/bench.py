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
from .stereo import StereoDepth, StereoOptions, compute_disparity, depth_to_disparity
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


# --------------------------------------------------------------------------- edge quality
@dataclass(frozen=True)
class EdgeOptions:
    """How depth-edge quality is scored, in full-resolution disparity pixels.

    A true depth discontinuity is a 4-neighbour pair whose true disparities differ by more than
    ``jump_px``; the pixels within ``band_px`` of one are "near edges", the rest "away". A pixel
    is bad when its disparity is off by more than ``bad_px`` (Middlebury's "bad 2.0"); a pixel on
    the far side of an edge (its true disparity ``jump_px`` below the largest within
    ``band_px``) whose estimate is more than ``bad_px`` too near is *fattened*: it took the
    nearer surface's depth.
    """

    jump_px: float = 4.0
    band_px: int = 15
    bad_px: float = 2.0

    def __post_init__(self) -> None:
        if self.jump_px <= 0 or self.band_px < 1 or self.bad_px <= 0:
            raise ValueError("EdgeOptions: jump_px and bad_px must be > 0, band_px >= 1")


def edge_counts(est: np.ndarray, truth: np.ndarray, options: EdgeOptions = EdgeOptions()
                ) -> dict[str, float]:
    """Raw counts for :func:`edge_summary` of one disparity map against its truth (both in the
    same pixels, larger = nearer, NaN = unknown)."""
    o = options
    known = np.isfinite(truth)
    t0 = np.where(known, truth, np.float32(-1e6)).astype(np.float32)
    near_edge = np.zeros(truth.shape, bool)
    for ax in (0, 1):
        a = np.take(t0, np.arange(t0.shape[ax] - 1), axis=ax)
        b = np.take(t0, np.arange(1, t0.shape[ax]), axis=ax)
        both = (a > -1e5) & (b > -1e5)
        hi_a = both & (a - b > o.jump_px)
        hi_b = both & (b - a > o.jump_px)
        sl_a = [slice(None)] * 2
        sl_b = [slice(None)] * 2
        sl_a[ax] = slice(0, t0.shape[ax] - 1)
        sl_b[ax] = slice(1, t0.shape[ax])
        near_edge[tuple(sl_a)] |= hi_a
        near_edge[tuple(sl_b)] |= hi_b
    dist = cv2.distanceTransform((~near_edge).view(np.uint8), cv2.DIST_L2, 5)
    k = 2 * o.band_px + 1
    local_max = cv2.dilate(t0, np.ones((k, k), np.uint8))
    band = known & (dist <= o.band_px)
    away = known & ~band
    valid = np.isfinite(est)
    with np.errstate(invalid="ignore"):
        err = est - truth
        bad = valid & known & (np.abs(err) > o.bad_px)
        far = band & (truth < local_max - o.jump_px) & ~near_edge
        fat = far & valid & (err > o.bad_px)
    return {"edge_px": float(near_edge.sum()), "band": float(band.sum()),
            "band_valid": float((band & valid).sum()), "band_bad": float((band & bad).sum()),
            "away": float(away.sum()), "away_valid": float((away & valid).sum()),
            "away_bad": float((away & bad).sum()), "far": float(far.sum()),
            "fat": float(fat.sum()),
            "fat_p90": float(np.percentile(dist[fat], 90)) if fat.any() else 0.0}


def edge_summary(counts: Sequence[dict[str, float]]) -> dict[str, float]:
    """Pooled edge quality: ``fat_width`` = fattened pixels per true edge pixel (for a vertical
    edge, the mean width in px of the band that took the nearer depth), ``fat_p90`` (px from the
    edge, the worst frame's), bad and valid rates near edges and away."""
    tot = {k: sum(c[k] for c in counts) for k in counts[0] if k != "fat_p90"}
    r = lambda a, b: tot[a] / max(1.0, tot[b])  # noqa: E731
    return {"fat_width": r("fat", "edge_px"), "fat_far": r("fat", "far"),
            "fat_p90": max(c["fat_p90"] for c in counts),
            "band_bad": r("band_bad", "band_valid"), "band_valid": r("band_valid", "band"),
            "away_bad": r("away_bad", "away_valid"), "away_valid": r("away_valid", "away")}


def studio_truth(src, i: int) -> tuple[Frame, np.ndarray]:
    """Frame ``i`` of a stereo :class:`~tracker.synth.SyntheticSource` and the true depth (m) at
    each raw left pixel (the room with the people's layer at the frame's own time; inf = none)."""
    frame = src.render(i)
    view = src.views[0]
    z = view.bg_z.astype(np.float32, copy=True)
    hit = src._layer_cache.get(i)
    layer = hit[1] if hit is not None else None
    if layer is not None and layer.roi is not None:
        u0, v0, u1, v1 = layer.roi
        np.minimum(z[v0:v1, u0:u1], layer.z, out=z[v0:v1, u0:u1])
    cam = view.cam
    if cam.map_x is not None:
        z = cv2.remap(z, cam.map_x, cam.map_y, cv2.INTER_NEAREST, borderMode=cv2.BORDER_REPLICATE)
    return frame, z


EDGE_VARIANTS: tuple[tuple[str, dict], ...] = (
    ("no edge check (session 3)", {"edge_check": False}),
    ("default (edge check)", {}),
    ("full left-right check, no edge check", {"lr_check": "full", "edge_check": False}),
    ("full left-right check + edge check", {"lr_check": "full"}),
    ("edge check, 3 passes", {"edge_passes": 3}),
)

#: the studio's scoring: 3 full-resolution px is 1.2 px at the stage's 0.4 processing scale
STUDIO_EDGES = EdgeOptions(bad_px=3.0)


def studio_edges(scenarios: Sequence[str] = ("calm", "cross", "lights", "gestures", "skin"),
                 step: int = 25, seed: int = 7, first: int = 30,
                 variants: Sequence[tuple[str, dict]] = EDGE_VARIANTS,
                 options: EdgeOptions = STUDIO_EDGES) -> list[dict]:
    """Edge quality of the stereo stage on the studio's frames ``first, first + step, ...``
    (truth: :func:`studio_truth`, in the working range), per scenario and variant."""
    from ..synth import SyntheticSource

    rows = []
    for name in scenarios:
        src = SyntheticSource(name, kind="stereo", frames=300, seed=seed)
        data = [studio_truth(src, i) for i in range(first, 300, step)]
        for label, kw in variants:
            opts = replace(StereoOptions(), **kw)
            st = StereoDepth(src.calibration, opts)
            Q = st.rect.Q
            counts = []
            for f, z in data:
                zt = np.where((z >= opts.min_depth_m) & (z <= opts.max_depth_m), z, np.nan)
                with np.errstate(invalid="ignore", divide="ignore"):
                    dt = np.asarray(depth_to_disparity(zt, Q), np.float32)
                    de = np.asarray(depth_to_disparity(st.process(f).depth_m, Q), np.float32)
                counts.append(edge_counts(de, dt, options))
            rows.append({"scenario": name, "variant": label, "frames": len(data),
                         **edge_summary(counts)})
    return rows


def middlebury_edges(variants: Sequence[tuple[str, dict]] = EDGE_VARIANTS,
                     options: EdgeOptions = EdgeOptions()) -> list[dict]:
    """Edge quality of :func:`compute_disparity` on Middlebury 2014 "Motorcycle" (scikit-image's
    copy, with ground truth), per variant."""
    from skimage import data as skdata

    left, right, gt = skdata.stereo_motorcycle()
    left = cv2.cvtColor(left, cv2.COLOR_RGB2GRAY)
    right = cv2.cvtColor(right, cv2.COLOR_RGB2GRAY)
    gt = np.asarray(gt, np.float32)
    rows = []
    for label, kw in variants:
        opts = replace(StereoOptions(min_disparity=0, num_disparities=80), **kw)
        d = compute_disparity(left, right, opts)
        rows.append({"scenario": "Motorcycle", "variant": label, "frames": 1,
                     **edge_summary([edge_counts(d, gt, options)])})
    return rows


def _markdown_table(head: str, lines: Sequence[str]) -> str:
    """A Markdown table: the header row ``head``, its separator (one ``---`` per column) and
    the body ``lines``."""
    return "\n".join([head, "|" + "---|" * (head.count("|") - 1), *lines])


def format_edges(rows: Sequence[dict]) -> str:
    head = ("| scenario | variant | fattening width px | far side fattened | fattened p90 px | "
            "near edges: bad | near edges: valid | away: bad | away: valid |")
    lines = []
    for r in rows:
        lines.append(f"| {r['scenario']} | {r['variant']} | {r['fat_width']:.2f} | "
                     f"{100 * r['fat_far']:.1f} % | {r['fat_p90']:.0f} | "
                     f"{100 * r['band_bad']:.1f} % | {100 * r['band_valid']:.1f} % | "
                     f"{100 * r['away_bad']:.1f} % | {100 * r['away_valid']:.1f} % |")
    return _markdown_table(head, lines)


def tracker_ab(scenarios: Sequence[str], seed: int, cache: str | None,
               variants: Sequence[tuple[str, dict]] = EDGE_VARIANTS[:2],
               frames: int = 300) -> list[dict]:
    """The tracker (default configuration) on stereo studio scenarios with each depth variant
    (``StereoOptions`` overrides), in one process: head and hands accuracy, pixel and 3D errors.

    Renders through ``bodydesk bench``'s cache (``{scenario}_stereo_{frames}_{seed}``)."""
    from ..commands.bench import render
    from ..evaluation import evaluate
    from ..pipeline import Tracker, TrackerOptions

    rows = []
    for name in scenarios:
        cal, fs, gt, _, fps = render(name, "stereo", frames, seed=seed, cache=cache)
        for label, kw in variants:
            tr = Tracker(cal, replace(TrackerOptions(), stereo=replace(StereoOptions(), **kw)))
            preds = [tr.process(f).frame_json() for f in fs]
            rep = evaluate(gt, preds, fps=fps, labels=None)
            row = {"scenario": name, "seed": seed, "variant": label}
            for j in ("head", "left_hand", "right_hand", "left_elbow", "right_elbow"):
                sc = rep.joints.get(j)
                row[j] = None if sc is None else sc.to_dict()
            rows.append(row)
    return rows


def speed_ab(cache: str | None, frames: int = 300, scenario: str = "calm", seed: int = 7,
             variants: Sequence[tuple[str, dict]] = EDGE_VARIANTS[:2]) -> list[dict]:
    """The whole stereo tracker (default configuration) with each depth variant, interleaved
    frame by frame in one process (so that other jobs' load hits them alike): wall and CPU ms
    per frame, and the depth stage's ms."""
    from ..commands.bench import render
    from ..pipeline import Tracker, TrackerOptions

    cal, fs, _, _, _ = render(scenario, "stereo", frames, seed=seed, cache=cache)
    trs = [Tracker(cal, replace(TrackerOptions(), stereo=replace(StereoOptions(), **kw)), seed=0)
           for _, kw in variants]
    for tr in trs:  # warm-up
        for f in fs[:10]:
            tr.process(f)
    trs = [Tracker(cal, replace(TrackerOptions(), stereo=replace(StereoOptions(), **kw)), seed=0)
           for _, kw in variants]
    wall: list[list[float]] = [[] for _ in trs]
    cpu: list[list[float]] = [[] for _ in trs]
    depth: list[list[float]] = [[] for _ in trs]
    for f in fs:
        for k, tr in enumerate(trs):
            c0, t0 = time.process_time(), time.perf_counter()
            r = tr.process(f)
            wall[k].append((time.perf_counter() - t0) * 1e3)
            cpu[k].append((time.process_time() - c0) * 1e3)
            depth[k].append(float(r.timings_ms.get("depth", float("nan"))))
    return [{"variant": label, "wall_ms": float(np.mean(wall[k])),
             "cpu_ms": float(np.mean(cpu[k])), "depth_ms": float(np.nanmean(depth[k])),
             "depth_median_ms": float(np.nanmedian(depth[k]))}
            for k, (label, _) in enumerate(variants)]


def format_ab(rows: Sequence[dict]) -> str:
    def pct(v):
        return "-" if v is None or v.get("accuracy") is None else f"{100 * v['accuracy']:.1f}"

    def px(v):
        return "-" if v is None or v.get("mean_px") is None else f"{v['mean_px']:.1f}"

    def cm(v):
        return "-" if v is None or v.get("median_3d_m") is None else f"{100 * v['median_3d_m']:.1f}"

    head = ("| scenario | seed | variant | head % | head px | head 3D cm | L hand % | R hand % | "
            "L/R hand px | L/R hand 3D cm | L/R elbow 3D cm |")
    lines = []
    for r in rows:
        lines.append(f"| {r['scenario']} | {r['seed']} | {r['variant']} | {pct(r['head'])} | "
                     f"{px(r['head'])} | {cm(r['head'])} | {pct(r['left_hand'])} | "
                     f"{pct(r['right_hand'])} | {px(r['left_hand'])}/{px(r['right_hand'])} | "
                     f"{cm(r['left_hand'])}/{cm(r['right_hand'])} | "
                     f"{cm(r['left_elbow'])}/{cm(r['right_elbow'])} |")
    return _markdown_table(head, lines)


def format_studio(rows: Sequence[dict]) -> str:
    head = ("| variant | head median cm | head p90 cm | hands median cm | hands p90 cm | "
            "hands > 4 cm | hands without depth |")
    lines = []
    for r in rows:
        lines.append(f"| {r['variant']} | {100 * r['head_median']:.1f} | {100 * r['head_p90']:.1f} | "
                     f"{100 * r['hand_median']:.1f} | {100 * r['hand_p90']:.1f} | "
                     f"{100 * r['hand_over_4cm']:.0f} % | {100 * r['hand_no_depth']:.0f} % |")
    return _markdown_table(head, lines)


def format_rows(rows: Sequence[dict]) -> str:
    head = ("| variant | total ms (median) | best ms | CPU ms | disparity ms | valid | within 5 % | >10 % off | median rel. "
            "error | face valid | hand valid | torso 1.6 m bias | face 1.5 m bias | hand 0.6 m bias | "
            "wall 3.8 m bias |")
    lines = []
    for r in rows:
        lines.append(
            f"| {r['variant']} | {r['ms_total']:.1f} | {r['ms_best']:.1f} | {r['cpu_ms']:.1f} | "
            f"{r['ms_disparity']:.1f} | "
            f"{100 * r['valid']:.1f} % | {100 * r['within5']:.1f} % | {100 * r['bad10']:.1f} % | "
            f"{100 * r['median_rel']:.2f} % | {100 * r['valid_face']:.0f} % | "
            f"{100 * r['valid_hand']:.0f} % | {100 * r['bias_torso']:.2f} % | "
            f"{100 * r['bias_face']:.2f} % | "
            f"{100 * r['bias_hand']:.2f} % | {100 * r['bias_wall']:.2f} % |")
    return _markdown_table(head, lines)


def main(argv: Sequence[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m tracker.depth",
                                description="Stereo depth: time the default, or sweep the options.")
    p.add_argument("--sweep", action="store_true", help="compare the option variants (slow)")
    p.add_argument("--studio", action="store_true",
                   help="depth at the synthetic studio's heads and hands, per variant (slow)")
    p.add_argument("--edges", action="store_true",
                   help="depth-edge quality (fattening, bad pixels near and away from edges) on "
                        "the studio and Middlebury Motorcycle, per variant (slow)")
    p.add_argument("--seed", type=int, default=7, help="studio seed for --edges and --tracker")
    p.add_argument("--tracker", nargs="+", metavar="SCENARIO",
                   help="track these stereo scenarios with and without the edge check")
    p.add_argument("--cache", help="rendering cache folder for --tracker (as bodydesk bench)")
    p.add_argument("--speed-ab", action="store_true",
                   help="the stereo tracker's ms per frame with and without the edge check, "
                        "interleaved in one process (studio calm)")
    p.add_argument("--repeats", type=int, default=30)
    a = p.parse_args(argv)
    print(f"CPU: {cpu_description()}; OpenCV {cv2.__version__}, {cv2.getNumThreads()} threads")
    if a.studio:
        print(format_studio(studio_accuracy()))
    if a.edges:
        print(format_edges(studio_edges(seed=a.seed) + middlebury_edges()))
    if a.speed_ab:
        rows = speed_ab(a.cache, seed=a.seed)
        print(f"load average {os.getloadavg()[0]:.1f}")
        for r in rows:
            print(f"{r['variant']}: wall {r['wall_ms']:.2f} ms/frame, CPU {r['cpu_ms']:.2f} "
                  f"ms/frame, depth stage mean {r['depth_ms']:.2f} / median "
                  f"{r['depth_median_ms']:.2f} ms")
        print(f"ratio new/old: wall {rows[1]['wall_ms'] / rows[0]['wall_ms']:.3f}, CPU "
              f"{rows[1]['cpu_ms'] / rows[0]['cpu_ms']:.3f}")
    if a.tracker:
        print(format_ab(tracker_ab(a.tracker, a.seed, a.cache)), flush=True)
    if a.sweep:
        print(format_rows(sweep(repeats=a.repeats)))
    if not (a.sweep or a.studio or a.edges or a.tracker or a.speed_ab):
        ms = bench_stereo(repeats=a.repeats)
        print("stereo depth at 640x480, median ms: "
              + ", ".join(f"{k} {v:.2f}" for k, v in ms.items()))
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
