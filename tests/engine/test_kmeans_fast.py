"""The Lloyd iterations of the skin K-means (column-wise distances, bincount means) against
the textbook form they replaced: identical labels and centres."""

import numpy as np
import pytest

from tracker.skin import _lloyd, reducing_kmeans


def _reference_lloyd(pts, centres, iters):
    k = len(centres)
    lab = np.zeros(len(pts), np.intp)
    for _ in range(iters):
        d = np.sum((pts[:, None, :] - centres[None]) ** 2, axis=2)
        lab = np.argmin(d, axis=1)
        for j in range(k):
            sel = lab == j
            if sel.any():
                centres[j] = pts[sel].mean(axis=0)
    return lab


@pytest.mark.parametrize("seed", range(6))
def test_lloyd_identical_to_reference(seed):
    rng = np.random.default_rng(seed)
    m = int(rng.integers(20, 2500))
    pts = np.concatenate([rng.normal(rng.uniform(0, 300, 2), rng.uniform(2, 30), (m, 2))
                          for _ in range(3)])
    if seed % 2:
        pts = np.round(pts)  # pixel positions: many equal distances (ties)
    for k in (1, 2, 3, 4):
        c = pts[rng.choice(len(pts), k, replace=False)].astype(float)
        c_ref, c_new = c.copy(), c.copy()
        if k == 4:  # a centre far away gets no points: it must stay where it was
            c_ref[3] = c_new[3] = (1e6, 1e6)
        want = _reference_lloyd(pts, c_ref, 8)
        got = _lloyd(pts, c_new, 8)
        np.testing.assert_array_equal(got, want)
        np.testing.assert_array_equal(c_new, c_ref)
        if k == 4:
            assert tuple(c_new[3]) == (1e6, 1e6)


def test_reducing_kmeans_still_finds_three_blobs():
    rng = np.random.default_rng(0)
    truth = np.array([[50.0, 50.0], [200.0, 60.0], [120.0, 200.0]])
    pts = np.concatenate([rng.normal(c, 5.0, (300, 2)) for c in truth])
    cl = reducing_kmeans(pts, 3, np.random.default_rng(1), min_size=50)
    assert len(cl) == 3
    found = np.array(sorted(c.centre for c in cl))
    np.testing.assert_allclose(found, np.array(sorted(map(tuple, truth))), atol=1.5)
