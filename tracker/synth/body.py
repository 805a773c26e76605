"""The synthetic person: body dimensions, a pose, forward kinematics and two-bone arm IK.

World frame: metres, x right, y down, z forward (away from the camera), horizontal; the camera
sits at the origin and the floor is the plane ``y = camera_height``. The body frame has the same
axes for a person standing upright and facing the camera (so the person's own left is ``+x``);
yaw turns it about the vertical, ``lean_fwd``/``lean_side`` tilt the trunk about the hips.

Elbows come from two-bone inverse kinematics with fixed bone lengths (shoulder-elbow =
``upper_arm``, elbow-hand centre = ``forearm``), so they obey the lengths exactly in every frame.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .geometry import CAPSULE, ELLIPSOID, Prim, rot_x, rot_y, rot_z, transform_prims, unit


@dataclass(frozen=True)
class BodyDims:
    """Metric sizes of one person (metres)."""

    scale: float = 1.0
    upper_arm: float = 0.30
    forearm: float = 0.27  # elbow to the hand's centre
    shoulder_half: float = 0.185
    spine: float = 0.52  # hip centre to the base of the neck
    hip_height: float = 0.95
    head_radii: tuple[float, float, float] = (0.078, 0.106, 0.092)
    hand_radii: tuple[float, float, float] = (0.044, 0.055, 0.03)

    @staticmethod
    def sample(rng: np.random.Generator) -> "BodyDims":
        s = float(rng.uniform(0.93, 1.06))
        return BodyDims(scale=s, upper_arm=0.30 * s, forearm=0.27 * s, shoulder_half=0.185 * s,
                        spine=0.52 * s, hip_height=0.95 * s,
                        head_radii=tuple(r * (0.96 + 0.04 * s) for r in (0.078, 0.106, 0.092)),
                        hand_radii=tuple(r * s for r in (0.044, 0.055, 0.03)))


#: the pose channels, one float each (see :func:`pose_skeleton`).
POSE_CHANNELS: tuple[str, ...] = (
    "present", "x", "z", "bob", "yaw", "lean_fwd", "lean_side",
    "head_yaw", "head_pitch", "head_roll",
    "lhx", "lhy", "lhz", "rhx", "rhy", "rhz", "lswivel", "rswivel", "stride",
)


def two_bone_ik(S: np.ndarray, target: np.ndarray, a: float, b: float,
                pole: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Elbow and hand for a shoulder ``S`` reaching to ``target`` (clamped to the arm's reach)."""
    v = target - S
    d = math.sqrt(float(v @ v))
    u = v / d if d > 1e-9 else np.array([0.0, 1.0, 0.0])
    d = min(max(d, abs(a - b) + 0.03), (a + b) * 0.995)
    H = S + u * d
    cos_a = (a * a + d * d - b * b) / (2 * a * d)
    sin_a = math.sqrt(max(0.0, 1 - cos_a * cos_a))
    w = pole - (pole @ u) * u
    if float(w @ w) < 1e-12:
        w = np.cross(u, np.array([1.0, 0.0, 0.0]))
    w = unit(w)
    E = S + a * (cos_a * u + sin_a * w)
    return E, H


@dataclass
class Skeleton:
    """Joint centres (camera frame) and the primitives of one person."""

    joints: dict[str, np.ndarray]
    prims: list[Prim]


def pose_skeleton(p: dict[str, float], dims: BodyDims, cam_R: np.ndarray, camera_height: float,
                  look_short_sleeves: bool, owner: int = 0) -> Skeleton:
    """Forward kinematics: pose channels -> joints and primitives in the camera frame."""
    s = dims.scale
    Rb = rot_y(p["yaw"]) @ rot_x(p["lean_fwd"]) @ rot_z(p["lean_side"])
    P = np.array([p["x"], camera_height - dims.hip_height + p["bob"], p["z"]])
    N = P + Rb @ np.array([0.0, -dims.spine, 0.0])
    S_l = N + Rb @ np.array([dims.shoulder_half, 0.035 * s, 0.0])
    S_r = N + Rb @ np.array([-dims.shoulder_half, 0.035 * s, 0.0])
    neck_top = N + Rb @ np.array([0.0, -0.085 * s, -0.012 * s])
    Rh = Rb @ rot_y(p["head_yaw"]) @ rot_x(p["head_pitch"]) @ rot_z(p["head_roll"])
    Hc = neck_top + Rh @ np.array([0.0, -0.105 * s, 0.012 * s])
    torso = P + Rb @ np.array([0.0, -0.27 * s, 0.0])
    joints_w: dict[str, np.ndarray] = {"head": Hc, "torso": torso}
    prims: list[Prim] = []
    sleeve = "shirt"
    for side, S, sign in (("left", S_l, 1.0), ("right", S_r, -1.0)):
        key = "l" if side == "left" else "r"
        tgt = S + Rb @ np.array([p[key + "hx"], p[key + "hy"], p[key + "hz"]])
        swivel = p[key + "swivel"]
        pole_b = np.array([sign * (0.55 + 0.4 * math.sin(swivel)), 1.0, 0.35 + 0.5 * math.cos(swivel)])
        E, H = two_bone_ik(S, tgt, dims.upper_arm, dims.forearm, Rb @ pole_b)
        joints_w[f"{side}_shoulder"] = S
        joints_w[f"{side}_elbow"] = E
        joints_w[f"{side}_hand"] = H
        f = unit(H - E)
        W = E + f * (dims.forearm - 0.055 * s)
        if look_short_sleeves:
            mid = S + 0.45 * (E - S)
            prims.append(Prim(CAPSULE, sleeve, f"{side}_upper_arm", a=S, b=mid, r=0.052 * s))
            prims.append(Prim(CAPSULE, "skin", f"{side}_upper_arm", a=mid, b=E, r=0.041 * s))
            prims.append(Prim(CAPSULE, "skin", f"{side}_forearm", a=E, b=W, r=0.033 * s))
        else:
            prims.append(Prim(CAPSULE, sleeve, f"{side}_upper_arm", a=S, b=E, r=0.047 * s))
            prims.append(Prim(CAPSULE, sleeve, f"{side}_forearm", a=E, b=W, r=0.039 * s))
            prims.append(Prim(CAPSULE, "skin", f"{side}_forearm", a=W - f * 0.02 * s, b=W,
                              r=0.028 * s))
        # hand: long axis along the forearm, thin axis facing forward
        fwd = Rb @ np.array([0.0, 0.0, -1.0])
        zt = unit(fwd - (fwd @ f) * f)
        xt = np.cross(f, zt)
        Rhand = np.stack([xt, f, zt], axis=1)
        prims.append(Prim(ELLIPSOID, "skin", f"{side}_hand", c=H, R=Rhand,
                          radii=np.array(dims.hand_radii)))
        # thumb, on the lateral side for a palm facing forward
        lat = xt * (-sign)
        th_a = H + lat * (0.026 * s) - f * (0.012 * s)
        th_b = th_a + unit(lat * 0.8 + f * 0.6) * (0.05 * s)
        prims.append(Prim(CAPSULE, "skin", f"{side}_hand", a=th_a, b=th_b, r=0.012 * s))
        # four fingers, index next to the thumb, slightly curled towards the palm's side
        for off, ln in ((0.026, 0.9), (0.009, 1.0), (-0.008, 0.95), (-0.024, 0.75)):
            base = H + f * (0.036 * s) + lat * (off * s)
            tip = base + f * (0.066 * ln * s) + zt * (0.008 * s)
            prims.append(Prim(CAPSULE, "skin", f"{side}_hand", a=base, b=tip, r=0.0085 * s))
        prims.append(Prim(ELLIPSOID, sleeve, f"{side}_shoulder", c=S + Rb @ np.array([-sign * 0.01 * s, 0.0, 0]),
                          R=Rb, radii=np.array([0.05, 0.05, 0.052]) * s))
    # trunk
    for S, sign in ((S_l, 1.0), (S_r, -1.0)):  # sloping shoulders (trapezius) from the neck
        prims.append(Prim(CAPSULE, "shirt", "torso", a=N + Rb @ np.array([sign * 0.05 * s, 0.02 * s, 0.005]),
                          b=S + Rb @ np.array([-sign * 0.025 * s, 0.02 * s, 0.0]), r=0.055 * s))
    prims.append(Prim(ELLIPSOID, "shirt", "torso", c=N + Rb @ np.array([0, 0.15 * s, 0.0]), R=Rb,
                      radii=np.array([0.175, 0.19, 0.105]) * s))
    prims.append(Prim(ELLIPSOID, "shirt", "torso", c=N + Rb @ np.array([0, 0.28 * s, 0.0]), R=Rb,
                      radii=np.array([0.162, 0.17, 0.102]) * s))  # the waist, between chest and belly
    prims.append(Prim(ELLIPSOID, "shirt", "torso", c=P + Rb @ np.array([0, -0.15 * s, 0.0]), R=Rb,
                      radii=np.array([0.158, 0.2, 0.1]) * s))
    prims.append(Prim(ELLIPSOID, "pants", "hips", c=P + Rb @ np.array([0, 0.03 * s, 0.0]), R=Rb,
                      radii=np.array([0.152, 0.12, 0.098]) * s))
    Ry = rot_y(p["yaw"])
    for sign in (1.0, -1.0):
        hip = P + Ry @ np.array([sign * 0.085 * s, 0.06 * s, 0.0])
        swing = sign * p["stride"]
        foot = np.array([hip[0], camera_height - 0.06, hip[2]]) + Ry @ np.array(
            [0.0, 0.0, swing * 0.35])
        prims.append(Prim(CAPSULE, "pants", "legs", a=hip, b=foot, r=0.068 * s))
    prims.append(Prim(CAPSULE, "skin", "neck", a=N + Rb @ np.array([0, 0.02 * s, 0.0]),
                      b=neck_top + Rh @ np.array([0, -0.03 * s, 0.01 * s]), r=0.05 * s))
    prims.append(Prim(ELLIPSOID, "face", "head", c=Hc, R=Rh, radii=np.array(dims.head_radii)))
    for q in prims:
        q.tex_o, q.tex_R, q.owner = P, Rb, owner
    joints = {k: cam_R @ v for k, v in joints_w.items()}
    prims = transform_prims(prims, cam_R, np.zeros(3))
    return Skeleton(joints=joints, prims=prims)
