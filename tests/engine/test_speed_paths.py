"""The RGB-D hot path's faster forms give exactly what their plain numpy formulas give."""

import numpy as np

from tracker.depth.rgbd import depth_lut, depth_units_to_m
from tracker.foreground import ForegroundOptions, color_deviation, color_features
from tracker.pipeline import masked_bins


def test_depth_units_to_m_every_value():
    d = np.arange(65536, dtype=np.uint16).reshape(256, 256)
    for scale in (0.001, 0.000125, 1 / 3000):
        want = np.multiply(d, np.float32(scale), dtype=np.float32)
        want[d == 0] = np.nan
        got = depth_units_to_m(d, scale)
        assert got.dtype == np.float32 and got.shape == d.shape
        np.testing.assert_array_equal(got, want)  # NaN == NaN here
        assert np.isnan(got).sum() == 1
    # a strided view and the range-limited table take the general path: same values
    np.testing.assert_array_equal(depth_units_to_m(d[:, ::2], 0.001), depth_units_to_m(
        np.ascontiguousarray(d[:, ::2]), 0.001))
    lut = depth_lut(0.001, 0.5, 3.0)
    assert np.isnan(lut[[0, 499, 3001]]).all() and lut[500] == np.float32(0.5)


def test_masked_bins_is_where():
    rng = np.random.default_rng(3)
    raw = rng.integers(0, 200, (240, 320)).astype(np.uint8)
    for p in (0.0, 0.3, 1.0):
        m = rng.random((240, 320)) < p
        got = masked_bins(raw, m, 255)
        np.testing.assert_array_equal(got, np.where(m, raw, np.uint8(255)))
        assert got.dtype == raw.dtype
    assert masked_bins(raw, None, 255) is raw


def _plain_deviation(feat, mean, var, o):
    d = (feat - mean) ** 2
    fl = np.array([o.min_sigma_chroma ** 2] * 2 + [o.min_sigma_intensity ** 2], np.float32)
    v = np.maximum(var, fl)
    chroma = (d[..., 0] / v[..., 0] + d[..., 1] / v[..., 1]) > np.float32(o.color_k_sigma ** 2)
    inten = d[..., 2] > v[..., 2] * np.float32(o.intensity_k_sigma ** 2)
    return chroma | inten


def test_colour_test_matches_plain_formula():
    rng = np.random.default_rng(5)
    o = ForegroundOptions()
    img = rng.integers(0, 256, (120, 160, 3), dtype=np.uint8)
    img[:10] = 0  # black: no chroma
    img[10:20] = 128  # grey
    feat = color_features(img, o.dark_intensity)
    assert np.isfinite(feat).all() and np.all(feat[:20, :, :2] == 0)
    mean = color_features(np.clip(img.astype(int) + rng.integers(-20, 21, img.shape), 0, 255)
                          .astype(np.uint8), o.dark_intensity)
    var = (rng.random(img.shape) * 0.003).astype(np.float32)
    got = color_deviation(feat, mean, var, o)
    np.testing.assert_array_equal(got, _plain_deviation(feat, mean, var, o))
    assert 0 < got.mean() < 1
    # the flat (N, 3) form the completion test uses
    np.testing.assert_array_equal(color_deviation(feat.reshape(-1, 3), mean.reshape(-1, 3),
                                                  var.reshape(-1, 3), o), got.ravel())
