import numpy as np
import pytest

from tracker.histogram import (HistogramOptions, bhattacharyya, bhattacharyya_distance,
                               bin_image, box_histograms, hsi_bins, integral_box_counts,
                               integral_histogram, model_histogram, normalised)
from tracker.color import bgr_to_hsi


def test_bhattacharyya_properties(rng):
    a = normalised(rng.random(30))
    b = normalised(rng.random(30))
    assert bhattacharyya(a, a) == pytest.approx(1.0)
    assert bhattacharyya_distance(a, a) == pytest.approx(0.0, abs=1e-6)
    assert bhattacharyya(a, b) == pytest.approx(bhattacharyya(b, a))
    assert 0 < bhattacharyya(a, b) < 1
    c = np.zeros(30); c[:10] = 1
    d = np.zeros(30); d[10:] = 1
    assert bhattacharyya(normalised(c), normalised(d)) == 0.0
    assert bhattacharyya_distance(normalised(c), normalised(d)) == pytest.approx(1.0)


def test_lut_bins_match_direct_conversion(rng):
    o = HistogramOptions(lut_bits=7)
    img = rng.integers(0, 256, (40, 40, 3)).astype(np.uint8)
    direct = hsi_bins(bgr_to_hsi(img), o)
    assert (bin_image(img, o) == direct).mean() > 0.9  # quantisation moves a few pixels
    assert bin_image(img, o).max() < o.nbins


def test_box_histograms_normalised_and_void():
    o = HistogramOptions(kernel=False)
    img = np.zeros((60, 60, 3), np.uint8)
    img[:, :30] = (40, 60, 200)  # a skin-ish red
    img[:, 30:] = (200, 80, 30)  # blue
    mask = np.ones((60, 60), bool)
    mask[:, 45:] = False
    bins = bin_image(img, o, mask)
    h = box_histograms(bins, np.array([[15.0, 30.0], [37.5, 30.0], [45.0, 30.0]]),
                       np.array([[10.0, 10.0], [7.5, 10.0], [10, 10]]), o)
    assert h.shape == (3, o.nbins)
    assert h[0].sum() == pytest.approx(1.0)
    assert h[1].sum() == pytest.approx(1.0)
    assert h[2].sum() == pytest.approx(0.5)  # half the box is background (void)
    assert bhattacharyya(normalised(h[0]), normalised(h[1])) == pytest.approx(0.0)
    m = model_histogram(bins, (15, 30), (10, 10), o)
    assert m.sum() == pytest.approx(1.0)
    # a box half off the image counts the outside as void
    off = box_histograms(bins, np.array([[0.0, 30.0]]), np.array([[10.0, 10.0]]), o)
    assert off.sum() == pytest.approx(0.5)


def test_grid_histogram_matches_integral_histogram(rng):
    o = HistogramOptions(kernel=False, grid=20)
    img = np.repeat(np.repeat(rng.integers(0, 256, (12, 12, 3)).astype(np.uint8), 5, 0), 5, 1)
    bins = bin_image(img, o)
    ih = integral_histogram(bins, o.nbins)
    exact = integral_box_counts(ih, np.array([[10, 10, 50, 50]]))[0]
    grid = box_histograms(bins, np.array([[29.5, 29.5]]), np.array([[20.0, 20.0]]), o)[0]
    assert bhattacharyya(normalised(exact), grid) > 0.97


def test_paper_form_has_20_bins():
    assert HistogramOptions.paper().nbins == 20
    with pytest.raises(ValueError):
        HistogramOptions(grid=1)
