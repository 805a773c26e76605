"""Test inputs shared by several test files: short studio clips and the real hand photos with
their Haar face (read in place from ../shared/data)."""

from __future__ import annotations

import cv2

from tracker.synth import SyntheticSource


def studio_clip(kind: str, n: int, width: int, height: int, present: bool = True,
                scenario: str = "calm"):
    """(calibration, frames) of the first ``n`` frames of a studio scenario (seed 0)."""
    src = SyntheticSource(scenario, kind=kind, frames=n, seed=0, present=present, width=width,
                          height=height)
    frames = []
    while (f := src.read()) is not None:
        frames.append(f)
    cal = src.calibration
    src.close()
    return cal, frames


def bench_clip(scenario: str, kind: str, seed: int, n: int, frames: int = 300):
    """(calibration, frames, ground truth) of the first ``n`` frames of the clip ``bodydesk
    bench accuracy`` tracks for ``scenario`` at ``seed`` (``frames`` long: a scenario's timing
    follows its length)."""
    src = SyntheticSource(scenario, kind=kind, frames=frames, seed=seed)
    out = [src.render(i) for i in range(n)]
    gt = [src.ground_truth(i) for i in range(n)]
    return src.calibration, out, gt


def hand_photos_with_faces(shared_data, folder: str = "four", width: int = 320):
    """(number of photos, [(image scaled to ``width``, the largest frontal Haar face (x, y, w,
    h) as ints), ...]) of the real hand-gesture photos in ``folder``, those where OpenCV's
    cascade finds a face."""
    casc = cv2.CascadeClassifier(cv2.data.haarcascades + "haarcascade_frontalface_default.xml")
    paths = sorted((shared_data / "hand_gesture_photos_mediapipe" / folder).glob("*.jpg"))
    out = []
    for p in paths:
        img = cv2.imread(str(p))
        s = width / img.shape[1]
        img = cv2.resize(img, (width, int(round(img.shape[0] * s))))
        faces = casc.detectMultiScale(cv2.cvtColor(img, cv2.COLOR_BGR2GRAY), 1.1, 5,
                                      minSize=(30, 30))
        if len(faces):
            out.append((img, tuple(int(v) for v in max(faces, key=lambda f: f[2]))))
    return len(paths), out
