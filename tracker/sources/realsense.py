"""Intel RealSense RGB-D cameras through ``pyrealsense2`` (the optional extra
``bodydesk[realsense]``).

Depth is aligned to the colour stream (``rs.align``), so ``Frame.depth`` is registered to
``Frame.color`` as the recording format requires; the colour intrinsics and the depth sensor's
scale make the calibration.
"""

from __future__ import annotations

import importlib
import time
from dataclasses import dataclass

import numpy as np

from ..calib import Calibration
from ..errors import DeviceError
from ..types import Frame
from .base import Source, SourceInfo

INSTALL_HINT = "pip install 'bodydesk[realsense]'"


@dataclass(frozen=True)
class RealSenseOptions:
    width: int = 640
    height: int = 480
    fps: int = 30
    timeout_ms: int = 2000

    def __post_init__(self) -> None:
        for name in ("width", "height", "fps", "timeout_ms"):
            if int(getattr(self, name)) <= 0:
                raise ValueError(f"RealSenseOptions.{name} must be positive")


def import_pyrealsense2():
    """The ``pyrealsense2`` module, or a DeviceError saying what to install."""
    try:
        return importlib.import_module("pyrealsense2")
    except ImportError:
        raise DeviceError(f"realsense: the Intel RealSense driver (Python package pyrealsense2) "
                          f"is not installed; run {INSTALL_HINT}") from None


def list_realsense() -> list[tuple[str, str]]:
    """``(serial, name)`` of connected RealSense cameras; empty without pyrealsense2."""
    try:
        rs = importlib.import_module("pyrealsense2")
    except ImportError:
        return []
    out = []
    try:
        for dev in rs.context().query_devices():
            out.append((dev.get_info(rs.camera_info.serial_number),
                        dev.get_info(rs.camera_info.name)))
    except Exception:  # a driver error while listing is not worth failing the listing
        return out
    return out


class RealSenseSource(Source):
    """``realsense`` or ``realsense:SERIAL``: colour + depth aligned to colour."""

    def __init__(self, serial: str | None = None, *, spec: str | None = None,
                 opts: RealSenseOptions | None = None) -> None:
        rs = import_pyrealsense2()
        self._rs = rs
        self.opts = opts = opts or RealSenseOptions()
        spec = spec or ("realsense" if serial is None else f"realsense:{serial}")
        self.spec = spec
        devices = list(rs.context().query_devices())
        if not devices:
            raise DeviceError(f"{spec}: no Intel RealSense camera found; plug it into a USB 3 "
                              f"port and try again")
        cfg = rs.config()
        if serial:
            cfg.enable_device(serial)
        cfg.enable_stream(rs.stream.color, opts.width, opts.height, rs.format.bgr8, opts.fps)
        cfg.enable_stream(rs.stream.depth, opts.width, opts.height, rs.format.z16, opts.fps)
        self._pipe = rs.pipeline()
        try:
            profile = self._pipe.start(cfg)
        except RuntimeError as exc:
            raise DeviceError(f"{spec}: cannot start the camera at {opts.width}x{opts.height} "
                              f"{opts.fps} fps ({exc}); is another program using it?") from None
        self._align = rs.align(rs.stream.color)
        depth_scale = float(profile.get_device().first_depth_sensor().get_depth_scale())
        intr = profile.get_stream(rs.stream.color).as_video_stream_profile().get_intrinsics()
        K = np.array([[intr.fx, 0, intr.ppx], [0, intr.fy, intr.ppy], [0, 0, 1.0]])
        D = np.array(list(intr.coeffs)[:5] + [0.0] * (5 - len(list(intr.coeffs)[:5])))
        self.calibration = Calibration(kind="rgbd", width=int(intr.width),
                                       height=int(intr.height), K=K, D=D,
                                       depth_scale=depth_scale).validate(spec)
        name = devices[0].get_info(rs.camera_info.name)
        self.info = SourceInfo(spec=spec, kind="rgbd",
                               description=f"{name} ({intr.width}x{intr.height}, depth aligned "
                                           f"to colour)", live=True, fps=float(opts.fps))
        self._index = 0
        self._closed = False

    def read(self) -> Frame | None:
        if self._closed:
            return None
        try:
            frames = self._pipe.wait_for_frames(self.opts.timeout_ms)
        except RuntimeError:
            raise DeviceError(f"{self.spec}: no frame for {self.opts.timeout_ms / 1000:g} s "
                              f"(unplugged or stalled); reconnect the camera and reopen the "
                              f"source") from None
        t = time.monotonic()
        aligned = self._align.process(frames)
        c, d = aligned.get_color_frame(), aligned.get_depth_frame()
        if not c or not d:
            raise DeviceError(f"{self.spec}: the camera delivered a frame without colour or depth")
        color = np.array(np.asanyarray(c.get_data()), dtype=np.uint8, copy=True)
        depth = np.array(np.asanyarray(d.get_data()), dtype=np.uint16, copy=True)
        f = Frame(index=self._index, t=t, color=color, depth=depth)
        self._index += 1
        return f

    def close(self) -> None:
        if not self._closed:
            self._closed = True
            try:
                self._pipe.stop()
            except RuntimeError:
                pass
