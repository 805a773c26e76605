"""A cluttered room behind the person, ray-cast once per camera and seed.

The room is a box (floor, ceiling, back and side walls) furnished with axis-aligned boxes
(bookshelf, cabinet, desk and monitor, door, pictures, a window, cardboard boxes) and ellipsoids
(plant foliage, a lamp shade). Surfaces carry procedural textures (painted walls, wooden planks,
book spines, pictures) and are lit by one point light plus hemispheric ambient light with a fake
ambient occlusion in the room's corners. Colours are linear BGR; the window and the lamp shade
emit light.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np

from .appearance import rgb
from .camera import VirtualCamera
from .geometry import INF, box_normal, cast_box, cast_ellipsoid

WALLS = ("#e8e4da", "#d9cfbf", "#c9ccc9", "#b9c7d3", "#c1cbb4", "#e4d6a8", "#d8c3c0", "#a9b3ad")
WOODS = ("#9a6b43", "#6b4a2e", "#b98d5f", "#4d3524", "#c9a77c")
CARPETS = ("#5d6166", "#3e4a5c", "#7a6e62", "#4f5a48")
BOOKS = ("#7a1f1f", "#1f3f7a", "#2f6a3a", "#c8b060", "#202020", "#e0e0d8", "#8a4a1a", "#4a2a6a",
         "#1f6a6a", "#b04040", "#d0d0c0", "#304050")
FURNITURE = ("#f0eee8", "#2a2a2c", "#7a5a3c", "#8c8f94", "#5a6a7a", "#a04030")


def _noise(rng: np.random.Generator, size: int, octaves=((4, 1.0), (16, 0.5), (64, 0.25))) -> np.ndarray:
    out = np.zeros((size, size), np.float32)
    for n, amp in octaves:
        g = rng.standard_normal((n, n)).astype(np.float32)
        out += amp * cv2.resize(g, (size, size), interpolation=cv2.INTER_CUBIC)
    return out / np.float32(sum(a for _, a in octaves))


@dataclass
class Material:
    kind: str  # "paint" | "wood" | "carpet" | "image" | "emissive"
    color: np.ndarray
    tex: np.ndarray | None = None  # 2-D noise (paint, wood) or HxWx3 linear image
    period: float = 1.0  # metres covered by one repeat of ``tex``
    origin: tuple[float, float] = (0.0, 0.0)  # image materials: face coords of the image's corner
    extent: tuple[float, float] = (1.0, 1.0)  # image materials: metres the image spans
    emission: float = 0.0
    depth_dropout: float = 0.0  # extra chance of a missing depth pixel (dark, glossy, glass)

    def albedo(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """(N,3) albedo at face coordinates ``a`` (horizontal) and ``b`` (vertical), metres."""
        if self.kind == "image":
            img = self.tex
            h, w = img.shape[:2]
            i = np.clip(((b - self.origin[1]) / self.extent[1] * h).astype(np.int32), 0, h - 1)
            j = np.clip(((a - self.origin[0]) / self.extent[0] * w).astype(np.int32), 0, w - 1)
            return img[i, j]
        tex = self.tex
        n = tex.shape[0]
        if self.kind == "wood":
            plank = np.floor(a / 0.14).astype(np.int32)
            off = (plank * 0.37) % 1.0
            seg = np.floor(b / 1.3 + off).astype(np.int32)
            h = ((plank * 73856093) ^ (seg * 19349663)) & 1023
            shade = 0.82 + 0.36 * (h / 1023.0)
            gi = ((a / 0.14 * 7.0) * n).astype(np.int32) % n
            gj = ((b / 2.0) * n).astype(np.int32) % n
            grain = 1.0 + 0.18 * tex[gi, gj]
            fa = (a / 0.14) % 1.0
            joint = np.where((fa < 0.02) | (fa > 0.98), 0.55, 1.0)
            val = (shade * grain * joint).astype(np.float32)
            return self.color[None, :] * val[:, None]
        ii = ((b / self.period) * n).astype(np.int32) % n
        jj = ((a / self.period) * n).astype(np.int32) % n
        amp = 0.05 if self.kind == "paint" else 0.22
        val = (1.0 + amp * tex[ii, jj]).astype(np.float32)
        return self.color[None, :] * val[:, None]


@dataclass
class Room:
    camera_height: float
    back_z: float
    left_x: float
    right_x: float
    height: float
    materials: dict[str, Material]
    boxes: list[tuple[np.ndarray, np.ndarray, str]] = field(default_factory=list)
    ellipsoids: list[tuple[np.ndarray, np.ndarray, str]] = field(default_factory=list)
    light_pos: np.ndarray = field(default_factory=lambda: np.array([0.8, -0.9, 1.2]))
    light_power: float = 3.0
    ambient: float = 0.35

    @property
    def ceiling_y(self) -> float:
        return self.camera_height - self.height


def _picture(rng: np.random.Generator, w: int, h: int) -> np.ndarray:
    img = np.zeros((h, w, 3), np.uint8)
    top = rng.integers(60, 230, 3)
    bot = rng.integers(20, 200, 3)
    ramp = np.linspace(0, 1, h)[:, None, None]
    img[:] = (top * (1 - ramp) + bot * ramp).astype(np.uint8)
    for _ in range(int(rng.integers(3, 9))):
        col = tuple(int(c) for c in rng.integers(0, 255, 3))
        if rng.random() < 0.5:
            cv2.circle(img, (int(rng.integers(0, w)), int(rng.integers(0, h))),
                       int(rng.integers(4, max(5, w // 3))), col, -1, cv2.LINE_AA)
        else:
            x0, y0 = int(rng.integers(0, w)), int(rng.integers(0, h))
            cv2.rectangle(img, (x0, y0), (x0 + int(rng.integers(5, w // 2)),
                                          y0 + int(rng.integers(5, h // 2))), col, -1)
    img = cv2.GaussianBlur(img, (0, 0), 1.2)
    border = max(2, w // 18)
    frame_col = rng.choice([(30, 30, 30), (200, 200, 200), (40, 70, 110)])
    img[:border], img[-border:], img[:, :border], img[:, -border:] = frame_col, frame_col, frame_col, frame_col
    return (img.astype(np.float32) / 255.0) ** 2.2


def _bookshelf(rng: np.random.Generator, w_m: float, h_m: float, wood: np.ndarray) -> np.ndarray:
    ppm = 220
    W, H = int(w_m * ppm), int(h_m * ppm)
    img = np.zeros((H, W, 3), np.float32)
    img[:] = wood * 0.25  # the dark inside of the shelf
    shelf_h = 0.34
    board = int(0.025 * ppm)
    y = 0
    while y < H:
        img[y:y + board] = wood
        top = y + board
        bottom = min(H, int(y + shelf_h * ppm))
        x = int(0.02 * ppm)
        while x < W - int(0.02 * ppm):
            bw = int(rng.uniform(0.018, 0.05) * ppm)
            if rng.random() < 0.12:  # a gap or a lying stack
                x += bw * 2
                continue
            bh = int(rng.uniform(0.55, 0.95) * (bottom - top))
            col = rgb(str(rng.choice(BOOKS))) * rng.uniform(0.7, 1.1)
            img[bottom - bh:bottom, x:min(x + bw, W)] = col
            if rng.random() < 0.5:  # a band on the spine
                yb = bottom - int(bh * rng.uniform(0.6, 0.85))
                img[yb:yb + max(2, bh // 12), x:min(x + bw, W)] = col * 0.4 + 0.3
            img[bottom - bh:bottom, x:x + 1] *= 0.6
            x += bw
        y = bottom
    img[:, :board] = wood
    img[:, -board:] = wood
    return img


def build_room(rng: np.random.Generator, camera_height: float, skin: np.ndarray | None = None) -> Room:
    """A furnished room (``skin``: add objects of that colour, for the ``skin`` scenario)."""
    back_z = float(rng.uniform(3.4, 4.6))
    left_x = -float(rng.uniform(1.9, 2.6))
    right_x = float(rng.uniform(1.9, 2.6))
    height = float(rng.uniform(2.5, 2.8))
    wood = rgb(str(rng.choice(WOODS)))
    mats: dict[str, Material] = {
        "wall": Material("paint", rgb(str(rng.choice(WALLS))), _noise(rng, 256), period=2.5),
        "wall2": Material("paint", rgb(str(rng.choice(WALLS))), _noise(rng, 256), period=2.5),
        "ceiling": Material("paint", rgb("#f2f2ee"), _noise(rng, 64), period=3.0),
        "skirting": Material("paint", rgb("#f4f4f0") * 0.9, _noise(rng, 64), period=2.0),
        "wood": Material("wood", wood, _noise(rng, 256, ((8, 1.0), (64, 0.6), (200, 0.4))), period=1.0),
        "dark": Material("paint", rgb("#151517"), _noise(rng, 64), period=1.0, depth_dropout=0.35),
        "glass": Material("emissive", rgb("#dfe8f2"), _noise(rng, 64), period=1.0, emission=2.2,
                          depth_dropout=0.9),
        "lampshade": Material("emissive", rgb("#f6e6c0"), _noise(rng, 64), period=0.5, emission=1.3),
        "plant": Material("carpet", rgb("#3f6e2e"), _noise(rng, 128, ((6, 1.0), (30, 1.0), (90, 1.0))),
                          period=0.4),
        "pot": Material("paint", rgb(str(rng.choice(["#b05a3a", "#e0e0e0", "#303030"]))),
                        _noise(rng, 64), period=0.5),
        "cabinet": Material("paint", rgb(str(rng.choice(FURNITURE))), _noise(rng, 64), period=1.0),
        "fabric": Material("carpet", rgb(str(rng.choice(["#5a4a6a", "#3a5a7a", "#7a3a3a", "#6a6a6a"]))),
                           _noise(rng, 128, ((20, 1.0), (100, 0.8))), period=0.6),
    }
    if rng.random() < 0.6:
        mats["floor"] = Material("wood", rgb(str(rng.choice(WOODS))),
                                 _noise(rng, 256, ((8, 1.0), (64, 0.6), (200, 0.4))), period=1.0)
    else:
        mats["floor"] = Material("carpet", rgb(str(rng.choice(CARPETS))),
                                 _noise(rng, 256, ((16, 1.0), (128, 1.0))), period=1.0)
    room = Room(camera_height=camera_height, back_z=back_z, left_x=left_x, right_x=right_x,
                height=height, materials=mats)
    fy = camera_height  # floor y
    boxes = room.boxes
    # skirting board along the back wall
    boxes.append((np.array([left_x, fy - 0.09, back_z - 0.015]), np.array([right_x, fy, back_z]), "skirting"))
    side = 1 if rng.random() < 0.5 else -1
    # bookshelf against the back wall
    bw, bh = float(rng.uniform(0.8, 1.3)), float(rng.uniform(1.6, 2.1))
    bx = side * float(rng.uniform(0.3, 1.0))
    lo = np.array([bx - bw / 2, fy - bh, back_z - 0.32])
    hi = np.array([bx + bw / 2, fy, back_z - 0.01])
    mats["books"] = Material("image", wood, _bookshelf(rng, bw, bh, wood), origin=(lo[0], lo[1]),
                             extent=(bw, bh))
    boxes.append((lo, hi, "books"))
    # a cabinet with a monitor, on the other side of the back wall
    cw = float(rng.uniform(0.8, 1.4))
    cx = -side * float(rng.uniform(0.6, 1.2))
    ch = float(rng.uniform(0.7, 0.85))
    boxes.append((np.array([cx - cw / 2, fy - ch, back_z - 0.5]), np.array([cx + cw / 2, fy, back_z - 0.01]),
                  "cabinet"))
    mw = float(rng.uniform(0.45, 0.65))
    boxes.append((np.array([cx - mw / 2, fy - ch - 0.36, back_z - 0.3]),
                  np.array([cx + mw / 2, fy - ch - 0.04, back_z - 0.26]), "dark"))
    boxes.append((np.array([cx - 0.04, fy - ch - 0.06, back_z - 0.28]),
                  np.array([cx + 0.04, fy - ch, back_z - 0.2]), "dark"))
    # pictures on the back wall
    for k in range(int(rng.integers(1, 4))):
        pw, ph = float(rng.uniform(0.3, 0.8)), float(rng.uniform(0.25, 0.6))
        px = float(rng.uniform(left_x + 0.4, right_x - 0.4))
        py = fy - float(rng.uniform(1.5, 1.9))
        name = f"picture{k}"
        img = _picture(rng, int(pw * 200), int(ph * 200))
        mats[name] = Material("image", rgb("#808080"), img, origin=(px - pw / 2, py - ph / 2), extent=(pw, ph))
        boxes.append((np.array([px - pw / 2, py - ph / 2, back_z - 0.03]),
                      np.array([px + pw / 2, py + ph / 2, back_z - 0.005]), name))
    # a window on a side wall (glass emits)
    wx = left_x if rng.random() < 0.5 else right_x
    wz0 = float(rng.uniform(1.3, back_z - 1.6))
    wzl = float(rng.uniform(0.9, 1.4))
    wy0, wy1 = fy - float(rng.uniform(2.0, 2.2)), fy - float(rng.uniform(0.9, 1.1))
    sgn = 1 if wx > 0 else -1
    boxes.append((np.array([min(wx, wx - sgn * 0.02), wy0, wz0]), np.array([max(wx, wx - sgn * 0.02), wy1, wz0 + wzl]),
                  "glass"))
    for frac in (0.0, 0.5, 1.0):  # frame bars
        zz = wz0 + frac * wzl
        boxes.append((np.array([min(wx, wx - sgn * 0.05), wy0, zz - 0.03]),
                      np.array([max(wx, wx - sgn * 0.05), wy1, zz + 0.03]), "skirting"))
    # the main light: a lamp near the ceiling, above and behind the camera or a little in front
    # (sometimes on the window's side)
    room.light_pos = np.array([float(rng.uniform(-1.2, 1.2)) if rng.random() < 0.6 else wx - sgn * 0.6,
                               fy - height + float(rng.uniform(0.3, 0.7)), float(rng.uniform(-0.3, 0.6))])
    # a door on the other side wall
    dx = right_x if wx < 0 else left_x
    dz = float(rng.uniform(1.6, back_z - 1.0))
    boxes.append((np.array([min(dx, dx - np.sign(dx) * 0.03), fy - 2.05, dz]),
                  np.array([max(dx, dx - np.sign(dx) * 0.03), fy, dz + 0.85]),
                  "wood" if rng.random() < 0.5 else "cabinet"))
    # a plant in a pot
    pxp = float(rng.uniform(left_x + 0.4, right_x - 0.4))
    pzp = back_z - float(rng.uniform(0.4, 0.9))
    if abs(pxp) < 0.9:
        pzp = back_z - 0.35
    boxes.append((np.array([pxp - 0.14, fy - 0.35, pzp - 0.14]), np.array([pxp + 0.14, fy, pzp + 0.14]), "pot"))
    for _ in range(3):
        c = np.array([pxp + rng.uniform(-0.15, 0.15), fy - 0.35 - rng.uniform(0.25, 0.55),
                      pzp + rng.uniform(-0.1, 0.1)])
        room.ellipsoids.append((c, rng.uniform(0.15, 0.3, 3), "plant"))
    # a floor lamp
    lx = float(np.clip(-pxp + rng.uniform(-0.3, 0.3), left_x + 0.4, right_x - 0.4))
    lz = back_z - 0.4
    boxes.append((np.array([lx - 0.015, fy - 1.5, lz - 0.015]), np.array([lx + 0.015, fy, lz + 0.015]), "dark"))
    room.ellipsoids.append((np.array([lx, fy - 1.6, lz]), np.array([0.18, 0.13, 0.18]), "lampshade"))
    # an armchair / sofa by a side wall
    sx = (left_x + 0.5) if rng.random() < 0.5 else (right_x - 0.5)
    sz = float(rng.uniform(2.2, back_z - 0.8))
    boxes.append((np.array([sx - 0.45, fy - 0.45, sz - 0.4]), np.array([sx + 0.45, fy, sz + 0.4]), "fabric"))
    boxes.append((np.array([sx - 0.45, fy - 0.85, sz + 0.25]), np.array([sx + 0.45, fy - 0.45, sz + 0.4]), "fabric"))
    if skin is not None:
        # skin-coloured clutter: a cardboard box, a pale-wood panel, a beige cushion and poster
        for k, (lo_, hi_) in enumerate((
                ([-side * 1.3 - 0.25, fy - 0.45, back_z - 0.9], [-side * 1.3 + 0.25, fy, back_z - 0.5]),
                ([side * 0.2 - 0.3, fy - 1.9, back_z - 0.02], [side * 0.2 + 0.3, fy - 1.2, back_z - 0.005]),
                ([sx - 0.25, fy - 0.75, sz + 0.05], [sx + 0.25, fy - 0.45, sz + 0.25]),
                ([cx - 0.15, fy - ch - 0.6, back_z - 0.2], [cx + 0.15, fy - ch - 0.4, back_z - 0.05]))):
            name = f"skin{k}"
            mats[name] = Material("paint", (skin * rng.uniform(0.8, 1.15, 3)).astype(np.float32),
                                  _noise(rng, 64), period=0.5)
            boxes.append((np.array(lo_), np.array(hi_), name))
    room.light_power = float(rng.uniform(2.2, 3.6))
    room.ambient = float(rng.uniform(0.25, 0.42))
    return room


def _face_coords(p: np.ndarray, face: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    ax = face // 2
    a = np.where(ax == 0, p[:, 2], p[:, 0])
    b = np.where(ax == 1, p[:, 2], p[:, 1])
    return a, b


def shade(room: Room, p_world: np.ndarray, n_world: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Irradiance (N,) of a point light plus hemispheric ambient at world points, and the share
    of it that comes straight from the light (what a shadow takes away)."""
    l = room.light_pos[None, :] - p_world
    d2 = np.maximum(np.einsum("ij,ij->i", l, l), 0.05)
    ndl = np.maximum(np.einsum("ij,ij->i", n_world, l) / np.sqrt(d2), 0.0)
    direct = room.light_power * ndl / d2
    hemi = room.ambient * (0.75 - 0.25 * n_world[:, 1])
    total = direct + hemi
    return total.astype(np.float32), (direct / np.maximum(total, 1e-6)).astype(np.float32)


def render_room(room: Room, cam: VirtualCamera, R_wc: np.ndarray, t_wc: np.ndarray
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Ray-cast the room into ``cam``'s ideal canvas.

    ``R_wc``, ``t_wc`` map world points into this camera: ``p_cam = R_wc @ p_world + t_wc``.
    Returns linear colour (ch,cw,3), camera depth z (ch,cw), a per-pixel chance of a missing
    depth measurement (ch,cw) from the surface's material, and the share of each pixel's light
    that comes straight from the point light (ch,cw).
    """
    X, Y = np.meshgrid(cam.xn, cam.yn)
    dc = np.stack([X, Y, np.ones_like(X)], axis=-1).astype(np.float32)
    dw = dc @ R_wc.astype(np.float32)  # rows: R^T @ d
    o = (-R_wc.T @ t_wc).astype(np.float64)
    dx, dy, dz = dw[..., 0], dw[..., 1], dw[..., 2]
    shape = X.shape
    tbest = np.full(shape, INF, np.float32)
    mat_id = np.full(shape, -1, np.int16)
    normal = np.zeros(shape + (3,), np.float32)
    names: list[str] = []

    def mid(name: str) -> int:
        if name not in names:
            names.append(name)
        return names.index(name)

    with np.errstate(divide="ignore", invalid="ignore"):
        planes = (  # (axis, value, normal sign, material)
            (1, room.camera_height, -1.0, "floor"), (1, room.ceiling_y, 1.0, "ceiling"),
            (2, room.back_z, -1.0, "wall"), (0, room.left_x, 1.0, "wall2"), (0, room.right_x, -1.0, "wall2"))
        for ax, val, sgn, name in planes:
            d = (dx, dy, dz)[ax]
            t = (np.float32(val - o[ax]) / d).astype(np.float32)
            t = np.where(t > 1e-3, t, INF)
            better = t < tbest
            tbest = np.where(better, t, tbest)
            mat_id = np.where(better, np.int16(mid(name)), mat_id)
            nv = np.zeros(3, np.float32)
            nv[ax] = sgn
            normal[better] = nv
    for lo, hi, name in room.boxes:
        t, face = cast_box(dx, dy, dz, o, lo, hi)
        better = t < tbest
        if not better.any():
            continue
        tbest = np.where(better, t, tbest)
        mat_id = np.where(better, np.int16(mid(name)), mat_id)
        normal[better] = box_normal(face[better])
    for c, radii, name in room.ellipsoids:
        cc = R_wc @ c + t_wc
        t = cast_ellipsoid(cam.xn, cam.yn, cc, np.eye(3), radii)
        better = t < tbest
        if not better.any():
            continue
        tbest = np.where(better, t, tbest)
        mat_id = np.where(better, np.int16(mid(name)), mat_id)
        pw = o + dw[better] * tbest[better][:, None]
        nn = (pw - c) / (radii ** 2)
        normal[better] = nn / np.linalg.norm(nn, axis=1, keepdims=True)
    tbest = np.where(np.isfinite(tbest), tbest, np.float32(room.back_z * 3))
    p = o[None, :] + dw.reshape(-1, 3) * tbest.reshape(-1, 1)
    nrm = normal.reshape(-1, 3)
    color = np.zeros((p.shape[0], 3), np.float32)
    dropout = np.zeros(p.shape[0], np.float32)
    ids = mat_id.ravel()
    irr, direct = shade(room, p, nrm)
    # fake ambient occlusion: darker near the room's edges
    dist = np.minimum.reduce([np.abs(p[:, 1] - room.camera_height), np.abs(p[:, 1] - room.ceiling_y),
                              np.abs(p[:, 2] - room.back_z), np.abs(p[:, 0] - room.left_x),
                              np.abs(p[:, 0] - room.right_x)])
    second = np.sort(np.stack([np.abs(p[:, 1] - room.camera_height), np.abs(p[:, 1] - room.ceiling_y),
                               np.abs(p[:, 2] - room.back_z), np.abs(p[:, 0] - room.left_x),
                               np.abs(p[:, 0] - room.right_x)]), axis=0)[1]
    ao = 1.0 - 0.35 * np.exp(-second / 0.25) * (dist < 0.05)
    for k, name in enumerate(names):
        sel = ids == k
        if not sel.any():
            continue
        m = room.materials[name]
        a, b = _face_coords(p[sel], np.argmax(np.abs(nrm[sel]), axis=1).astype(np.int8) * 2)
        alb = m.albedo(a, b)
        if m.kind == "emissive":
            color[sel] = alb * np.float32(m.emission)
            direct[sel] = 0.0
        else:
            color[sel] = alb * (irr[sel] * ao[sel])[:, None]
        dropout[sel] = m.depth_dropout
    color = color.reshape(shape + (3,))
    return color, tbest.astype(np.float32), dropout.reshape(shape), direct.reshape(shape)
