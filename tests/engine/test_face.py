from pathlib import Path

import cv2
import numpy as np
import pytest

from tracker.face import FaceDetector, FaceOptions


@pytest.fixture(scope="module")
def photos(shared_data) -> Path:
    return shared_data / "face_video_and_photos_face_recognition"


def _fit(img, width=640):
    s = width / img.shape[1]
    return cv2.resize(img, (width, int(round(img.shape[0] * s))), interpolation=cv2.INTER_AREA)


def test_finds_the_face_in_a_portrait(photos):
    img = _fit(cv2.imread(str(photos / "obama.jpg")))
    det = FaceDetector().process(img)
    assert 1 <= len(det) <= 2  # the face, largest first (a small false positive may follow)
    assert det[0].box[2] > 2.5 * max([d.box[2] for d in det[1:]], default=0)
    x, y, w, h = det[0].box
    assert 0.25 * img.shape[1] < x + w / 2 < 0.75 * img.shape[1]
    assert w > 0.15 * img.shape[1]


def test_two_people_and_largest_first(photos):
    img = _fit(cv2.imread(str(photos / "two_people.jpg")))
    det = FaceDetector().process(img)
    assert len(det) == 2
    assert det[0].box[2] * det[0].box[3] >= det[1].box[2] * det[1].box[3]
    assert abs(det[0].centre[0] - det[1].centre[0]) > 200  # two people, not one face twice


def test_foreground_and_roi_restrict_detection(photos):
    img = _fit(cv2.imread(str(photos / "two_people.jpg")))
    fd = FaceDetector()
    both = fd.process(img)
    assert fd.process(img, foreground=np.zeros(img.shape[:2], bool)) == []
    # only the first face's half of the image is foreground
    cx = both[0].centre[0]
    fg = np.zeros(img.shape[:2], bool)
    if cx < img.shape[1] / 2:
        fg[:, : img.shape[1] // 2] = True
    else:
        fg[:, img.shape[1] // 2:] = True
    one = fd.process(img, foreground=fg)
    assert len(one) == 1 and abs(one[0].centre[0] - cx) < 5
    x, y, w, h = both[1].box
    roi = (int(x - w), int(y - h), int(x + 2 * w), int(y + 2 * h))
    inroi = fd.process(img, roi=roi)
    assert len(inroi) == 1 and abs(inroi[0].centre[0] - both[1].centre[0]) < 8


def test_no_face_in_noise_or_tiny_roi(rng):
    img = rng.integers(0, 256, (480, 640, 3)).astype(np.uint8)
    fd = FaceDetector()
    assert fd.process(img) == []
    assert fd.process(img, roi=(0, 0, 5, 5)) == []


def test_options_validate():
    with pytest.raises(ValueError):
        FaceOptions(scale_factor=1.0)
