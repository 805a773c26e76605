"""Camera calibrations and their ``calib.yaml`` (OpenCV FileStorage YAML).

One class, :class:`Calibration`, for the three kinds of input:

- ``rgbd``: ``width``, ``height``, ``K`` (3x3), ``D`` (1x5), ``depth_scale`` (metres per unit);
- ``mono``: ``width``, ``height``, ``K``, ``D`` (or none at all: :meth:`Calibration.assumed_mono`
  gives a 60 degree horizontal field of view and says so);
- ``stereo``: ``width``, ``height``, ``K1``, ``D1``, ``K2``, ``D2``, ``R``, ``T`` (OpenCV's
  stereoCalibrate convention: a point ``X1`` in the left camera's frame is ``R @ X1 + T`` in the
  right camera's frame; metres), optionally the rectification ``R1``, ``R2``, ``P1``, ``P2``, ``Q``.

Every load is validated; a problem raises :class:`~tracker.errors.InputError` naming the file and
the key.
"""

from __future__ import annotations

import errno
import math
import os
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from .errors import InputError

_SHAPES: dict[str, tuple[int, ...]] = {
    "K": (3, 3), "K1": (3, 3), "K2": (3, 3),
    "D": (5,), "D1": (5,), "D2": (5,),
    "R": (3, 3), "T": (3,),
    "R1": (3, 3), "R2": (3, 3), "P1": (3, 4), "P2": (3, 4), "Q": (4, 4),
}
_REQUIRED: dict[str, tuple[str, ...]] = {
    "rgbd": ("width", "height", "K", "D", "depth_scale"),
    "mono": ("width", "height", "K", "D"),
    "stereo": ("width", "height", "K1", "D1", "K2", "D2", "R", "T"),
}
_OPTIONAL_MATS = ("R1", "R2", "P1", "P2", "Q")


def _ro(a: np.ndarray) -> np.ndarray:
    a = np.array(a, dtype=np.float64)
    a.flags.writeable = False
    return a


class CalibrationWriteError(InputError):
    """:meth:`Calibration.save` could not write ``path``; ``os_error`` says why and ``full``
    whether the disk (or the user's quota or file-size limit) ran out of space."""

    def __init__(self, path: Path, os_error: OSError) -> None:
        self.path = Path(path)
        self.os_error = os_error
        self.reason = os_error.strerror or str(os_error)
        self.full = os_error.errno in (errno.ENOSPC, errno.EDQUOT, errno.EFBIG)
        hint = ("free some space or save to another disk" if self.full else
                "check that the folder exists and that you may write in it")
        super().__init__(f"{path}: cannot write the calibration ({self.reason}); {hint}")


@dataclass(frozen=True)
class Calibration:
    """Intrinsics (and for stereo, extrinsics) of the camera(s) behind a source.

    For ``stereo``, ``K``/``D`` are the left camera's (``K1``/``D1`` in the file) and
    ``K2``/``D2`` the right's.
    """

    kind: str
    width: int
    height: int
    K: np.ndarray
    D: np.ndarray
    depth_scale: float | None = None
    K2: np.ndarray | None = None
    D2: np.ndarray | None = None
    R: np.ndarray | None = None
    T: np.ndarray | None = None
    R1: np.ndarray | None = None
    R2: np.ndarray | None = None
    P1: np.ndarray | None = None
    P2: np.ndarray | None = None
    Q: np.ndarray | None = None
    assumed: bool = False  # True when no calibration existed and a default was assumed
    meta: Mapping[str, Any] = field(default_factory=dict)

    # ------------------------------------------------------------------ constructors
    @staticmethod
    def from_fov(kind: str, width: int, height: int, hfov_deg: float = 60.0,
                 depth_scale: float | None = None) -> "Calibration":
        """A distortion-free pinhole with the given horizontal field of view."""
        fx = (width / 2.0) / math.tan(math.radians(hfov_deg) / 2.0)
        K = np.array([[fx, 0, (width - 1) / 2.0], [0, fx, (height - 1) / 2.0], [0, 0, 1]])
        return Calibration(kind=kind, width=int(width), height=int(height), K=_ro(K),
                           D=_ro(np.zeros(5)), depth_scale=depth_scale)

    @staticmethod
    def assumed_mono(width: int, height: int) -> "Calibration":
        """What a mono recording without ``calib.yaml`` gets: 60 degree horizontal FOV."""
        return replace(Calibration.from_fov("mono", width, height, 60.0), assumed=True)

    # ------------------------------------------------------------------ derived
    @property
    def fx(self) -> float:
        return float(self.K[0, 0])

    @property
    def fy(self) -> float:
        return float(self.K[1, 1])

    @property
    def cx(self) -> float:
        return float(self.K[0, 2])

    @property
    def cy(self) -> float:
        return float(self.K[1, 2])

    @property
    def size(self) -> tuple[int, int]:
        return self.width, self.height

    @property
    def baseline(self) -> float | None:
        """Stereo baseline in metres (|T|)."""
        return None if self.T is None else float(np.linalg.norm(self.T))

    def project(self, xyz: np.ndarray) -> np.ndarray:
        """Project (N,3) camera-frame points to (N,2) pixels with K (no distortion)."""
        xyz = np.atleast_2d(np.asarray(xyz, dtype=np.float64))
        z = xyz[:, 2:3]
        uv = (xyz[:, :2] / z) * np.array([self.fx, self.fy]) + np.array([self.cx, self.cy])
        return uv

    def backproject(self, uv: np.ndarray, z: np.ndarray | float) -> np.ndarray:
        """Back-project (N,2) pixels at depth(s) ``z`` (metres) to (N,3) camera-frame points."""
        uv = np.atleast_2d(np.asarray(uv, dtype=np.float64))
        z = np.broadcast_to(np.asarray(z, dtype=np.float64), (uv.shape[0],))
        x = (uv[:, 0] - self.cx) / self.fx * z
        y = (uv[:, 1] - self.cy) / self.fy * z
        return np.stack([x, y, z], axis=1)

    def scaled(self, width: int, height: int) -> "Calibration":
        """The same camera at another resolution (intrinsics scaled)."""
        sx, sy = width / self.width, height / self.height
        S = np.diag([sx, sy, 1.0])
        kw: dict[str, Any] = {"width": int(width), "height": int(height), "K": _ro(S @ self.K)}
        if self.K2 is not None:
            kw["K2"] = _ro(S @ self.K2)
        kw.update(R1=None, R2=None, P1=None, P2=None, Q=None)
        return replace(self, **kw)

    # ------------------------------------------------------------------ validation
    def validate(self, source: str = "calibration") -> "Calibration":
        """Check shapes, finiteness and plausibility; raise InputError naming ``source``."""
        if self.kind not in _REQUIRED:
            raise InputError(f"{source}: unknown calibration kind {self.kind!r} "
                             f"(expected rgbd, stereo or mono)")
        if self.width <= 0 or self.height <= 0:
            raise InputError(f"{source}: width and height must be positive, "
                             f"got {self.width}x{self.height}")
        mats = {"K": self.K, "D": self.D, "K2": self.K2, "D2": self.D2, "R": self.R,
                "T": self.T, "R1": self.R1, "R2": self.R2, "P1": self.P1, "P2": self.P2,
                "Q": self.Q}
        for name, m in mats.items():
            if m is None:
                continue
            label = {"K": "K1", "D": "D1"}.get(name, name) if self.kind == "stereo" else name
            want = _SHAPES[name]
            if m.size != int(np.prod(want)):
                raise InputError(f"{source}: key '{label}' must be {'x'.join(map(str, want))}, "
                                 f"got shape {tuple(m.shape)}")
            if not np.all(np.isfinite(m)):
                raise InputError(f"{source}: key '{label}' contains a non-finite value (NaN or inf)")
        for name, K in (("K", self.K), ("K2", self.K2)):
            if K is None:
                continue
            label = {"K": "K1"}.get(name, name) if self.kind == "stereo" else name
            fx, fy, cx, cy = K[0, 0], K[1, 1], K[0, 2], K[1, 2]
            if fx <= 0 or fy <= 0:
                raise InputError(f"{source}: key '{label}' has a non-positive focal length")
            if not (-0.5 * self.width <= cx <= 1.5 * self.width
                    and -0.5 * self.height <= cy <= 1.5 * self.height):
                raise InputError(f"{source}: key '{label}' puts the principal point "
                                 f"({cx:.0f}, {cy:.0f}) far outside the "
                                 f"{self.width}x{self.height} image")
        if self.kind == "rgbd":
            if self.depth_scale is None or not math.isfinite(self.depth_scale) or self.depth_scale <= 0:
                raise InputError(f"{source}: key 'depth_scale' must be a positive number of "
                                 f"metres per depth unit (e.g. 0.001), got {self.depth_scale}")
        if self.kind == "stereo":
            if self.R is None or self.T is None or self.K2 is None or self.D2 is None:
                raise InputError(f"{source}: a stereo calibration needs K2, D2, R and T")
            if abs(np.linalg.det(self.R.reshape(3, 3)) - 1.0) > 1e-3:
                raise InputError(f"{source}: key 'R' is not a rotation matrix (det != 1)")
            if float(np.linalg.norm(self.T)) <= 1e-6:
                raise InputError(f"{source}: key 'T' has zero length: the two cameras coincide")
        return self

    # ------------------------------------------------------------------ file I/O
    @staticmethod
    def load(path: str | os.PathLike, kind: str | None = None) -> "Calibration":
        """Read ``calib.yaml``; ``kind`` defaults to what the keys say."""
        import cv2

        path = Path(path)
        if not path.is_file():
            raise InputError(f"{path}: calibration file not found")
        try:
            text = path.read_text(encoding="utf-8", errors="strict")
        except (OSError, UnicodeDecodeError) as exc:
            raise InputError(f"{path}: cannot read the calibration file ({exc})") from None
        if not text.lstrip().startswith("%YAML"):
            text = "%YAML:1.0\n" + text
        try:
            fs = cv2.FileStorage(text, cv2.FILE_STORAGE_READ | cv2.FILE_STORAGE_MEMORY)
        except (cv2.error, SystemError) as exc:
            msg = str(getattr(exc, "__cause__", None) or exc).strip()
            first = msg.splitlines()[-1] if msg else "parse error"
            raise InputError(f"{path}: not a valid OpenCV YAML calibration file ({first})") from None
        try:
            root = fs.root()
            keys = set(root.keys()) if not root.empty() else set()
            if kind is None:
                kind = ("stereo" if "K1" in keys else "rgbd" if "depth_scale" in keys else "mono")
            if kind not in _REQUIRED:
                raise InputError(f"{path}: unknown calibration kind {kind!r}")
            missing = [k for k in _REQUIRED[kind] if k not in keys]
            if missing:
                raise InputError(f"{path}: missing key{'s' if len(missing) > 1 else ''} "
                                 f"{', '.join(repr(m) for m in missing)} for a {kind} calibration")

            def mat(name: str) -> np.ndarray | None:
                if name not in keys:
                    return None
                node = fs.getNode(name)
                m = node.mat()
                if m is None:
                    if node.isSeq():
                        m = np.array([node.at(i).real() for i in range(node.size())])
                    else:
                        raise InputError(f"{path}: key '{name}' is not a matrix")
                m = np.asarray(m, dtype=np.float64)
                want = _SHAPES[name]
                if m.size != int(np.prod(want)):
                    raise InputError(f"{path}: key '{name}' must be {'x'.join(map(str, want))}, "
                                     f"got shape {tuple(m.shape)}")
                return _ro(m.reshape(want))

            def num(name: str) -> float:
                node = fs.getNode(name)
                if not (node.isReal() or node.isInt()):
                    raise InputError(f"{path}: key '{name}' must be a number")
                return float(node.real())

            width, height = num("width"), num("height")
            if not (width.is_integer() and height.is_integer()):
                raise InputError(f"{path}: keys 'width' and 'height' must be whole numbers")
            meta: dict[str, Any] = {}
            for k in keys:
                if k in _SHAPES or k in ("width", "height", "depth_scale"):
                    continue
                node = fs.getNode(k)
                if node.isString():
                    meta[k] = node.string()
                elif node.isReal() or node.isInt():
                    meta[k] = node.real()
            if kind == "stereo":
                cal = Calibration(kind="stereo", width=int(width), height=int(height),
                                  K=mat("K1"), D=mat("D1"), K2=mat("K2"), D2=mat("D2"),  # type: ignore[arg-type]
                                  R=mat("R"), T=mat("T"), **{k: mat(k) for k in _OPTIONAL_MATS},
                                  meta=meta)
            else:
                cal = Calibration(kind=kind, width=int(width), height=int(height),
                                  K=mat("K"), D=mat("D"),  # type: ignore[arg-type]
                                  depth_scale=num("depth_scale") if kind == "rgbd" else None,
                                  meta=meta)
        finally:
            fs.release()
        return cal.validate(str(path))

    def save(self, path: str | os.PathLike) -> None:
        """Write ``calib.yaml`` atomically: the YAML is made in memory by OpenCV, written and
        synced to a temporary file beside ``path``, then renamed over it. A write that fails (a
        full disk, a read-only folder) is an :class:`InputError` naming ``path``; the previous
        file, if any, is left as it was. (OpenCV's own file writer does not report a full disk:
        it leaves a cut-off file.)"""
        import cv2

        self.validate(str(path))
        path = Path(path)
        tmp = path.with_name(path.name + ".tmp.yaml")
        fs = cv2.FileStorage("", cv2.FILE_STORAGE_WRITE | cv2.FILE_STORAGE_MEMORY
                             | cv2.FILE_STORAGE_FORMAT_YAML)
        try:
            fs.write("width", int(self.width))
            fs.write("height", int(self.height))
            if self.kind == "stereo":
                items = [("K1", self.K), ("D1", self.D.reshape(1, 5)), ("K2", self.K2),
                         ("D2", None if self.D2 is None else self.D2.reshape(1, 5)),
                         ("R", self.R), ("T", None if self.T is None else self.T.reshape(3, 1))]
                items += [(k, getattr(self, k)) for k in _OPTIONAL_MATS]
            else:
                items = [("K", self.K), ("D", self.D.reshape(1, 5))]
            for name, m in items:
                if m is not None:
                    fs.write(name, np.ascontiguousarray(m, dtype=np.float64))
            if self.kind == "rgbd":
                fs.write("depth_scale", float(self.depth_scale))  # type: ignore[arg-type]
            for k, v in self.meta.items():
                if isinstance(v, (int, float)):
                    fs.write(k, float(v))
                elif isinstance(v, str):
                    fs.write(k, v)
        except BaseException:
            fs.release()
            raise
        data = fs.releaseAndGetString().encode("utf-8")
        try:
            with open(tmp, "wb") as fh:
                fh.write(data)
                fh.flush()
                os.fsync(fh.fileno())
            os.replace(tmp, path)
        except OSError as exc:
            try:
                tmp.unlink()
            except OSError:
                pass
            raise CalibrationWriteError(path, exc) from None
