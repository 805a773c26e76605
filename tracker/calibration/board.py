"""The calibration target: a chessboard or a ChArUco board, and its 3D corner positions."""

from __future__ import annotations

import re
from dataclasses import dataclass

import numpy as np

from ..errors import InputError

#: ChArUco dictionaries accepted by ``--charuco`` (OpenCV's predefined names, without ``DICT_``).
CHARUCO_DICTS: tuple[str, ...] = (
    "4X4_50", "4X4_100", "4X4_250", "4X4_1000", "5X5_50", "5X5_100", "5X5_250", "5X5_1000",
    "6X6_50", "6X6_100", "6X6_250", "6X6_1000", "7X7_50", "7X7_100", "7X7_250", "7X7_1000",
    "ARUCO_ORIGINAL", "APRILTAG_16H5", "APRILTAG_25H9", "APRILTAG_36H10", "APRILTAG_36H11",
)


def _dict_name(name: str) -> str:
    n = name.strip().upper()
    return n[5:] if n.startswith("DICT_") else n


@dataclass(frozen=True)
class BoardSpec:
    """A planar calibration board.

    ``cols`` x ``rows`` are INNER corners (a 9x6 board has 10x7 squares), ``square`` the side of
    one square in metres. With ``charuco`` set (a dictionary name such as ``"4X4_50"``) the board
    is a ChArUco board of ``(cols+1) x (rows+1)`` squares whose markers are ``marker`` metres wide
    (default 0.75 of a square). Corner ``i`` sits at ``object_points()[i]``: row-major from the
    top-left inner corner, x along a row, z = 0 (OpenCV's order for both kinds).
    """

    cols: int
    rows: int
    square: float
    charuco: str | None = None
    marker: float | None = None

    def __post_init__(self) -> None:
        if self.cols < 2 or self.rows < 2:
            raise InputError(f"board {self.cols}x{self.rows}: a board needs at least 2x2 inner "
                             "corners (give --board as INNER corners, e.g. 9x6)")
        if self.cols == self.rows and self.charuco is None:
            raise InputError(f"board {self.cols}x{self.rows}: a square chessboard is ambiguous "
                             "under rotation; use a board with different column and row counts")
        if not (self.square > 0 and np.isfinite(self.square)):
            raise InputError(f"board square size must be a positive number of metres, "
                             f"got {self.square}")
        if self.charuco is not None:
            name = _dict_name(self.charuco)
            if name not in CHARUCO_DICTS:
                raise InputError(f"unknown ChArUco dictionary {self.charuco!r}; use one of "
                                 f"{', '.join(CHARUCO_DICTS)}")
            object.__setattr__(self, "charuco", name)
            if self.marker is not None and not (0 < self.marker < self.square):
                raise InputError(f"ChArUco marker size {self.marker} m must be smaller than the "
                                 f"square ({self.square} m)")

    @staticmethod
    def parse(text: str, square: float, charuco: str | None = None,
              marker: float | None = None) -> "BoardSpec":
        """``"9x6"`` (inner corners) -> BoardSpec."""
        m = re.fullmatch(r"\s*(\d+)\s*[xX*]\s*(\d+)\s*", text or "")
        if not m:
            raise InputError(f"board {text!r}: expected COLSxROWS inner corners, e.g. 9x6")
        return BoardSpec(int(m.group(1)), int(m.group(2)), float(square), charuco, marker)

    @property
    def n_corners(self) -> int:
        return self.cols * self.rows

    @property
    def pattern_size(self) -> tuple[int, int]:
        return self.cols, self.rows

    @property
    def marker_length(self) -> float:
        return self.marker if self.marker is not None else 0.75 * self.square

    @property
    def label(self) -> str:
        kind = f"ChArUco {self.charuco}" if self.charuco else "chessboard"
        return f"{self.cols}x{self.rows} {kind}, {self.square * 1000:.1f} mm squares"

    def object_points(self) -> np.ndarray:
        """(N, 3) float32 corner positions in metres on the board plane."""
        j, i = np.mgrid[0:self.rows, 0:self.cols]
        pts = np.stack([i.ravel(), j.ravel(), np.zeros(i.size)], axis=1) * self.square
        return pts.astype(np.float32)

    def outline(self) -> np.ndarray:
        """(4, 3) outer inner-corners: top-left, top-right, bottom-right, bottom-left."""
        w, h = (self.cols - 1) * self.square, (self.rows - 1) * self.square
        return np.array([[0, 0, 0], [w, 0, 0], [w, h, 0], [0, h, 0]], dtype=np.float32)

    def cv_charuco(self):
        """The OpenCV ``CharucoBoard`` (ChArUco boards only)."""
        import cv2

        if self.charuco is None:
            raise ValueError("not a ChArUco board")
        d = cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, "DICT_" + self.charuco))
        return cv2.aruco.CharucoBoard((self.cols + 1, self.rows + 1), float(self.square),
                                      float(self.marker_length), d)
