"""Motion scripts: the pose channels of every frame of a scenario.

A :class:`Script` holds one keyframe track per pose channel (see
:data:`tracker.synth.body.POSE_CHANNELS`); moves between keyframes follow a minimum-jerk profile,
as human reaching does, and small smooth random sway (breathing, balance, tremor) is added on
top. Hand targets are given in the body frame relative to each shoulder as
``(out, down, forward)`` in metres: ``out`` away from the body's midline, ``down`` below the
shoulder, ``forward`` towards the camera for a person facing it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .body import POSE_CHANNELS, BodyDims

FPS = 30.0

#: rest poses of a hand relative to its shoulder: (out, down, forward)
HANG = (0.05, 0.53, 0.06)


def min_jerk(s: np.ndarray) -> np.ndarray:
    s = np.clip(s, 0.0, 1.0)
    return s * s * s * (10 - 15 * s + 6 * s * s)


@dataclass
class Track:
    keys: list[tuple[float, float]] = field(default_factory=list)

    def value_at(self, f: float) -> float:
        if not self.keys:
            return 0.0
        for (f0, v0), (f1, v1) in zip(self.keys, self.keys[1:]):
            if f0 <= f <= f1:
                return v0 if f1 == f0 else v0 + (v1 - v0) * float(min_jerk(np.array((f - f0) / (f1 - f0))))
        return self.keys[-1][1] if f >= self.keys[-1][0] else self.keys[0][1]

    def add(self, f: float, v: float) -> None:
        if self.keys and f < self.keys[-1][0]:
            raise ValueError("keyframes must be added in time order")
        self.keys.append((float(f), float(v)))

    def sample(self, n: int) -> np.ndarray:
        out = np.empty(n, np.float64)
        if not self.keys:
            out[:] = 0.0
            return out
        f = np.arange(n, dtype=np.float64)
        fs = np.array([k[0] for k in self.keys])
        vs = np.array([k[1] for k in self.keys])
        idx = np.clip(np.searchsorted(fs, f, side="right") - 1, 0, len(fs) - 1)
        nxt = np.clip(idx + 1, 0, len(fs) - 1)
        span = fs[nxt] - fs[idx]
        s = np.where(span > 0, (f - fs[idx]) / np.where(span > 0, span, 1), 1.0)
        out = vs[idx] + (vs[nxt] - vs[idx]) * min_jerk(s)
        out[f < fs[0]] = vs[0]
        return out


class Script:
    """Keyframed pose channels plus scripted events (gesture labels, lighting)."""

    def __init__(self, dims: BodyDims, rng: np.random.Generator) -> None:
        self.dims = dims
        self.rng = rng
        self.tracks = {c: Track() for c in POSE_CHANNELS}
        self.labels: list[tuple[str, str, int, int]] = []
        self.t = 0.0  # current frame (the end of the last scheduled move)

    def value(self, ch: str, f: float | None = None) -> float:
        return self.tracks[ch].value_at(self.t if f is None else f)

    def set(self, f: float, **values: float) -> None:
        for ch, v in values.items():
            self.tracks[ch].add(f, v)

    def move(self, start: float, dur: float, **values: float) -> None:
        """Move channels to ``values`` over ``dur`` frames from ``start`` (or, for a channel still
        busy with an earlier move, from the end of that move)."""
        for ch, v in values.items():
            tr = self.tracks[ch]
            if tr.keys and tr.keys[-1][0] > start:
                s0, v0 = tr.keys[-1]
            else:
                s0, v0 = start, tr.value_at(start)
            tr.add(s0, v0)
            tr.add(s0 + max(dur, 1e-3), v)

    def cut(self, f: float) -> None:
        """Drop every plan after frame ``f`` (the pose at ``f`` is kept)."""
        for tr in self.tracks.values():
            if tr.keys and tr.keys[-1][0] > f:
                v = tr.value_at(f)
                tr.keys = [k for k in tr.keys if k[0] <= f] + [(float(f), v)]

    def hand(self, side: str, start: float, dur: float, out: float, down: float, fwd: float,
             swivel: float | None = None) -> None:
        k = "l" if side == "left" else "r"
        sign = 1.0 if side == "left" else -1.0
        vals = {f"{k}hx": sign * out, f"{k}hy": down, f"{k}hz": -fwd}
        if swivel is not None:
            vals[f"{k}swivel"] = swivel
        self.move(start, dur, **vals)

    def hand_at(self, side: str, f: float) -> tuple[float, float, float]:
        k = "l" if side == "left" else "r"
        sign = 1.0 if side == "left" else -1.0
        return (sign * self.value(f"{k}hx", f), self.value(f"{k}hy", f), -self.value(f"{k}hz", f))

    def sample(self, n: int) -> dict[str, np.ndarray]:
        return {c: tr.sample(n) for c, tr in self.tracks.items()}

    # ------------------------------------------------------------------ body helpers
    def chin_target(self) -> tuple[float, float, float]:
        """Where a hand's centre rests under the chin, relative to the left shoulder (out, down, fwd)."""
        s = self.dims.scale
        return (-self.dims.shoulder_half + 0.01, -0.085 * s, 0.10 * s)


def smooth_noise(rng: np.random.Generator, n: int, sigma_frames: float, amp: float) -> np.ndarray:
    """Zero-mean smooth random signal with standard deviation ``amp``."""
    k = int(max(1, 3 * sigma_frames))
    raw = rng.standard_normal(n + 2 * k)
    x = np.arange(-k, k + 1)
    g = np.exp(-0.5 * (x / sigma_frames) ** 2)
    sm = np.convolve(raw, g / g.sum(), mode="same")[k:k + n]
    sd = sm.std()
    return sm * (amp / sd) if sd > 0 else sm


def add_sway(ch: dict[str, np.ndarray], rng: np.random.Generator, scale: float = 1.0) -> None:
    n = len(ch["x"])
    for name, sig, amp in (("x", 40, 0.012), ("z", 50, 0.01), ("lean_side", 45, 0.012),
                           ("lean_fwd", 45, 0.012), ("yaw", 50, 0.03), ("head_yaw", 25, 0.03),
                           ("head_pitch", 25, 0.025), ("head_roll", 30, 0.02),
                           ("lhx", 12, 0.006), ("lhy", 12, 0.006), ("lhz", 12, 0.006),
                           ("rhx", 12, 0.006), ("rhy", 12, 0.006), ("rhz", 12, 0.006),
                           ("lswivel", 30, 0.1), ("rswivel", 30, 0.1)):
        ch[name] = ch[name] + smooth_noise(rng, n, sig, amp * scale)
    # breathing
    f = np.arange(n)
    ch["bob"] = ch["bob"] + 0.003 * np.sin(2 * np.pi * f / (FPS * rng.uniform(3.5, 5.0)))


# ---------------------------------------------------------------------- walking
def half_view_width(z: float, fx: float, width: int) -> float:
    return z * (width / 2) / fx


def walk(sc: Script, start: float, x0: float, x1: float, z0: float, z1: float, speed: float,
         arrive_facing: bool = True) -> float:
    """Walk from (x0, z0) to (x1, z1) starting at frame ``start``; return the arrival frame."""
    dist = math.hypot(x1 - x0, z1 - z0)
    dur = max(10.0, dist / speed * FPS)
    heading = math.atan2(x1 - x0, -(z1 - z0))  # yaw that faces the walking direction
    yaw_walk = -heading
    rng = sc.rng
    sc.set(start, x=x0, z=z0)
    sc.move(start, 6, yaw=yaw_walk * 0.9, head_yaw=-yaw_walk * rng.uniform(0.15, 0.45),
            head_pitch=rng.uniform(-0.05, 0.1))
    sc.set(start + dur, x=x1, z=z1)
    # stride and bob with about two steps a second, arms swinging in anti-phase
    steps = max(2, int(round(dur / FPS * 2.0)))
    for k in range(steps + 1):
        f = start + dur * k / steps
        sgn = 1.0 if k % 2 == 0 else -1.0
        amp = 0.0 if k in (0, steps) else 1.0
        sc.set(f, stride=sgn * amp * 0.8, bob=-0.015 * amp)
        sc.set(f, lhx=0.05, lhy=0.52, lhz=-0.06 + sgn * amp * 0.14,
               rhx=-0.05, rhy=0.52, rhz=-0.06 - sgn * amp * 0.14)
        if k < steps:
            mid = f + dur / steps / 2
            sc.set(mid, bob=0.0 if amp else 0.0)
    end = start + dur
    if arrive_facing:
        sc.move(end, 18, yaw=0.0, head_yaw=0.0, head_pitch=0.0)
        end += 18
    sc.t = end
    return end


def enter(sc: Script, present: bool, fx: float, width: int, empty: int = 30) -> float:
    """The room alone for ``empty`` frames, then the person walks in; or already there."""
    rng = sc.rng
    z = float(sc.value("z"))
    x = float(sc.value("x"))
    lh, rh = HANG, HANG
    sc.set(0.0, lswivel=0.0, rswivel=0.0, stride=0.0, bob=0.0, lean_fwd=0.0, lean_side=0.0,
           head_roll=0.0, head_pitch=0.0, head_yaw=0.0, yaw=0.0)
    sc.set(0.0, lhx=lh[0], lhy=lh[1], lhz=-lh[2], rhx=-rh[0], rhy=rh[1], rhz=-rh[2])
    if present:
        sc.set(0.0, present=1.0, x=x, z=z)
        sc.t = 0.0
        return 0.0
    side = 1.0 if rng.random() < 0.5 else -1.0
    x_out = side * (half_view_width(z + 0.3, fx, width) + 0.7)
    sc.set(0.0, present=0.0, x=x_out, z=z + 0.3)
    sc.set(float(empty) - 0.5, present=0.0)
    sc.set(float(empty), present=1.0)
    end = walk(sc, float(empty), x_out, x, z + 0.3, z, rng.uniform(0.9, 1.3))
    return end


def leave(sc: Script, start: float, fx: float, width: int) -> float:
    rng = sc.rng
    z = float(sc.value("z", start))
    x = float(sc.value("x", start))
    side = 1.0 if rng.random() < 0.5 else -1.0
    x_out = side * (half_view_width(z + 0.3, fx, width) + 0.8)
    sc.cut(start)
    sc.hand("left", start, 15, *HANG)
    sc.hand("right", start, 15, *HANG)
    end = walk(sc, start + 15, x, x_out, z, z + 0.3, rng.uniform(0.9, 1.3), arrive_facing=False)
    sc.set(end, present=1.0)
    sc.set(end + 0.5, present=0.0)
    sc.t = end + 1
    return end + 1


def come_back(sc: Script, start: float, x: float, z: float) -> float:
    """Walk back in from wherever the person went (after :func:`leave`)."""
    x_out, z_out = sc.value("x", start), sc.value("z", start)
    sc.set(start, present=0.0)
    sc.set(start + 0.5, present=1.0)
    sc.set(start, x=x_out, z=z_out)
    return walk(sc, start + 1, x_out, x, z_out, z, sc.rng.uniform(0.9, 1.3))


# ---------------------------------------------------------------------- activities
def reach_block(sc: Script, until: float, speed: str = "calm", cross: bool = False) -> None:
    """Reaching, head turns, leaning and a hand at the chin until frame ``until``."""
    rng = sc.rng
    t = sc.t
    dur_rng = {"calm": (28, 55), "fast": (7, 13)}[speed]
    chin_at = t + rng.uniform(0.15, 0.5) * max(until - t, 0.0)  # at least one hand-at-chin rest
    chin_done = False
    while t < until - 10:
        r = rng.random()
        if not chin_done and t >= chin_at and until - t > 120:
            r = 0.8
        chin_done = chin_done or 0.74 <= r < 0.84
        d = float(rng.uniform(*dur_rng))
        if r < 0.45:  # reach with one or both hands
            sides = ["left", "right"] if rng.random() < 0.3 else [str(rng.choice(["left", "right"]))]
            for side in sides:
                out = rng.uniform(-0.15, 0.42)
                down = rng.uniform(-0.3, 0.42)
                fwd = rng.uniform(0.15, 0.45)
                sc.hand(side, t, d, out, down, fwd, swivel=rng.uniform(-0.6, 0.6))
            t += d + rng.uniform(0, 20 if speed == "calm" else 4)
        elif r < 0.62:  # head turns far (beyond a frontal detector) and tilts
            yaw = rng.choice([-1, 1]) * rng.uniform(0.5, 1.15)
            sc.move(t, d, head_yaw=yaw, head_pitch=rng.uniform(-0.3, 0.3), head_roll=rng.uniform(-0.2, 0.2))
            sc.move(t + d + rng.uniform(10, 30), rng.uniform(20, 40), head_yaw=rng.uniform(-0.15, 0.15),
                    head_pitch=rng.uniform(-0.08, 0.08), head_roll=0.0)
            t += d * 0.7
        elif r < 0.74:  # lean the body
            sc.move(t, max(d, 25), lean_fwd=rng.uniform(-0.08, 0.16), lean_side=rng.uniform(-0.12, 0.12),
                    yaw=rng.uniform(-0.35, 0.35), x=sc.value("x") + rng.uniform(-0.15, 0.15))
            t += d * 0.5
        elif r < 0.84:  # a hand comes to rest at the chin
            side = str(rng.choice(["left", "right"]))
            out, down, fwd = sc.chin_target()
            sc.hand(side, t, max(d, 30), out, down, fwd, swivel=0.4)
            sc.move(t, max(d, 30), head_pitch=0.12, head_yaw=rng.uniform(-0.2, 0.2))
            hold = rng.uniform(30, 60)
            sc.hand(side, t + max(d, 30) + hold, 35, *HANG)
            t += max(d, 30) + hold * 0.6
        elif r < 0.92 or cross:  # hands back to rest
            sc.hand("left", t, d, *HANG)
            sc.hand("right", t, d, *HANG)
            t += d
        else:
            t += rng.uniform(5, 20)
        sc.t = t


def cross_block(sc: Script, until: float) -> None:
    """Hands crossing each other in front of the body and passing in front of the face."""
    rng = sc.rng
    t = sc.t
    s = sc.dims.scale
    sh = sc.dims.shoulder_half
    while t < until - 10:
        r = rng.random()
        d = float(rng.uniform(18, 36))
        if r < 0.35:  # cross the hands in front of the chest
            sc.hand("left", t, d, -sh - rng.uniform(0.05, 0.2), rng.uniform(0.1, 0.3), rng.uniform(0.25, 0.4))
            sc.hand("right", t, d, -sh - rng.uniform(0.05, 0.2), rng.uniform(0.1, 0.3), rng.uniform(0.2, 0.35))
            t += d + rng.uniform(5, 20)
            sc.hand("left", t, d, rng.uniform(0.0, 0.25), rng.uniform(0.2, 0.45), 0.2)
            sc.hand("right", t, d, rng.uniform(0.0, 0.25), rng.uniform(0.2, 0.45), 0.2)
            t += d
        elif r < 0.7:  # one hand sweeps across the face
            side = str(rng.choice(["left", "right"]))
            fwd = rng.uniform(0.25, 0.35)
            sc.hand(side, t, d, rng.uniform(0.05, 0.2), -0.2 * s, fwd)
            t += d
            sc.hand(side, t, d * 1.2, -sh - rng.uniform(0.1, 0.25), -0.21 * s, fwd)
            t += d * 1.2 + rng.uniform(3, 15)
            sc.hand(side, t, d, 0.05, 0.45, 0.1)
            t += d * 0.6
        elif r < 0.85:  # both hands in front of the face, passing each other
            sc.hand("left", t, d, -0.1, -0.2 * s, 0.3)
            sc.hand("right", t, d, -0.25, -0.16 * s, 0.22)
            t += d + rng.uniform(10, 25)
            sc.hand("left", t, d, *HANG)
            sc.hand("right", t, d, *HANG)
            t += d
        else:
            sc.move(t, d, head_yaw=rng.uniform(-0.6, 0.6), head_pitch=rng.uniform(-0.2, 0.2))
            t += d * 0.5
        sc.t = t
