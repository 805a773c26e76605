"""Fake sources for the GUI tests: a scripted scene with known joints, and ways to fail.

:class:`ScriptedSource` renders a tiny RGB-D scene (a grey room at 3.5 m; a head and two hands as
discs at about 2 m) whose joints follow known trajectories (:func:`truth`), and can be told to
fail, stall or change its frame size after some frames, like a camera being unplugged.
"""

from __future__ import annotations

import math
import threading
import time
from dataclasses import dataclass

import numpy as np

from tracker.calib import Calibration
from tracker.errors import DeviceError
from tracker.sources.base import Source, SourceInfo
from tracker.types import JOINTS, Frame

W, H = 320, 240
CAL = Calibration.from_fov("rgbd", W, H, 60.0, depth_scale=0.001)


def truth(index: int) -> dict[str, np.ndarray]:
    """Camera-frame metres of the eight joints at frame ``index`` (hands circling)."""
    a = index * 0.15
    head = np.array([0.0, -0.25, 2.0])
    torso = np.array([0.0, 0.15, 2.05])
    ls, rs = np.array([0.18, -0.05, 2.05]), np.array([-0.18, -0.05, 2.05])
    lh = np.array([0.35 + 0.1 * math.cos(a), 0.05 + 0.1 * math.sin(a), 1.8])
    rh = np.array([-0.35 - 0.1 * math.cos(a), 0.05 - 0.1 * math.sin(a), 1.8])
    le, re = (ls + lh) / 2 + [0.05, 0.08, 0.05], (rs + rh) / 2 + [-0.05, 0.08, 0.05]
    return dict(zip(JOINTS, (head, torso, ls, le, lh, rs, re, rh)))


def render(index: int, size: tuple[int, int] = (W, H)) -> tuple[np.ndarray, np.ndarray]:
    w, h = size
    color = np.full((h, w, 3), 90, np.uint8)
    depth = np.full((h, w), 3500, np.uint16)
    vv, uu = np.mgrid[0:h, 0:w]
    cal = CAL.scaled(w, h)
    for name, bgr, r in (("torso", (160, 90, 40), 0.2), ("head", (120, 160, 220), 0.1),
                         ("left_hand", (110, 150, 210), 0.05), ("right_hand", (110, 150, 210), 0.05)):
        p = truth(index)[name]
        u, v = cal.project(p[None])[0]
        rp = r * cal.fx / p[2]
        m = (uu - u) ** 2 + (vv - v) ** 2 <= rp * rp
        color[m] = bgr
        depth[m] = int(p[2] * 1000)
    return color, depth


@dataclass
class Faults:
    fail_after: int | None = None  # read() raises DeviceError (unplugged)
    stall_after: int | None = None  # read() blocks until close()
    resize_after: int | None = None  # frames come at half size


class ScriptedSource(Source):
    def __init__(self, spec: str = "fake:scripted", frames: int | None = None, fps: float = 30.0,
                 faults: Faults | None = None, realtime: bool = True) -> None:
        self.info = SourceInfo(spec=spec, kind="rgbd", description="scripted test scene",
                               live=frames is None, frames=frames, fps=fps)
        self.calibration = CAL
        self.frames = frames
        self.fps = fps
        self.faults = faults or Faults()
        self.realtime = realtime
        self._i = 0
        self._closed = threading.Event()
        self._next_t = time.monotonic()
        self.closed = False

    @property
    def seekable(self) -> bool:
        return self.frames is not None

    def seek(self, index: int) -> None:
        self._i = int(index)

    def read(self) -> Frame | None:
        f = self.faults
        if self.frames is not None and self._i >= self.frames:
            return None
        if f.fail_after is not None and self._i >= f.fail_after:
            raise DeviceError(f"{self.info.spec}: the camera was unplugged (test)")
        if f.stall_after is not None and self._i >= f.stall_after:
            self._closed.wait(30.0)
            return None
        if self.realtime:
            delay = self._next_t - time.monotonic()
            if delay > 0:
                time.sleep(delay)
            self._next_t = max(self._next_t + 1.0 / self.fps, time.monotonic())
        size = (W // 2, H // 2) if f.resize_after is not None and self._i >= f.resize_after else (W, H)
        color, depth = render(self._i, size)
        frame = Frame(index=self._i, t=self._i / self.fps, color=color, depth=depth)
        self._i += 1
        return frame

    def close(self) -> None:
        self.closed = True
        self._closed.set()


class StandInEngine:
    """A test double of ``tracker.pipeline.Tracker`` with known output.

    It reports the scripted scene's true joints, boxes and particles, so the GUI tests can check
    exactly where the overlays and the avatar go, and records every command it receives. The
    real tracker runs in test_real_pipeline.py, test_settings_live.py and test_startup.py.
    """

    def __init__(self, calibration: Calibration, options=None, seed: int = 0) -> None:
        self.calibration = calibration
        self.options = options
        self.commands: list[str] = []
        self.rng = np.random.default_rng(seed)

    def process(self, frame: Frame):
        from tracker.types import JointEstimate, Status, TargetView, TrackResult

        cal = self.calibration
        joints, targets = {}, []
        for name, xyz in truth(frame.index).items():
            uv = cal.project(xyz[None])[0]
            joints[name] = JointEstimate(uv=(float(uv[0]), float(uv[1])),
                                         xyz=tuple(float(x) for x in xyz), confidence=0.9)
            if name in ("head", "left_hand", "right_hand"):
                r = (0.1 if name == "head" else 0.05) * cal.fx / xyz[2]
                parts = uv + self.rng.normal(0, r / 2, (50, 2))
                wts = np.exp(-np.sum((parts - uv) ** 2, axis=1) / (r * r))
                targets.append(TargetView(name, (uv[0] - r, uv[1] - r, 2 * r, 2 * r),
                                          particles=parts, weights=wts / wts.sum(),
                                          depth_m=float(xyz[2])))
        depth = frame.depth.astype(np.float32) * np.float32(cal.depth_scale)
        depth[frame.depth == 0] = np.nan
        return TrackResult(frame_index=frame.index, t=frame.t, status=Status.TRACKING,
                           joints=joints, targets=tuple(targets), depth_m=depth,
                           foreground=frame.depth < 3000,
                           cluster_centres=np.array([joints["left_hand"].uv, joints["right_hand"].uv]))

    def reset(self) -> None:
        self.commands.append("reset")

    def relearn_background(self) -> None:
        self.commands.append("relearn")

    def update_options(self, options) -> None:
        self.commands.append("options")
        self.options = options
