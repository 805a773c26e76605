"""A face has contrast (eyes, brows, mouth): the grey-level contrast rule that refuses Haar boxes
on blank wall, checked on real faces (photos, the real face video, also dimmed) and on wall."""

import cv2
import numpy as np
import pytest

from tracker.face import FaceDetector
from tracker.pipeline import TrackerOptions, _contrast


@pytest.fixture(scope="module")
def faces(shared_data):
    d = shared_data / "face_video_and_photos_face_recognition"
    out = []
    for name in ("obama.jpg", "biden.jpg", "two_people.jpg", "obama_small.jpg"):
        img = cv2.imread(str(d / name))
        s = 640 / img.shape[1]
        img = cv2.resize(img, (640, int(round(img.shape[0] * s))), interpolation=cv2.INTER_AREA)
        out += [(img, det.box) for det in FaceDetector().process(img)[:2]]
    cap = cv2.VideoCapture(str(d / "short_hamilton_clip.mp4"))
    i = 0
    while len(out) < 40:
        ok, img = cap.read()
        if not ok:
            break
        if i % 10 == 0:
            out += [(img, det.box) for det in FaceDetector().process(img)[:1]]
        i += 1
    cap.release()
    assert len(out) >= 12
    return out


def test_real_faces_pass_also_dim_and_noisy(faces, rng):
    t = TrackerOptions().face_min_contrast
    for img, box in faces:
        assert _contrast(img, box) >= 2 * t
        dim = np.clip(img.astype(float) * 0.25 + 8 + rng.normal(0, 2, img.shape), 0, 255)
        assert _contrast(dim.astype(np.uint8), box) >= t  # a dark room, a noisy sensor


def test_blank_wall_is_refused(rng):
    t = TrackerOptions().face_min_contrast
    wall = np.full((480, 640, 3), (150, 160, 170), np.float64) + rng.normal(0, 3, (480, 640, 3))
    wall = np.clip(wall, 0, 255).astype(np.uint8)
    assert _contrast(wall, (100.0, 100.0, 48.0, 48.0)) < t
    assert _contrast(wall, (630.0, 470.0, 48.0, 48.0)) == 1.0  # no crop: no evidence against
