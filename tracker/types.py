"""Immutable, timestamped messages that flow between the engine's stages and out to the GUI.

Every message is a frozen dataclass carrying ``frame_index`` (or ``index``) and a timestamp in
seconds. Arrays handed across threads are made read-only with :func:`readonly`.

Coordinate conventions (one home for each):
- image: pixels, ``u`` right, ``v`` down, origin at the top-left pixel's centre (OpenCV);
- camera: metres in the colour (left) camera's frame, OpenCV axes: x right, y down, z forward;
- "left" and "right" body parts are the person's own: facing the camera, the person's left hand
  appears on the image's right.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import Enum
from typing import Literal, Mapping

import numpy as np

#: The eight control points of the paper's upper-body model, in output order.
JOINTS: tuple[str, ...] = (
    "head",
    "torso",
    "left_shoulder",
    "left_elbow",
    "left_hand",
    "right_shoulder",
    "right_elbow",
    "right_hand",
)
#: Parts that carry a bounding box in the ground truth.
BOXED_JOINTS: tuple[str, ...] = ("head", "left_hand", "right_hand")
#: The 2D skeleton's edges, for drawing.
SKELETON_EDGES: tuple[tuple[str, str], ...] = (
    ("head", "torso"),
    ("left_shoulder", "right_shoulder"),
    ("left_shoulder", "left_elbow"),
    ("left_elbow", "left_hand"),
    ("right_shoulder", "right_elbow"),
    ("right_elbow", "right_hand"),
)

Kind = Literal["rgbd", "stereo", "mono"]
KINDS: tuple[str, ...] = ("rgbd", "stereo", "mono")


class Status(str, Enum):
    """The tracker's supervisory state (the output contract's ``status``)."""

    NO_PERSON = "no_person"
    INITIALISING = "initialising"
    TRACKING = "tracking"
    RECOVERING = "recovering"


def readonly(a: np.ndarray | None) -> np.ndarray | None:
    """Return ``a`` with its write flag cleared (no copy), for handing across threads."""
    if a is not None:
        a.flags.writeable = False
    return a


@dataclass(frozen=True)
class Frame:
    """One capture: the colour image plus depth (RGB-D) or the right image (stereo).

    ``color`` is HxWx3 uint8 BGR (the left camera of a stereo rig, raw, not rectified);
    ``depth`` is HxW uint16 in units of the calibration's ``depth_scale`` (0 = no measurement),
    registered to ``color``; ``right`` is the right camera's raw HxWx3 uint8 BGR image.
    ``t`` is seconds (recording timestamps, or a monotonic clock for live sources).
    """

    index: int
    t: float
    color: np.ndarray
    depth: np.ndarray | None = None
    right: np.ndarray | None = None

    def __post_init__(self) -> None:
        readonly(self.color)
        readonly(self.depth)
        readonly(self.right)

    @property
    def kind(self) -> str:
        if self.depth is not None:
            return "rgbd"
        if self.right is not None:
            return "stereo"
        return "mono"

    @property
    def size(self) -> tuple[int, int]:
        """(width, height) of the colour image."""
        return int(self.color.shape[1]), int(self.color.shape[0])


@dataclass(frozen=True)
class GroundTruthJoint:
    xyz: tuple[float, float, float]
    uv: tuple[float, float]
    visible: bool = True
    box: tuple[float, float, float, float] | None = None  # x, y, w, h in pixels


@dataclass(frozen=True)
class GroundTruthFrame:
    frame: int
    person: bool
    joints: Mapping[str, GroundTruthJoint] = field(default_factory=dict)

    def to_json(self) -> dict:
        out: dict = {"frame": self.frame, "person": self.person, "joints": {}}
        for name, j in self.joints.items():
            d: dict = {"xyz": [float(x) for x in j.xyz], "uv": [float(x) for x in j.uv],
                       "visible": bool(j.visible)}
            if j.box is not None:
                d["box"] = [float(x) for x in j.box]
            out["joints"][name] = d
        return out

    @staticmethod
    def from_json(d: Mapping) -> "GroundTruthFrame":
        joints = {}
        for name, j in (d.get("joints") or {}).items():
            box = j.get("box")
            joints[name] = GroundTruthJoint(
                xyz=tuple(float(x) for x in j["xyz"]),  # type: ignore[arg-type]
                uv=tuple(float(x) for x in j["uv"]),  # type: ignore[arg-type]
                visible=bool(j.get("visible", True)),
                box=tuple(float(x) for x in box) if box is not None else None,  # type: ignore[arg-type]
            )
        return GroundTruthFrame(frame=int(d["frame"]), person=bool(d["person"]), joints=joints)


@dataclass(frozen=True)
class GestureLabel:
    """A scripted gesture in a recording's ``gestures.json`` (frames inclusive)."""

    name: str
    hand: str
    start: int
    end: int


@dataclass(frozen=True)
class JointEstimate:
    """One control point as the tracker reports it."""

    uv: tuple[float, float]
    xyz: tuple[float, float, float] | None
    confidence: float

    def to_json(self) -> dict:
        return {
            "uv": [round(float(self.uv[0]), 2), round(float(self.uv[1]), 2)],
            "xyz": None if self.xyz is None else [round(float(x), 4) for x in self.xyz],
            "confidence": round(float(self.confidence), 3),
        }


@dataclass(frozen=True)
class GestureEvent:
    """A recognised gesture (the output contract's ``{"type": "gesture"}`` line)."""

    frame_index: int
    t: float
    name: str
    hand: str  # "left", "right", "both" or "none"
    confidence: float = 1.0
    params: Mapping[str, float] = field(default_factory=dict)

    def to_json(self) -> dict:
        d = {"type": "gesture", "frame": self.frame_index, "t": round(self.t, 4),
             "name": self.name, "hand": self.hand, "confidence": round(self.confidence, 3)}
        if self.params:
            d["params"] = {k: (round(v, 4) if isinstance(v, float) else v)
                           for k, v in self.params.items()}
        return d


@dataclass(frozen=True)
class TargetView:
    """What the GUI needs to draw one tracked target (head or a hand)."""

    name: str
    box: tuple[float, float, float, float]  # x, y, w, h in pixels
    particles: np.ndarray | None = None  # (N, 2) particle centres in pixels, read-only
    weights: np.ndarray | None = None  # (N,) normalised weights, read-only
    depth_m: float | None = None

    def __post_init__(self) -> None:
        readonly(self.particles)
        readonly(self.weights)


@dataclass(frozen=True)
class TrackResult:
    """The engine's output for one frame.

    ``joints`` maps each of :data:`JOINTS` to an estimate or ``None``. The optional views
    (``depth_m``, ``foreground``, ``targets``, ``cluster_centres``) are for display; they are
    read-only and may be ``None`` when a stage did not run.
    """

    frame_index: int
    t: float
    status: Status
    joints: Mapping[str, JointEstimate | None]
    targets: tuple[TargetView, ...] = ()
    depth_m: np.ndarray | None = None  # HxW float32 metres, NaN unknown, registered to colour
    foreground: np.ndarray | None = None  # HxW bool
    cluster_centres: np.ndarray | None = None  # (K, 2) pixels, while the hands are being found
    gestures: tuple[GestureEvent, ...] = ()
    timings_ms: Mapping[str, float] = field(default_factory=dict)
    message: str = ""

    def __post_init__(self) -> None:
        readonly(self.depth_m)
        readonly(self.foreground)
        readonly(self.cluster_centres)

    def frame_json(self) -> dict:
        """The output contract's ``{"type": "frame"}`` line."""
        return {
            "type": "frame",
            "frame": self.frame_index,
            "t": round(self.t, 4),
            "status": self.status.value,
            "joints": {name: (None if (j := self.joints.get(name)) is None else j.to_json())
                       for name in JOINTS},
        }
