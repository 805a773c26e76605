"""The real face photos of ../shared/data (face_video_and_photos_face_recognition) for the face
detector's tests: the folder as a fixture and a helper that scales a photo to a frame's width."""

from pathlib import Path

import cv2
import pytest


@pytest.fixture(scope="module")
def photos(shared_data) -> Path:
    return shared_data / "face_video_and_photos_face_recognition"


def fit(img, width: int = 640):
    """``img`` scaled to ``width`` pixels wide (aspect kept)."""
    s = width / img.shape[1]
    return cv2.resize(img, (width, int(round(img.shape[0] * s))), interpolation=cv2.INTER_AREA)
