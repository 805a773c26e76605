"""The light input of the recognisers: joint positions (metres) and a timestamp per frame.

:class:`BodySample` is built from a :class:`~tracker.types.TrackResult` (only the metric ``xyz``
of joints whose confidence is high enough), from a studio ground-truth frame, or directly from
arrays (scripted tracks in tests). The user's own axes, in camera coordinates (OpenCV: x right,
y down, z forward) for a person facing the camera:

- ``LEFT``: towards the user's own left = the camera's +x;
- ``UP``: the camera's -y;
- ``TOWARDS``: towards the camera = the camera's -z.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Iterable, Mapping

import numpy as np

from ..types import JOINTS, GroundTruthFrame, Status, TrackResult

LEFT = np.array([1.0, 0.0, 0.0])
UP = np.array([0.0, -1.0, 0.0])
TOWARDS = np.array([0.0, 0.0, -1.0])
#: rows: the user's left, up, towards the camera
USER_AXES = np.stack([LEFT, UP, TOWARDS])


@dataclass(frozen=True)
class BodySample:
    """One frame of the body: ``joints[name]`` is a read-only (3,) array or ``None``."""

    frame_index: int
    t: float
    person: bool
    joints: Mapping[str, np.ndarray | None] = field(default_factory=dict)
    tracking: bool = True  # the tracker's status was "tracking" (not initialising, recovering)

    def get(self, name: str) -> np.ndarray | None:
        return self.joints.get(name)

    @staticmethod
    def from_arrays(frame_index: int, t: float, joints: Mapping[str, Iterable[float] | None],
                    person: bool = True) -> "BodySample":
        out: dict[str, np.ndarray | None] = {}
        for name in JOINTS:
            v = joints.get(name)
            if v is None:
                out[name] = None
                continue
            a = np.asarray(v, dtype=np.float64).reshape(3)
            if not np.all(np.isfinite(a)):
                out[name] = None
                continue
            a.flags.writeable = False
            out[name] = a
        return BodySample(frame_index, float(t), bool(person), out)

    @staticmethod
    def from_track_result(result: TrackResult, min_confidence: float = 0.3,
                          require_tracking: bool = False) -> "BodySample":
        """Use only the metric ``xyz``; low-confidence or missing joints become ``None``."""
        person = result.status not in (Status.NO_PERSON,)
        joints: dict[str, Iterable[float] | None] = {}
        usable = person and (result.status == Status.TRACKING or not require_tracking)
        for name in JOINTS:
            j = result.joints.get(name) if usable else None
            joints[name] = (None if j is None or j.xyz is None or j.confidence < min_confidence
                            else j.xyz)
        s = BodySample.from_arrays(result.frame_index, result.t, joints, person=person)
        return BodySample(s.frame_index, s.t, s.person, s.joints,
                          result.status == Status.TRACKING)

    @staticmethod
    def from_ground_truth(gt: GroundTruthFrame, t: float) -> "BodySample":
        joints: dict[str, Iterable[float] | None] = {}
        for name in JOINTS:
            j = gt.joints.get(name) if gt.person else None
            joints[name] = None if j is None else j.xyz
        return BodySample.from_arrays(gt.frame, t, joints, person=gt.person)


def to_user(v: np.ndarray) -> np.ndarray:
    """Camera-frame vector(s) (..., 3) in the user's axes (left, up, towards the camera)."""
    return np.asarray(v, dtype=np.float64) @ USER_AXES.T
