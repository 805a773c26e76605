import cv2
import numpy as np
import pytest

from tracker.face import FaceDetector, FaceOptions, Region, search_regions

from ._photos import fit, photos  # noqa: F401 (photos: a fixture)


def test_finds_the_face_in_a_portrait(photos):
    img = fit(cv2.imread(str(photos / "obama.jpg")))
    det = FaceDetector().process(img)
    assert 1 <= len(det) <= 2  # the face, largest first (a small false positive may follow)
    assert det[0].box[2] > 2.5 * max([d.box[2] for d in det[1:]], default=0)
    x, y, w, h = det[0].box
    assert 0.25 * img.shape[1] < x + w / 2 < 0.75 * img.shape[1]
    assert w > 0.15 * img.shape[1]


def test_two_people_and_largest_first(photos):
    img = fit(cv2.imread(str(photos / "two_people.jpg")))
    det = FaceDetector().process(img)
    assert len(det) == 2
    assert det[0].box[2] * det[0].box[3] >= det[1].box[2] * det[1].box[3]
    assert abs(det[0].centre[0] - det[1].centre[0]) > 200  # two people, not one face twice


def test_foreground_and_roi_restrict_detection(photos):
    img = fit(cv2.imread(str(photos / "two_people.jpg")))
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


# ---------------------------------------------------------------- search regions (speed)
def _person_mask(h=240, w=320, cx=160, top=60, head_r=18, shoulders=(110, 210)):
    """A head disc on top of a torso block, at a working resolution."""
    yy, xx = np.mgrid[0:h, 0:w]
    m = (xx - cx) ** 2 + (yy - (top + head_r)) ** 2 <= head_r ** 2
    m |= (yy >= top + 2 * head_r - 4) & (xx >= shoulders[0]) & (xx < shoulders[1])
    return m


def test_search_region_is_the_top_of_the_person_with_face_sizes_from_depth():
    m = _person_mask()
    z = np.where(m, 1.5, np.nan).astype(np.float32)
    fx = 525.0
    (r,) = search_regions(m, 2.0, z, fx, face_width_m=(0.08, 0.30), top_margin=1.0,
                          min_w=20, max_w=320, pad=0.25)
    assert r.min_w == pytest.approx(0.08 * fx / 1.5, rel=0.02)
    assert r.max_w == pytest.approx(0.30 * fx / 1.5, rel=0.02)
    # the band: from above the head's top to (1 + top_margin) largest faces below it
    assert r.y0 < 2 * 60 <= r.y0 + 0.3 * r.max_w
    assert r.y1 == pytest.approx(2 * 60 + 2 * r.max_w, abs=0.3 * r.max_w + 4)
    assert r.y1 < 2 * 240 * 0.75  # the rest of the body is not searched
    assert r.area < 0.25 * 640 * 480
    # no depth: the sizes are the bounds given (a face no wider than its blob)
    (r2,) = search_regions(m, 2.0, None, None, min_w=20, max_w=320)
    assert r2.min_w == 20 and r2.max_w <= 2 * 100 * 1.5


def test_search_regions_skip_blobs_too_small_for_a_face_and_empty_masks():
    m = np.zeros((240, 320), bool)
    assert search_regions(m, 2.0) == []
    m[10:13, 10:13] = True  # 6 full-resolution pixels: no 24-px face fits
    assert search_regions(m, 2.0, min_w=24, max_w=320, pad=0.25) == []
    # a blob far away in depth only allows faces smaller than the smallest searched
    m2 = _person_mask()
    z = np.where(m2, 40.0, np.nan).astype(np.float32)
    assert search_regions(m2, 2.0, z, 525.0, min_w=28, max_w=320) == []


def test_regions_find_the_face_only_where_and_at_the_sizes_they_allow(photos):
    img = fit(cv2.imread(str(photos / "obama.jpg")))
    fd = FaceDetector()
    (ref,) = fd.process(img)[:1]
    x, y, w, h = ref.box
    around = Region(int(x - 0.3 * w), int(y - 0.3 * h), int(x + 1.3 * w), int(y + 1.3 * h),
                    0.6 * w, 1.6 * w)
    got = fd.process_regions(img, [around])
    assert len(got) == 1 and abs(got[0].centre[0] - ref.centre[0]) < 0.1 * w
    assert abs(got[0].box[2] - w) < 0.2 * w
    # elsewhere, or for other face sizes, nothing
    H, W = img.shape[:2]
    away = Region(0, 0, max(17, int(x - 0.5 * w)), H)
    assert fd.process_regions(img, [away]) == []
    assert fd.process_regions(img, [Region(around.x0, around.y0, around.x1, around.y1,
                                           0.2 * w, 0.5 * w)]) == []
    # a region whose smallest face is large is searched shrunk: the same face is found
    big = Region(around.x0, around.y0, around.x1, around.y1, 0.8 * w, 1.6 * w)
    got = fd.process_regions(img, [big])
    assert len(got) == 1 and abs(got[0].centre[0] - ref.centre[0]) < 0.15 * w


def test_schedule_options_validate():
    with pytest.raises(ValueError):
        FaceOptions(detect_min_px=20)
    with pytest.raises(ValueError):
        FaceOptions(profile_every=0)
    with pytest.raises(ValueError):
        FaceOptions(confirm_size_ratio=0.9)
