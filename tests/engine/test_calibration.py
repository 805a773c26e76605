"""Stereo calibration engine on synthetic ground truth: boards rendered through a known rig.

Tolerances (stated in docs/calibration.md): corners within 0.1 px RMS of the truth; focal
lengths within 0.5 %, principal points within 3 px, k1 within 0.02; the baseline vector within
2 mm and the rotation between the cameras within 0.2 degrees.
"""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest

from tracker.calib import Calibration
from tracker.calibration import (AcceptOptions, BoardSpec, CalibrationSession, DetectOptions, Reason,
                                 SessionOptions, StereoView, check_solution, coverage, detect,
                                 hint, solve, view_parameters)
from tracker.calibration.coverage import CoverageOptions, param_distance
from tracker.calibration.quality import edge_width, tilt_deg
from tracker.calibration.ros import camera_info_yaml, write_camera_info
from tracker.calibration.solve import (CameraFit, check_intrinsics, check_views, depth_check,
                                       find_outliers, solve_dropping_outliers)
from tracker.calibration.synthetic import SyntheticRig, default_poses, render_stereo, render_view
from tracker.errors import InputError

BOARD = BoardSpec(9, 6, 0.025)
RIG = SyntheticRig()


@pytest.fixture(scope="module")
def synthetic_set():
    """20 rendered stereo views with their true corner positions, detected once per module."""
    rng = np.random.default_rng(7)
    out = []
    for k, (rv, tv) in enumerate(default_poses(20, rng, BOARD, RIG)):
        li, ri, lt, rt = render_stereo(BOARD, RIG, rv, tv, rng)
        out.append((f"syn{k:02d}", li, ri, lt, rt, detect(li, BOARD), detect(ri, BOARD)))
    return out


@pytest.fixture(scope="module")
def synthetic_solution(synthetic_set):
    views = [StereoView(n, dl, dr) for n, _, _, _, _, dl, dr in synthetic_set]
    return solve(views, BOARD)


# ---------------------------------------------------------------------------------- board
def test_board_parse_and_validation():
    b = BoardSpec.parse("9x6", 0.03)
    assert (b.cols, b.rows, b.n_corners) == (9, 6, 54)
    pts = b.object_points()
    assert pts.shape == (54, 3) and pts[1, 0] == pytest.approx(0.03) and pts[9, 1] == pytest.approx(0.03)
    for bad in ("9", "9x", "axb", ""):
        with pytest.raises(InputError, match="COLSxROWS"):
            BoardSpec.parse(bad, 0.03)
    with pytest.raises(InputError, match="square"):
        BoardSpec.parse("9x6", -1)
    with pytest.raises(InputError, match="ambiguous"):
        BoardSpec.parse("6x6", 0.03)
    with pytest.raises(InputError, match="ChArUco dictionary"):
        BoardSpec.parse("5x4", 0.03, charuco="9X9_1")
    assert BoardSpec.parse("5x4", 0.03, charuco="dict_4x4_50").charuco == "4X4_50"


# ---------------------------------------------------------------------------------- detection
def test_chessboard_corners_subpixel_accurate(synthetic_set):
    errs = []
    for _, _, _, lt, rt, dl, dr in synthetic_set:
        assert dl.found and dl.complete and dr.found and dr.complete
        errs.append(dl.corners - lt)
        errs.append(dr.corners - rt)
    e = np.concatenate(errs)
    rms = float(np.sqrt(np.mean(np.sum(e ** 2, axis=1))))
    assert rms < 0.1, rms
    assert np.abs(e.mean(axis=0)).max() < 0.02  # no systematic half-pixel shift


def test_refinement_improves_on_the_raw_detector(synthetic_set):
    _, li, _, lt, _, dl, _ = synthetic_set[0]
    ok, raw = cv2.findChessboardCorners(li, BOARD.pattern_size)
    assert ok
    raw = raw.reshape(-1, 2)
    if raw[0].sum() > raw[-1].sum():
        raw = raw[::-1]
    assert np.sqrt(np.mean((dl.corners - lt) ** 2)) < np.sqrt(np.mean((raw - lt) ** 2))


def test_detection_negatives():
    blank = np.full((240, 320), 128, np.uint8)
    d = detect(blank, BOARD)
    assert not d.found and d.size == (320, 240)
    noise = np.random.default_rng(0).integers(0, 255, (240, 320, 3), dtype=np.uint8)
    assert not detect(noise, BOARD).found
    with pytest.raises(ValueError, match="image"):
        detect(np.zeros((4, 4, 2), np.uint8), BOARD)


def test_board_near_the_edge_is_flagged():
    K1, D1, *_ = RIG.matrices()
    # the board's left column about 25 px from the left edge (its white margin still visible)
    z = 0.5
    tvec = np.array([(25 - K1[0, 2]) / K1[0, 0] * z, -0.05, z])
    img, truth = render_view(BOARD, K1, np.zeros(5), np.zeros(3), tvec, (RIG.width, RIG.height))
    assert 20 < truth[:, 0].min() < 30
    assert not detect(img, BOARD).touches_edge  # default margin 8 px
    d = detect(img, BOARD, DetectOptions(edge_margin_px=30))
    assert d.found and d.touches_edge


def _charuco_scene(board: BoardSpec, crop: float | None = None):
    """A ChArUco board image warped by a known homography (truth: the warped inner corners)."""
    sq = 40
    W, H = (board.cols + 1) * sq, (board.rows + 1) * sq
    img = board.cv_charuco().generateImage((W, H), marginSize=0)
    canvas = np.full((H + 2 * sq, W + 2 * sq), 255, np.uint8)
    canvas[sq:sq + H, sq:sq + W] = img
    src = np.float32([[0, 0], [canvas.shape[1], 0], [canvas.shape[1], canvas.shape[0]], [0, canvas.shape[0]]])
    dst = np.float32([[60, 40], [560, 70], [540, 420], [80, 440]])
    Hm = cv2.getPerspectiveTransform(src, dst)
    # inner corner (i, j) sits at the pixel edge (i+1)*sq in the board image: -0.5 in centre units
    j, i = np.mgrid[0:board.rows, 0:board.cols]
    pts = np.stack([(i.ravel() + 1) * sq + sq - 0.5, (j.ravel() + 1) * sq + sq - 0.5], 1)
    truth = cv2.perspectiveTransform(pts[None].astype(np.float64), Hm)[0]
    out = cv2.warpPerspective(canvas, Hm, (640, 480), flags=cv2.INTER_LINEAR, borderValue=90)
    if crop is not None:
        out[:, int(640 * crop):] = 90
    return out, truth


def test_charuco_detection_full_and_partial():
    board = BoardSpec(7, 5, 0.03, charuco="4X4_50")
    img, truth = _charuco_scene(board)
    d = detect(img, board)
    assert d.found and d.complete and len(d.ids) == 35
    err = np.linalg.norm(d.corners - truth[d.ids], axis=1)
    assert float(np.sqrt(np.mean(err ** 2))) < 0.3
    part, truth = _charuco_scene(board, crop=0.5)
    dp = detect(part, board)
    assert dp.found and not dp.complete and 6 <= len(dp.ids) < 35
    assert np.sqrt(np.mean(np.linalg.norm(dp.corners - truth[dp.ids], axis=1) ** 2)) < 0.3
    # coverage parameters from a partial view come from the homography: close to the full view's
    pf = view_parameters(d.corners, d.ids, board, d.size)
    pp = view_parameters(dp.corners, dp.ids, board, dp.size)
    assert np.allclose(pf, pp, atol=0.02)


# ---------------------------------------------------------------------------------- coverage
def _grid(board: BoardSpec, x0, y0, w, h, shear=0.0):
    j, i = np.mgrid[0:board.rows, 0:board.cols]
    u = x0 + i.ravel() / (board.cols - 1) * w + shear * (j.ravel() / (board.rows - 1)) * h
    v = y0 + j.ravel() / (board.rows - 1) * h
    return np.stack([u, v], 1), np.arange(board.n_corners)


def test_view_parameters_match_hand_computation():
    c, ids = _grid(BOARD, 100, 100, 200, 150)
    p = view_parameters(c, ids, BOARD, (640, 480))
    border = math.sqrt(200 * 150)
    assert p[0] == pytest.approx((200 - border / 2) / (640 - border))
    assert p[1] == pytest.approx((175 - border / 2) / (480 - border))
    assert p[2] == pytest.approx(math.sqrt(200 * 150 / (640 * 480)))
    assert p[3] == pytest.approx(0.0, abs=1e-9)
    # shear the grid so that the top-right angle is 90 - 10 degrees: skew = 2 * 10 degrees
    c2, _ = _grid(BOARD, 100, 100, 200, 150, shear=math.tan(math.radians(10)))
    assert view_parameters(c2, ids, BOARD, (640, 480))[3] == pytest.approx(math.radians(20), rel=1e-6)


def test_coverage_progress_and_cells():
    opts = CoverageOptions(ranges=(0.7, 0.7, 0.4, 0.5), required=(1, 1, 1, 1))
    p = np.array([[0.1, 0.2, 0.2, 0.1], [0.8, 0.5, 0.3, 0.6], [0.5, 0.95, 0.1, 0.0]])
    cov = coverage(p, opts)
    assert cov.progress[0] == pytest.approx(1.0)  # 0.7 spread / 0.7
    assert cov.progress[1] == pytest.approx(1.0)  # 0.75 spread, capped
    assert cov.progress[2] == pytest.approx(0.3 / 0.4)  # measured from 0
    assert cov.progress[3] == pytest.approx(1.0)
    assert cov.cells.sum() == 3 and cov.cells[0, 0] == 1 and cov.cells[2, 1] == 1
    assert cov.missing() == ["size 75% of 100%"]
    assert not cov.enough
    assert coverage(np.zeros((0, 4)), opts).n_views == 0
    assert param_distance(p[0], p).tolist() == pytest.approx([0.0, 1.6, 1.35])


def test_hint_names_the_missing_direction():
    opts = CoverageOptions()
    only_right = coverage(np.array([[0.8, 0.5, 0.3, 0.3], [0.9, 0.1, 0.3, 0.4], [0.85, 0.9, 0.35, 0.5]]), opts)
    assert "left" in hint(only_right, opts)
    only_top = coverage(np.array([[0.0, 0.1, 0.3, 0.5], [1.0, 0.15, 0.3, 0.5]]), opts)
    assert "bottom" in hint(only_top, opts)
    far = coverage(np.array([[0.0, 0.0, 0.1, 0.5], [1.0, 1.0, 0.12, 0.5]]), opts)
    assert "closer" in hint(far, opts)
    flat = coverage(np.array([[0.0, 0.0, 0.5, 0.0], [1.0, 1.0, 0.5, 0.05]]), opts)
    assert "Tilt" in hint(flat, opts)
    assert "Hold the board" in hint(coverage(np.zeros((0, 4)), opts), opts)
    # the advice also says where: the left third of the image, or an uncovered cell
    from tracker.calibration.coverage import advice
    assert advice(only_right, opts).region == pytest.approx((0.0, 0.0, 1 / 3, 1.0))
    assert advice(only_top, opts).region == pytest.approx((0.0, 2 / 3, 1.0, 1.0))
    assert advice(far, opts).region is None
    done = coverage(np.array([[0.0, 0.0, 0.5, 0.0], [1.0, 1.0, 0.5, 0.6]]), opts)
    a = advice(done, opts)
    assert "Coverage is enough" in a.text and "top centre" in a.text
    assert a.region == pytest.approx((1 / 3, 0.0, 2 / 3, 1 / 3))


# ---------------------------------------------------------------------------------- quality
def test_edge_width_grows_with_blur():
    K1, D1, *_ = RIG.matrices()
    rv, tv = np.array([0.2, -0.3, 0.1]), np.array([-0.1, -0.05, 0.6])
    widths = []
    for s in (0.0, 1.0, 2.0):
        img, truth = render_view(BOARD, K1, D1, rv, tv, (640, 480), np.random.default_rng(1), blur_sigma=s)
        widths.append(edge_width(img, truth))
    assert widths[0] < 2.5 and widths[0] < widths[1] < widths[2] and widths[2] > 4.0
    # contrast does not matter (a step's width, not its height)
    img, truth = render_view(BOARD, K1, D1, rv, tv, (640, 480))
    low = (img.astype(np.float32) * 0.4 + 60).astype(np.uint8)
    assert edge_width(low, truth) == pytest.approx(edge_width(img, truth), rel=0.15)


def test_tilt_from_pose():
    K1, *_ = RIG.matrices()
    for deg in (0.0, 30.0, 55.0):
        rv = np.array([0.0, math.radians(deg), 0.0])
        tv = np.array([-0.1, -0.06, 0.6])
        _, truth = render_view(BOARD, K1, np.zeros(5), rv, tv, (640, 480))
        assert tilt_deg(truth, np.arange(54), BOARD, K1) == pytest.approx(deg, abs=0.5)


# ---------------------------------------------------------------------------------- solve
def test_synthetic_rig_recovered(synthetic_solution):
    sol = synthetic_solution
    cal = sol.calibration
    K1, D1, K2, D2, R, T = RIG.matrices()
    for K, Kt in ((cal.K, K1), (cal.K2, K2)):
        assert K[0, 0] == pytest.approx(Kt[0, 0], rel=0.005)
        assert K[1, 1] == pytest.approx(Kt[1, 1], rel=0.005)
        assert abs(K[0, 2] - Kt[0, 2]) < 3 and abs(K[1, 2] - Kt[1, 2]) < 3
    assert cal.D[0] == pytest.approx(D1[0], abs=0.02)
    assert cal.D2[0] == pytest.approx(D2[0], abs=0.02)
    assert np.linalg.norm(cal.T - T) < 0.002
    dR = cal.R @ R.T
    assert math.degrees(np.linalg.norm(cv2.Rodrigues(dR)[0])) < 0.2
    assert sol.rms < 0.2 and sol.epipolar.rms < 0.2
    assert check_solution(sol, AcceptOptions(min_views=10)) == []


def test_depth_check_agrees_on_synthetic(synthetic_solution):
    rng = np.random.default_rng(3)
    rv, tv = np.array([0.1, 0.2, 0.0]), np.array([-0.12, -0.06, 0.7])
    li, ri, _, _ = render_stereo(BOARD, RIG, rv, tv, rng)
    dc = depth_check(synthetic_solution.calibration, StereoView("x", detect(li, BOARD), detect(ri, BOARD)), BOARD)
    true = float(np.linalg.norm(cv2.Rodrigues(rv)[0] @ BOARD.object_points().mean(0) + tv))
    assert dc.from_size == pytest.approx(true, rel=0.01)
    assert dc.from_stereo == pytest.approx(true, rel=0.01)


def test_outlier_view_is_flagged_and_dropped(synthetic_set):
    views = [StereoView(n, dl, dr) for n, _, _, _, _, dl, dr in synthetic_set]
    # corrupt one view: shift the right camera's corners by a growing offset (a bad detection)
    bad = views[5]
    shifted = bad.right.corners + np.linspace(0, 3.0, len(bad.right.ids))[:, None]
    from dataclasses import replace
    views[5] = StereoView(bad.name, bad.left, replace(bad.right, corners=shifted))
    sol = solve(views, BOARD)
    assert 5 in sol.outliers
    again = solve_dropping_outliers(views, BOARD)
    assert bad.name in again.dropped and bad.name not in again.view_names
    assert again.rms < sol.rms
    assert find_outliers(np.array([0.1, 0.11, 0.12, 0.1])) == ()


def test_too_few_views_cannot_be_solved(synthetic_set):
    views = [StereoView(n, dl, dr) for n, _, _, _, _, dl, dr in synthetic_set[:2]]
    with pytest.raises(InputError, match="only 2 view"):
        solve(views, BOARD)


# ---------------------------------------------------------------------------------- refusal
def test_refusal_names_what_is_missing():
    opts = AcceptOptions()
    flat = coverage(np.array([[0.35, 0.43, 0.28, 0.15]] * 14), opts.coverage)
    problems = check_views(14, flat, opts, flat)
    text = " ".join(problems)
    assert "coverage" in text and "X 0%" in text and "Y 0%" in text and "skew" in text
    assert check_views(4, flat, opts)[0].startswith("too few views: 4")
    # a focal length of tens of pixels for a 320 px wide image
    fit = CameraFit(K=np.array([[28.0, 0, 160], [0, 30.0, 120], [0, 0, 1]]), D=np.zeros(5),
                    rms=0.3, std=np.array([0.2, 0.2, 1, 1]), view_errors=np.zeros(3))
    p = check_intrinsics(fit, (320, 240), "left", opts)
    assert any("fx=28.0" in m and "field of view" in m for m in p)
    wobbly = CameraFit(K=np.array([[300.0, 0, 160], [0, 300.0, 120], [0, 0, 1]]), D=np.zeros(5),
                       rms=0.3, std=np.array([40.0, 40, 1, 1]), view_errors=np.zeros(3))
    assert any("do not pin down the focal length" in m for m in check_intrinsics(wobbly, (320, 240), "right", opts))
    off = CameraFit(K=np.array([[300.0, 0, 300], [0, 300.0, 120], [0, 0, 1]]), D=np.zeros(5),
                    rms=0.3, std=np.array([1.0, 1, 1, 1]), view_errors=np.zeros(3))
    assert any("principal point" in m for m in check_intrinsics(off, (320, 240), "left", opts))


# ---------------------------------------------------------------------------------- files
def test_calib_yaml_round_trip(synthetic_solution, tmp_path):
    cal = synthetic_solution.calibration
    path = tmp_path / "calib.yaml"
    cal.save(path)
    back = Calibration.load(path)
    assert back.kind == "stereo" and back.size == cal.size
    for k in ("K", "D", "K2", "D2", "R", "T", "R1", "R2", "P1", "P2", "Q"):
        assert np.allclose(getattr(back, k), getattr(cal, k)), k
    assert back.meta["board"] == "9x6 chessboard"
    assert back.meta["square_size"] == pytest.approx(0.025)
    assert back.meta["rms"] == pytest.approx(synthetic_solution.rms)
    assert str(back.meta["date"]).startswith("20")
    text = path.read_text()
    for key in ("width", "height", "K1", "D1", "K2", "D2", "R", "T", "R1", "R2", "P1", "P2", "Q"):
        assert f"\n{key}:" in text


def test_ros_camera_info_export(synthetic_solution, tmp_path):
    cal = synthetic_solution.calibration
    lp, rp = write_camera_info(cal, tmp_path / "ros")
    for p, K, D, Rr, P in ((lp, cal.K, cal.D, cal.R1, cal.P1), (rp, cal.K2, cal.D2, cal.R2, cal.P2)):
        fs = cv2.FileStorage("%YAML:1.0\n" + p.read_text(), cv2.FILE_STORAGE_READ | cv2.FILE_STORAGE_MEMORY)
        assert int(fs.getNode("image_width").real()) == cal.width
        assert int(fs.getNode("image_height").real()) == cal.height
        assert fs.getNode("distortion_model").string() == "plumb_bob"

        def arr(name):
            n = fs.getNode(name).getNode("data")
            return np.array([n.at(i).real() for i in range(n.size())])
        assert np.allclose(arr("camera_matrix"), K.ravel(), rtol=1e-8)
        assert np.allclose(arr("distortion_coefficients"), D.ravel(), rtol=1e-8, atol=1e-12)
        assert np.allclose(arr("rectification_matrix"), Rr.ravel(), rtol=1e-8, atol=1e-12)
        assert np.allclose(arr("projection_matrix"), P.ravel(), rtol=1e-8, atol=1e-9)
    # the right camera's projection carries Tx = -fx' * baseline
    assert arr("projection_matrix")[3] == pytest.approx(cal.P2[0, 3])
    with pytest.raises(ValueError):
        camera_info_yaml(Calibration.from_fov("mono", 320, 240), "left")


# ---------------------------------------------------------------------------------- session
def _session_frames(pose, rng, **kw):
    li, ri, _, _ = render_stereo(BOARD, RIG, *pose, rng, **kw)
    return li, ri


def test_session_verdicts():
    rng = np.random.default_rng(11)
    s = CalibrationSession(BOARD, SessionOptions(still_frames=1))
    poses = default_poses(3, rng, BOARD, RIG, max_tilt_deg=25)
    li, ri = _session_frames(poses[0], rng)
    blank = np.full_like(li, 120)
    assert s.add_view(blank, blank).reason is Reason.NO_BOARD
    assert s.add_view(li, blank).reason is Reason.ONE_CAMERA
    v = s.add_view(li, ri)
    assert v.reason is Reason.MOVING  # first sight: not yet known to be still
    v = s.add_view(li, ri)
    assert v.accepted and v.index == 0 and s.n_views == 1
    v = s.add_view(li, ri)
    assert v.reason is Reason.DUPLICATE and "view 1" in v.message
    # blurred
    lb, rb = _session_frames(poses[1], rng, blur_sigma=2.5)
    s.add_view(lb, rb)
    v = s.add_view(lb, rb)
    assert v.reason is Reason.BLURRED and "Blurred" in v.message
    # tilted too far (65 degrees about the vertical axis; at most 60 allowed)
    steep = (np.array([0.0, math.radians(65), 0.0]), np.array([0.0, -0.06, 0.5]))
    ls, rs = _session_frames(steep, rng)
    s.add_view(ls, rs)
    v = s.add_view(ls, rs)
    assert v.reason is Reason.SHARP_ANGLE and v.tilt_deg == pytest.approx(65, abs=4)
    # a sharp new view is captured
    l2, r2 = _session_frames(poses[2], rng)
    s.add_view(l2, r2)
    v = s.add_view(l2, r2)
    assert v.accepted and v.index == 1 and s.n_views == 2
    assert not s.ready and "too few views: 2" in " ".join(s.problems())
    s.drop(0)
    assert s.n_views == 1


def test_session_partial_view_rejected():
    K1 = np.array(RIG.K1)
    z = 0.5
    tvec = np.array([(2 - K1[0, 2]) / K1[0, 0] * z, -0.05, z])
    li, _, lt, _ = render_stereo(BOARD, RIG, np.zeros(3), tvec)
    # OpenCV's detector finds no chessboard closer than ~10 px to the edge (it needs the white
    # border), so exercise the check with a wider margin
    assert 9 < lt[:, 0].min() < 20
    s = CalibrationSession(BOARD, SessionOptions(still_frames=0,
                                                 detect=DetectOptions(edge_margin_px=20)))
    v = s.add_view(li, li)  # the session judges images, not geometry: the same image twice is fine
    assert v.reason is Reason.PARTIAL and "edge" in v.message
    assert s.n_views == 0


def test_session_captures_enough_synthetic_views_and_calibrates():
    rng = np.random.default_rng(5)
    s = CalibrationSession(BOARD, SessionOptions(still_frames=0))
    for pose in default_poses(40, rng, BOARD, RIG):
        li, ri = _session_frames(pose, rng)
        s.add_view(li, ri)
        if s.ready and s.n_views >= 14:
            break
    assert s.ready, s.problems()
    sol = s.calibrate()
    assert sol.calibration.K[0, 0] == pytest.approx(600.0, rel=0.01)
    assert s.solution_problems() == []


# ---------------------------------------------------------------------------------- feeds
def test_session_from_a_stereo_recording(tmp_path):
    """A stereo recording (the format tracker.sources reads) as the calibrator's source."""
    from tracker.calibration.feed import SourceFeed, open_feed
    from tracker.recording import RecordingWriter
    from tracker.types import Frame

    K1, D1, K2, D2, R, T = RIG.matrices()
    cal = Calibration(kind="stereo", width=RIG.width, height=RIG.height, K=K1, D=D1, K2=K2, D2=D2,
                      R=R, T=T)
    rng = np.random.default_rng(21)
    hold, n = 2, 12
    with RecordingWriter(tmp_path / "rec", "stereo", cal, fps=10.0) as w:
        for k, pose in enumerate(default_poses(n, rng, BOARD, RIG)):
            li, ri, _, _ = render_stereo(BOARD, RIG, *pose, rng)
            for j in range(hold):
                i = k * hold + j
                w.write(Frame(index=i, t=i / 10.0, color=cv2.cvtColor(li, cv2.COLOR_GRAY2BGR),
                              right=cv2.cvtColor(ri, cv2.COLOR_GRAY2BGR)))
    feed = open_feed(str(tmp_path / "rec"))
    try:
        assert isinstance(feed, SourceFeed)
        s = CalibrationSession(BOARD, SessionOptions(still_frames=1))
        for _ in range(n * hold):
            f = feed.read()
            s.add_view(f.left, f.right, f.name)
    finally:
        feed.close()
    assert s.n_views >= 10  # lossy video compression keeps the corners sharp enough
    assert s.calibrate().calibration.K[0, 0] == pytest.approx(600.0, rel=0.02)


def test_feeds_refuse_what_they_cannot_use(tmp_path):
    from tracker.calibration.feed import PairFeed, find_pairs, open_feed

    with pytest.raises(InputError, match="neither a folder of left"):
        open_feed(str(tmp_path))
    with pytest.raises(InputError, match="not a stereo source"):
        open_feed("synthetic:calm?kind=mono")
    (tmp_path / "left1.png").write_bytes(b"")
    with pytest.raises(InputError, match="no left"):
        find_pairs(tmp_path)
    img = np.zeros((20, 30), np.uint8)
    cv2.imwrite(str(tmp_path / "right1.png"), img)
    cv2.imwrite(str(tmp_path / "left1.png"), img)
    cv2.imwrite(str(tmp_path / "left2.png"), img)
    cv2.imwrite(str(tmp_path / "right2.png"), np.zeros((10, 30), np.uint8))
    feed = PairFeed.from_folder(tmp_path, hold=2, loop=False)
    assert [feed.read().name for _ in range(2)] == ["left1.png", "left1.png"]
    with pytest.raises(InputError, match="differ in size"):
        feed.read()


def test_charuco_rig_recovered_with_partial_views():
    """ChArUco boards rendered by inverse texture mapping, some partly outside the image."""
    from tracker.calibration.synthetic import (TextureRenderer, charuco_texture,
                                               render_charuco_stereo)

    board = BoardSpec(7, 5, 0.03, charuco="4X4_50")
    K1, D1, K2, D2, R, T = RIG.matrices()
    size = (RIG.width, RIG.height)
    ren = (TextureRenderer(K1, D1, size, 2), TextureRenderer(K2, D2, size, 2))
    tex, A = charuco_texture(board)
    rng = np.random.default_rng(3)
    poses = default_poses(12, rng, board, RIG)
    # two more with the board's left part outside the left image
    for rv, tv in poses[:2]:
        poses.append((rv, tv + np.array([-0.12, 0.0, 0.0]) * tv[2]))
    views, partial = [], 0
    for k, (rv, tv) in enumerate(poses):
        li, ri, lt, rt = render_charuco_stereo(board, RIG, ren, tex, A, rv, tv, rng)
        dl, dr = detect(li, board), detect(ri, board)
        assert dl.found and dr.found, k
        err = np.linalg.norm(dl.corners - lt[dl.ids], axis=1)
        assert np.sqrt(np.mean(err ** 2)) < 0.25
        partial += int(not dl.complete)
        views.append(StereoView(f"c{k}", dl, dr))
    assert partial >= 1
    sol = solve(views, board)
    cal = sol.calibration
    assert cal.K[0, 0] == pytest.approx(K1[0, 0], rel=0.01)
    assert cal.K2[1, 1] == pytest.approx(K2[1, 1], rel=0.01)
    assert abs(cal.K[0, 2] - K1[0, 2]) < 4 and abs(cal.K[1, 2] - K1[1, 2]) < 4
    assert np.linalg.norm(cal.T - T) < 0.005  # mostly along z, the least constrained
    assert sol.rms < 0.2
