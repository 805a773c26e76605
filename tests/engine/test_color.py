import numpy as np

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
