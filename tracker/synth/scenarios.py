"""The studio's scenarios: what the person (and anyone else) does, and how the light changes.

Each builder fills a :class:`Plan` with per-frame pose channels for the tracked person, an
optional second person, the illumination (gain, white-balance tint, a left-right light ramp)
and, for ``gestures``, the scripted gesture labels. Every scenario starts with 30 frames of the
empty room and the person walking in, unless ``present`` is set.
"""

from __future__ import annotations

import csv
import math
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..types import GestureLabel
from .body import BodyDims
from .motion import (FPS, HANG, Script, add_sway, come_back, cross_block, enter, half_view_width,
                     leave, reach_block, walk)

SCENARIOS: tuple[str, ...] = ("calm", "fast", "cross", "sign", "intruder", "lights", "leave", "skin",
                              "gestures")
EMPTY_FRAMES = 30
DEFAULT_FRAMES = 300
SIGN_DIR = "asl_rwth_boston104_hand_nose_tracks"


@dataclass
class Plan:
    n: int
    main: dict[str, np.ndarray]
    other: dict[str, np.ndarray] | None = None
    gain: np.ndarray | None = None  # (n,) exposure x illumination
    tint: np.ndarray | None = None  # (n,3) white-balance multipliers (BGR)
    ramp: np.ndarray | None = None  # (n,) strength of a left-right illumination ramp
    labels: list[GestureLabel] = field(default_factory=list)


@dataclass(frozen=True)
class Stage:
    """What a scenario needs to know about the camera and the room."""

    fx: float
    width: int
    back_z: float
    person_z: float
    person_x: float


def check_scenario(name: str) -> str:
    if name not in SCENARIOS:
        raise InputError(f"unknown synthetic scenario {name!r}; choose one of {', '.join(SCENARIOS)}")
    return name


def shared_data_dir() -> Path:
    env = os.environ.get("BODYDESK_SHARED_DATA")
    if env:
        return Path(env)
    return Path(__file__).resolve().parents[2].parent / "shared" / "data"


def load_sign_tracks() -> dict[int, np.ndarray]:
    """RWTH-BOSTON-104 tracks: video -> (frames, 6) left x,y, right x,y, nose x,y (pixels)."""
    root = shared_data_dir()
    path = root / SIGN_DIR / "hands_condensed.csv"
    if not path.is_file():
        raise InputError(f"{path}: the RWTH-BOSTON-104 hand tracks that drive the 'sign' scenario "
                         f"are missing; set BODYDESK_SHARED_DATA to the folder holding {SIGN_DIR}/ "
                         f"(default: ../shared/data beside the repository)")
    rows: dict[int, list[tuple[int, list[float]]]] = {}
    try:
        with path.open(newline="", encoding="utf-8") as fh:
            reader = csv.DictReader(fh)
            for r in reader:
                rows.setdefault(int(r["video"]), []).append(
                    (int(r["frame"]), [float(r[k]) for k in ("left-x", "left-y", "right-x", "right-y",
                                                               "nose-x", "nose-y")]))
    except (OSError, KeyError, ValueError) as exc:
        raise InputError(f"{path}: cannot read the sign-language tracks ({exc})") from None
    return {v: np.array([x for _, x in sorted(fr)]) for v, fr in rows.items()}


# ---------------------------------------------------------------------- builders
def _base(dims: BodyDims, rng: np.random.Generator, stage: Stage, present: bool) -> tuple[Script, float]:
    sc = Script(dims, rng)
    sc.set(0.0, x=stage.person_x, z=stage.person_z)
    start = enter(sc, present, stage.fx, stage.width, EMPTY_FRAMES)
    sc.t = start + (0 if present else 5)
    return sc, start


def _finish(sc: Script, n: int, rng: np.random.Generator, sway: float = 1.0) -> dict[str, np.ndarray]:
    ch = sc.sample(n)
    add_sway(ch, rng, sway)
    ch["present"] = (ch["present"] > 0.5).astype(np.float64)
    return ch


def build_calm(dims, rng, stage, present, n):
    sc, _ = _base(dims, rng, stage, present)
    reach_block(sc, n, "calm")
    return Plan(n=n, main=_finish(sc, n, rng))


def build_fast(dims, rng, stage, present, n):
    sc, _ = _base(dims, rng, stage, present)
    reach_block(sc, n, "fast")
    return Plan(n=n, main=_finish(sc, n, rng))


def build_cross(dims, rng, stage, present, n):
    sc, _ = _base(dims, rng, stage, present)
    cross_block(sc, n)
    return Plan(n=n, main=_finish(sc, n, rng))


def build_skin(dims, rng, stage, present, n):
    return build_calm(dims, rng, stage, present, n)


def build_leave(dims, rng, stage, present, n):
    sc, start = _base(dims, rng, stage, present)
    span = n - start
    t_leave = start + 0.3 * span
    reach_block(sc, t_leave, "calm")
    back = leave(sc, max(sc.t, t_leave), stage.fx, stage.width)
    t_back = back + rng.uniform(40, 70)
    sc.t = come_back(sc, t_back, stage.person_x, stage.person_z)
    reach_block(sc, n, "calm")
    return Plan(n=n, main=_finish(sc, n, rng))


def build_lights(dims, rng, stage, present, n):
    plan = build_calm(dims, rng, stage, present, n)
    f = np.arange(n, dtype=np.float64)
    gain = np.ones(n)
    tint = np.ones((n, 3))
    ramp = np.zeros(n)
    t1 = int(0.4 * n)
    t2 = int(0.72 * n)
    warm = np.array([0.72, 0.95, 1.3])  # BGR: warmer light
    cool = np.array([1.25, 1.02, 0.82])
    # a light goes off: sudden drop, auto exposure and white balance recover part of it
    s1 = np.clip((f - t1) / 3.0, 0, 1)
    rec1 = np.clip((f - t1 - 3) / (1.5 * FPS), 0, 1)
    drop = rng.uniform(0.4, 0.6)
    g1 = 1 - s1 * (1 - drop) + s1 * rec1 * (1 - drop) * 0.6
    w1 = 1 + s1[:, None] * (warm - 1) * (1 - 0.5 * rec1[:, None])
    # later a bright cool light comes on from one side
    s2 = np.clip((f - t2) / 4.0, 0, 1)
    rec2 = np.clip((f - t2 - 4) / (1.2 * FPS), 0, 1)
    g2 = 1 + s2 * 0.6 - s2 * rec2 * 0.35
    w2 = 1 + s2[:, None] * (cool / (w1[t2] if t2 < n else 1) - 1) * (1 - 0.4 * rec2[:, None])
    gain = g1 * g2
    tint = w1 * w2
    ramp = 0.5 * s1 * (1 - s2) * rng.choice([-1, 1]) + 0.35 * s2 * rng.choice([-1, 1])
    plan.gain, plan.tint, plan.ramp = gain, tint, ramp
    return plan


def build_intruder(dims, rng, stage, present, n):
    plan = build_calm(dims, rng, stage, present, n)
    other = Script(BodyDims.sample(rng), rng)
    z2 = min(stage.person_z + rng.uniform(0.9, 1.4), stage.back_z - 0.7)
    xo = half_view_width(z2, stage.fx, stage.width) + 0.7
    side = 1.0 if rng.random() < 0.5 else -1.0
    other.set(0.0, present=0.0, x=side * xo, z=z2, lswivel=0.0, rswivel=0.0, stride=0.0, bob=0.0,
              lean_fwd=0.0, lean_side=0.0, head_roll=0.0, head_pitch=0.0, head_yaw=0.0, yaw=0.0)
    other.set(0.0, lhx=HANG[0], lhy=HANG[1], lhz=-HANG[2], rhx=-HANG[0], rhy=HANG[1], rhz=-HANG[2])
    t = max(EMPTY_FRAMES + 80.0, 0.35 * n) if not present else 0.3 * n
    for k in range(2):
        other.set(t - 1, present=0.0)
        other.set(t, present=1.0)
        end = walk(other, t, side * xo, -side * xo, z2, z2, rng.uniform(0.8, 1.2), arrive_facing=False)
        # glance at the camera half way
        mid = 0.5 * (t + end)
        other.cut(mid - 10)
        other.move(mid - 10, 10, head_yaw=-other.value("yaw", mid - 10) * 0.8)
        other.move(mid + 8, 10, head_yaw=0.0)
        other.set(end, present=1.0)
        other.set(end + 0.5, present=0.0)
        side = -side
        t = end + rng.uniform(30, 60)
        if t > n - 60:
            break
    plan.other = _finish(other, n, rng)
    return plan


def build_sign(dims, rng, stage, present, n):
    tracks = load_sign_tracks()
    sc, start = _base(dims, rng, stage, present)
    vids = sorted(tracks)
    order = rng.permutation(vids)
    s = dims.scale
    px = 0.0031 * s  # metres per pixel of the original video (shoulders ~ 120 px apart)
    sh = dims.shoulder_half
    head_rel = np.array([0.0, -0.035 * s - 0.085 * s - 0.105 * s])  # head centre above shoulder line
    t = sc.t + 10
    # settle into the signing rest pose
    k = 0
    main_len = n
    sc.hand("left", sc.t, 10, 0.05, 0.45, 0.15)
    sc.hand("right", sc.t, 10, 0.05, 0.45, 0.15)
    while t < main_len - 5 and k < len(order):
        tr = tracks[int(order[k])]
        k += 1
        lx, ly, rx, ry, nx, ny = tr.T
        nose = np.array([np.median(nx), np.median(ny)])
        m = len(tr)
        fs = t + np.arange(m)
        for i in range(m):
            f = float(fs[i])
            if f >= main_len:
                break
            for side, hx, hy, sign in (("left", lx[i], ly[i], 1.0), ("right", rx[i], ry[i], -1.0)):
                # body frame: +x is the signer's left = the image's right in the video
                bx = (hx - nose[0]) * px
                by = (hy - nose[1]) * px + 0.02
                rel_x = bx - sign * sh  # relative to this side's shoulder, body x
                rel_y = by + head_rel[1]
                out = sign * rel_x
                fwd = float(np.clip(0.34 - 0.45 * max(0.0, rel_y - 0.15), 0.08, 0.36))
                key = "l" if side == "left" else "r"
                sc.set(f, **{f"{key}hx": sign * out, f"{key}hy": rel_y, f"{key}hz": -fwd})
            dn = (nx[i] - nose[0]) * px
            dv = (ny[i] - nose[1]) * px
            sc.set(f, lean_side=float(np.clip(-dn * 1.5, -0.15, 0.15)),
                   head_pitch=float(np.clip(dv * 4.0, -0.3, 0.3)),
                   head_roll=float(np.clip(dn * 3.0, -0.2, 0.2)))
        t = float(fs[-1]) + rng.uniform(8, 20)
        if rng.random() < 0.4:  # look aside between signs
            sc.move(t - 5, 15, head_yaw=rng.uniform(-0.9, 0.9))
            sc.move(t + 15, 15, head_yaw=0.0)
    return Plan(n=n, main=_finish(sc, n, rng, sway=0.6))


GESTURE_ORDER: tuple[tuple[str, str], ...] = (
    ("swipe_left", "right"), ("swipe_right", "right"), ("swipe_up", "right"), ("swipe_down", "right"),
    ("push", "right"), ("pull", "right"), ("raise_hand", "left"), ("wave", "right"),
    ("spread", "both"), ("pinch", "both"), ("clap", "both"),
    ("swipe_right", "left"), ("swipe_left", "left"),
)
#: the engaged rest pose of a hand relative to its shoulder (out, down, fwd): in front of the chest
ENGAGED_REST = (0.08, 0.14, 0.32)
#: frames of stillness in the engaged zone between two gestures (>= 1 s)
REST_FRAMES = 36
#: where the engaging hand waves (out, down, fwd from its shoulder: beside the head) and how
#: many 0.23 s swings of 0.18 m it makes
FOCUS_WAVE_AT = (0.15, -0.18, 0.12)
FOCUS_SWINGS = 5


def gesture_script(dims, rng, stage, present) -> tuple[Script, list[GestureLabel]]:
    """Engage, then every gesture of docs/gesture-vocabulary.md, each clearly above its thresholds.

    Preparatory and returning moves are slow and short enough not to look like another gesture
    (under 0.3 m for swipes, under 0.2 m for push/pull, under 0.25 m of hand-distance change).
    A fast raise of the hand is also a swipe up by the vocabulary's rules; raising and lowering
    are kept slow to limit that.
    """
    sc, start = _base(dims, rng, stage, present)
    labels: list[GestureLabel] = []
    sh = dims.shoulder_half
    t = sc.t + 15

    def lab(name, hand, a, b):
        labels.append(GestureLabel(name=name, hand=hand, start=int(math.floor(a)), end=int(math.ceil(b))))

    def quick():
        return float(rng.uniform(11, 15))  # 0.37-0.5 s: within the vocabulary's time limits

    # engage: the focus wave (docs/gestures.md): the right hand raised beside the head and waved
    # side to side while the left hangs, then lowered slowly into the engaged zone
    sc.hand("right", t, 40, *FOCUS_WAVE_AT)
    sc.hand("left", t, 40, *HANG)
    t += 40 + 6
    t0 = t
    for j in range(FOCUS_SWINGS):
        sc.hand("right", t, 7, FOCUS_WAVE_AT[0] + (0.09 if j % 2 == 0 else -0.09),
                *FOCUS_WAVE_AT[1:])
        t += 7
    sc.hand("right", t, 7, *FOCUS_WAVE_AT)
    t += 7
    lab("engage", "right", t0, t)
    t += 6
    sc.hand("right", t, 45, *ENGAGED_REST, swivel=0.0)
    t += 45 + REST_FRAMES
    for name, hand in GESTURE_ORDER:
        d = quick()
        if name in ("swipe_left", "swipe_right"):
            side = hand
            if side == "left":  # bring the left hand up into the engaged zone first, slowly
                sc.hand("right", t, 75, *HANG)
                sc.hand("left", t, 75, *ENGAGED_REST)
                t += 75 + 20
            to_user_left = name == "swipe_left"
            grows = (side == "left") == to_user_left
            a, b = (-0.14, 0.28) if grows else (0.28, -0.14)
            sc.hand(side, t, 28, a, 0.16, 0.32)
            t += 28 + 8
            sc.hand(side, t, d, b, 0.16, 0.32)
            lab(name, side, t, t + d)
            t += d + 6
            sc.hand(side, t, 28, *ENGAGED_REST)
            t += 28
        elif name in ("swipe_up", "swipe_down"):
            side = hand
            a, b = (0.3, -0.13) if name == "swipe_up" else (-0.1, 0.3)
            sc.hand(side, t, 28, 0.1, a, 0.3)
            t += 28 + 8
            sc.hand(side, t, d, 0.1, b, 0.3)
            lab(name, side, t, t + d)
            t += d + 6
            sc.hand(side, t, 30, *ENGAGED_REST)
            t += 30
        elif name in ("push", "pull"):
            side = hand
            a, b = (0.14, 0.44) if name == "push" else (0.44, 0.14)
            sc.hand(side, t, 28, 0.08, 0.12, a)
            t += 28 + 8
            sc.hand(side, t, d, 0.08, 0.12, b)
            lab(name, side, t, t + d)
            t += d + 6
            sc.hand(side, t, 28, *ENGAGED_REST)
            t += 28
        elif name == "raise_hand":
            side = hand
            sc.hand(side, t, 40, 0.1, -0.42 * dims.scale, 0.08)
            lab(name, side, t, t + 40 + 24)
            t += 40 + 24
            sc.hand(side, t, 110, *HANG)
            t += 110
        elif name == "wave":
            side = hand
            sc.hand(side, t, 40, 0.15, -0.18, 0.12)
            t += 40 + 6
            t0 = t
            for j in range(5):
                sc.hand(side, t, 7, 0.15 + (0.09 if j % 2 == 0 else -0.09), -0.18, 0.12)
                t += 7
            sc.hand(side, t, 7, 0.15, -0.18, 0.12)
            t += 7
            lab(name, side, t0, t)
            t += 6
            sc.hand(side, t, 45, *ENGAGED_REST)
            t += 45
        elif name == "spread":
            sc.hand("left", t, 60, 0.02, 0.16, 0.3)
            sc.hand("right", t, 60, 0.02, 0.16, 0.3)
            t += 60 + 10
            for side in ("left", "right"):
                sc.hand(side, t, d, 0.26, 0.16, 0.3)
            lab(name, "both", t, t + d)
            t += d
        elif name == "pinch":
            for side in ("left", "right"):
                sc.hand(side, t, d, -0.02, 0.16, 0.3)
            lab(name, "both", t, t + d)
            t += d
        elif name == "clap":
            dd = float(rng.uniform(8, 11))
            for side in ("left", "right"):
                sc.hand(side, t, dd, -sh + 0.045, 0.16, 0.3)
            lab(name, "both", t, t + dd)
            t += dd + 8
            for side in ("left", "right"):  # part slowly (less than a spread)
                sc.hand(side, t, 36, -0.02, 0.16, 0.3)
            t += 36
            sc.hand("left", t, 60, *HANG)
            sc.hand("right", t, 40, *ENGAGED_REST)
            t += 60
        t += REST_FRAMES  # >= 1 s of rest in the engaged zone between gestures
        sc.t = t
    # disengage: both hands down
    sc.hand("left", t, 75, *HANG)
    sc.hand("right", t, 75, *HANG)
    sc.t = t + 75 + 45
    return sc, labels


def build_gestures(dims, rng, stage, present, n):
    sc, labels = gesture_script(dims, rng, stage, present)
    if n <= 0:
        n = int(sc.t) + 1
    if sc.t < n:
        reach_block(sc, n, "calm")
    labels = [g for g in labels if g.end < n]
    return Plan(n=n, main=_finish(sc, n, rng, sway=0.6), labels=labels)


BUILDERS = {"calm": build_calm, "fast": build_fast, "cross": build_cross, "sign": build_sign,
            "intruder": build_intruder, "lights": build_lights, "leave": build_leave,
            "skin": build_skin, "gestures": build_gestures}

#: a scenario's length when ``frames`` is None
NATURAL_FRAMES = {"calm": 300, "fast": 300, "cross": 300, "sign": 450, "intruder": 360,
                  "lights": 360, "leave": 420, "skin": 300, "gestures": 0}


def build_plan(scenario: str, dims: BodyDims, rng: np.random.Generator, stage: Stage, present: bool,
               frames: int | None) -> Plan:
    check_scenario(scenario)
    n = NATURAL_FRAMES[scenario] if frames is None else int(frames)
    return BUILDERS[scenario](dims, rng, stage, present, n)
