"""Depth edges: foreground fattening of the stereo stage and the edge check that removes it.

Synthetic ground truth first (a near square before a weakly textured wall, exact depth), then
Middlebury 2014 "Motorcycle" (scikit-image's copy, with ground truth).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from tracker.depth import StereoDepth, StereoOptions, compute_disparity, edge_check
from tracker.depth.bench import EdgeOptions, edge_counts, edge_summary
from tracker.depth.stereo import depth_to_disparity
from tracker.depth.synthetic import frontal, noise_texture, render_stereo, synthetic_rig
from tracker.errors import ConfigError
from tracker.types import Frame


def _check(d, grey):
    """edge_check with the stage's default options."""
    o = StereoOptions()
    return edge_check(d, grey, jump=o.edge_jump, window=o.edge_window, reach=o.edge_reach,
                      stats_window=o.edge_stats_window, margin=o.edge_margin,
                      var_floor=o.edge_var_floor)


def _square_scene(wall_contrast: float = 0.05, square_offset: int = -70, seed: int = 3):
    """A textured 40 cm square at 1.2 m before a weakly textured wall at 3 m, seen by a raw
    (distorted, slightly rotated) 640x480 rig; the square darker than the wall."""
    rng = np.random.default_rng(seed)
    cal = synthetic_rig(640, 480, baseline_m=0.09)
    wall = noise_texture(rng, 1024, contrast=wall_contrast, scales=(2.0, 6.0, 18.0))
    sq = noise_texture(rng, 1024, contrast=0.7).astype(np.int16) + square_offset
    sq = np.clip(sq, 0, 255).astype(np.uint8)
    planes = [frontal(3.0, texel_m=0.006, texture=0),
              frontal(1.2, half_w=0.2, half_h=0.2, texel_m=0.002, texture=1)]
    left, right, z = render_stereo(cal, planes, [wall, sq], rng=rng, noise_sigma=1.0)
    return cal, left, right, z


def _edge_quality(cal, left, right, z, options: StereoOptions) -> dict[str, float]:
    st = StereoDepth(cal, options)
    Q = st.rect.Q
    ze = st.process(Frame(0, 0.0, left, right=right)).depth_m
    de = np.asarray(depth_to_disparity(ze, Q), np.float32)
    dt = np.asarray(depth_to_disparity(z, Q), np.float32)
    return edge_summary([edge_counts(de, dt, EdgeOptions(bad_px=3.0))])


@pytest.fixture(scope="module")
def square_scene():
    return _square_scene()


def test_edge_counts_measure_a_known_fattening():
    """A disparity map with the near square's disparity spilled exactly 6 px to its left:
    fattening width 6 px per edge pixel on that side, nothing bad away from the edge."""
    truth = np.full((60, 80), 10.0, np.float32)
    truth[20:40, 40:60] = 30.0
    est = truth.copy()
    est[20:40, 34:40] = 30.0
    s = edge_summary([edge_counts(est, truth, EdgeOptions())])
    # 20 rows x 6 px fattened; the near edge (the square's outline) has 4 * 20 - 4 = 76 px
    assert s["fat_width"] == pytest.approx(20 * 6 / 76)
    assert s["fat_p90"] == pytest.approx(6.0)
    assert s["away_bad"] == 0.0 and s["away_valid"] == 1.0
    exact = edge_summary([edge_counts(truth, truth, EdgeOptions())])
    assert exact["fat_width"] == 0.0 and exact["band_bad"] == 0.0


def test_edge_check_shrinks_the_fattened_border_of_a_near_square(square_scene):
    before = _edge_quality(*square_scene, StereoOptions(edge_check=False))
    after = _edge_quality(*square_scene, StereoOptions())
    # without the check SGBM spills the square's depth ~8 px onto the wall (measured 7.7)
    assert before["fat_width"] > 5.0
    # with it: within 4.5 px on average (measured 3.8), 40 % less at least
    assert after["fat_width"] < 4.5
    assert after["fat_width"] < 0.6 * before["fat_width"]
    assert after["band_bad"] < before["band_bad"]
    # nothing changes away from the edges
    assert after["away_valid"] > 0.95
    assert after["away_bad"] <= before["away_bad"] + 0.005


def test_edge_check_keeps_the_depth_of_the_square_itself(square_scene):
    cal, left, right, z = square_scene
    ze = StereoDepth(cal).process(Frame(0, 0.0, left, right=right)).depth_m
    inner = np.isclose(z, 1.2, atol=0.05)
    # the square's inside, away from its border (erode by 12 px)
    import cv2

    core = cv2.erode(inner.view(np.uint8), np.ones((25, 25), np.uint8)).view(bool)
    assert np.isfinite(ze[core]).mean() > 0.97
    assert abs(float(np.nanmedian(ze[core])) - 1.2) < 0.02


def test_edge_check_drops_nothing_where_both_sides_look_alike():
    """A near surface before a wall of the same grey-level statistics (a hand before a
    skin-coloured wall): the check cannot tell the sides apart and must leave them alone."""
    rng = np.random.default_rng(5)
    h, w = 120, 160
    grey = np.clip(rng.normal(128, 20, (h, w)), 0, 255).astype(np.uint8)
    d = np.full((h, w), 8.0, np.float32)
    d[30:90, 60:110] = 20.0
    out = _check(d, grey)
    assert np.isnan(out).mean() < 0.01


def test_edge_check_drops_the_wall_coloured_band_of_a_fattened_disparity():
    """A dark near square whose disparity spills ``edge_reach`` px onto a bright wall: the band
    goes to NaN, the square keeps its disparity."""
    rng = np.random.default_rng(6)
    h, w = 120, 160
    reach = StereoOptions().edge_reach
    grey = np.clip(rng.normal(180, 4, (h, w)), 0, 255)
    grey[30:90, 60:110] = np.clip(rng.normal(60, 15, (60, 50)), 0, 255)
    grey = grey.astype(np.uint8)
    d = np.full((h, w), 8.0, np.float32)
    d[30:90, 60 - reach:110] = 20.0  # fattened by `reach` px on the left
    out = _check(d, grey)
    band = np.isnan(out[30:90, 60 - reach:60])
    assert band.mean() > 0.9
    assert np.isfinite(out[30:90, 60:110]).mean() > 0.98
    assert np.isfinite(out[:, :50]).all()  # the wall far away is untouched


def test_motorcycle_edges_are_not_worse_with_the_edge_check():
    """Middlebury 2014 Motorcycle (ground truth): the check lowers the fattening and the bad
    pixels near depth edges and keeps the bounds of test_depth's real-pair test."""
    import cv2
    from skimage import data as skdata

    left, right, gt = skdata.stereo_motorcycle()
    left = cv2.cvtColor(left, cv2.COLOR_RGB2GRAY)
    right = cv2.cvtColor(right, cv2.COLOR_RGB2GRAY)
    gt = np.asarray(gt, np.float32)
    base = StereoOptions(min_disparity=0, num_disparities=80)
    rows = {}
    for label, opts in (("off", replace(base, edge_check=False)), ("on", base)):
        d = compute_disparity(left, right, opts)
        rows[label] = edge_summary([edge_counts(d, gt, EdgeOptions())])
        known = np.isfinite(gt)
        both = known & np.isfinite(d)
        err = np.abs(d[both] - gt[both])
        assert both.sum() / known.sum() > 0.75, label
        assert (err > 2.0).mean() < 0.12, label
    assert rows["on"]["fat_width"] < rows["off"]["fat_width"]
    assert rows["on"]["band_bad"] < rows["off"]["band_bad"]
    assert rows["on"]["away_bad"] <= rows["off"]["away_bad"] + 0.002


@pytest.mark.parametrize("kw", [{"edge_jump": 0}, {"edge_reach": 0}, {"edge_window": 8},
                                {"edge_window": 9, "edge_reach": 5}, {"edge_stats_window": 1},
                                {"edge_margin": -1}, {"edge_var_floor": 0}])
def test_invalid_edge_options_are_refused(kw):
    with pytest.raises(ConfigError, match="stereo options"):
        StereoOptions(**kw)
