"""The depth stage: disparity against known shifts and geometry, raw stereo round trip, RGB-D."""

from __future__ import annotations

from dataclasses import replace

import cv2
import numpy as np
import pytest

from tracker.calib import Calibration
from tracker.depth import (
    DepthResult,
    RGBDDepth,
    StereoDepth,
    StereoOptions,
    compute_disparity,
    depth_to_disparity,
    disparity_to_depth,
    fixed_to_float,
    lr_consistency,
    make_depth_stage,
)
from tracker.depth.synthetic import (
    Plane,
    frontal,
    ideal_rig,
    noise_texture,
    render_stereo,
    room_scene,
    synthetic_rig,
)
from tracker.errors import ConfigError
from tracker.types import Frame


# ------------------------------------------------------------------ pure conversions
def test_fixed_point_conversion_is_divided_by_16_once_and_invalid_is_nan():
    raw = np.array([[-16, 0, 16 * 5 + 8, 16 * 3]], dtype=np.int16)
    d = fixed_to_float(raw, min_disparity=0)
    assert d.dtype == np.float32
    assert np.isnan(d[0, 0])
    np.testing.assert_allclose(d[0, 1:], [0.0, 5.5, 3.0])
    # with a positive minimum, anything below it is invalid
    d4 = fixed_to_float(raw, min_disparity=4)
    assert np.isnan(d4[0, [0, 1, 3]]).all() and d4[0, 2] == 5.5


def test_disparity_to_depth_matches_known_geometry_of_a_rotated_rig():
    cal = synthetic_rig(640, 480, baseline_m=0.1)
    R1, R2, P1, P2, Q, _, _ = cv2.stereoRectify(cal.K, cal.D, cal.K2, cal.D2, (640, 480),
                                                cal.R, cal.T.reshape(3, 1),
                                                flags=cv2.CALIB_ZERO_DISPARITY, alpha=0)
    rng = np.random.default_rng(3)
    X = np.column_stack([rng.uniform(-1, 1, 50), rng.uniform(-0.7, 0.7, 50), rng.uniform(0.5, 4, 50)])
    Xr = X @ R1.T  # the points in the rectified left camera's frame
    h = np.column_stack([Xr, np.ones(50)])
    x1 = h @ P1.T
    x2 = h @ P2.T
    u1, u2 = x1[:, 0] / x1[:, 2], x2[:, 0] / x2[:, 2]
    np.testing.assert_allclose(x1[:, 1] / x1[:, 2], x2[:, 1] / x2[:, 2], atol=1e-6)  # rows align
    z = disparity_to_depth((u1 - u2).astype(np.float32), Q)
    np.testing.assert_allclose(z, Xr[:, 2], rtol=1e-5)
    # the inverse, and OpenCV's own reprojection, agree
    np.testing.assert_allclose(depth_to_disparity(Xr[:, 2], Q), u1 - u2, rtol=1e-6)
    pts = cv2.perspectiveTransform(np.column_stack([u1, x1[:, 1] / x1[:, 2], u1 - u2])[None], Q)
    np.testing.assert_allclose(pts[0, :, 2], Xr[:, 2], rtol=1e-6)


def test_disparity_to_depth_rejects_nonpositive_and_nan():
    Q = np.array([[1, 0, 0, -320], [0, 1, 0, -240], [0, 0, 0, 500], [0, 0, 10, 0]], float)
    z = disparity_to_depth(np.array([np.nan, 0.0, -2.0, 10.0], np.float32), Q)
    assert np.isnan(z[:3]).all()
    assert z[3] == pytest.approx(500 / 100)


def test_lr_consistency_flags_disagreeing_pixels():
    dl = np.full((2, 20), 4.0, np.float32)
    dr = np.full((2, 20), 4.0, np.float32)
    dr[0, 6] = 9.0  # the right view disagrees for left pixel x=10 of row 0
    ok = lr_consistency(dl, dr, 1.0)
    assert not ok[0, 10] and ok[0, 11] and ok[1, 10]
    assert not ok[:, :4].any()  # matches falling off the right image's left edge


# ------------------------------------------------------------------ matching on known shifts
def _shifted_pair(d: float, size=(240, 320), seed=0):
    """A textured pair with right(x) = left(x + d), shifted exactly (Fourier, band-limited)."""
    h, w = size
    n = 512
    tex = noise_texture(np.random.default_rng(seed), size=n).astype(np.float64)
    tex = cv2.GaussianBlur(tex, (0, 0), 0.7)  # band-limit so that the shift is exact
    k = np.fft.fftfreq(n)
    spec = np.fft.fft(tex, axis=1)
    shifted = np.real(np.fft.ifft(spec * np.exp(2j * np.pi * k * d)[None, :], axis=1))
    left = np.clip(tex[:h, 50:50 + w], 0, 255).astype(np.uint8)
    right = np.clip(shifted[:h, 50:50 + w], 0, 255).astype(np.uint8)
    return left, right


@pytest.mark.parametrize("matcher,block", [("sgbm", 5), ("bm", 9)])
@pytest.mark.parametrize("d", [7.0, 12.25, 20.6])
def test_constant_subpixel_shift_is_recovered(matcher, block, d):
    left, right = _shifted_pair(d)
    opts = StereoOptions(matcher=matcher, block_size=block, min_disparity=0, num_disparities=32)
    disp = compute_disparity(left, right, opts)
    valid = np.isfinite(disp)
    assert valid.mean() > 0.85  # the padded left border gets disparities too
    # columns in [d, num_disparities) have a match; unpadded OpenCV leaves them invalid
    assert valid[:, int(d) + 6:32].mean() > 0.7
    err = np.abs(disp[valid] - d)
    assert np.median(err) < 0.1
    assert (err < 0.5).mean() > 0.97


def test_refinement_removes_pixel_locking_bias():
    left, right = _shifted_pair(9.3)
    base = StereoOptions(min_disparity=0, num_disparities=32)
    raw = compute_disparity(left, right, replace(base, refine_window=0))
    ref = compute_disparity(left, right, base)
    assert abs(np.nanmedian(raw) - 9.3) > 0.1  # OpenCV's sub-pixel fit alone is biased
    assert abs(np.nanmedian(ref) - 9.3) < 0.08
    assert abs(np.nanmedian(ref) - 9.3) < 0.5 * abs(np.nanmedian(raw) - 9.3)


def test_steps_of_a_rendered_rectified_scene_have_known_disparity():
    cal = ideal_rig(320, 240, baseline_m=0.09)
    planes, tex = room_scene(np.random.default_rng(1))
    left, right, depth = render_stereo(cal, planes, tex, rng=np.random.default_rng(2))
    gt = cal.fx * 0.09 / depth
    for opts in (StereoOptions(min_disparity=4, num_disparities=48),
                 StereoOptions(matcher="bm", block_size=9, min_disparity=4, num_disparities=48)):
        d = compute_disparity(left, right, opts)
        valid = np.isfinite(d)
        assert valid.mean() > 0.8
        err = np.abs(d[valid] - gt[valid])
        assert (err < 0.5).mean() > 0.85, opts.matcher
        for z in (3.8, 1.6, 0.6):  # every step, far to near
            m = np.isclose(depth, z) & valid
            assert m.sum() > 100
            assert abs(np.median(d[m] - gt[m])) < 0.1, (opts.matcher, z)


def test_full_lr_check_removes_occluded_pixels():
    cal = ideal_rig(320, 240, baseline_m=0.09)
    planes, tex = room_scene(np.random.default_rng(1))
    left, right, depth = render_stereo(cal, planes, tex, rng=np.random.default_rng(2))
    gt = cal.fx * 0.09 / depth
    base = StereoOptions(min_disparity=4, num_disparities=48)
    bad_off = _bad_fraction(compute_disparity(left, right, replace(base, lr_check="off")), gt)
    bad_full = _bad_fraction(compute_disparity(left, right, replace(base, lr_check="full")), gt)
    assert bad_full < bad_off


def _bad_fraction(d, gt):
    v = np.isfinite(d)
    return float((np.abs(d[v] - gt[v]) > 1.0).mean())


def test_size_mismatch_is_refused():
    with pytest.raises(ValueError, match="differ in size"):
        compute_disparity(np.zeros((10, 20), np.uint8), np.zeros((10, 21), np.uint8))


# ------------------------------------------------------------------ raw stereo -> raw-left depth
@pytest.fixture(scope="module")
def raw_rig_scene():
    cal = synthetic_rig(640, 480, baseline_m=0.09)
    planes, tex = room_scene(np.random.default_rng(1))
    left, right, depth = render_stereo(cal, planes, tex, rng=np.random.default_rng(2))
    return cal, left, right, depth


def test_raw_stereo_depth_is_registered_to_the_raw_left_image(raw_rig_scene):
    cal, left, right, depth = raw_rig_scene
    stage = StereoDepth(cal)
    res = stage.process(Frame(0, 0.0, left, right=right))
    assert isinstance(res, DepthResult)
    z = res.depth_m
    assert z.shape == (480, 640) and z.dtype == np.float32
    assert not z.flags.writeable
    valid = np.isfinite(z)
    assert valid.mean() > 0.85  # alpha=1 keeps the raw image's borders
    rel = np.abs(z[valid] - depth[valid]) / depth[valid]
    assert (rel < 0.05).sum() / z.size > 0.72  # of all pixels: within 5 % of the truth
    assert (rel < 0.05).mean() > 0.78
    for zt in (3.8, 2.6, 1.6, 0.6):  # each plane's median within 2 %
        m = np.isclose(depth, zt) & valid
        assert m.sum() > 200
        assert abs(np.median(z[m]) / zt - 1) < 0.02, zt
    w_s, h_s = stage.rect.size_s
    assert res.disparity is not None and res.disparity.shape == (h_s, w_s)
    assert res.scale == pytest.approx(w_s / 640)
    assert set(res.timings_ms) == {"rectify", "disparity", "register"}


def test_slanted_plane_depth_follows_the_slant():
    cal = synthetic_rig(640, 480, baseline_m=0.1, k1=-0.15)
    tex = [noise_texture(np.random.default_rng(5), contrast=0.8)]
    s = np.sin(np.radians(30))
    c = np.cos(np.radians(30))
    planes = [Plane((0.0, 0.0, 1.5), (c, 0.0, s), (0.0, 1.0, 0.0), texel_m=0.002)]
    left, right, depth = render_stereo(cal, planes, tex, rng=np.random.default_rng(6))
    z = StereoDepth(cal).process(Frame(0, 0.0, left, right=right)).depth_m
    valid = np.isfinite(z) & np.isfinite(depth)
    assert valid.mean() > 0.7
    assert np.median(np.abs(z[valid] / depth[valid] - 1)) < 0.01
    # depth grows from left to right, as the plane recedes
    row = 240
    cols = np.arange(150, 600, 50)
    vals = [np.nanmedian(z[row - 5:row + 5, c0 - 5:c0 + 5]) for c0 in cols]
    assert np.all(np.diff(vals) > 0)


def test_full_resolution_agrees_with_half(raw_rig_scene):
    cal, left, right, depth = raw_rig_scene
    f = Frame(0, 0.0, left, right=right)
    z_half = StereoDepth(cal).process(f).depth_m
    z_full = StereoDepth(cal, StereoOptions(scale=1.0)).process(f).depth_m
    m = np.isclose(depth, 1.6) & np.isfinite(z_half) & np.isfinite(z_full)
    assert abs(np.median(z_full[m]) - np.median(z_half[m])) < 0.02


def test_precomputed_rectification_in_the_calibration_is_used(raw_rig_scene):
    cal, left, right, depth = raw_rig_scene
    R1, R2, P1, P2, Q, _, _ = cv2.stereoRectify(cal.K, cal.D, cal.K2, cal.D2, (640, 480),
                                                cal.R, cal.T.reshape(3, 1),
                                                flags=cv2.CALIB_ZERO_DISPARITY, alpha=0)
    Q2 = Q.copy()
    Q2[3, 2] /= 2.0  # as if the baseline were twice as long
    with_q = replace(cal, R1=R1, R2=R2, P1=P1, P2=P2, Q=Q2)
    f = Frame(0, 0.0, left, right=right)
    z = StereoDepth(cal).process(f).depth_m
    z2 = StereoDepth(with_q, StereoOptions(min_disparity=5, num_disparities=48)).process(f).depth_m
    m = np.isclose(depth, 1.6) & np.isfinite(z) & np.isfinite(z2)
    assert np.median(z2[m] / z[m]) == pytest.approx(2.0, rel=0.01)


def test_disparity_range_follows_the_working_depth_range():
    cal = synthetic_rig(640, 480, baseline_m=0.12)
    st = StereoDepth(cal)
    lo, num = st.disparity_range
    Q = st.rect.Q
    s = st.rect.scale
    assert lo <= s * depth_to_disparity(4.0, Q)
    assert lo + num >= s * depth_to_disparity(0.5, Q)
    assert num % 16 == 0


def test_bad_frames_give_nan_depth_and_a_message(raw_rig_scene):
    cal, left, right, _ = raw_rig_scene
    st = StereoDepth(cal)
    r = st.process(Frame(0, 0.0, left))
    assert np.isnan(r.depth_m).all() and "right image" in r.message
    small = np.zeros((240, 320, 3), np.uint8)
    r = st.process(Frame(1, 0.0, small, right=small))
    assert r.depth_m.shape == (240, 320) and np.isnan(r.depth_m).all() and "320x240" in r.message
    black = np.zeros_like(left)
    r = st.process(Frame(2, 0.0, black, right=black))
    assert r.depth_m.shape == (480, 640) and np.isfinite(r.depth_m).mean() < 0.05
    r = st.process(Frame(3, 0.0, left, right=right))
    assert np.isfinite(r.depth_m).mean() > 0.75  # good again


# ------------------------------------------------------------------ RGB-D and the factory
def test_rgbd_depth_scales_and_marks_holes():
    cal = Calibration.from_fov("rgbd", 8, 6, depth_scale=0.001)
    depth = np.full((6, 8), 1500, np.uint16)
    depth[2, 3] = 0
    color = np.zeros((6, 8, 3), np.uint8)
    res = RGBDDepth(cal).process(Frame(0, 0.0, color, depth=depth))
    assert res.depth_m.dtype == np.float32 and not res.depth_m.flags.writeable
    assert np.isnan(res.depth_m[2, 3])
    assert np.nanmax(np.abs(res.depth_m - 1.5)) < 1e-6
    assert res.disparity is None
    bad = RGBDDepth(cal).process(Frame(1, 0.0, color))
    assert np.isnan(bad.depth_m).all() and bad.message


def test_rgbd_lookup_table_equals_the_direct_conversion():
    """The stage converts through a 65536-entry table: every value, holes and the range limits
    give exactly what depth_units_to_m gives."""
    from tracker.depth import RGBDOptions, depth_units_to_m

    cal = Calibration.from_fov("rgbd", 256, 256, depth_scale=0.00025)
    depth = np.arange(65536, dtype=np.uint16).reshape(256, 256)
    color = np.zeros((256, 256, 3), np.uint8)
    for opts in (RGBDOptions(), RGBDOptions(min_depth_m=0.4, max_depth_m=4.5)):
        got = RGBDDepth(cal, opts).process(Frame(0, 0.0, color, depth=depth)).depth_m
        want = depth_units_to_m(depth, 0.00025, opts.min_depth_m, opts.max_depth_m)
        np.testing.assert_array_equal(got, want)  # NaN where NaN, bit-equal elsewhere
        assert np.isnan(got[0, 0]) and got.dtype == np.float32
    assert np.isnan(got.ravel()[int(0.4 / 0.00025) - 1]) and np.isfinite(got.ravel()[2000])


def test_make_depth_stage_picks_by_kind():
    assert isinstance(make_depth_stage(Calibration.from_fov("rgbd", 64, 48, depth_scale=0.001)),
                      RGBDDepth)
    assert isinstance(make_depth_stage(ideal_rig(64, 48)), StereoDepth)
    assert make_depth_stage(Calibration.from_fov("mono", 64, 48)) is None
    with pytest.raises(ConfigError):
        StereoDepth(Calibration.from_fov("mono", 64, 48))


@pytest.mark.parametrize("kw", [dict(matcher="census"), dict(mode="fast"), dict(block_size=4),
                                dict(num_disparities=40), dict(scale=0.0), dict(scale=2.0),
                                dict(min_depth_m=3.0, max_depth_m=1.0), dict(lr_check="maybe"),
                                dict(matcher="bm", block_size=3), dict(refine_window=4),
                                dict(uniqueness_ratio=200), dict(p1=100, p2=10)])
def test_invalid_options_are_refused(kw):
    with pytest.raises(ConfigError, match="stereo options"):
        StereoOptions(**kw)


# ------------------------------------------------------------------ real pairs
def test_aloe_real_pair_is_dense_consistent_and_plausible(shared_data):
    folder = shared_data / "stereo_pair_aloe_opencv"
    left = cv2.pyrDown(cv2.imread(str(folder / "aloeL.jpg")))
    right = cv2.pyrDown(cv2.imread(str(folder / "aloeR.jpg")))
    opts = StereoOptions(min_disparity=16, num_disparities=96, lr_check="off")
    d = compute_disparity(left, right, opts)
    assert d.shape == left.shape[:2]
    valid = np.isfinite(d)
    assert valid.mean() > 0.8
    assert np.nanpercentile(d, 1) > 16 and np.nanpercentile(d, 99) < 112
    # the right view, matched independently, agrees on most pixels
    dr = cv2.flip(compute_disparity(cv2.flip(right, 1), cv2.flip(left, 1), opts), 1)
    ok = lr_consistency(d, dr, 1.0)
    assert ok.sum() / valid.sum() > 0.85
    full = compute_disparity(left, right, replace(opts, lr_check="full"))
    assert np.isfinite(full).mean() > 0.7


def test_motorcycle_real_pair_against_middlebury_ground_truth():
    from skimage import data as skdata  # Middlebury 2014 "Motorcycle", shipped by scikit-image

    left, right, gt = skdata.stereo_motorcycle()
    left = cv2.cvtColor(left, cv2.COLOR_RGB2GRAY)
    right = cv2.cvtColor(right, cv2.COLOR_RGB2GRAY)
    d = compute_disparity(left, right, StereoOptions(min_disparity=0, num_disparities=80))
    known = np.isfinite(gt)
    both = known & np.isfinite(d)
    assert both.sum() / known.sum() > 0.75
    err = np.abs(d[both] - gt[both])
    assert (err > 2.0).mean() < 0.12  # the Middlebury "bad 2.0" rate
    assert np.median(err) < 0.5


def test_studio_stereo_depth_at_the_head_and_hands():
    """On the synthetic studio's raw stereo pair, the depth at the face and the hands matches the
    ground truth (the head's centre lies ~9 cm behind the face, a hand's ~3 cm behind its skin)."""
    from tracker.evaluation import in_view
    from tracker.synth import SyntheticSource

    src = SyntheticSource("calm", kind="stereo", frames=300, seed=0)
    stage = StereoDepth(src.calibration)
    errs = {"head": [], "left_hand": [], "right_hand": []}
    for i in (100, 160, 190, 220):
        f = src.render(i)
        g = src.ground_truth(i)
        assert in_view(g, (src.calibration.width, src.calibration.height))
        z = stage.process(f).depth_m
        for name, behind in (("head", 0.09), ("left_hand", 0.03), ("right_hand", 0.03)):
            j = g.joints[name]
            x, y, w, h = j.box
            if x < 4 or y < 4 or x + w > 636 or y + h > 476:
                continue  # cut by the image border
            cx, cy = x + w / 2, y + h / 2
            patch = z[int(cy - h / 4):int(cy + h / 4) + 1, int(cx - w / 4):int(cx + w / 4) + 1]
            assert np.isfinite(patch).mean() > 0.5, (i, name)
            errs[name].append(abs(np.nanmedian(patch) - (j.xyz[2] - behind)))
    for name, e in errs.items():
        assert len(e) >= 1, name
        assert np.median(e) < 0.05, (name, e)


def test_bench_stereo_reports_median_milliseconds(raw_rig_scene):
    from tracker.depth import bench_stereo

    cal, left, right, _ = raw_rig_scene
    ms = bench_stereo(repeats=3, frames=[Frame(0, 0.0, left, right=right)], calibration=cal)
    assert set(ms) == {"rectify", "disparity", "register", "total", "cpu_total"}
    assert all(v > 0 for v in ms.values())
    assert ms["total"] >= ms["disparity"]


def test_register_equals_sampling_the_disparity_then_converting(raw_rig_scene):
    """register() converts at the processing scale and samples with integer maps: the same
    depth as sampling the disparity onto the raw grid (nearest) and converting there."""
    cal, left, right, _ = raw_rig_scene
    stage = StereoDepth(cal)
    disp = stage.process(Frame(0, 0.0, left, right=right)).disparity
    r = stage.rect
    d_raw = cv2.remap(disp, r.raw_to_rect[0], r.raw_to_rect[1], cv2.INTER_NEAREST,
                      borderMode=cv2.BORDER_CONSTANT, borderValue=float("nan"))
    Qs = np.array(r.Q, dtype=np.float64)
    Qs[3, 2] /= r.scale
    want = disparity_to_depth(d_raw, Qs)
    got = stage.register(disp)
    assert got.shape == (480, 640) and got.dtype == np.float32
    assert np.isfinite(got).mean() > 0.8
    np.testing.assert_array_equal(got, want)  # NaN where NaN, the same floats elsewhere
