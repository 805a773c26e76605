"""Coverage statistics of a set of views, after ROS camera_calibration.

Each view is summarised by four numbers in [0, 1] (:func:`view_parameters`):

- ``X``, ``Y``: where the board sits across the image (0 = touching the left/top edge,
  1 = the right/bottom edge), allowing for the board's own size;
- ``size``: sqrt(board area / image area);
- ``skew``: how far the board's corner angle departs from 90 degrees (tilt), 1 = 45 degrees.

The coverage of a set (:func:`coverage`) is, per parameter, the spread of the views divided by
the spread that counts as enough (ROS: 0.7, 0.7, 0.4, 0.5); small sizes and skews are not
rewarded, so their spread is measured from 0. A 3x3 occupancy grid of where the board has
been feeds the hints.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .board import BoardSpec

PARAM_NAMES: tuple[str, ...] = ("X", "Y", "size", "skew")


@dataclass(frozen=True)
class CoverageOptions:
    """``ranges``: the spread of each parameter that counts as full coverage (ROS's values).
    ``required``: the fraction of each range needed before calibrating is allowed.
    ``grid``: cells across and down of the where-has-the-board-been grid used for hints."""

    ranges: tuple[float, float, float, float] = (0.7, 0.7, 0.4, 0.5)
    required: tuple[float, float, float, float] = (1.0, 1.0, 1.0, 1.0)
    grid: int = 3

    def __post_init__(self) -> None:
        if len(self.ranges) != 4 or len(self.required) != 4:
            raise ValueError("ranges and required need four values (X, Y, size, skew)")
        if any(not (0 < r <= 1) for r in self.ranges):
            raise ValueError("coverage ranges must be in (0, 1]")
        if any(not (0 <= r <= 1) for r in self.required):
            raise ValueError("required coverage fractions must be in [0, 1]")
        if self.grid < 1:
            raise ValueError("grid must be at least 1")


@dataclass(frozen=True)
class Coverage:
    """Coverage of a set of views: per-parameter (X, Y, size, skew) low, high and progress."""

    low: tuple[float, ...]
    high: tuple[float, ...]
    progress: tuple[float, ...]
    required: tuple[float, ...]
    cells: np.ndarray  # (grid, grid) number of views whose board centre fell in each cell
    n_views: int

    @property
    def enough(self) -> bool:
        return self.n_views > 0 and not self.missing()

    def missing(self, required: tuple[float, ...] | None = None) -> list[str]:
        """The parameters below their requirement (``required`` overrides the stored one),
        e.g. ``["size 40% of 60%"]``."""
        req = self.required if required is None else required
        return [f"{n} {p:.0%} of {r:.0%}" for n, p, r in zip(PARAM_NAMES, self.progress, req)
                if p < r - 1e-9]

    def as_dict(self) -> dict[str, float]:
        return dict(zip(PARAM_NAMES, self.progress))


def outer_corners(corners: np.ndarray, ids: np.ndarray, board: BoardSpec) -> np.ndarray:
    """(4, 2) image positions of the board's outer inner-corners (TL, TR, BR, BL).

    Complete chessboards read them off directly; partial (ChArUco) views map them through the
    board-to-image homography.
    """
    import cv2

    if len(ids) == board.n_corners:
        c = corners
        return np.array([c[0], c[board.cols - 1], c[-1], c[-board.cols]], dtype=np.float64)
    obj = board.object_points()[ids, :2].astype(np.float64)
    H, _ = cv2.findHomography(obj, corners.astype(np.float64), 0)
    if H is None:
        raise ValueError("degenerate corner set (collinear)")
    out = cv2.perspectiveTransform(board.outline()[None, :, :2].astype(np.float64), H)
    return out.reshape(4, 2)


def _angle(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> float:
    ab, cb = a - b, c - b
    cosv = float(np.dot(ab, cb) / (np.linalg.norm(ab) * np.linalg.norm(cb)))
    return float(np.arccos(np.clip(cosv, -1.0, 1.0)))


def quad_area(quad: np.ndarray) -> float:
    """Area of a quadrilateral (shoelace)."""
    x, y = quad[:, 0], quad[:, 1]
    return float(abs(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))) / 2.0)


def view_parameters(corners: np.ndarray, ids: np.ndarray, board: BoardSpec,
                    size: tuple[int, int]) -> np.ndarray:
    """(4,) X, Y, size, skew of one view (see the module docstring)."""
    w, h = size
    quad = outer_corners(corners, ids, board)
    area = quad_area(quad)
    skew = min(1.0, 2.0 * abs(np.pi / 2.0 - _angle(quad[0], quad[1], quad[2])))
    border = np.sqrt(area)
    cx, cy = quad.mean(axis=0)
    px = float(np.clip((cx - border / 2.0) / max(w - border, 1e-9), 0.0, 1.0))
    py = float(np.clip((cy - border / 2.0) / max(h - border, 1e-9), 0.0, 1.0))
    psize = float(np.sqrt(area / (w * h)))
    return np.array([px, py, psize, skew])


def param_distance(params: np.ndarray, db: np.ndarray) -> np.ndarray:
    """L1 distance from ``params`` (4,) to each row of ``db`` (M, 4) (ROS's novelty measure)."""
    db = np.atleast_2d(np.asarray(db, dtype=np.float64))
    if db.size == 0:
        return np.zeros(0)
    return np.abs(db - np.asarray(params)[None, :]).sum(axis=1)


def coverage(params: np.ndarray, options: CoverageOptions = CoverageOptions()) -> Coverage:
    """Coverage of the views whose parameters are the rows of ``params`` (M, 4)."""
    p = np.asarray(params, dtype=np.float64).reshape(-1, 4)
    g = options.grid
    cells = np.zeros((g, g), dtype=np.int64)
    if len(p) == 0:
        z = (0.0, 0.0, 0.0, 0.0)
        return Coverage(z, z, z, tuple(options.required), cells, 0)
    lo = p.min(axis=0)
    hi = p.max(axis=0)
    lo[2:] = 0.0  # don't reward small boards or small skew
    prog = np.minimum((hi - lo) / np.asarray(options.ranges), 1.0)
    ix = np.clip((p[:, 0] * g).astype(int), 0, g - 1)
    iy = np.clip((p[:, 1] * g).astype(int), 0, g - 1)
    np.add.at(cells, (iy, ix), 1)
    cells.flags.writeable = False  # a Coverage is handed across threads
    return Coverage(tuple(float(v) for v in lo), tuple(float(v) for v in hi),
                    tuple(float(v) for v in prog), tuple(options.required), cells, len(p))


_CELL_NAMES = {0: ("top", "left"), 1: ("middle", "centre"), 2: ("bottom", "right")}


@dataclass(frozen=True)
class Advice:
    """What to do next: a sentence, and where in the image to put the board (``region``:
    x0, y0, x1, y1 as fractions of the image's width and height; None = anywhere)."""

    text: str
    region: tuple[float, float, float, float] | None = None


def advice(cov: Coverage, options: CoverageOptions = CoverageOptions()) -> Advice:
    """Where to move or how to tilt the board next: the parameter furthest below its target
    decides; once every target is met, an image cell no view has covered yet."""
    g = options.grid
    if cov.n_views == 0:
        return Advice("Hold the board still where both cameras see all of it.")
    prog = np.asarray(cov.progress)
    req = np.asarray(cov.required)
    short = prog - req
    if np.all(short >= -1e-9):
        empty = np.argwhere(cov.cells == 0)
        if len(empty):
            iy, ix = (int(v) for v in empty[0])
            return Advice(f"Coverage is enough; a view at the {_cell_name(iy, ix, g)} would "
                          "still help, or press Calibrate.", (ix / g, iy / g, (ix + 1) / g, (iy + 1) / g))
        return Advice("Coverage is enough: press Calibrate (more varied views still help).")
    worst = int(np.argmin(short))
    lo, hi = cov.low[worst], cov.high[worst]
    third = 1.0 / 3.0
    if worst == 0:
        if lo > 1.0 - hi:
            return Advice("Move the board towards the left edge of the image.", (0.0, 0.0, third, 1.0))
        return Advice("Move the board towards the right edge of the image.", (1 - third, 0.0, 1.0, 1.0))
    if worst == 1:
        if lo > 1.0 - hi:
            return Advice("Move the board towards the top of the image.", (0.0, 0.0, 1.0, third))
        return Advice("Move the board towards the bottom of the image.", (0.0, 1 - third, 1.0, 1.0))
    if worst == 2:
        return Advice("Bring the board closer to the cameras so that it fills more of the image.")
    return Advice("Tilt the board: turn it about its vertical or horizontal axis "
                  "(about 30 to 45 degrees).")


def hint(cov: Coverage, options: CoverageOptions = CoverageOptions()) -> str:
    """One sentence saying where to move or how to tilt the board next (see :func:`advice`)."""
    return advice(cov, options).text


def _cell_name(iy: int, ix: int, g: int) -> str:
    if g != 3:
        return f"cell row {iy + 1}, column {ix + 1}"
    v, h = _CELL_NAMES[int(iy)][0], _CELL_NAMES[int(ix)][1]
    if v == "middle" and h == "centre":
        return "centre"
    if v == "middle":
        return f"middle {h}"
    if h == "centre":
        return f"{v} centre"
    return f"{v} {h}"
