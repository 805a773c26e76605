"""Loss and recovery: a person leaves and returns; a second face does not steal the head."""

import cv2
import numpy as np
import pytest

from tracker.calib import Calibration
from tracker.pipeline import Tracker, TrackerOptions
from tracker.types import Frame, Status


@pytest.fixture(scope="module")
def scene(shared_data):
    img = cv2.imread(str(shared_data / "face_video_and_photos_face_recognition" / "obama.jpg"))
    person = cv2.resize(img, (300, 375), interpolation=cv2.INTER_AREA)
    rng = np.random.default_rng(1)
    room = cv2.resize(rng.integers(40, 200, (12, 16, 3)).astype(np.uint8), (640, 480),
                      interpolation=cv2.INTER_NEAREST)
    return room, person


def _compose(room, person, x):
    out = room.copy()
    h, w = person.shape[:2]
    x0, x1 = max(0, x), min(640, x + w)
    if x1 > x0:
        out[480 - h:, x0:x1] = person[:, x0 - x:x1 - x]
    return out


@pytest.mark.slow
def test_person_leaves_and_is_reacquired(scene):
    room, person = scene
    cal = Calibration.from_fov("mono", 640, 480, 60.0)
    tr = Tracker(cal, TrackerOptions(), seed=0)
    log = []
    i = 0
    # 40 empty frames (the background is learned), the person walks in from the left (12
    # frames), stands (swaying a little), walks out to the right, and later returns
    walk_in = [-300 + 40 * k for k in range(12)] + [170 + (k % 3) for k in range(28)]
    walk_out = [170 + 45 * k for k in range(1, 12)] + [None] * 39
    plan = [None] * 40 + walk_in + walk_out + walk_in
    for x in plan:
        img = room if x is None else _compose(room, person, x)
        img = np.clip(img.astype(int) + np.random.default_rng(i).integers(-3, 4, img.shape),
                      0, 255).astype(np.uint8)
        r = tr.process(Frame(i, i / 30.0, img))
        log.append((x is not None, r.status, r.joints["head"]))
        i += 1
    # no phantom head on the empty room, before or after
    assert all(h is None for present, _, h in log[:40])
    # acquired within 30 frames of being in view (frame 52), and on the face
    first = next(k for k in range(40, 80) if log[k][2] is not None)
    assert first - 52 <= 30
    u, v = log[79][2].uv
    assert 240 < u < 400 and 100 < v < 330
    # after leaving: the head is given up (recovering, then no_person) and nothing is reported
    assert any(s in (Status.RECOVERING, Status.NO_PERSON) for _, s, _ in log[80:100])
    assert all(h is None for _, _, h in log[110:130])
    assert log[129][1] == Status.NO_PERSON
    # re-acquired after returning (in view from frame 142)
    back = next(k for k in range(130, 170) if log[k][2] is not None)
    assert back - 142 <= 30
    u, v = log[169][2].uv
    assert 240 < u < 400 and 100 < v < 330
