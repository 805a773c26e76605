"""Stereo frames for the calibration session: a folder (or globs) of left/right image pairs,
or any stereo :mod:`tracker.sources` source (a camera pair, a side-by-side camera, a recording).

A pair folder "holds" each pair for ``hold`` frames, as a person would hold the board still,
so that the session's stillness check sees it; at the end it starts over (``loop``).
"""

from __future__ import annotations

import glob
import os
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import InputError

_IMAGE_EXT = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff", ".pgm", ".ppm")


@dataclass(frozen=True)
class StereoFrame:
    left: np.ndarray
    right: np.ndarray
    name: str  # a stable name for captured views (file name, or "frame N")
    index: int

    def __post_init__(self) -> None:
        self.left.flags.writeable = False
        self.right.flags.writeable = False


def _natural_key(p: Path):
    return [int(t) if t.isdigit() else t.lower() for t in re.split(r"(\d+)", p.name)]


def find_pairs(folder: str | os.PathLike) -> list[tuple[Path, Path]]:
    """``left*``/``right*`` image pairs in ``folder`` (matched by the rest of the name)."""
    d = Path(folder)
    if not d.is_dir():
        raise InputError(f"{d}: not a folder of left*/right* image pairs")
    files = [p for p in d.iterdir() if p.suffix.lower() in _IMAGE_EXT]
    left = {p.name[4:].lower(): p for p in files if p.name.lower().startswith("left")}
    right = {p.name[5:].lower(): p for p in files if p.name.lower().startswith("right")}
    keys = sorted(set(left) & set(right), key=lambda k: _natural_key(Path(k)))
    if not keys:
        raise InputError(f"{d}: no left*/right* image pairs (e.g. left01.png and right01.png)")
    return [(left[k], right[k]) for k in keys]


def is_pair_folder(spec: str) -> bool:
    p = Path(os.path.expanduser(spec.removeprefix("images:")))
    if not p.is_dir():
        return False
    try:
        find_pairs(p)
    except InputError:
        return False
    return True


class PairFeed:
    """Left/right image pairs from a folder, each repeated ``hold`` times."""

    live = False

    def __init__(self, pairs: list[tuple[Path, Path]], hold: int = 3, loop: bool = True,
                 description: str | None = None) -> None:
        import cv2

        if not pairs:
            raise InputError("no image pairs to calibrate from")
        if hold < 1:
            raise ValueError("hold must be at least 1")
        self.pairs = pairs
        self.hold = hold
        self.loop = loop
        self.description = description or f"{len(pairs)} image pairs"
        self._i = 0
        self._cache: tuple[int, StereoFrame] | None = None
        self._cv2 = cv2

    @staticmethod
    def from_folder(folder: str | os.PathLike, hold: int = 3, loop: bool = True) -> "PairFeed":
        pairs = find_pairs(folder)
        return PairFeed(pairs, hold, loop, f"{len(pairs)} image pairs in {folder}")

    @staticmethod
    def from_globs(left: str, right: str, hold: int = 3, loop: bool = True) -> "PairFeed":
        lf, rf = sorted(glob.glob(left)), sorted(glob.glob(right))
        if not lf or len(lf) != len(rf):
            raise InputError(f"{left} and {right} must match the same number (> 0) of images")
        return PairFeed([(Path(a), Path(b)) for a, b in zip(lf, rf)], hold, loop)

    def _load(self, k: int) -> StereoFrame:
        lp, rp = self.pairs[k]
        imgs = []
        for p in (lp, rp):
            img = self._cv2.imread(str(p), self._cv2.IMREAD_UNCHANGED)
            if img is None:
                raise InputError(f"{p}: cannot read the image")
            imgs.append(img)
        if imgs[0].shape[:2] != imgs[1].shape[:2]:
            raise InputError(f"{lp} and {rp} differ in size")
        return StereoFrame(imgs[0], imgs[1], lp.name, k)

    def read(self) -> StereoFrame | None:
        n = len(self.pairs) * self.hold
        if self._i >= n:
            if not self.loop:
                return None
            self._i = 0
        k = self._i // self.hold
        self._i += 1
        if self._cache is None or self._cache[0] != k:
            self._cache = (k, self._load(k))
        return self._cache[1]

    def close(self) -> None:
        self._cache = None


class SourceFeed:
    """Stereo frames from a :mod:`tracker.sources` source (``stereo:L,R``, ``sbs:N``, a
    stereo recording)."""

    def __init__(self, spec: str) -> None:
        from ..sources.spec import open_source

        self.source = open_source(spec, realtime=True, loop=True)
        self.live = bool(self.source.info.live)
        self.description = self.source.info.description
        if self.source.info.kind != "stereo":
            self.source.close()
            raise InputError(f"{spec}: not a stereo source ({self.source.info.kind}); the "
                             "calibrator needs stereo:L,R, sbs:N, a stereo recording or a "
                             "folder of left*/right* images")
        self._n = 0

    def read(self) -> StereoFrame | None:
        f = self.source.read()
        if f is None:
            return None
        if f.right is None:
            raise InputError(f"{self.source.info.spec}: the frame has no right image")
        self._n += 1
        return StereoFrame(f.color, f.right, f"frame{f.index:05d}", f.index)

    def close(self) -> None:
        self.source.close()


def open_feed(spec: str, hold: int = 3):
    """A folder of left*/right* pairs (or ``images:DIR``) -> :class:`PairFeed`; anything else
    goes to :func:`tracker.sources.open_source`."""
    s = spec.strip()
    if s.startswith("images:") or is_pair_folder(s):
        return PairFeed.from_folder(Path(os.path.expanduser(s.removeprefix("images:"))), hold)
    p = Path(os.path.expanduser(s))
    if p.is_dir() and not (p / "meta.json").is_file():
        raise InputError(f"{p}: neither a folder of left*/right* image pairs (e.g. left01.png, "
                         "right01.png) nor a stereo recording (no meta.json)")
    return SourceFeed(s)
