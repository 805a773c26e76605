"""Several faces pass the acquisition's tests: one far less of skin's hues than another is no
face (``TrackerOptions.face_skin_compete``, docs/tracker.md Head).

Found on the studio's one-camera `calm` with the person in view from frame 0 (seed 7): Haar
takes a bookshelf for a 160 px face beside the person's 44 px one, every frame. Its core's
median hue lies in the skin sector (the wood, the pink wall), so it passed, and the larger face
was started: the head stayed on the shelf (57.5 % of the frames right, both hands 0 %)."""

from dataclasses import replace

import numpy as np
import pytest

from tracker.errors import ConfigError
from tracker.face import FaceDetector
from tracker.pipeline import Tracker, TrackerOptions

SKIN_BGR = (120, 150, 205)


def test_skin_share_counts_the_cores_skin_pixels():
    fd = FaceDetector()
    img = np.zeros((100, 200, 3), np.uint8)
    img[:, :100] = SKIN_BGR
    # books: stripes of blue, green, white, dark red, and the skin's colour
    cols = [(160, 60, 30), (60, 140, 40), (230, 230, 230), (40, 40, 150), SKIN_BGR]
    for i in range(100, 200, 4):
        img[:, i:i + 4] = cols[(i // 4) % len(cols)]
    assert fd.skin_share(img, (0, 0, 100, 100)) == pytest.approx(1.0)
    shelf = fd.skin_share(img, (100, 0, 100, 100))
    assert 0.1 < shelf < 0.6
    assert fd.skin_share(img, (300, 300, 10, 10)) == 0.0  # outside the image


@pytest.fixture(scope="module")
def present_mono():
    from tracker.synth import SyntheticSource

    src = SyntheticSource("calm", kind="mono", frames=300, seed=7, present=True)
    n = 40
    return src.calibration, [src.render(i) for i in range(n)], \
        [src.ground_truth(i) for i in range(n)]


def _first_head(cal, frames, gt, options):
    """(frame, head box centre in full pixels, the true head box) when the head starts."""
    tr = Tracker(cal, options, seed=0)
    for f, g in zip(frames, gt):
        tr.process(f)
        if tr.head.active:
            x, y, w, h = tr.head.box()
            k = 1.0 / tr.scale
            return f.index, ((x + w / 2) * k, (y + h / 2) * k), g.joints["head"].box
    return None, None, None


@pytest.mark.slow
def test_the_person_not_the_bookshelf_starts_the_head(present_mono):
    cal, frames, gt = present_mono
    i, c, box = _first_head(cal, frames, gt, TrackerOptions())
    assert i is not None and i <= 20
    x, y, w, h = box
    assert x <= c[0] <= x + w and y <= c[1] <= y + h  # on the person's head
    # without the rule the shelf, 160 px wide and left of the person, is taken
    i0, c0, box0 = _first_head(cal, frames, gt, replace(TrackerOptions(),
                                                        face_skin_compete=0.0))
    assert i0 is not None
    assert not (box0[0] <= c0[0] <= box0[0] + box0[2])


def test_the_option_is_validated_and_off_in_the_paper_configuration():
    with pytest.raises(ConfigError):
        TrackerOptions(face_skin_compete=1.5)
    assert TrackerOptions.paper().face_skin_compete == 0.0
