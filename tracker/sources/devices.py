"""The small device layer under the camera sources: one protocol, an OpenCV backend, a fake.

Camera sources (``camera:``, ``stereo:``, ``sbs:``) talk to a :class:`VideoDevice`:
``grab()`` latches a frame (fast, so two devices can be grabbed close together), ``retrieve()``
decodes it. :func:`open_device` picks the backend:

- the fake backend when fakes were installed with :func:`set_fake_devices` /
  :func:`fake_devices`, or when the environment variable ``BODYDESK_FAKE_DEVICES`` is set (so
  subprocess tests of ``bodydesk record`` can use it);
- otherwise :class:`OpenCVDevice` (``cv2.VideoCapture``).

``BODYDESK_FAKE_DEVICES`` lists fake cameras separated by ``;``, each ``ID:OPTIONS`` with ``ID`` a
camera index (``/dev/videoN`` is the same as ``N``) and ``OPTIONS`` comma-separated ``key=value``
pairs of :class:`FakeDeviceSpec` (``size=64x48``, ``fps=30``, ``video=PATH``,
``unplug_after=N``, ``stall_after=N``, ``resize_after=N``, ``resize_to=WxH``), e.g.
``BODYDESK_FAKE_DEVICES="0:size=320x240,fps=30;1:video=/tmp/clip.avi,unplug_after=40"``.
While fakes are active only the fake cameras exist.
"""

from __future__ import annotations

import contextlib
import glob
import os
import re
import sys
import threading
import time
from dataclasses import dataclass, fields
from typing import Iterator, Mapping, Protocol, runtime_checkable

import numpy as np

from ..errors import DeviceError

ENV_FAKE = "BODYDESK_FAKE_DEVICES"
#: how many camera indices are probed where /dev/video* cannot be listed
PROBE_INDICES = 8


@runtime_checkable
class VideoDevice(Protocol):
    """A camera as the sources see it."""

    name: str  # for messages, e.g. "/dev/video0" or "fake camera 0"

    def grab(self) -> bool:
        """Latch the next frame; False when the device delivered nothing (e.g. unplugged)."""

    def retrieve(self) -> np.ndarray | None:
        """The latched frame as HxWx3 uint8 BGR (or HxW grey), or None."""

    def release(self) -> None:
        """Free the device (also wakes up a ``grab`` stuck in a stalled device)."""

    @property
    def fps(self) -> float | None:
        """The device's nominal frame rate, when it says."""


DeviceId = int | str


def normalise_id(ident: DeviceId) -> DeviceId:
    """``"/dev/video3"`` and ``"3"`` -> ``3``; other paths stay strings."""
    if isinstance(ident, int):
        return ident
    s = str(ident).strip()
    if s.isdigit():
        return int(s)
    m = re.fullmatch(r"/dev/video(\d+)", s)
    if m:
        return int(m.group(1))
    return s


def device_label(ident: DeviceId) -> str:
    ident = normalise_id(ident)
    if isinstance(ident, int):
        return f"camera {ident} (/dev/video{ident})" if sys.platform.startswith("linux") \
            else f"camera {ident}"
    return f"camera {ident}"


# ---------------------------------------------------------------------------------------------
# OpenCV backend
# ---------------------------------------------------------------------------------------------

class OpenCVDevice:
    """A camera opened with ``cv2.VideoCapture`` (V4L2 on Linux)."""

    def __init__(self, ident: DeviceId, *, width: int | None = None, height: int | None = None,
                 fps: float | None = None) -> None:
        import cv2

        self.ident = normalise_id(ident)
        self.name = device_label(self.ident)
        linux = sys.platform.startswith("linux")
        api = cv2.CAP_V4L2 if linux else cv2.CAP_ANY
        target = self.ident
        node = f"/dev/video{target}" if isinstance(target, int) and linux else target
        if isinstance(node, str) and not os.path.exists(node):
            raise DeviceError(f"{self.name}: no such camera ({node} does not exist); plug it "
                              f"in, or run 'bodydesk sources' to list the cameras")
        with _quiet_opencv():
            self._cap = cv2.VideoCapture(target, api)
        if not self._cap.isOpened():
            self._cap.release()
            raise DeviceError(f"{self.name}: cannot open the camera (is it plugged in and not in "
                              f"use by another program?); run 'bodydesk sources' to list the "
                              f"cameras")
        # keep the driver's queue short: frames are stamped when grabbed, so a stale queued frame
        # would carry a wrong time (and add latency); ignored where unsupported
        self._cap.set(cv2.CAP_PROP_BUFFERSIZE, 1)
        if width:
            self._cap.set(cv2.CAP_PROP_FRAME_WIDTH, int(width))
        if height:
            self._cap.set(cv2.CAP_PROP_FRAME_HEIGHT, int(height))
        if fps:
            self._cap.set(cv2.CAP_PROP_FPS, float(fps))

    @property
    def fps(self) -> float | None:
        import cv2

        v = float(self._cap.get(cv2.CAP_PROP_FPS) or 0.0)
        return v if np.isfinite(v) and v > 0 else None

    def size(self) -> tuple[int, int]:
        import cv2

        return (int(self._cap.get(cv2.CAP_PROP_FRAME_WIDTH)),
                int(self._cap.get(cv2.CAP_PROP_FRAME_HEIGHT)))

    def grab(self) -> bool:
        return bool(self._cap.grab())

    def retrieve(self) -> np.ndarray | None:
        ok, img = self._cap.retrieve()
        return img if ok else None

    def release(self) -> None:
        self._cap.release()


@contextlib.contextmanager
def _quiet_opencv() -> Iterator[None]:
    """Keep OpenCV's own warnings about cameras that do not open off the user's terminal (our
    DeviceError says it better); restores the previous log level."""
    import cv2

    lg = getattr(cv2.utils, "logging", None)
    before = None
    if lg is not None:
        with contextlib.suppress(Exception):
            before = lg.getLogLevel()
            lg.setLogLevel(lg.LOG_LEVEL_ERROR)
    try:
        yield
    finally:
        if lg is not None and before is not None:
            with contextlib.suppress(Exception):
                lg.setLogLevel(before)


def _list_opencv_devices() -> list[tuple[DeviceId, str, tuple[int, int] | None]]:
    if sys.platform.startswith("linux"):
        paths = sorted(glob.glob("/dev/video*"),
                       key=lambda p: int(re.sub(r"\D", "", p) or 0))
        candidates: list[DeviceId] = [normalise_id(p) for p in paths]
    else:
        candidates = list(range(PROBE_INDICES))
    found = []
    for ident in candidates:
        try:
            dev = OpenCVDevice(ident)
        except DeviceError:
            continue
        try:
            size = dev.size()
        finally:
            dev.release()
        found.append((ident, dev.name, size if size[0] > 0 else None))
    return found


# ---------------------------------------------------------------------------------------------
# fake backend
# ---------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class FakeDeviceSpec:
    """How a fake camera behaves.

    It plays ``video`` (looping) or, without one, generates ``size`` frames: a gradient with a
    bright square moving one pixel a frame and the frame counter written into the first row
    (``row[0, :8]`` holds the counter's 8 little-endian bytes in channel 0), so tests can tell
    frames apart. ``fps`` > 0 paces ``grab()`` like a real camera. After ``unplug_after``
    frames ``grab()`` returns False for good; after ``stall_after`` frames it blocks (as a stalled
    USB camera does) until released; after ``resize_after`` frames the frames are ``resize_to``.
    """

    size: tuple[int, int] = (64, 48)
    fps: float = 30.0
    video: str | None = None
    unplug_after: int | None = None
    stall_after: int | None = None
    resize_after: int | None = None
    resize_to: tuple[int, int] = (32, 24)

    def __post_init__(self) -> None:
        for name in ("unplug_after", "stall_after", "resize_after"):
            v = getattr(self, name)
            if v is not None and (not isinstance(v, int) or v < 0):
                raise ValueError(f"{name} must be a whole number >= 0, got {v!r}")
        for name in ("size", "resize_to"):
            w, h = getattr(self, name)
            if w <= 0 or h <= 0:
                raise ValueError(f"{name} must be positive, got {w}x{h}")
        if not (self.fps >= 0):
            raise ValueError(f"fps must be >= 0, got {self.fps}")

    @staticmethod
    def parse(text: str) -> "FakeDeviceSpec":
        """``"size=64x48,fps=30,unplug_after=5"`` -> spec (ValueError naming the bad part)."""
        kw: dict = {}
        names = {f.name for f in fields(FakeDeviceSpec)}
        for part in filter(None, (p.strip() for p in text.split(","))):
            key, sep, val = part.partition("=")
            key = key.strip()
            if not sep or key not in names:
                raise ValueError(f"unknown fake device option {part!r} "
                                 f"(known: {', '.join(sorted(names))})")
            val = val.strip()
            if key in ("size", "resize_to"):
                m = re.fullmatch(r"(\d+)x(\d+)", val)
                if not m:
                    raise ValueError(f"{key} must be WxH, got {val!r}")
                kw[key] = (int(m.group(1)), int(m.group(2)))
            elif key == "fps":
                kw[key] = float(val)
            elif key == "video":
                kw[key] = val
            else:
                kw[key] = int(val)
        return FakeDeviceSpec(**kw)


def parse_fake_env(text: str) -> dict[DeviceId, FakeDeviceSpec]:
    """Parse ``BODYDESK_FAKE_DEVICES``; a DeviceError naming the variable on a bad entry."""
    out: dict[DeviceId, FakeDeviceSpec] = {}
    for entry in filter(None, (e.strip() for e in text.split(";"))):
        ident, _, opts = entry.partition(":")
        if not ident.strip():
            raise DeviceError(f"{ENV_FAKE}: entry {entry!r} has no camera id (expected ID:OPTIONS)")
        try:
            out[normalise_id(ident)] = FakeDeviceSpec.parse(opts)
        except ValueError as exc:
            raise DeviceError(f"{ENV_FAKE}: entry {entry!r}: {exc}") from None
    return out


def generated_frame(spec_size: tuple[int, int], counter: int) -> np.ndarray:
    """The fake camera's synthetic frame number ``counter`` (see :class:`FakeDeviceSpec`)."""
    w, h = spec_size
    yy, xx = np.mgrid[0:h, 0:w]
    img = np.empty((h, w, 3), np.uint8)
    img[..., 0] = (xx * 255 // max(w - 1, 1)).astype(np.uint8)
    img[..., 1] = (yy * 255 // max(h - 1, 1)).astype(np.uint8)
    img[..., 2] = 60
    s = max(2, min(w, h) // 6)
    x0 = counter % max(w - s, 1)
    y0 = (h - s) // 2
    img[y0:y0 + s, x0:x0 + s] = 255
    stamp = np.frombuffer(int(counter).to_bytes(8, "little"), np.uint8)
    n = min(8, w)
    img[0, :n, 0] = stamp[:n]
    return img


def frame_counter(img: np.ndarray) -> int:
    """Read back the counter :func:`generated_frame` wrote."""
    return int.from_bytes(bytes(img[0, :8, 0].tolist()), "little")


class FakeDevice:
    """A :class:`VideoDevice` for tests (see :class:`FakeDeviceSpec`)."""

    #: release() may be called while another thread is inside grab() (it wakes a stall)
    release_from_any_thread = True

    def __init__(self, ident: DeviceId, spec: FakeDeviceSpec) -> None:
        self.ident = normalise_id(ident)
        self.name = f"fake {device_label(self.ident)}"
        self.spec = spec
        self.grabbed = 0
        self._latched: np.ndarray | None = None
        self._released = threading.Event()
        self._next_due: float | None = None
        self._cap = None
        if spec.video is not None:
            import cv2

            if not os.path.isfile(spec.video):
                raise DeviceError(f"{self.name}: its video {spec.video} does not exist")
            self._cap = cv2.VideoCapture(spec.video)
            if not self._cap.isOpened():
                raise DeviceError(f"{self.name}: cannot play its video {spec.video}")

    @property
    def fps(self) -> float | None:
        return self.spec.fps or None

    def _pace(self) -> None:
        if not self.spec.fps:
            return
        now = time.monotonic()
        if self._next_due is None or now - self._next_due > 1.0 / self.spec.fps:
            self._next_due = now
        elif self._next_due > now:
            self._released.wait(self._next_due - now)
        self._next_due += 1.0 / self.spec.fps

    def grab(self) -> bool:
        sp = self.spec
        if self._released.is_set():
            return False
        if sp.unplug_after is not None and self.grabbed >= sp.unplug_after:
            return False
        if sp.stall_after is not None and self.grabbed >= sp.stall_after:
            self._released.wait()  # stuck until release(), as a stalled USB camera
            return False
        self._pace()
        size = sp.resize_to if (sp.resize_after is not None and self.grabbed >= sp.resize_after) \
            else sp.size
        if self._cap is not None:
            import cv2

            ok, img = self._cap.read()
            if not ok:
                self._cap.set(cv2.CAP_PROP_POS_FRAMES, 0)
                ok, img = self._cap.read()
                if not ok:
                    return False
            if sp.resize_after is not None and self.grabbed >= sp.resize_after:
                img = cv2.resize(img, size)
        else:
            img = generated_frame(size, self.grabbed)
        self._latched = img
        self.grabbed += 1
        return True

    def retrieve(self) -> np.ndarray | None:
        img, self._latched = self._latched, None
        return img

    def release(self) -> None:
        self._released.set()
        if self._cap is not None:
            self._cap.release()


_fakes: dict[DeviceId, FakeDeviceSpec] | None = None
_fakes_lock = threading.Lock()


def set_fake_devices(specs: Mapping[DeviceId, FakeDeviceSpec | str] | None) -> None:
    """Use fake cameras (``None`` goes back to the environment / OpenCV)."""
    global _fakes
    with _fakes_lock:
        if specs is None:
            _fakes = None
        else:
            _fakes = {normalise_id(k): (v if isinstance(v, FakeDeviceSpec)
                                        else FakeDeviceSpec.parse(v)) for k, v in specs.items()}


@contextlib.contextmanager
def fake_devices(specs: Mapping[DeviceId, FakeDeviceSpec | str]) -> Iterator[None]:
    """``with fake_devices({0: FakeDeviceSpec()}): ...`` (restores the previous setting)."""
    global _fakes
    before = _fakes
    set_fake_devices(specs)
    try:
        yield
    finally:
        with _fakes_lock:
            _fakes = before


def active_fakes() -> dict[DeviceId, FakeDeviceSpec] | None:
    """The fake cameras in use, or None for real ones."""
    with _fakes_lock:
        if _fakes is not None:
            return dict(_fakes)
    env = os.environ.get(ENV_FAKE)
    if env is not None and env.strip():
        return parse_fake_env(env)
    return None


def open_device(ident: DeviceId, **options) -> VideoDevice:
    """Open a camera through the active backend; DeviceError naming it if it is not there."""
    fakes = active_fakes()
    ident = normalise_id(ident)
    if fakes is not None:
        if ident not in fakes:
            have = ", ".join(str(k) for k in fakes) or "none"
            raise DeviceError(f"{device_label(ident)}: no such camera (fake cameras: {have}); "
                              f"run 'bodydesk sources' to list the cameras")
        return FakeDevice(ident, fakes[ident])
    return OpenCVDevice(ident, **options)


def list_devices() -> list[tuple[DeviceId, str, tuple[int, int] | None]]:
    """``(id, name, (width, height) or None)`` of every camera that opens."""
    fakes = active_fakes()
    if fakes is not None:
        return [(k, f"fake {device_label(k)}", v.size) for k, v in fakes.items()]
    return _list_opencv_devices()
