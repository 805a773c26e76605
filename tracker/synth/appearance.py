"""How a synthetic person looks: face texture in a chosen skin tone, hair, clothes.

Colours are handled in linear light (float32, BGR channel order like OpenCV images) and turned
back into 8-bit sRGB only by the sensor model. The face photos live in ``resources/faces/`` (see
its ``SOURCE.txt``); ``faces.json`` describes each crop: the image's frame is the head's ellipse
(mapped onto the head ellipsoid's front), ``jaw`` is the face's own ellipse, and pixels outside
the jaw below ``fill_below_row`` (background, collar) are replaced by skin.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from functools import lru_cache

import cv2
import numpy as np

from ..errors import InputError

_LIN_LUT = ((np.arange(256, dtype=np.float64) / 255.0) ** 2.2).astype(np.float32)
_SRGB_STEPS = 4096
_SRGB_LUT = np.clip(np.round(255.0 * (np.arange(_SRGB_STEPS) / (_SRGB_STEPS - 1)) ** (1 / 2.2)),
                    0, 255).astype(np.uint8)


def srgb_to_linear(img: np.ndarray) -> np.ndarray:
    return _LIN_LUT[np.asarray(img, dtype=np.uint8)]


def linear_to_srgb(lin: np.ndarray) -> np.ndarray:
    """Linear [0, 1] float -> 8-bit sRGB-ish (gamma 2.2) via a lookup table."""
    idx = np.clip(lin * np.float32(_SRGB_STEPS - 1) + np.float32(0.5), 0, _SRGB_STEPS - 1)
    return _SRGB_LUT[idx.astype(np.uint16)]


def rgb(hexstr: str) -> np.ndarray:
    """'#rrggbb' (sRGB) -> linear BGR float32."""
    h = hexstr.lstrip("#")
    r, g, b = (int(h[i:i + 2], 16) for i in (0, 2, 4))
    return _LIN_LUT[np.array([b, g, r], dtype=np.uint8)]


#: target skin colours in OpenCV's 8-bit Lab (L, a, b): pale to deep.
SKIN_TONES: dict[str, tuple[float, float, float]] = {
    "pale": (182.0, 138.0, 146.0),
    "light": (170.0, 140.0, 150.0),
    "medium": (152.0, 141.0, 154.0),
    "olive": (140.0, 135.0, 157.0),
    "tan": (126.0, 143.0, 156.0),
    "brown": (106.0, 144.0, 152.0),
    "deep": (86.0, 141.0, 145.0),
}

SHIRTS = ("#1f2f4f", "#3a3a3e", "#8c1d1d", "#2f5d3a", "#d9d9d2", "#1b1b1d", "#2d5f9a",
          "#5a1e32", "#b08a2a", "#1f6b6b", "#6e6e74", "#4b3a6e")
BEIGE_SHIRTS = ("#d8b99a", "#cfae8c", "#e0c4a8")
PANTS = ("#23262e", "#2f3a52", "#4a4038", "#1a1a1a", "#555a60")


@lru_cache(maxsize=1)
def _faces() -> tuple[tuple[np.ndarray, dict], ...]:
    from ..resources import resource

    meta_path = resource("faces", "faces.json")
    try:
        meta = json.loads(meta_path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise InputError(f"{meta_path}: cannot read the face list ({exc}); reinstall bodydesk") from None
    out = []
    for f in meta["faces"]:
        p = resource("faces", f["file"])
        img = cv2.imread(str(p), cv2.IMREAD_COLOR)
        if img is None:
            raise InputError(f"{p}: cannot read this face image; reinstall bodydesk")
        out.append((img, f))
    return tuple(out)


def _box_mean(img: np.ndarray, boxes) -> np.ndarray:
    return np.concatenate([img[y0:y1, x0:x1].reshape(-1, img.shape[2])
                           for x0, y0, x1, y1 in boxes]).mean(axis=0)


@lru_cache(maxsize=32)
def _head_texture_cached(tone: str, face_index: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    out = _head_texture(tone, face_index)
    for a in out:
        a.flags.writeable = False
    return out


def head_texture(tone: str, face_index: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A head texture recoloured to ``tone``: (linear HxWx3 texture, skin colour, hair colour)."""
    return _head_texture_cached(tone, int(face_index))


def _head_texture(tone: str, face_index: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A head texture recoloured to ``tone``: (linear HxWx3 texture, skin colour, hair colour)."""
    faces = _faces()
    img, meta = faces[face_index % len(faces)]
    h, w = img.shape[:2]
    lab = cv2.cvtColor(img, cv2.COLOR_BGR2Lab).astype(np.float32)
    src = _box_mean(lab, meta["skin_boxes"])
    L, A, B = SKIN_TONES[tone]
    # keep the face's relative contrast (what the face detector needs), move the mean
    k = np.float32(0.85 + 0.15 * (L / src[0]))
    lab[..., 0] = L + (lab[..., 0] - src[0]) * k
    lab[..., 1] += A - src[1]
    lab[..., 2] += B - src[2]
    out = cv2.cvtColor(np.clip(lab, 0, 255).astype(np.uint8), cv2.COLOR_Lab2BGR)
    lin = srgb_to_linear(out)
    skin = _box_mean(lin, meta["skin_boxes"]).astype(np.float32)
    hair = _box_mean(lin, [meta["hair_box"]]).astype(np.float32)
    # the photo's background (connected to the border) becomes hair above, skin below; the
    # collar outside the jaw becomes skin; both feathered
    flood = np.zeros((h + 2, w + 2), np.uint8)
    tol = (meta["flood_tolerance"],) * 3
    for sx, sy in meta["border_seeds"]:
        cv2.floodFill(img.copy(), flood, (int(sx), int(sy)), 0, tol, tol,
                      cv2.FLOODFILL_MASK_ONLY | 4 | (1 << 8))
    yy, xx = np.mgrid[0:h, 0:w].astype(np.float32)
    hx, hy, hax, hay = meta.get("head", (w / 2, h / 2, w, h))
    outside = (((xx - hx) / hax) ** 2 + ((yy - hy) / hay) ** 2) > 1.0
    bg = cv2.GaussianBlur(((flood[1:-1, 1:-1] > 0) | outside).astype(np.float32), (0, 0), 1.5)
    jx, jy, jax, jay = meta["jaw"]
    rj = np.sqrt(((xx - jx) / jax) ** 2 + ((yy - jy) / jay) ** 2)
    below = np.clip((yy - meta["fill_below_row"]) / 10.0, 0, 1)
    collar = np.clip((rj - 0.97) / 0.08, 0, 1) * below
    upper = np.clip((meta["hair_until_row"] - yy) / 10.0, 0, 1)[..., None]
    fill = upper * hair + (1 - upper) * skin
    grain = 1.0 + 0.25 * (cv2.GaussianBlur(np.random.default_rng(0).standard_normal((h, w)).astype(np.float32),
                                          (0, 0), 1.0))[..., None]
    lin = lin * (1 - bg[..., None]) + fill * grain * bg[..., None]
    lin = lin * (1 - collar[..., None]) + skin * collar[..., None]
    return lin.astype(np.float32), skin, hair


@dataclass(frozen=True)
class Look:
    """A person's appearance (linear BGR colours)."""

    tone: str
    face: np.ndarray  # HxWx3 linear head texture (front hemisphere)
    skin: np.ndarray
    hair: np.ndarray
    shirt: np.ndarray
    shirt2: np.ndarray  # second colour of a pattern
    pattern: str  # "plain" | "stripes" | "check"
    short_sleeves: bool
    pants: np.ndarray
    cloth_noise: np.ndarray  # 2-D texture of fabric/fold shading, around 1.0


def sample_look(rng: np.random.Generator, *, beige: bool = False, short_sleeves: bool | None = None,
                tone: str | None = None) -> Look:
    faces = _faces()
    fi = int(rng.integers(len(faces)))
    allowed = [t for t in faces[fi][1].get("tones", list(SKIN_TONES)) if t in SKIN_TONES]
    tone = tone or str(rng.choice(allowed))
    face, skin, hair_tex = head_texture(tone, fi)
    hair = hair_tex * np.float32(rng.uniform(0.75, 1.0))
    if beige:
        shirt = rgb(str(rng.choice(BEIGE_SHIRTS)))
        pattern = "plain"
    else:
        shirt = rgb(str(rng.choice(SHIRTS)))
        pattern = str(rng.choice(["plain", "plain", "stripes", "check"]))
    shirt2 = np.clip(shirt * rng.uniform(0.35, 0.7) + rgb(str(rng.choice(SHIRTS))) * 0.3, 0, 1)
    if short_sleeves is None:
        short_sleeves = bool(rng.random() < 0.3)
    size = 128
    noise = np.zeros((size, size), np.float32)
    for octave, amp in ((4, 0.10), (12, 0.05), (40, 0.03)):
        g = rng.standard_normal((octave, octave)).astype(np.float32)
        noise += amp * cv2.resize(g, (size, size), interpolation=cv2.INTER_CUBIC)
    return Look(tone=tone, face=face, skin=skin, hair=hair.astype(np.float32),
                shirt=shirt.astype(np.float32), shirt2=shirt2.astype(np.float32), pattern=pattern,
                short_sleeves=short_sleeves, pants=rgb(str(rng.choice(PANTS))),
                cloth_noise=1.0 + noise)
