"""Face detection with OpenCV's Haar cascades (the paper's section 3.3 initialisation).

Runs only at (re)initialisation, at a reduced resolution, restricted to a region of interest
(the foreground's bounding box or the area around the last head) and keeps only faces that lie
on the foreground. A profile cascade (both orientations, by mirroring) can be tried when the
frontal one finds nothing.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np

from .errors import DeviceError


@dataclass(frozen=True)
class FaceOptions:
    frontal: str = "haarcascade_frontalface_default.xml"
    profile: str | None = "haarcascade_profileface.xml"
    detect_width: int = 640  # the image is scaled to this width for detection (Haar needs >= 24 px faces)
    scale_factor: float = 1.05
    min_neighbors: int = 3
    min_face_frac: float = 0.045  # smallest face side, as a fraction of the image width
    max_face_frac: float = 0.5
    min_foreground: float = 0.5  # share of the face box that must be foreground
    # a face's core must have a human skin hue: every skin tone lies in the red-orange-yellow
    # sector (hue as a fraction of the circle, circular), with some but not full saturation
    skin_hue: tuple[float, float] = (-0.10, 0.17)
    skin_saturation: tuple[float, float] = (0.05, 0.75)
    overlap: float = 0.1  # a detection overlapping a larger one by this much is dropped

    def __post_init__(self) -> None:
        if self.detect_width < 64:
            raise ValueError("FaceOptions.detect_width must be >= 64")
        if self.scale_factor <= 1.0:
            raise ValueError("FaceOptions.scale_factor must be > 1")
        if not 0 < self.min_face_frac < self.max_face_frac <= 1:
            raise ValueError("FaceOptions: 0 < min_face_frac < max_face_frac <= 1")
        if not 0 <= self.min_foreground <= 1:
            raise ValueError("FaceOptions.min_foreground lies in [0, 1]")


@dataclass(frozen=True)
class FaceDetection:
    box: tuple[float, float, float, float]  # x, y, w, h in full-resolution pixels
    profile: bool = False

    @property
    def centre(self) -> tuple[float, float]:
        x, y, w, h = self.box
        return x + w / 2.0, y + h / 2.0


def _cascade(name: str):
    import cv2

    path = os.path.join(cv2.data.haarcascades, name)
    c = cv2.CascadeClassifier(path)
    if c.empty():
        raise DeviceError(f"{path}: the Haar cascade could not be loaded; reinstall "
                          "opencv-python-headless (>=4.10,<5), which ships the cascades")
    return c


class FaceDetector:
    """``process(bgr, foreground=None, roi=None) -> list[FaceDetection]``, largest first."""

    def __init__(self, options: FaceOptions | None = None) -> None:
        self.options = options or FaceOptions()
        self._frontal = _cascade(self.options.frontal)
        self._profile = _cascade(self.options.profile) if self.options.profile else None

    def process(self, bgr: np.ndarray, foreground: np.ndarray | None = None,
                roi: tuple[int, int, int, int] | None = None,
                use_profile: bool = False) -> list[FaceDetection]:
        import cv2

        o = self.options
        H, W = bgr.shape[:2]
        x0, y0, x1, y1 = (0, 0, W, H) if roi is None else roi
        x0, y0 = max(0, int(x0)), max(0, int(y0))
        x1, y1 = min(W, int(x1)), min(H, int(y1))
        if x1 - x0 < 16 or y1 - y0 < 16:
            return []
        scale = min(1.0, o.detect_width / float(W))
        crop = bgr[y0:y1, x0:x1]
        grey = cv2.cvtColor(crop, cv2.COLOR_BGR2GRAY)
        if scale < 1.0:
            grey = cv2.resize(grey, (max(1, int(round(grey.shape[1] * scale))),
                                     max(1, int(round(grey.shape[0] * scale)))),
                              interpolation=cv2.INTER_AREA)
        grey = cv2.equalizeHist(grey)
        mn = max(12, int(o.min_face_frac * W * scale))
        mx = max(mn + 1, int(o.max_face_frac * W * scale))
        found: list[tuple[np.ndarray, bool]] = []
        r = self._frontal.detectMultiScale(grey, scaleFactor=o.scale_factor,
                                           minNeighbors=o.min_neighbors,
                                           minSize=(mn, mn), maxSize=(mx, mx))
        found += [(np.asarray(b, float), False) for b in (r if len(r) else [])]
        if not found and use_profile and self._profile is not None:
            for flip in (False, True):
                g = grey[:, ::-1].copy() if flip else grey
                r = self._profile.detectMultiScale(g, scaleFactor=o.scale_factor,
                                                   minNeighbors=o.min_neighbors,
                                                   minSize=(mn, mn), maxSize=(mx, mx))
                for b in (r if len(r) else []):
                    b = np.asarray(b, float)
                    if flip:
                        b[0] = g.shape[1] - b[0] - b[2]
                    found.append((b, True))
        out: list[FaceDetection] = []
        for b, prof in found:
            bx, by, bw, bh = b / scale
            box = (bx + x0, by + y0, bw, bh)
            if foreground is not None and o.min_foreground > 0:
                fx0, fy0 = int(max(0, box[0])), int(max(0, box[1]))
                fx1, fy1 = int(min(W, box[0] + box[2])), int(min(H, box[1] + box[3]))
                patch = foreground[fy0:fy1, fx0:fx1]
                if patch.size == 0 or patch.mean() < o.min_foreground:
                    continue
            if not self._skin_coloured(bgr, box):
                continue
            out.append(FaceDetection(box=tuple(float(v) for v in box), profile=prof))
        out.sort(key=lambda d: -d.box[2] * d.box[3])
        kept: list[FaceDetection] = []
        for d in out:  # non-maximum suppression: the larger box wins
            if all(_overlap(d.box, k.box) <= o.overlap for k in kept):
                kept.append(d)
        return kept

    def _skin_coloured(self, bgr: np.ndarray, box) -> bool:
        from .color import bgr_to_hsi

        o = self.options
        x, y, w, h = box
        H, W = bgr.shape[:2]
        core = bgr[int(max(0, y + h * 0.3)):int(min(H, y + h * 0.7)),
                   int(max(0, x + w * 0.3)):int(min(W, x + w * 0.7))]
        if core.size == 0:
            return False
        hsi = bgr_to_hsi(core).reshape(-1, 3)
        hue = float(np.median(((hsi[:, 0] + 0.5) % 1.0) - 0.5))
        sat = float(np.median(hsi[:, 1]))
        return (o.skin_hue[0] <= hue <= o.skin_hue[1]
                and o.skin_saturation[0] <= sat <= o.skin_saturation[1])


def _overlap(a, b) -> float:
    """Intersection over the smaller box's area."""
    ix = max(0.0, min(a[0] + a[2], b[0] + b[2]) - max(a[0], b[0]))
    iy = max(0.0, min(a[1] + a[3], b[1] + b[3]) - max(a[1], b[1]))
    small = min(a[2] * a[3], b[2] * b[3])
    return ix * iy / small if small > 0 else 0.0
