"""The profile cascade's schedule: with profile_alternate its mirrored orientation is left to
the search after the one that tried it as is, never both in one frame."""

from dataclasses import replace

import numpy as np
import pytest

from tracker.face import FaceDetector, FaceOptions, Region
from tracker.pipeline import Tracker, TrackerOptions

from ._clips import studio_clip
from ._fakes import Recorder as _Recorder


def test_process_regions_searches_the_orientations_asked_for():
    rng = np.random.default_rng(0)
    img = rng.integers(0, 255, (120, 160, 3)).astype(np.uint8)
    det = FaceDetector(FaceOptions())
    det._frontal, det._profile = _Recorder(), _Recorder()
    reg = [Region(0, 0, 160, 120)]
    det.process_regions(img, reg, use_profile=True)  # default: both orientations
    as_is, mirrored = det._profile.images
    np.testing.assert_array_equal(mirrored, as_is[:, ::-1])
    det._profile.images.clear()
    det.process_regions(img, reg, use_profile=True, profile_flips=(True,))
    assert len(det._profile.images) == 1
    np.testing.assert_array_equal(det._profile.images[0], as_is[:, ::-1])
    det._profile.images.clear()
    det.process_regions(img, reg, use_profile=False, profile_flips=(True,))
    assert det._profile.images == []


@pytest.fixture(scope="module")
def walk_in():
    return studio_clip("rgbd", 75, 320, 240, present=False)


@pytest.mark.slow
@pytest.mark.parametrize("alternate", [True, False])
def test_tracker_spreads_the_profile_orientations_over_frames(walk_in, alternate):
    cal, frames = walk_in
    o = TrackerOptions()
    o = replace(o, face=replace(o.face, profile_alternate=alternate))
    tr = Tracker(cal, o, seed=0)
    calls = []
    real = tr.face.process_regions

    def spy(*a, **kw):
        if kw.get("use_profile") and "scale_factor" not in kw:  # (not the head's re-check)
            calls.append((tr._frames, tuple(kw.get("profile_flips", (False, True)))))
        return real(*a, **kw)

    tr.face.process_regions = spy
    for f in frames:
        tr.process(f)
    assert len(calls) >= 4  # the walk-in was searched with the profile cascade
    every = o.face.profile_every
    for i, (frame, flips) in enumerate(calls):
        if alternate:
            # one orientation a frame: as is on the schedule's frames, mirrored on the next
            # search after one (that found nothing)
            if flips == (True,):
                assert i > 0 and calls[i - 1][1] == (False,) and calls[i - 1][0] < frame
            else:
                assert flips == (False,) and frame % every == 0
        else:
            assert flips == (False, True) and frame % every == 0
    if alternate:
        assert {f for _, (f,) in calls} == {False, True}
