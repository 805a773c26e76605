"""The one interface every frame source implements."""

from __future__ import annotations

import abc
from dataclasses import dataclass
from typing import Iterator

from ..calib import Calibration
from ..types import Frame


@dataclass(frozen=True)
class SourceInfo:
    """What a source is, for the GUI's picker and the status bar."""

    spec: str  # the spec string that reopens it, e.g. "camera:0"
    kind: str  # "rgbd" | "stereo" | "mono"
    description: str  # one human line, e.g. "USB camera /dev/video0 (640x480)"
    live: bool  # a camera (True) or a file/synthetic source that can seek (False)
    frames: int | None = None  # number of frames when known (recordings, videos)
    fps: float | None = None


class Source(abc.ABC):
    """Yields immutable :class:`~tracker.types.Frame` objects.

    Use as an iterator or call :meth:`read` (``None`` at the end). Always :meth:`close` it (or use
    ``with``). Errors are :class:`~tracker.errors.DeviceError` / :class:`~tracker.errors.InputError`
    with a message naming the device or file.
    """

    info: SourceInfo
    calibration: Calibration
    #: one line for the user when the calibration was assumed or is doubtful, e.g.
    #: "no calib.yaml: assuming a 60 degree horizontal field of view"; None when it is real
    calibration_note: str | None = None

    @abc.abstractmethod
    def read(self) -> Frame | None:
        """The next frame, or ``None`` when a finite source is exhausted."""

    def close(self) -> None:  # noqa: B027 - optional hook
        """Release the device or files."""

    # Seekable sources (recordings, videos, synthetic) override these.
    @property
    def seekable(self) -> bool:
        return False

    def seek(self, index: int) -> None:
        raise NotImplementedError(f"{self.info.spec} cannot seek")

    def __iter__(self) -> Iterator[Frame]:
        while True:
            f = self.read()
            if f is None:
                return
            yield f

    def __enter__(self) -> "Source":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
