"""Recordings (format version 1): a folder of PNG frames with its calibration and timestamps.

Layout (see ``docs/recording-format.md`` for every field)::

    meta.json          {"format": "recording", "version": 1, "kind": ..., "fps": ..., "frames": N}
    calib.yaml         OpenCV FileStorage YAML (mono may omit it: a 60 degree FOV is assumed)
    color/000000.png   8-bit BGR, the colour (stereo: left) camera, raw
    depth/000000.png   16-bit depth registered to color/, units of depth_scale (rgbd)
    right/000000.png   the right camera's raw image (stereo)
    timestamps.csv     frame,t
    groundtruth.jsonl  optional, one JSON object a frame
    gestures.json      optional, a list of scripted gesture labels

:class:`RecordingReader` validates everything it reads and raises
:class:`~tracker.errors.InputError` naming the file. It never opens a file outside the
recording's folder: file names are built from frame numbers, never taken from ``meta.json``,
and a symbolic link that leads out of the folder is refused.

:class:`RecordingWriter` keeps the folder a valid recording after every :meth:`~RecordingWriter.write`:
the images are written first (to a temporary name, then renamed), then the ``timestamps.csv``
(and ``groundtruth.jsonl``) line is appended and flushed, and last ``meta.json`` is replaced
atomically with the new frame count. A process killed at any moment therefore leaves a recording
of every frame whose ``write`` returned (the reader ignores surplus lines past ``frames``).

:class:`ThreadedRecordingWriter` runs a writer in a thread fed by a bounded queue: it never drops
a frame; when the disk cannot keep up and the queue is full, :meth:`~ThreadedRecordingWriter.submit`
blocks until there is room (so a live camera's driver drops frames instead, which shows as gaps
in ``timestamps.csv``) and the time spent waiting is counted in ``blocked_seconds``.
"""

from __future__ import annotations

import concurrent.futures as cf
import io
import json
import logging
import math
import operator
import os
import queue
import shutil
import stat
import struct
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterator, Mapping, Sequence

import numpy as np

from .calib import Calibration, CalibrationWriteError
from .errors import InputError
from .types import JOINTS, KINDS, Frame, GestureLabel, GroundTruthFrame, GroundTruthJoint

log = logging.getLogger(__name__)

FORMAT = "recording"
VERSION = 1
META = "meta.json"
CALIB = "calib.yaml"
TIMESTAMPS = "timestamps.csv"
GROUNDTRUTH = "groundtruth.jsonl"
GESTURES = "gestures.json"
#: image folders each kind has, in order (colour first)
FOLDERS: dict[str, tuple[str, ...]] = {
    "rgbd": ("color", "depth"),
    "stereo": ("color", "right"),
    "mono": ("color",),
}
GESTURE_HANDS: tuple[str, ...] = ("left", "right", "both", "none")
ASSUMED_NOTE = "no calib.yaml: assuming a 60 degree horizontal field of view"

_PNG_SIG = b"\x89PNG\r\n\x1a\n"
_PNG_END = b"IEND\xaeB`\x82"
_REQUIRED_META = ("format", "version", "kind", "fps", "frames")
#: meta.json and gestures.json are small; refuse to read a huge file posing as one
MAX_SMALL_FILE_BYTES = 1 << 20


def frame_name(i: int) -> str:
    """The file name of frame ``i`` in each image folder."""
    return f"{i:06d}.png"


@dataclass(frozen=True)
class RecordingMeta:
    """The validated contents of ``meta.json`` (unknown keys go to ``extra``)."""

    kind: str
    fps: float
    frames: int
    extra: Mapping[str, Any] = field(default_factory=dict)

    def to_json(self) -> dict:
        d: dict[str, Any] = {"format": FORMAT, "version": VERSION, "kind": self.kind,
                             "fps": float(self.fps), "frames": int(self.frames)}
        for k, v in self.extra.items():
            if k not in d:
                d[k] = v
        return d


# ---------------------------------------------------------------------------------------------
# validation helpers (pure functions)
# ---------------------------------------------------------------------------------------------

def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def _is_int(v: Any) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def parse_meta(data: Any, source: str) -> RecordingMeta:
    """Validate the decoded ``meta.json``; raise InputError naming ``source``."""
    if not isinstance(data, dict):
        raise InputError(f"{source}: must hold a JSON object, got {type(data).__name__}")
    missing = [k for k in _REQUIRED_META if k not in data]
    if missing:
        raise InputError(f"{source}: missing key{'s' if len(missing) > 1 else ''} "
                         f"{', '.join(repr(m) for m in missing)} (a recording's meta.json needs "
                         f"format, version, kind, fps and frames)")
    if data["format"] != FORMAT:
        raise InputError(f"{source}: 'format' is {data['format']!r}, expected {FORMAT!r}: "
                         f"this folder is not a bodydesk recording")
    if not _is_int(data["version"]) or data["version"] != VERSION:
        raise InputError(f"{source}: recording format version {data['version']!r} is not "
                         f"supported (this bodydesk reads version {VERSION}); update bodydesk")
    if data["kind"] not in KINDS:
        raise InputError(f"{source}: 'kind' is {data['kind']!r}, expected one of "
                         f"{', '.join(KINDS)}")
    if not _is_number(data["fps"]) or data["fps"] <= 0:
        raise InputError(f"{source}: 'fps' must be a positive number, got {data['fps']!r}")
    if not _is_int(data["frames"]) or data["frames"] < 0:
        raise InputError(f"{source}: 'frames' must be a whole number >= 0, got {data['frames']!r}")
    extra = {k: v for k, v in data.items() if k not in _REQUIRED_META}
    return RecordingMeta(kind=data["kind"], fps=float(data["fps"]), frames=int(data["frames"]),
                         extra=extra)


def parse_timestamps(text: str, frames: int, source: str) -> np.ndarray:
    """Parse ``timestamps.csv`` (``frame,t``) into a read-only float64 array of ``frames`` values.

    Lines past ``frames`` are ignored (a writer killed between appending a line and updating
    ``meta.json`` leaves one), including a last line cut short.
    """
    lines = text.splitlines()
    if not lines or lines[0].strip().replace(" ", "") != "frame,t":
        raise InputError(f"{source}: the first line must be the header 'frame,t'")
    rows = lines[1:]
    if len(rows) < frames:
        raise InputError(f"{source}: has {len(rows)} timestamp row{'s' if len(rows) != 1 else ''} "
                         f"but meta.json says {frames} frames")
    out = np.empty(frames, dtype=np.float64)
    for i in range(frames):
        parts = rows[i].split(",")
        try:
            if len(parts) != 2:
                raise ValueError
            idx, t = int(parts[0]), float(parts[1])
        except ValueError:
            raise InputError(f"{source}: line {i + 2} is not 'frame,t': {rows[i][:60]!r}") from None
        if idx != i:
            raise InputError(f"{source}: line {i + 2} is for frame {idx}, expected frame {i}")
        if not math.isfinite(t):
            raise InputError(f"{source}: line {i + 2} has a non-finite time {parts[1].strip()!r}")
        out[i] = t
    if frames > 1 and np.any(np.diff(out) < 0):
        bad = int(np.argmax(np.diff(out) < 0)) + 1
        raise InputError(f"{source}: times go backwards at frame {bad}")
    out.flags.writeable = False
    return out


def _vec(v: Any, n: int, what: str) -> tuple[float, ...]:
    if not isinstance(v, list) or len(v) != n or not all(_is_number(x) for x in v):
        raise ValueError(f"{what} must be a list of {n} finite numbers")
    return tuple(float(x) for x in v)


def parse_ground_truth_line(d: Any, expect_frame: int) -> GroundTruthFrame:
    """Validate one decoded ``groundtruth.jsonl`` object (raises ValueError with the reason)."""
    if not isinstance(d, dict):
        raise ValueError("not a JSON object")
    for k in ("frame", "person", "joints"):
        if k not in d:
            raise ValueError(f"missing key {k!r}")
    if not _is_int(d["frame"]) or d["frame"] != expect_frame:
        raise ValueError(f"'frame' is {d['frame']!r}, expected {expect_frame}")
    if not isinstance(d["person"], bool):
        raise ValueError("'person' must be true or false")
    if not isinstance(d["joints"], dict):
        raise ValueError("'joints' must be an object")
    joints: dict[str, GroundTruthJoint] = {}
    for name, j in d["joints"].items():
        if name not in JOINTS:
            raise ValueError(f"unknown joint {name!r} (expected {', '.join(JOINTS)})")
        if not isinstance(j, dict):
            raise ValueError(f"joint {name!r} must be an object")
        for k in ("xyz", "uv"):
            if k not in j:
                raise ValueError(f"joint {name!r} is missing {k!r}")
        xyz = _vec(j["xyz"], 3, f"{name}.xyz")
        uv = _vec(j["uv"], 2, f"{name}.uv")
        visible = j.get("visible", True)
        if not isinstance(visible, bool):
            raise ValueError(f"{name}.visible must be true or false")
        box = j.get("box")
        if box is not None:
            box = _vec(box, 4, f"{name}.box")
            if box[2] < 0 or box[3] < 0:
                raise ValueError(f"{name}.box has a negative width or height")
        joints[name] = GroundTruthJoint(xyz=xyz, uv=uv, visible=visible, box=box)  # type: ignore[arg-type]
    return GroundTruthFrame(frame=expect_frame, person=d["person"], joints=joints)


def parse_gestures(data: Any, frames: int, source: str) -> list[GestureLabel]:
    """Validate the decoded ``gestures.json``."""
    if not isinstance(data, list):
        raise InputError(f"{source}: must hold a JSON list of gesture labels")
    out = []
    for n, g in enumerate(data):
        where = f"{source}: label {n}"
        if not isinstance(g, dict):
            raise InputError(f"{where} is not a JSON object")
        for k in ("name", "hand", "start", "end"):
            if k not in g:
                raise InputError(f"{where} is missing key {k!r}")
        if not isinstance(g["name"], str) or not g["name"]:
            raise InputError(f"{where}: 'name' must be a non-empty string")
        if g["hand"] not in GESTURE_HANDS:
            raise InputError(f"{where}: 'hand' is {g['hand']!r}, expected one of "
                             f"{', '.join(GESTURE_HANDS)}")
        if not (_is_int(g["start"]) and _is_int(g["end"]) and 0 <= g["start"] <= g["end"]):
            raise InputError(f"{where}: 'start' and 'end' must be frame numbers with start <= end")
        if g["end"] >= frames:
            raise InputError(f"{where}: ends at frame {g['end']} but the recording has "
                             f"{frames} frames")
        out.append(GestureLabel(name=g["name"], hand=g["hand"], start=g["start"], end=g["end"]))
    return out


def png_size(data: bytes) -> tuple[int, int] | None:
    """(width, height) from a PNG's header, or None if ``data`` does not start like a PNG."""
    if len(data) < 24 or data[:8] != _PNG_SIG or data[12:16] != b"IHDR":
        return None
    w, h = struct.unpack(">II", data[16:24])
    return int(w), int(h)


def decode_png(data: bytes, source: str, *, depth: bool) -> np.ndarray:
    """Decode a recording's PNG (BGR uint8, or uint16 depth); InputError naming ``source``."""
    import cv2

    if len(data) == 0:
        raise InputError(f"{source}: the image file is empty (0 bytes)")
    if png_size(data) is None:
        raise InputError(f"{source}: not a PNG image")
    if not data.rstrip(b"\x00").endswith(_PNG_END):
        raise InputError(f"{source}: the PNG image is truncated (no end marker); "
                         f"the recording was cut short while this frame was written")
    img = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_UNCHANGED)
    if img is None:
        raise InputError(f"{source}: the PNG image is corrupt and cannot be decoded")
    if depth:
        if img.dtype != np.uint16 or img.ndim != 2:
            raise InputError(f"{source}: a depth image must be 16-bit single-channel, got "
                             f"{img.dtype} with {1 if img.ndim == 2 else img.shape[2]} channel(s)")
        return img
    if img.dtype != np.uint8:
        raise InputError(f"{source}: a colour image must be 8-bit, got {img.dtype}")
    if img.ndim == 2:
        img = cv2.cvtColor(img, cv2.COLOR_GRAY2BGR)
    elif img.shape[2] == 4:
        img = cv2.cvtColor(img, cv2.COLOR_BGRA2BGR)
    return np.ascontiguousarray(img)


# ---------------------------------------------------------------------------------------------
# reader
# ---------------------------------------------------------------------------------------------

class RecordingGoneError(InputError):
    """The recording folder itself went away while it was read (deleted, moved, its disk
    removed): not one bad frame to skip, the end of the recording."""


class RecordingReader:
    """Read and validate a recording folder.

    Opening validates ``meta.json``, ``calib.yaml`` and ``timestamps.csv``; images are read on
    demand by :meth:`frame` (which raises on a bad image) or :meth:`__iter__` (which reports a bad
    frame in :attr:`problems` and the log, and skips it).
    """

    def __init__(self, path: str | os.PathLike) -> None:
        self.path = Path(path)
        if not self.path.is_dir():
            if self.path.exists():
                raise InputError(f"{self.path}: not a recording folder (it is a file)")
            raise InputError(f"{self.path}: recording folder not found")
        self._root = self.path.resolve()
        self.problems: list[str] = []
        self.calibration_note: str | None = None

        meta_path = self._inside(META)
        if not meta_path.is_file():
            raise InputError(f"{self.path / META}: not found; a recording folder needs meta.json "
                             f"(is {self.path} a recording?)")
        text = self._read_text(META, MAX_SMALL_FILE_BYTES)
        try:
            data = json.loads(text)
        except json.JSONDecodeError as exc:
            raise InputError(f"{self.path / META}: not valid JSON ({exc.msg} at line {exc.lineno})") from None
        self.meta = parse_meta(data, str(self.path / META))
        self.kind = self.meta.kind
        self.fps = self.meta.fps

        self.timestamps = parse_timestamps(self._read_text(TIMESTAMPS), self.meta.frames,
                                           str(self.path / TIMESTAMPS))

        calib_path = self._inside(CALIB)
        if calib_path.exists():
            self.calibration = Calibration.load(calib_path, kind=self.kind)
        elif self.kind == "mono":
            self.calibration = Calibration.assumed_mono(*self._guess_size())
            self.calibration_note = ASSUMED_NOTE
        else:
            raise InputError(f"{self.path / CALIB}: not found; a {self.kind} recording needs its "
                             f"calibration (only mono recordings may omit it)")
        for folder in FOLDERS[self.kind]:
            p = self._inside(folder)
            if self.meta.frames > 0 and not p.is_dir():
                raise InputError(f"{p}: image folder not found; a {self.kind} recording has "
                                 f"{' and '.join(f + '/' for f in FOLDERS[self.kind])}")

    # ------------------------------------------------------------------ file access
    def _inside(self, rel: str) -> Path:
        """``rel`` under the folder, refusing anything that resolves outside it."""
        p = self.path / rel
        try:
            resolved = p.resolve()
        except (OSError, RuntimeError) as exc:  # symlink loops
            raise InputError(f"{p}: cannot be resolved ({exc})") from None
        if not resolved.is_relative_to(self._root):
            raise InputError(f"{p}: leads outside the recording folder (to {resolved}); "
                             f"refusing to read it")
        return p

    def _read_bytes(self, rel: str, limit: int | None = None) -> bytes:
        p = self._inside(rel)
        try:
            st = p.stat()
            if stat.S_ISDIR(st.st_mode):
                raise IsADirectoryError
            if not stat.S_ISREG(st.st_mode):  # a FIFO or device would block or never end
                raise InputError(f"{p}: is not a regular file; refusing to read it")
            if limit is not None and st.st_size > limit:
                raise InputError(f"{p}: is {st.st_size} bytes, far too large for this file "
                                 f"(at most {limit}); is it really a recording's {p.name}?")
            return p.read_bytes()
        except FileNotFoundError:
            if not (self.path / META).is_file():
                raise RecordingGoneError(
                    f"{self.path}: the recording folder disappeared while it was read (deleted, "
                    f"moved or its disk removed); put it back and start again") from None
            raise InputError(f"{p}: not found") from None
        except IsADirectoryError:
            raise InputError(f"{p}: is a folder, expected a file") from None
        except OSError as exc:
            raise InputError(f"{p}: cannot be read ({exc.strerror or exc})") from None

    def _read_text(self, rel: str, limit: int | None = None) -> str:
        data = self._read_bytes(rel, limit)
        try:
            return data.decode("utf-8")
        except UnicodeDecodeError:
            raise InputError(f"{self.path / rel}: not UTF-8 text") from None

    def _optional_text(self, rel: str, limit: int | None = None) -> str | None:
        """The text of an optional file of the format, or None when the recording has none."""
        if not self._inside(rel).exists():
            return None
        return self._read_text(rel, limit)

    def _guess_size(self) -> tuple[int, int]:
        """Image size of a mono recording without calib.yaml: the first readable frame's, or
        meta.json's ``width``/``height``."""
        for i in range(self.meta.frames):
            try:
                size = png_size(self._read_bytes(f"color/{frame_name(i)}"))
            except InputError:
                continue
            if size is not None:
                return size
        w, h = self.meta.extra.get("width"), self.meta.extra.get("height")
        if _is_int(w) and _is_int(h) and w > 0 and h > 0:
            return int(w), int(h)
        raise InputError(f"{self.path}: a mono recording without calib.yaml needs at least one "
                         f"readable frame (or width and height in meta.json) to know its size")

    # ------------------------------------------------------------------ frames
    def __len__(self) -> int:
        return self.meta.frames

    def _image(self, folder: str, i: int, *, depth: bool) -> np.ndarray:
        rel = f"{folder}/{frame_name(i)}"
        src = str(self.path / rel)
        data = self._read_bytes(rel)
        cal = self.calibration
        # check the size in the PNG header before decoding (no decompression bombs)
        size = png_size(data)
        if size is not None and size != (cal.width, cal.height):
            why = ("assumed from the first frame" if self.calibration_note else "in calib.yaml")
            raise InputError(f"{src}: the image is {size[0]}x{size[1]} but the calibration "
                             f"({why}) is {cal.width}x{cal.height}")
        return decode_png(data, src, depth=depth)

    def frame(self, i: int) -> Frame:
        """Frame ``i`` (0-based); InputError naming the file for a missing or bad image."""
        i = operator.index(i)
        if not 0 <= i < self.meta.frames:
            raise IndexError(f"{self.path}: frame {i} out of range (0..{self.meta.frames - 1})")
        color = self._image("color", i, depth=False)
        depth = self._image("depth", i, depth=True) if self.kind == "rgbd" else None
        right = self._image("right", i, depth=False) if self.kind == "stereo" else None
        return Frame(index=i, t=float(self.timestamps[i]), color=color, depth=depth, right=right)

    def __iter__(self) -> Iterator[Frame]:
        for i in range(self.meta.frames):
            try:
                yield self.frame(i)
            except RecordingGoneError:
                raise
            except InputError as exc:
                msg = f"skipped frame {i}: {exc.message}"
                self.problems.append(msg)
                log.warning("%s", msg)

    # ------------------------------------------------------------------ labels
    def ground_truth(self) -> list[GroundTruthFrame] | None:
        """The per-frame ground truth from ``groundtruth.jsonl``, or None when there is none."""
        text = self._optional_text(GROUNDTRUTH)
        if text is None:
            return None
        src = str(self.path / GROUNDTRUTH)
        lines = text.splitlines()
        if len(lines) < self.meta.frames:
            raise InputError(f"{src}: has {len(lines)} lines but the recording has "
                             f"{self.meta.frames} frames (one line a frame)")
        out = []
        for i in range(self.meta.frames):
            try:
                out.append(parse_ground_truth_line(json.loads(lines[i]), i))
            except json.JSONDecodeError as exc:
                raise InputError(f"{src}: line {i + 1} is not valid JSON ({exc.msg})") from None
            except ValueError as exc:
                raise InputError(f"{src}: line {i + 1}: {exc}") from None
        return out

    def gestures(self) -> list[GestureLabel] | None:
        """The scripted gesture labels from ``gestures.json``, or None when there are none."""
        text = self._optional_text(GESTURES, MAX_SMALL_FILE_BYTES)
        if text is None:
            return None
        src = str(self.path / GESTURES)
        try:
            data = json.loads(text)
        except json.JSONDecodeError as exc:
            raise InputError(f"{src}: not valid JSON ({exc.msg} at line {exc.lineno})") from None
        return parse_gestures(data, self.meta.frames, src)

    def __repr__(self) -> str:
        return f"RecordingReader({str(self.path)!r}, kind={self.kind}, frames={len(self)})"


# ---------------------------------------------------------------------------------------------
# writer
# ---------------------------------------------------------------------------------------------

def _atomic_write(path: Path, data: bytes) -> None:
    tmp = path.with_name(f".{path.name}.tmp")
    with open(tmp, "wb") as f:
        f.write(data)
        f.flush()
    os.replace(tmp, path)


def png_params(level: int) -> list[int]:
    """OpenCV PNG settings for a compression ``level``: 0 stores raw (no filter, no zlib
    compression: fastest, largest); 1 (the default) uses the SUB filter with zlib's RLE strategy,
    about twice as fast as zlib's defaults on camera frames and depth maps for similar size
    (measured on 640x480 video frames: 8 ms instead of 13 ms, 276 kB instead of 222 kB; on Kinect
    depth: 2 ms instead of 4 ms, same size); 2-9 use OpenCV's adaptive filtering at that zlib
    level for smaller files."""
    import cv2

    level = int(level)
    if not 0 <= level <= 9:
        raise ValueError(f"PNG compression level must be 0-9, got {level}")
    if level == 0:
        return [cv2.IMWRITE_PNG_COMPRESSION, 0, cv2.IMWRITE_PNG_FILTER, cv2.IMWRITE_PNG_FILTER_NONE]
    if level == 1:
        return [cv2.IMWRITE_PNG_COMPRESSION, 1, cv2.IMWRITE_PNG_FILTER, cv2.IMWRITE_PNG_FILTER_SUB,
                cv2.IMWRITE_PNG_STRATEGY, cv2.IMWRITE_PNG_STRATEGY_RLE]
    return [cv2.IMWRITE_PNG_COMPRESSION, level]


def _encode_png(img: np.ndarray, params: list[int]) -> bytes:
    import cv2

    ok, buf = cv2.imencode(".png", img, params)
    if not ok:  # pragma: no cover - OpenCV failing to encode a valid array
        raise InputError("could not encode a frame as PNG")
    return buf.tobytes()


def prepare_output(path: Path, overwrite: bool) -> None:
    """Make ``path`` an empty folder; refuse a non-empty one unless ``overwrite``.

    With ``overwrite`` only an existing *recording* (a folder with a recording's meta.json) is
    deleted; any other non-empty folder is refused, so a typo cannot wipe unrelated files.
    """
    if path.is_symlink() or (path.exists() and not path.is_dir()):
        raise InputError(f"{path}: exists and is not a folder; choose another output folder")
    if path.is_dir() and any(path.iterdir()):
        if not overwrite:
            raise InputError(f"{path}: the folder exists and is not empty; choose another "
                             f"folder or pass --overwrite")
        try:
            data = json.loads((path / META).read_text(encoding="utf-8"))
            is_rec = isinstance(data, dict) and data.get("format") == FORMAT
        except (OSError, ValueError):
            is_rec = False
        if not is_rec:
            raise InputError(f"{path}: not a recording (no recording meta.json), so --overwrite "
                             f"will not delete it; empty it yourself or choose another folder")
        # a folder we may not delete in is found before anything is deleted, so a failed
        # --overwrite never leaves half of the old recording
        locked = [d for d in (path, *(q for q in path.rglob("*")
                                      if q.is_dir() and not q.is_symlink()))
                  if not os.access(d, os.W_OK | os.X_OK)]  # a symlink is removed, not followed
        if locked:
            raise InputError(f"{path}: cannot delete the old recording ({locked[0]} is read-only "
                             f"or not yours); nothing was deleted; choose another folder")
        try:
            shutil.rmtree(path)
        except OSError as exc:
            raise InputError(f"{path}: cannot delete the old recording ({exc.strerror or exc}); "
                             f"choose another folder") from None
    above = next((q for q in path.parents if q.exists()), None)
    if above is not None and not above.is_dir():
        raise InputError(f"{path}: {above} is a file, not a folder; choose another output folder")
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(f"{path}: cannot create the folder ({exc.strerror or exc}); choose a "
                         f"folder you may write in") from None


@dataclass(frozen=True)
class EncodedFrame:
    """A frame ready for :meth:`RecordingWriter.write_encoded`: its time, its PNGs (image folder,
    bytes) and its ground truth."""

    t: float
    pngs: tuple[tuple[str, bytes], ...]
    ground_truth: GroundTruthFrame | None = None


class RecordingWriter:
    """Write a recording frame by frame; the folder is a valid recording after every write.

    Use as a context manager. ``calibration`` must be of ``kind``; for mono an *assumed*
    calibration (``Calibration.assumed_mono``) is not written, so readers say it was assumed.
    """

    def __init__(self, path: str | os.PathLike, kind: str, calibration: Calibration, fps: float,
                 *, overwrite: bool = False, extra_meta: Mapping | None = None,
                 png_compression: int = 1) -> None:
        if kind not in KINDS:
            raise ValueError(f"kind must be one of {KINDS}, got {kind!r}")
        if calibration.kind != kind:
            raise ValueError(f"a {kind} recording needs a {kind} calibration, "
                             f"got {calibration.kind}")
        if not (_is_number(fps) and fps > 0):
            raise ValueError(f"fps must be a positive number, got {fps!r}")
        extra = dict(extra_meta or {})
        clash = [k for k in _REQUIRED_META if k in extra]
        if clash:
            raise ValueError(f"extra_meta may not set {clash}")
        try:
            json.dumps(extra)
        except (TypeError, ValueError) as exc:
            raise ValueError(f"extra_meta must be JSON-serialisable: {exc}") from None
        self.path = Path(path)
        self.kind = kind
        self.calibration = calibration
        self.fps = float(fps)
        self.frames_written = 0
        self._png_params = png_params(png_compression)
        self._extra = {**extra, "width": calibration.width, "height": calibration.height}
        self._gt_mode: bool | None = None  # decided by the first write
        self._closed = False
        self._last_t = -math.inf

        prepare_output(self.path, overwrite)
        try:
            for folder in FOLDERS[kind]:
                (self.path / folder).mkdir(exist_ok=True)
            if not (kind == "mono" and calibration.assumed):
                self._save_calibration(calibration)
            self._ts = open(self.path / TIMESTAMPS, "w", encoding="utf-8", newline="\n")
            self._ts.write("frame,t\n")
            self._ts.flush()
            self._gt: io.TextIOBase | None = None
            self._write_meta()
        except OSError as exc:
            raise InputError(f"{self.path}: cannot write the recording ({exc.strerror or exc})") from None

    def _save_calibration(self, calibration: Calibration) -> None:
        """Write calib.yaml and read it back: OpenCV's writer does not report a full disk (it
        leaves a cut-off file), so a calibration that does not load again is a write error."""
        import cv2

        path = self.path / CALIB
        try:
            calibration.save(path)
            Calibration.load(path, kind=self.kind)
        except (InputError, cv2.error) as exc:
            why = (exc.reason if isinstance(exc, CalibrationWriteError) else
                   exc.message if isinstance(exc, InputError) else "OpenCV could not write it")
            raise InputError(f"{self.path}: cannot write the recording's calib.yaml ({why}); is "
                             f"the disk full? free some space or record to another disk") from None

    # ------------------------------------------------------------------
    def _write_meta(self) -> None:
        meta = RecordingMeta(self.kind, self.fps, self.frames_written, self._extra)
        _atomic_write(self.path / META, (json.dumps(meta.to_json(), indent=1) + "\n").encode())

    def check(self, frame: Frame, ground_truth: GroundTruthFrame | None = None) -> None:
        """Raise ValueError if ``frame`` (and its ground truth) cannot go into this recording."""
        if frame.kind != self.kind:
            raise ValueError(f"{self.path}: a {self.kind} recording cannot take a {frame.kind} frame")
        cal = self.calibration
        imgs = [("color", frame.color, False), ("depth", frame.depth, True),
                ("right", frame.right, False)]
        for name, img, is_depth in imgs:
            if img is None:
                continue
            if is_depth:
                if img.dtype != np.uint16 or img.ndim != 2:
                    raise ValueError(f"depth must be HxW uint16, got {img.dtype} {img.shape}")
            elif img.dtype != np.uint8 or img.ndim != 3 or img.shape[2] != 3:
                raise ValueError(f"{name} must be HxWx3 uint8 BGR, got {img.dtype} {img.shape}")
            if (img.shape[1], img.shape[0]) != (cal.width, cal.height):
                raise ValueError(f"{name} is {img.shape[1]}x{img.shape[0]} but the calibration "
                                 f"is {cal.width}x{cal.height}")
        if not math.isfinite(frame.t):
            raise ValueError(f"frame time must be finite, got {frame.t}")
        if ground_truth is not None:
            d = ground_truth.to_json()
            d["frame"] = 0
            parse_ground_truth_line(json.loads(json.dumps(d)), 0)

    def encode(self, frame: Frame, ground_truth: GroundTruthFrame | None = None) -> "EncodedFrame":
        """Check and PNG-encode ``frame`` (thread-safe: no state is touched; OpenCV's encoder
        releases the GIL, so several threads can encode at once)."""
        self.check(frame, ground_truth)
        pngs = tuple((folder, _encode_png(img, self._png_params))
                     for folder, img in (("color", frame.color), ("depth", frame.depth),
                                         ("right", frame.right)) if img is not None)
        return EncodedFrame(t=float(frame.t), pngs=pngs, ground_truth=ground_truth)

    def write(self, frame: Frame, ground_truth: GroundTruthFrame | None = None) -> None:
        """Append ``frame`` (renumbered to the next index) and optionally its ground truth.

        Either every frame has ground truth or none does.
        """
        self.write_encoded(self.encode(frame, ground_truth))

    def write_encoded(self, enc: "EncodedFrame") -> None:
        """Append a frame :meth:`encode` prepared (frames are numbered in the order written)."""
        if self._closed:
            raise ValueError(f"{self.path}: the writer is closed")
        if enc.t < self._last_t:
            raise ValueError(f"frame times must not go backwards ({enc.t} after {self._last_t})")
        i = self.frames_written
        has_gt = enc.ground_truth is not None
        if self._gt_mode is None:
            self._gt_mode = has_gt
        elif self._gt_mode != has_gt:
            raise ValueError("either every frame has ground truth or none does")
        gt_line = None
        if enc.ground_truth is not None:
            d = enc.ground_truth.to_json()
            d["frame"] = i
            gt_line = json.dumps(d, separators=(",", ":")) + "\n"
        try:
            for folder, png in enc.pngs:
                _atomic_write(self.path / folder / frame_name(i), png)
            self._ts.write(f"{i},{enc.t:.6f}\n")
            self._ts.flush()
            if gt_line is not None:
                if self._gt is None:
                    self._gt = open(self.path / GROUNDTRUTH, "w", encoding="utf-8", newline="\n")
                self._gt.write(gt_line)
                self._gt.flush()
            self.frames_written = i + 1
            self._last_t = enc.t
            self._write_meta()
        except OSError as exc:
            raise InputError(f"{self.path}: cannot write frame {i} ({exc.strerror or exc}); free "
                             f"some space or record to another disk") from None

    def write_gestures(self, labels: Sequence[GestureLabel]) -> None:
        """Write ``gestures.json`` (validated against the frames written so far at close)."""
        data = [{"name": g.name, "hand": g.hand, "start": int(g.start), "end": int(g.end)}
                for g in labels]
        parse_gestures(json.loads(json.dumps(data)), 2**62, str(self.path / GESTURES))
        try:
            _atomic_write(self.path / GESTURES, (json.dumps(data, indent=1) + "\n").encode())
        except OSError as exc:
            raise InputError(f"{self.path}: cannot write gestures.json ({exc.strerror or exc})") from None

    def close(self) -> None:
        """Flush everything to disk (fsync). Safe to call twice."""
        if self._closed:
            return
        self._closed = True
        failed: OSError | None = None
        for f in (self._ts, self._gt):
            if f is None:
                continue
            try:
                f.flush()
                os.fsync(f.fileno())
            except OSError as exc:  # a full disk: meta.json still counts only whole frames
                failed = failed or exc
            finally:
                try:
                    f.close()
                except OSError as exc:
                    failed = failed or exc
        try:
            self._write_meta()
        except OSError as exc:  # the previous meta.json stays (it is replaced atomically)
            failed = failed or exc
        if failed is not None:
            why = failed.strerror or str(failed)
            raise InputError(f"{self.path}: cannot finish the recording ({why}); the "
                             f"{self.frames_written} frames written before are kept")

    def __enter__(self) -> "RecordingWriter":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class _Stop:
    pass


class ThreadedRecordingWriter:
    """A :class:`RecordingWriter` behind a bounded queue: PNG encoding on ``encoders`` threads
    (in parallel; OpenCV releases the GIL), writing in frame order on one writer thread.

    :meth:`submit` checks the frame at once (a ValueError for a wrong frame) and never drops it:
    while ``max_queue`` frames are waiting (the disk or the encoders cannot keep up) it blocks
    until there is room, and ``blocked_seconds`` / ``blocked_submits`` count those waits. An
    error while encoding or writing (e.g. the disk is full) stops the writing and is re-raised by
    the next :meth:`submit` and by :meth:`close`; the frames written before it stay a valid
    recording.
    """

    def __init__(self, writer: RecordingWriter, max_queue: int = 64,
                 encoders: int | None = None) -> None:
        if max_queue < 1:
            raise ValueError("max_queue must be >= 1")
        if encoders is None:
            encoders = max(1, min(2, os.cpu_count() or 1))
        if encoders < 1:
            raise ValueError("encoders must be >= 1")
        self.writer = writer
        self._q: queue.Queue = queue.Queue(maxsize=max_queue)
        self._pool = cf.ThreadPoolExecutor(max_workers=encoders,
                                           thread_name_prefix="bodydesk-png-encoder")
        self._error: BaseException | None = None
        self.submitted = 0
        self.blocked_seconds = 0.0
        self.blocked_submits = 0
        self._closed = False
        self._thread = threading.Thread(target=self._run, name="bodydesk-recording-writer",
                                        daemon=True)
        self._thread.start()

    @classmethod
    def create(cls, path: str | os.PathLike, kind: str, calibration: Calibration, fps: float,
               *, overwrite: bool = False, extra_meta: Mapping | None = None,
               max_queue: int = 64, encoders: int | None = None,
               png_compression: int = 1) -> "ThreadedRecordingWriter":
        """Open a :class:`RecordingWriter` and put it behind a queue in one call."""
        return cls(RecordingWriter(path, kind, calibration, fps, overwrite=overwrite,
                                   extra_meta=extra_meta, png_compression=png_compression),
                   max_queue=max_queue, encoders=encoders)

    @property
    def frames_written(self) -> int:
        return self.writer.frames_written

    @property
    def failed(self) -> bool:
        """The writer thread met a write error (nothing more will be written)."""
        return self._error is not None

    @property
    def pending(self) -> int:
        """Frames submitted but not yet on disk (at most ``max_queue`` + 1)."""
        return self.submitted - self.writer.frames_written

    def _run(self) -> None:
        while True:
            item = self._q.get()
            try:
                if isinstance(item, _Stop):
                    return
                if self._error is None:
                    self.writer.write_encoded(item.result())
            except BaseException as exc:  # noqa: BLE001 - handed to the submitting thread
                self._error = exc
            finally:
                self._q.task_done()

    def _raise_error(self) -> None:
        if self._error is not None:
            exc = self._error
            if isinstance(exc, InputError):
                raise InputError(exc.message)
            raise exc

    def submit(self, frame: Frame, ground_truth: GroundTruthFrame | None = None) -> None:
        """Queue ``frame`` for writing; blocks while the queue is full (never drops)."""
        if self._closed:
            raise ValueError("the threaded writer is closed")
        self._raise_error()
        self.writer.check(frame, ground_truth)
        fut = self._pool.submit(self.writer.encode, frame, ground_truth)
        try:
            self._q.put_nowait(fut)
        except queue.Full:
            t0 = time.monotonic()
            self.blocked_submits += 1
            while True:
                try:
                    self._q.put(fut, timeout=0.1)
                    break
                except queue.Full:
                    if self._error is not None:
                        fut.cancel()
                        self._raise_error()
            self.blocked_seconds += time.monotonic() - t0
        self.submitted += 1

    def write_gestures(self, labels: Sequence[GestureLabel]) -> None:
        self.flush()
        self.writer.write_gestures(labels)

    def flush(self) -> None:
        """Wait until every queued frame is on disk."""
        self._q.join()
        self._raise_error()

    def close(self) -> None:
        """Write every queued frame, stop the thread and close the recording."""
        if self._closed:
            return
        self._closed = True
        self._q.put(_Stop())
        self._thread.join()
        self._pool.shutdown(wait=True)
        self.writer.close()
        self._raise_error()

    def close_quietly(self) -> None:
        """:meth:`close` without re-raising an earlier write error (it was already reported)."""
        try:
            self.close()
        except Exception:
            if self._error is None:
                raise

    def __enter__(self) -> "ThreadedRecordingWriter":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def open_recording(path: str | os.PathLike) -> RecordingReader:
    """Shorthand for :class:`RecordingReader`."""
    return RecordingReader(path)
