import numpy as np
import pytest

from tracker.color import bgr_to_hsi, hsi_to_bgr


def test_hsi_known_colours():
    px = np.array([[[0, 0, 255], [0, 255, 0], [255, 0, 0], [128, 128, 128]]], np.uint8)  # BGR
    h = bgr_to_hsi(px)[0]
    np.testing.assert_allclose(h[0], [0.0, 1.0, 1 / 3], atol=1e-5)  # red
    np.testing.assert_allclose(h[1], [1 / 3, 1.0, 1 / 3], atol=1e-5)  # green
    np.testing.assert_allclose(h[2], [2 / 3, 1.0, 1 / 3], atol=1e-5)  # blue
    assert h[3][0] == 0 and abs(h[3][1]) < 1e-6 and abs(h[3][2] - 128 / 255) < 1e-6  # grey


def test_hsi_round_trip(rng):
    x = rng.integers(0, 256, (64, 64, 3)).astype(np.uint8)
    assert np.abs(hsi_to_bgr(bgr_to_hsi(x)).astype(int) - x).max() <= 1


@pytest.mark.parametrize("bits", [3, 4, 5, 6, 7])
def test_packed_colour_index_equals_colour_index(bits):
    """The tracker's packed 32-bit colour index is histogram.colour_index, bit for bit (random
    images of several shapes, the extremes, a non-contiguous view), and refuses other bits."""
    from tracker.color import packed_colour_index
    from tracker.histogram import colour_index

    rng = np.random.default_rng(bits)
    images = [rng.integers(0, 256, shp + (3,), dtype=np.uint8)
              for shp in ((240, 320), (7, 5), (1, 1), (480, 640))]
    images += [np.zeros((4, 6, 3), np.uint8), np.full((4, 6, 3), 255, np.uint8),
               rng.integers(0, 256, (20, 30, 3), dtype=np.uint8)[::2, ::3]]
    for im in images:
        got, want = packed_colour_index(im, bits), colour_index(im, bits)
        assert got.dtype == want.dtype and got.shape == want.shape
        np.testing.assert_array_equal(got, want)
    assert packed_colour_index(images[-2], bits).max() == (1 << 3 * bits) - 1
    with pytest.raises(ValueError):
        packed_colour_index(images[0], 8)
