"""A trivial baseline tracker: Haar frontal-face detection alone, on every frame.

The head is the centre of the largest detected face; its 3D point comes from the depth at the
face (the median over the box's centre, pushed back to the head's centre) when there is depth.
Hands, elbows, shoulders and torso are never reported. It exists to give the evaluation a floor:
``python -m tracker.baseline`` prints its eval table for every synthetic scenario.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from dataclasses import dataclass
from typing import Sequence

import cv2
import numpy as np

from .calib import Calibration
from .errors import ConfigError
from .evaluation import EvalReport, evaluate, summary_table
from .types import JOINTS, Frame, JointEstimate, Status, TrackResult


@dataclass(frozen=True)
class BaselineOptions:
    cascade: str = "haarcascade_frontalface_default.xml"
    scale_factor: float = 1.1
    min_neighbors: int = 5
    min_face_px: int = 24
    equalize: bool = False  # histogram-equalise first (off: it lost the face on the test frame)
    depth_patch: float = 0.5  # the central fraction of the face box whose median depth is used
    head_behind_face_m: float = 0.09  # the head's centre lies this far behind the face

    def __post_init__(self) -> None:
        if not self.scale_factor > 1.0:
            raise ConfigError(f"baseline options: scale_factor must be > 1, got {self.scale_factor}")
        if self.min_neighbors < 0 or self.min_face_px < 1:
            raise ConfigError("baseline options: min_neighbors >= 0 and min_face_px >= 1")
        if not 0 < self.depth_patch <= 1:
            raise ConfigError(f"baseline options: depth_patch must be in (0, 1], got {self.depth_patch}")
        if self.head_behind_face_m < 0:
            raise ConfigError("baseline options: head_behind_face_m must be >= 0")


def load_cascade(name: str) -> cv2.CascadeClassifier:
    path = cv2.data.haarcascades + name
    c = cv2.CascadeClassifier(path)
    if c.empty():
        raise ConfigError(f"{path}: the Haar cascade could not be loaded (is opencv-python-headless "
                          f"<5 installed?)")
    return c


def head_from_depth(box: tuple[float, float, float, float], depth_m: np.ndarray | None,
                    calibration: Calibration, patch: float, behind_m: float
                    ) -> tuple[float, float, float] | None:
    """The head centre's 3D point from the median depth of the face box's central patch."""
    if depth_m is None:
        return None
    x, y, w, h = box
    cx, cy = x + w / 2.0, y + h / 2.0
    hw, hh = max(1.0, w * patch / 2.0), max(1.0, h * patch / 2.0)
    H, W = depth_m.shape[:2]
    x0, x1 = int(max(0, math.floor(cx - hw))), int(min(W, math.ceil(cx + hw)))
    y0, y1 = int(max(0, math.floor(cy - hh))), int(min(H, math.ceil(cy + hh)))
    region = depth_m[y0:y1, x0:x1]
    vals = region[np.isfinite(region)]
    if vals.size == 0:
        return None
    z = float(np.median(vals)) + behind_m
    p = calibration.backproject(np.array([[cx, cy]]), z)[0]
    return float(p[0]), float(p[1]), float(p[2])


class HaarBaseline:
    """``process(frame, depth_m=None) -> TrackResult`` with only the head."""

    def __init__(self, calibration: Calibration, options: BaselineOptions | None = None,
                 depth_stage=None) -> None:
        self.calibration = calibration
        self.options = options or BaselineOptions()
        self._cascade = load_cascade(self.options.cascade)
        if depth_stage is None:
            from .depth import make_depth_stage

            depth_stage = make_depth_stage(calibration)
        self.depth_stage = depth_stage

    def detect(self, color: np.ndarray) -> tuple[float, float, float, float] | None:
        grey = cv2.cvtColor(color, cv2.COLOR_BGR2GRAY) if color.ndim == 3 else color
        o = self.options
        if o.equalize:
            grey = cv2.equalizeHist(grey)
        faces = self._cascade.detectMultiScale(grey, scaleFactor=o.scale_factor,
                                               minNeighbors=o.min_neighbors,
                                               minSize=(o.min_face_px, o.min_face_px))
        if len(faces) == 0:
            return None
        x, y, w, h = max(faces, key=lambda f: f[2] * f[3])
        return float(x), float(y), float(w), float(h)

    def process(self, frame: Frame) -> TrackResult:
        t0 = time.perf_counter()
        depth = None
        timings: dict[str, float] = {}
        if self.depth_stage is not None:
            res = self.depth_stage.process(frame)
            depth = res.depth_m
            timings["depth"] = (time.perf_counter() - t0) * 1e3
        t1 = time.perf_counter()
        box = self.detect(frame.color)
        timings["face"] = (time.perf_counter() - t1) * 1e3
        joints: dict[str, JointEstimate | None] = {n: None for n in JOINTS}
        if box is None:
            return TrackResult(frame_index=frame.index, t=frame.t, status=Status.NO_PERSON,
                               joints=joints, depth_m=depth, timings_ms=timings)
        x, y, w, h = box
        xyz = head_from_depth(box, depth, self.calibration, self.options.depth_patch,
                              self.options.head_behind_face_m)
        joints["head"] = JointEstimate(uv=(x + w / 2.0, y + h / 2.0), xyz=xyz, confidence=1.0)
        return TrackResult(frame_index=frame.index, t=frame.t, status=Status.TRACKING,
                           joints=joints, depth_m=depth, timings_ms=timings)


def run_on_source(source, frames: int | None = None,
                  options: BaselineOptions | None = None) -> list[TrackResult]:
    """Run the baseline over a source (anything with ``calibration`` and ``read()``)."""
    tracker = HaarBaseline(source.calibration, options)
    out = []
    while frames is None or len(out) < frames:
        f = source.read()
        if f is None:
            break
        out.append(tracker.process(f))
    return out


def evaluate_scenario(scenario: str, kind: str = "rgbd", frames: int = 300, seed: int = 0,
                      options: BaselineOptions | None = None, present: bool = False,
                      save: str | os.PathLike | None = None) -> EvalReport:
    """Render a synthetic scenario, run the baseline on it and score it.

    ``save``: a .jsonl path for the baseline's output (the output contract); the ground truth
    and the gesture labels go beside it (``.groundtruth.jsonl``, ``.gestures.json``).
    """
    from .synth import SyntheticSource

    src = SyntheticSource(scenario, kind=kind, frames=frames, seed=seed, present=present)
    try:
        results = run_on_source(src, frames, options)
        gt = [src.ground_truth(i) for i in range(len(results))]
        labels = src.gestures()
        if save is not None:  # the predictions, and the truth they were scored against
            base = os.fspath(save).removesuffix(".jsonl")
            with open(base + ".jsonl", "w", encoding="utf-8") as fh:
                for r in results:
                    fh.write(json.dumps(r.frame_json(), separators=(",", ":")) + "\n")
            with open(base + ".groundtruth.jsonl", "w", encoding="utf-8") as fh:
                for g in gt:
                    fh.write(json.dumps(g.to_json(), separators=(",", ":")) + "\n")
            with open(base + ".gestures.json", "w", encoding="utf-8") as fh:
                json.dump([{"name": x.name, "hand": x.hand, "start": x.start, "end": x.end}
                           for x in labels or []], fh)
        info = getattr(src, "info", None)
        fps = float(getattr(info, "fps", None) or 30.0)
        cal = src.calibration
        return evaluate(gt, results, fps=fps, labels=labels,
                        image_size=(int(cal.width), int(cal.height)))
    finally:
        close = getattr(src, "close", None)
        if close is not None:
            close()


def baseline_table(scenarios: Sequence[str] | None = None, kind: str = "rgbd", frames: int = 300,
                   seed: int = 0, progress=None, save_dir: str | os.PathLike | None = None) -> str:
    """The baseline's eval table over ``scenarios`` (default: every synthetic scenario).

    ``progress(name, report, seconds)`` is called after each scenario; with ``save_dir`` the
    predictions go to ``save_dir/KIND_SCENARIO.jsonl``.
    """
    if scenarios is None:
        from .synth import SCENARIOS

        scenarios = list(SCENARIOS)
    reports = {}
    for name in scenarios:
        t0 = time.perf_counter()
        save = None if save_dir is None else os.path.join(save_dir, f"{kind}_{name}.jsonl")
        reports[name] = evaluate_scenario(name, kind=kind, frames=frames, seed=seed, save=save)
        if progress is not None:
            progress(name, reports[name], time.perf_counter() - t0)
    return summary_table(reports)


def main(argv: Sequence[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m tracker.baseline",
                                description="Eval table of the Haar-face-only baseline on every "
                                            "synthetic scenario.")
    p.add_argument("--kind", choices=("rgbd", "stereo", "mono"), default="rgbd")
    p.add_argument("--frames", type=int, default=300)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--save", metavar="DIR", help="also write each scenario's predictions there")
    p.add_argument("scenarios", nargs="*", help="default: all")
    a = p.parse_args(argv)
    print(f"baseline (Haar face only, hands absent), kind {a.kind}, {a.frames} frames, "
          f"seed {a.seed}")
    def progress(name: str, rep: EvalReport, sec: float) -> None:
        print(f"  {name}: done in {sec:.0f} s", file=sys.stderr, flush=True)
        print(summary_table({name: rep}), file=sys.stderr, flush=True)

    print(baseline_table(a.scenarios or None, kind=a.kind, frames=a.frames, seed=a.seed,
                         progress=progress, save_dir=a.save))
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
