import numpy as np
import pytest

from tracker.skin import SkinModel, SkinOptions, name_hands, reducing_kmeans


def _blob(rng, c, n=300, r=4.0):
    return rng.normal(0, r, (n, 2)) + np.asarray(c, float)


def test_kmeans_finds_three_separate_blobs(rng):
    pts = np.vstack([_blob(rng, (20, 20)), _blob(rng, (80, 20)), _blob(rng, (50, 80))])
    cl = reducing_kmeans(pts, 3, rng, min_size=50)
    assert len(cl) == 3
    centres = sorted(c.centre for c in cl)
    np.testing.assert_allclose(centres, [(20, 20), (50, 80), (80, 20)], atol=1.5)


def test_kmeans_reduces_count_when_blobs_merge(rng):
    # two blobs move together: 3 -> 2 clusters, then all three: -> 1
    two = np.vstack([_blob(rng, (20, 20)), _blob(rng, (24, 22)), _blob(rng, (80, 70))])
    cl = reducing_kmeans(two, 3, rng, min_size=50)
    assert len(cl) == 2
    assert cl[0].size == 600  # the merged region, largest first
    one = np.vstack([_blob(rng, (50, 50)), _blob(rng, (53, 50)), _blob(rng, (50, 53))])
    assert len(reducing_kmeans(one, 3, rng, min_size=50)) == 1


def test_kmeans_drops_specks(rng):
    pts = np.vstack([_blob(rng, (20, 20)), _blob(rng, (90, 90), n=5)])
    cl = reducing_kmeans(pts, 3, rng, min_size=50)
    assert len(cl) == 1 and cl[0].size >= 300
    assert reducing_kmeans(np.zeros((3, 2)), 3, rng, min_size=10) == []


def test_name_hands_person_left_is_image_right():
    assert name_hands([(300.0, 200.0), (100.0, 210.0)], 200.0) == {"left_hand": 0,
                                                                  "right_hand": 1}
    assert name_hands([(100.0, 200.0)], 200.0) == {"right_hand": 0}
    assert name_hands([(260.0, 200.0)], 200.0) == {"left_hand": 0}


def test_skin_model_from_face_colours(rng):
    img = np.full((100, 100, 3), (200, 120, 40), np.uint8)  # blue background
    skin = np.array([110, 140, 200], np.uint8)
    noise = rng.integers(-6, 7, (100, 100, 3))
    img[20:60, 20:60] = np.clip(skin.astype(int) + noise[20:60, 20:60], 0, 255)
    img[70:90, 70:90] = np.clip(skin.astype(int) * 0.8 + noise[70:90, 70:90], 0, 255)  # hand, shaded
    img[70:90, 5:25] = (60, 160, 60)  # green object
    m = SkinModel.from_face(img, (20, 20, 40, 40), SkinOptions())
    mask = m.mask(img)
    assert mask[25:55, 25:55].mean() > 0.95
    assert mask[72:88, 72:88].mean() > 0.9
    assert mask[72:88, 7:23].mean() == 0
    assert mask[:15, :].mean() == 0
    assert SkinModel.from_face(img, (0, 0, 2, 2)) is None


def test_skin_options_validate():
    with pytest.raises(ValueError):
        SkinOptions(intensity_range=(1.2, 2.0))


def test_kmeans_keeps_an_elongated_connected_region_whole(rng):
    t = rng.random(600)
    line = np.stack([20 + 80 * t, 30 + 60 * t], axis=1) + rng.normal(0, 1.5, (600, 2))
    other = _blob(rng, (120, 10))
    pts = np.vstack([line, other])
    regions = np.r_[np.zeros(600, int), np.ones(300, int)]
    cl = reducing_kmeans(pts, 3, rng, min_size=50, regions=regions)
    assert len(cl) == 2 and cl[0].size == 600
