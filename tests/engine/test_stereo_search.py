"""The stereo stage's narrower search from the tracked person's depth, and the edge check's
passes that peel a spill wider than its reach (synthetic ground truth)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from tracker.depth import StereoDepth, StereoOptions, edge_check
from tracker.depth.bench import EdgeOptions, edge_counts, edge_summary
from tracker.depth.stereo import depth_to_disparity
from tracker.depth.synthetic import frontal, noise_texture, render_stereo, synthetic_rig
from tracker.errors import ConfigError
from tracker.types import Frame


def _planes_scene(seed: int = 4):
    """A textured 60 cm square at 1.5 m before a textured wall at 3.5 m (raw 640x480 rig)."""
    rng = np.random.default_rng(seed)
    cal = synthetic_rig(640, 480, baseline_m=0.09)
    wall = noise_texture(rng, 1024, contrast=0.4)
    sq = noise_texture(rng, 1024, contrast=0.7)
    planes = [frontal(3.5, texel_m=0.006, texture=0),
              frontal(1.5, half_w=0.3, half_h=0.3, texel_m=0.002, texture=1)]
    left, right, z = render_stereo(cal, planes, [wall, sq], rng=rng, noise_sigma=1.0)
    return cal, left, right, z


@pytest.fixture(scope="module")
def planes_scene():
    return _planes_scene()


ARM = StereoOptions(person_reach_m=0.9)  # the measured setting (off by default)


def test_search_follows_the_person_and_never_widens():
    cal = synthetic_rig(640, 480, baseline_m=0.09)
    st = StereoDepth(cal, ARM)
    full = st.disparity_range
    assert st.search_for(None) == full
    assert st.search_for(float("nan")) == full
    lo, num = st.search_for(2.0)
    assert lo == full[0] and num % 16 == 0 and num < full[1]
    # the narrow search still reaches person_reach_m in front of the person...
    reach = ARM.person_reach_m
    s, Q = st.rect.scale, st.rect.Q
    assert lo + num >= s * depth_to_disparity(2.0 - reach, Q)
    # ...and the far end of the working range
    assert lo <= s * depth_to_disparity(StereoOptions().max_depth_m, Q)
    # a person so near that the reach passes min_depth_m: the whole range, no wider
    assert st.search_for(0.6) == full
    # off (the default), or a range fixed by the user: always the whole range
    assert StereoDepth(cal).search_for(2.0) == full
    fixed = StereoDepth(cal, StereoOptions(person_reach_m=0.9, min_disparity=0,
                                           num_disparities=64))
    assert fixed.search_for(2.0) == (0, 64)


def test_narrow_search_gives_the_same_depth_of_the_person_and_the_wall(planes_scene):
    cal, left, right, z = planes_scene
    st = StereoDepth(cal, ARM)
    frame = Frame(0, 0.0, left, right=right)
    wide = st.process(frame).depth_m
    narrow = st.process(frame, person_depth_m=1.5).depth_m
    assert st.search_for(1.5)[1] < st.disparity_range[1]  # the narrow search is narrower
    for zt in (1.5, 3.5):
        m = np.isclose(z, zt, atol=0.01) & np.isfinite(wide) & np.isfinite(narrow)
        assert m.sum() > 5000
        assert np.median(narrow[m] / zt) == pytest.approx(1.0, abs=0.01)
        assert np.median(np.abs(narrow[m] - wide[m]) / zt) < 0.005
    known = np.isfinite(z)
    assert np.isfinite(narrow[known]).mean() > np.isfinite(wide[known]).mean() - 0.02


def _check(d, grey, passes):
    o = StereoOptions()
    return edge_check(d, grey, jump=o.edge_jump, window=o.edge_window, reach=o.edge_reach,
                      stats_window=o.edge_stats_window, margin=o.edge_margin,
                      var_floor=o.edge_var_floor, passes=passes)


def test_edge_passes_peel_a_spill_wider_than_the_reach():
    """A dark near square whose disparity spills 2 px more than the reach onto a bright wall:
    one pass drops the band's outer part only (measured 70 %), three passes nearly all of it
    (98 %), the square keeps its disparity."""
    rng = np.random.default_rng(7)
    h, w = 120, 200
    spill = StereoOptions().edge_reach + 2
    grey = np.clip(rng.normal(180, 4, (h, w)), 0, 255)
    grey[30:90, 80:130] = np.clip(rng.normal(60, 15, (60, 50)), 0, 255)
    grey = grey.astype(np.uint8)
    d = np.full((h, w), 8.0, np.float32)
    d[30:90, 80 - spill:130] = 20.0
    band = (slice(35, 85), slice(80 - spill, 80))  # the rows away from the corners
    one, three = _check(d, grey, 1), _check(d, grey, 3)
    assert np.isnan(one[band]).mean() < 0.8
    assert np.isnan(three[band]).mean() > 0.95
    for out in (one, three):
        assert np.isfinite(out[30:90, 80:130]).mean() > 0.98
        assert np.isfinite(out[:, :40]).all()


def test_edge_passes_drop_nothing_where_both_sides_look_alike():
    rng = np.random.default_rng(5)
    grey = np.clip(rng.normal(128, 20, (120, 160)), 0, 255).astype(np.uint8)
    d = np.full((120, 160), 8.0, np.float32)
    d[30:90, 60:110] = 20.0
    assert np.isnan(_check(d, grey, 3)).mean() < 0.01


def test_edge_passes_narrow_the_fattened_border_of_a_rendered_square():
    """The rendered near square before a weakly textured wall (test_depth_edges' scene):
    more passes, less fattening, the square's own depth kept."""
    from tests.engine.test_depth_edges import _edge_quality, _square_scene

    scene = _square_scene()
    one = _edge_quality(*scene, StereoOptions(edge_passes=1))
    three = _edge_quality(*scene, StereoOptions(edge_passes=3))
    assert three["fat_width"] < one["fat_width"]
    assert three["away_valid"] > 0.95
    assert three["away_bad"] <= one["away_bad"] + 0.005


@pytest.mark.parametrize("kw", [dict(edge_passes=0), dict(person_reach_m=0.0),
                                dict(person_reach_m=-1.0), dict(person_reach_m=math.inf)])
def test_invalid_search_and_pass_options_are_refused(kw):
    with pytest.raises(ConfigError, match="stereo options"):
        StereoOptions(**kw)
