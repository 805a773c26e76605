"""Coarse-to-fine face search (``FaceOptions.coarse_scale_factor``): the cascade runs at a
coarse pyramid step first and at the search's own step only in a window round each coarse
hit; the tracker uses it for the acquisition's searches on the foreground of the sources in
``TrackerOptions.coarse_face_kinds``."""

from dataclasses import replace

import cv2
import numpy as np
import pytest

from tracker.errors import ConfigError
from tracker.face import FaceDetector, FaceOptions, Region
from tracker.pipeline import Tracker, TrackerOptions

from ._clips import studio_clip
from ._photos import fit, photos  # noqa: F401 (photos: a fixture)


class _Spy:
    """A real cascade that records the pyramid step and image size of every call."""

    def __init__(self, cascade):
        self.cascade, self.calls = cascade, []

    def detectMultiScale(self, grey, **kw):
        self.calls.append((kw["scaleFactor"], grey.shape[:2], kw["minSize"][0]))
        return self.cascade.detectMultiScale(grey, **kw)


def _whole(img):
    return [Region(0, 0, img.shape[1], img.shape[0])]


@pytest.mark.parametrize("name,faces", [("obama.jpg", 1), ("two_people.jpg", 2)])
def test_coarse_to_fine_finds_the_faces_the_fine_search_finds(photos, name, faces):
    img = fit(cv2.imread(str(photos / name)))
    det = FaceDetector()
    fine = det.process_regions(img, _whole(img))
    coarse = det.process_regions(img, _whole(img), coarse=True)
    assert len(fine) >= faces and len(coarse) >= faces
    for f in fine[:faces]:  # each real face, at its place and size
        c = min(coarse, key=lambda d: np.hypot(d.centre[0] - f.centre[0],
                                              d.centre[1] - f.centre[1]))
        assert np.hypot(c.centre[0] - f.centre[0], c.centre[1] - f.centre[1]) < 0.15 * f.box[2]
        assert 1 / 1.2 < c.box[2] / f.box[2] < 1.2


def test_the_fine_step_runs_only_in_a_window_round_each_coarse_hit(photos):
    img = fit(cv2.imread(str(photos / "obama.jpg")))
    det = FaceDetector()
    o = det.options
    grey = cv2.equalizeHist(cv2.cvtColor(img, cv2.COLOR_BGR2GRAY))
    mn, mx = int(o.min_face_frac * img.shape[1]), int(np.ceil(o.max_face_frac * img.shape[1]))
    hits = det._frontal.detectMultiScale(grey, scaleFactor=o.coarse_scale_factor,
                                         minNeighbors=o.coarse_min_neighbors,
                                         minSize=(mn, mn), maxSize=(mx, mx))
    spy = det._frontal = _Spy(det._frontal)
    det.process_regions(img, _whole(img), coarse=True)
    assert spy.calls[0][0] == o.coarse_scale_factor and spy.calls[0][1] == img.shape[:2]
    fine = spy.calls[1:]
    assert len(fine) == len(hits) > 0  # one window a coarse hit, at the fine step
    assert all(sf == o.scale_factor for sf, _, _ in fine)
    # each window: its hit and refine_pad of its width round it (less at the image's edge),
    # searched for sizes within refine_ratio of the hit's
    want = sorted((int(np.floor(cw / o.refine_ratio)), cw) for _, _, cw, _ in hits)
    got = sorted(fine, key=lambda c: c[2])
    for (lo, cw), (_, (h, w), mn_) in zip(want, got):
        assert mn_ == max(mn, lo)
        assert max(h, w) <= cw * (1 + 2 * o.refine_pad) + 2


def test_a_fruitless_search_runs_the_coarse_step_alone():
    rng = np.random.default_rng(3)
    img = cv2.GaussianBlur(rng.integers(0, 256, (240, 320, 3)).astype(np.uint8), (5, 5), 0)
    det = FaceDetector()
    spy = det._frontal = _Spy(det._frontal)
    prof = det._profile = _Spy(det._profile)
    assert det.process_regions(img, _whole(img), use_profile=True, coarse=True) == []
    steps = [sf for sf, _, _ in spy.calls + prof.calls]
    assert steps == [det.options.coarse_scale_factor] * 3  # frontal, profile as is, mirrored


def test_off_or_not_asked_for_is_the_plain_search(photos):
    img = fit(cv2.imread(str(photos / "two_people.jpg")))
    plain = FaceDetector().process_regions(img, _whole(img))
    for det, coarse in ((FaceDetector(), False),
                        (FaceDetector(FaceOptions(coarse_scale_factor=None)), True)):
        spy = det._frontal = _Spy(det._frontal)
        assert det.process_regions(img, _whole(img), coarse=coarse) == plain
        assert [sf for sf, _, _ in spy.calls] == [det.options.scale_factor]


def test_options_validate():
    for bad in (dict(coarse_scale_factor=1.0), dict(refine_pad=-0.1), dict(refine_ratio=0.9),
                dict(coarse_min_neighbors=-1)):
        with pytest.raises(ValueError):
            FaceOptions(**bad)
    with pytest.raises(ConfigError):
        TrackerOptions(coarse_face_kinds=("webcam",))
    assert TrackerOptions.paper().coarse_face_kinds == ()


@pytest.fixture(scope="module")
def walk_in():
    return studio_clip("rgbd", 90, 320, 240, present=False)


@pytest.mark.parametrize("kinds", [("rgbd",), ()])
def test_tracker_asks_for_it_on_the_foreground_searches_of_its_kinds(walk_in, kinds):
    cal, frames = walk_in
    tr = Tracker(cal, replace(TrackerOptions(), coarse_face_kinds=kinds), seed=0)
    calls = []
    real = tr.face.process_regions

    def spy(col, regions, foreground=None, *a, **kw):
        if "scale_factor" not in kw and len(regions) and kw.get("coarse") is not None:
            calls.append((foreground is not None, kw["coarse"]))  # (acquisition searches)
        return real(col, regions, foreground, *a, **kw)

    tr.face.process_regions = spy
    states = [tr.process(f).status.value for f in frames]
    on_fg = [c for fg, c in calls if fg]
    assert on_fg, "the walk-in was searched on the foreground"
    assert all(c is bool(kinds) for c in on_fg)
    assert not any(c for fg, c in calls if not fg)  # before a background: the full search
    if kinds:  # the walking-in face is found (frame 80 of the clip; the plain search: later)
        assert "tracking" in states or "initialising" in states


class _CoarseOnly:
    """A cascade that fires at the coarse step only: one box, never confirmed by the fine one."""

    def __init__(self, coarse_step):
        self.coarse_step, self.steps = coarse_step, []

    def detectMultiScale(self, grey, **kw):
        self.steps.append(kw["scaleFactor"])
        return np.array([[40, 30, 60, 60]]) if kw["scaleFactor"] == self.coarse_step else ()


@pytest.mark.parametrize("keep", [True, False])
def test_an_unconfirmed_coarse_hit_stands_only_when_the_options_keep_it(keep):
    det = FaceDetector(FaceOptions(coarse_keep_unconfirmed=keep))
    o = det.options
    det._frontal = _CoarseOnly(o.coarse_scale_factor)
    grey = np.zeros((240, 320), np.uint8)
    boxes = det._detect(det._frontal, grey, o.scale_factor, 24, 160, coarse=True)
    assert det._frontal.steps == [o.coarse_scale_factor, o.scale_factor]  # the window was tried
    assert [tuple(b) for b in boxes] == ([(40.0, 30.0, 60.0, 60.0)] if keep else [])
