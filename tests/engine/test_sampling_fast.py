"""The vectorised box sampling (separable grid, one bincount) against the per-sample
definition it replaced: identical indexes, masks, histograms and box depths, also for boxes
partly or wholly outside the image and for depth with holes."""

import numpy as np
import pytest

from tracker.histogram import (HistogramOptions, _grid, bhattacharyya, box_histograms,
                               sample_image, sample_indexes)
from tracker.target import box_depths


def _reference_indexes(centres, half, shape, grid, kernel):
    offs, k = _grid(grid, kernel)
    h, w = shape
    px = centres[:, None, 0] + offs[None, :, 0] * half[:, None, 0]
    py = centres[:, None, 1] + offs[None, :, 1] * half[:, None, 1]
    xi = np.rint(px).astype(np.int32)
    yi = np.rint(py).astype(np.int32)
    inside = (xi >= 0) & (xi < w) & (yi >= 0) & (yi < h)
    xi = np.clip(xi, 0, w - 1)
    yi = np.clip(yi, 0, h - 1)
    return yi * w + xi, inside, k


def _reference_histograms(bins, centres, half, o):
    n = centres.shape[0]
    idx, inside, k = _reference_indexes(centres, half, bins.shape, o.grid, o.kernel)
    b = bins.reshape(-1)[idx].astype(np.int64)
    b[~inside] = o.void
    nb1 = o.nbins + 1
    flat = (np.arange(n)[:, None] * nb1 + b).ravel()
    wts = np.broadcast_to(k, b.shape).ravel()
    counts = np.bincount(flat, weights=wts, minlength=n * nb1).reshape(n, nb1)
    return counts[:, : o.nbins] / float(k.sum())


def _reference_depths(depth, centres, half, grid, core, quantile, ref=None, gate=0.0,
                      gate_far=np.inf):
    idx, inside, _ = _reference_indexes(centres, half * core, depth.shape, grid, False)
    z = np.where(inside, depth.reshape(-1)[idx], np.nan)
    if ref is not None and gate > 0:
        with np.errstate(invalid="ignore"):
            z = np.where((z >= ref - gate) & (z <= ref + gate_far), z, np.nan)
    return np.array([np.nan if not np.isfinite(r).any()
                     else np.quantile(r[np.isfinite(r)], quantile) for r in z])


@pytest.fixture
def scene():
    rng = np.random.default_rng(3)
    o = HistogramOptions()
    bins = rng.integers(0, o.nbins + 1, (60, 80)).astype(np.uint8)
    depth = rng.uniform(0.8, 2.5, (60, 80)).astype(np.float32)
    depth[rng.random(depth.shape) < 0.2] = np.nan
    n = 200  # centres from well outside to well inside, sizes from sub-pixel to larger
    centres = np.c_[rng.uniform(-30, 110, n), rng.uniform(-30, 90, n)]
    half = rng.uniform(0.3, 25, (n, 2))
    return rng, o, bins, depth, centres, half


@pytest.mark.parametrize("grid,kernel", [(10, True), (5, False), (7, True), (2, False)])
def test_indexes_match_per_sample_definition(scene, grid, kernel):
    _, _, bins, _, centres, half = scene
    idx, inside, k = sample_indexes(centres, half, bins.shape, grid, kernel)
    ridx, rinside, rk = _reference_indexes(centres, half, bins.shape, grid, kernel)
    assert (inside != rinside).sum() == 0 and (~inside).any() and inside.any()
    np.testing.assert_array_equal(idx, ridx)
    np.testing.assert_array_equal(k, rk)
    v = sample_image(bins, centres, half, grid, 255)
    np.testing.assert_array_equal(v, np.where(rinside, bins.reshape(-1)[ridx], 255))


@pytest.mark.parametrize("options", [HistogramOptions(), HistogramOptions.paper(),
                                     HistogramOptions(grid=6, kernel=False)])
def test_box_histograms_bit_identical(scene, options):
    rng, _, _, _, centres, half = scene
    bins = rng.integers(0, options.nbins + 1, (60, 80)).astype(np.uint8)
    for sl in (slice(None), slice(0, 1), slice(5, 7)):
        got = box_histograms(bins, centres[sl], half[sl], options)
        want = _reference_histograms(bins, centres[sl], half[sl], options)
        assert got.shape == want.shape and np.array_equal(got, want)
    # a box wholly outside the image has an empty histogram; one wholly inside on one bin
    # holds its whole kernel weight there
    assert box_histograms(bins, [[-100.0, -100.0]], [[5.0, 5.0]], options).sum() == 0
    one = np.full((60, 80), 3, np.uint8)
    h = box_histograms(one, [[40.0, 30.0]], [[10.0, 10.0]], options)[0]
    assert h[3] == pytest.approx(1.0) and h.sum() == pytest.approx(1.0)


def test_bhattacharyya_unchanged():
    rng = np.random.default_rng(0)
    a, b = rng.random((50, 64)), rng.random(64)
    assert np.array_equal(bhattacharyya(b[None, :], a), np.sum(np.sqrt(b[None, :] * a), axis=-1))


@pytest.mark.parametrize("quantile,ref,gate", [(0.5, None, 0.0), (0.3, 1.5, 0.2),
                                               (0.7, 1.2, 0.4)])
def test_box_depths_match_quantile_definition(scene, quantile, ref, gate):
    _, _, _, depth, centres, half = scene
    got = box_depths(depth, centres, half, 5, 0.6, quantile, ref, gate)
    want = _reference_depths(depth, centres, half, 5, 0.6, quantile, ref, gate)
    assert np.isnan(got).any() and np.isfinite(got).any()
    np.testing.assert_allclose(got, want, rtol=1e-6, equal_nan=True)
