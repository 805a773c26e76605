"""The whole tracker on real recordings from ../shared/data."""

from dataclasses import replace

import cv2
import numpy as np
import pytest

from tracker.calib import Calibration
from tracker.face import FaceDetector
from tracker.pipeline import Tracker, TrackerOptions
from tracker.sources import open_source
from tracker.types import Frame, Status

KINECT = "rgbd_kinect_person_upper_body_uva_cv2"


def _kinect_frames(root, with_depth):
    for i in range(100):
        c = cv2.imread(str(root / f"{i:010d}.jpg"))
        d = cv2.imread(str(root / f"{i:010d}_depth.png"), cv2.IMREAD_UNCHANGED) if with_depth \
            else None
        m = cv2.imread(str(root / f"{i:010d}_mask.jpg"), cv2.IMREAD_GRAYSCALE) > 127
        yield Frame(i, i / 30.0, c, d), m


@pytest.mark.parametrize("kind", ["rgbd", "mono"])
def test_head_stays_on_the_head_while_the_person_turns_round(shared_data, kind):
    # camera.xml: fx = fy = 525, principal point (320, 240). The depth is NOT registered to the
    # colour image (its silhouette is offset): the depth likelihood must not pull the head off.
    cal = Calibration.from_fov(kind, 640, 480, 60.0,
                               depth_scale=0.001 if kind == "rgbd" else None)
    cal = replace(cal, K=np.array([[525.0, 0, 320], [0, 525.0, 240], [0, 0, 1]]))
    tr = Tracker(cal, TrackerOptions(), seed=0)
    on_head = 0
    tracked_from = None
    for frame, mask in _kinect_frames(shared_data / KINECT, kind == "rgbd"):
        r = tr.process(frame)
        h = r.joints["head"]
        if h is None:
            continue
        tracked_from = frame.index if tracked_from is None else tracked_from
        ys, xs = np.nonzero(mask)
        u, v = int(round(h.uv[0])), int(round(h.uv[1]))
        top, bottom = ys.min(), ys.max()
        # on the person, in the top third of the silhouette (the head: the person's arms are
        # down, so the top third of the mask is head and shoulders)
        if 0 <= v < 480 and 0 <= u < 640 and mask[v, u] and v < top + 0.35 * (bottom - top):
            on_head += 1
    assert tracked_from is not None and tracked_from <= 10  # the person is there at frame 0
    assert on_head >= 90, f"head on the head in {on_head}/100 frames"
    assert r.status in (Status.TRACKING, Status.INITIALISING)


@pytest.mark.slow
def test_real_face_video_agrees_with_independent_detections(shared_data):
    path = shared_data / "face_video_and_photos_face_recognition" / "short_hamilton_clip.mp4"
    src = open_source(f"video:{path}")
    tr = Tracker(src.calibration, TrackerOptions(), seed=0)
    fd = FaceDetector()
    checked = agree = tracked = n = 0
    for f in src:
        r = tr.process(f)
        n += 1
        h = r.joints["head"]
        tracked += h is not None
        # the stage shot (frames 90..210, after the cuts) has one frontal performer
        if f.index % 5 == 0 and 90 <= f.index <= 210:
            d = fd.process(f.color)
            if len(d) == 1:
                checked += 1
                x, y, w, hh = d[0].box
                agree += h is not None and abs(h.uv[0] - (x + w / 2)) < 0.75 * w \
                    and abs(h.uv[1] - (y + hh / 2)) < 0.75 * hh
    src.close()
    assert n == 275
    assert tracked >= 0.8 * n
    assert checked >= 10 and agree >= 0.7 * checked
