"""Synthetic calibration views with known ground truth: a chessboard rendered through known
intrinsics, distortion and stereo extrinsics (for tests and for trying the wizard without
a camera).

The board's squares are projected with ``cv2.projectPoints`` (edges subdivided so that lens
distortion bends them) and filled anti-aliased at a supersampled resolution, then reduced.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .board import BoardSpec


@dataclass(frozen=True)
class SyntheticRig:
    """A known stereo rig: both cameras' K and D, and R, T (OpenCV: X2 = R X1 + T, metres)."""

    width: int = 640
    height: int = 480
    K1: tuple = ((600.0, 0.0, 322.0), (0.0, 600.0, 238.0), (0.0, 0.0, 1.0))
    D1: tuple = (-0.12, 0.08, 0.0005, -0.0008, 0.0)
    K2: tuple = ((610.0, 0.0, 316.0), (0.0, 610.0, 244.0), (0.0, 0.0, 1.0))
    D2: tuple = (-0.10, 0.05, -0.0004, 0.0006, 0.0)
    rvec: tuple = (0.004, -0.035, 0.002)  # right camera's rotation (Rodrigues)
    T: tuple = (-0.10, 0.002, 0.003)

    def matrices(self):
        import cv2

        R, _ = cv2.Rodrigues(np.array(self.rvec, dtype=np.float64))
        return (np.array(self.K1, float), np.array(self.D1, float), np.array(self.K2, float),
                np.array(self.D2, float), R, np.array(self.T, float))


def default_poses(n: int, rng: np.random.Generator, board: BoardSpec,
                  rig: SyntheticRig = SyntheticRig(), margin_px: float = 20.0,
                  max_tilt_deg: float = 35.0) -> list[tuple[np.ndarray, np.ndarray]]:
    """``n`` board poses (rvec, tvec of the board in the left camera) spread over the image and
    over distance, tilted up to ``max_tilt_deg``, each with the whole board (plus a margin)
    inside both cameras' images."""
    import cv2

    K1, D1, K2, D2, R, T = rig.matrices()
    obj = board.object_points().astype(np.float64)
    centre = obj.mean(axis=0)
    poses: list[tuple[np.ndarray, np.ndarray]] = []
    for _ in range(200 * n):
        if len(poses) == n:
            break
        z = rng.uniform(0.4, 1.0)
        rvec = np.radians(np.array([rng.uniform(-max_tilt_deg, max_tilt_deg),
                                    rng.uniform(-max_tilt_deg, max_tilt_deg),
                                    rng.uniform(-20, 20)]))
        Rb, _ = cv2.Rodrigues(rvec)
        # put the board's centre on a random ray of the left camera at depth z
        u, v = rng.uniform(0, rig.width), rng.uniform(0, rig.height)
        ray = np.linalg.solve(K1, np.array([u, v, 1.0]))
        tvec = ray * z - Rb @ centre
        ok = True
        for K, D, Rc, Tc in ((K1, D1, np.eye(3), np.zeros(3)), (K2, D2, R, T)):
            Xc = (Rc @ (Rb @ obj.T + tvec[:, None])).T + Tc
            if np.any(Xc[:, 2] <= 0.1):
                ok = False
                break
            uv, _ = cv2.projectPoints(Xc, np.zeros(3), np.zeros(3), K, D)
            uv = uv.reshape(-1, 2)
            if (uv.min() < margin_px or np.any(uv[:, 0] > rig.width - margin_px)
                    or np.any(uv[:, 1] > rig.height - margin_px)):
                ok = False
                break
        if ok:
            poses.append((rvec, tvec))
    if len(poses) < n:
        raise ValueError(f"could only place {len(poses)} of {n} boards in view of both cameras")
    return poses


def _square_outline(board: BoardSpec, i: int, j: int, sub: int) -> np.ndarray:
    """Board-plane outline of the square whose top-left corner is inner-grid (i - 1, j - 1)."""
    s = board.square
    x0, y0 = (i - 1) * s, (j - 1) * s
    t = np.linspace(0.0, 1.0, sub, endpoint=False)
    top = np.stack([x0 + t * s, np.full(sub, y0)], 1)
    right = np.stack([np.full(sub, x0 + s), y0 + t * s], 1)
    bottom = np.stack([x0 + s - t * s, np.full(sub, y0 + s)], 1)
    left = np.stack([np.full(sub, x0), y0 + s - t * s], 1)
    return np.concatenate([top, right, bottom, left])


def render_view(board: BoardSpec, K: np.ndarray, D: np.ndarray, rvec: np.ndarray, tvec: np.ndarray,
                size: tuple[int, int], rng: np.random.Generator | None = None,
                noise: float = 1.5, blur_sigma: float = 0.0, supersample: int = 4,
                background: int = 110) -> tuple[np.ndarray, np.ndarray]:
    """Render ``board`` (a chessboard) posed by ``rvec``/``tvec`` in a camera (K, D).

    Returns (grey uint8 image, (N, 2) true pixel positions of the inner corners).
    """
    import cv2

    w, h = size
    ss = supersample
    S = np.diag([ss, ss, 1.0])
    Ks = S @ K
    Ks[0, 2] += (ss - 1) / 2.0  # pixel centres: u_s = ss * u + (ss - 1) / 2
    Ks[1, 2] += (ss - 1) / 2.0
    img = np.full((h * ss, w * ss), background, dtype=np.uint8)
    shift = 4

    def poly(pts2: np.ndarray, value: int) -> None:
        P = np.concatenate([pts2, np.zeros((len(pts2), 1))], 1)
        uv, _ = cv2.projectPoints(P, rvec, tvec, Ks, D)
        uv = np.round(uv.reshape(-1, 2) * (1 << shift)).astype(np.int32)
        cv2.fillPoly(img, [uv], int(value), lineType=cv2.LINE_AA, shift=shift)

    s = board.square
    # white paper: one square of margin around the (cols+1) x (rows+1) squares
    x0, y0 = -2 * s, -2 * s
    x1, y1 = (board.cols + 1) * s, (board.rows + 1) * s
    sub = 24
    t = np.linspace(0, 1, sub, endpoint=False)
    paper = np.concatenate([np.stack([x0 + t * (x1 - x0), np.full(sub, y0)], 1),
                            np.stack([np.full(sub, x1), y0 + t * (y1 - y0)], 1),
                            np.stack([x1 - t * (x1 - x0), np.full(sub, y1)], 1),
                            np.stack([np.full(sub, x0), y1 - t * (y1 - y0)], 1)])
    poly(paper, 235)
    for j in range(board.rows + 1):
        for i in range(board.cols + 1):
            if (i + j) % 2 == 0:
                poly(_square_outline(board, i, j, 12), 25)
    out = cv2.resize(img, (w, h), interpolation=cv2.INTER_AREA).astype(np.float32)
    if blur_sigma > 0:
        out = cv2.GaussianBlur(out, (0, 0), blur_sigma)
    if rng is not None and noise > 0:
        out = out + rng.normal(0.0, noise, out.shape)
    truth, _ = cv2.projectPoints(board.object_points().astype(np.float64), rvec, tvec, K, D)
    return np.clip(out, 0, 255).astype(np.uint8), truth.reshape(-1, 2)


def render_stereo(board: BoardSpec, rig: SyntheticRig, rvec: np.ndarray, tvec: np.ndarray,
                  rng: np.random.Generator | None = None, **kw):
    """(left image, right image, left truth (N,2), right truth (N,2)) for one board pose."""
    import cv2

    K1, D1, K2, D2, R, T = rig.matrices()
    R0, _ = cv2.Rodrigues(np.asarray(rvec, dtype=np.float64))
    r2, _ = cv2.Rodrigues(R @ R0)
    t2 = R @ np.asarray(tvec, dtype=np.float64) + T
    size = (rig.width, rig.height)
    li, lt = render_view(board, K1, D1, rvec, tvec, size, rng, **kw)
    ri, rt = render_view(board, K2, D2, r2.ravel(), t2, size, rng, **kw)
    return li, ri, lt, rt


def _rays(K: np.ndarray, D: np.ndarray, size: tuple[int, int], supersample: int) -> np.ndarray:
    """(H*ss, W*ss, 2) normalised undistorted coordinates of every (sub)pixel centre."""
    import cv2

    w, h = size
    ss = supersample
    u = (np.arange(w * ss) - (ss - 1) / 2.0) / ss
    v = (np.arange(h * ss) - (ss - 1) / 2.0) / ss
    uu, vv = np.meshgrid(u, v)
    pts = np.stack([uu.ravel(), vv.ravel()], 1).reshape(-1, 1, 2)
    crit = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 30, 1e-9)
    und = cv2.undistortPointsIter(pts, K, D, None, None, crit)
    return und.reshape(h * ss, w * ss, 2)


class TextureRenderer:
    """Renders a flat textured board through a camera by inverse mapping: every output
    (sub)pixel's ray (lens distortion undone once per camera) meets the board plane, and the
    texture is sampled there. Works for any board picture (ChArUco boards here)."""

    def __init__(self, K: np.ndarray, D: np.ndarray, size: tuple[int, int], supersample: int = 3):
        self.K, self.D, self.size, self.ss = K, D, size, supersample
        self._rays = _rays(K, D, size, supersample)

    def render(self, texture: np.ndarray, tex_from_board: np.ndarray, rvec, tvec,
               background: int = 110) -> np.ndarray:
        """``tex_from_board``: 3x3 affine taking board-plane metres (x, y, 1) to texture pixel
        centres. Returns a grey uint8 image of ``size``."""
        import cv2

        Rb, _ = cv2.Rodrigues(np.asarray(rvec, dtype=np.float64))
        Hm = np.column_stack([Rb[:, 0], Rb[:, 1], np.asarray(tvec, dtype=np.float64)])
        Hinv = tex_from_board @ np.linalg.inv(Hm)  # normalised image coords -> texture pixels
        r = self._rays
        x, y = r[:, :, 0], r[:, :, 1]
        den = Hinv[2, 0] * x + Hinv[2, 1] * y + Hinv[2, 2]
        mx = ((Hinv[0, 0] * x + Hinv[0, 1] * y + Hinv[0, 2]) / den).astype(np.float32)
        my = ((Hinv[1, 0] * x + Hinv[1, 1] * y + Hinv[1, 2]) / den).astype(np.float32)
        big = cv2.remap(texture, mx, my, cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT,
                        borderValue=background)
        w, h = self.size
        return cv2.resize(big, (w, h), interpolation=cv2.INTER_AREA)


def charuco_texture(board: BoardSpec, px_per_square: int = 48) -> tuple[np.ndarray, np.ndarray]:
    """A ChArUco board picture with a one-square white margin, and the affine taking the board
    frame of :meth:`BoardSpec.object_points` (metres, corner 0 at the origin) to its pixels."""
    import cv2

    sq = px_per_square
    W, H = (board.cols + 1) * sq, (board.rows + 1) * sq
    img = board.cv_charuco().generateImage((W, H), marginSize=0)
    tex = np.full((H + 2 * sq, W + 2 * sq), 255, np.uint8)
    tex[sq:sq + H, sq:sq + W] = img
    s = sq / board.square
    # corner 0 is one square in from the board's top-left, which is one square in from the edge
    A = np.array([[s, 0, 2 * sq - 0.5], [0, s, 2 * sq - 0.5], [0, 0, 1.0]])
    return tex, A


def render_charuco_stereo(board: BoardSpec, rig: SyntheticRig, renderers, texture, A, rvec, tvec,
                          rng: np.random.Generator | None = None, noise: float = 1.5):
    """(left, right, left truth, right truth) of a ChArUco board posed by rvec/tvec (left camera).
    ``renderers``: a (left, right) pair of :class:`TextureRenderer` for ``rig``."""
    import cv2

    K1, D1, K2, D2, R, T = rig.matrices()
    R0, _ = cv2.Rodrigues(np.asarray(rvec, dtype=np.float64))
    r2, _ = cv2.Rodrigues(R @ R0)
    t2 = R @ np.asarray(tvec, dtype=np.float64) + T
    out = []
    obj = board.object_points().astype(np.float64)
    for ren, (rv, tv, K, D) in zip(renderers, ((rvec, tvec, K1, D1), (r2.ravel(), t2, K2, D2))):
        img = ren.render(texture, A, rv, tv).astype(np.float32)
        if rng is not None and noise > 0:
            img = img + rng.normal(0.0, noise, img.shape)
        truth, _ = cv2.projectPoints(obj, np.asarray(rv, dtype=np.float64), tv, K, D)
        out.append((np.clip(img, 0, 255).astype(np.uint8), truth.reshape(-1, 2)))
    return out[0][0], out[1][0], out[0][1], out[1][1]
