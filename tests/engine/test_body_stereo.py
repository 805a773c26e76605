"""The hands' depth on stereo-like depth (noise, speckles, holes, the wall and the forearm in
the hand's box): synthetic depth with a known hand surface."""

import numpy as np
import pytest

from tracker.body import BodyImages, BodyModel, BodyOptions, PartObservation
from tracker.calib import Calibration

W, H = 640, 480
K = 0.5  # working scale


def _cal() -> Calibration:
    return Calibration.from_fov("stereo", W, H, 60.0)


def _scene(cal, z_hand, rng, wall_m=0.25, noise_m=0.015, speckle=0.03, holes=0.15):
    """Working-size depth and foreground: a wall ``wall_m`` behind the hand (background), a
    person's trunk 0.3 m behind the hand filling the left half of the hand's box, a forearm
    reaching the hand from below-left at 4 cm behind its surface, and a hand (disc of 4 cm
    radius) at ``z_hand``; Gaussian noise, speckles (random depths of 0.5-3 m) and holes."""
    h, w = int(H * K), int(W * K)
    vv, uu = np.mgrid[0:h, 0:w]
    (u, v), = cal.project(np.array([[0.2, 0.1, z_hand]]))
    u, v = u * K, v * K
    px = cal.fx * K / z_hand  # working px per metre at the hand
    depth = np.full((h, w), z_hand + wall_m)
    fg = np.zeros((h, w), bool)
    trunk = uu < u - 0.01 * px
    depth[trunk], fg[trunk] = z_hand + 0.3, True
    fore = (np.abs((uu - u) + (vv - v)) <= 0.03 * px) & (vv > v) & (uu < u)
    depth[fore], fg[fore] = z_hand + 0.04, True
    hand = (uu - u) ** 2 + (vv - v) ** 2 <= (0.04 * px) ** 2
    depth[hand], fg[hand] = z_hand, True
    # stereo's fattening: the hand's outline is foreground a few pixels beyond the hand,
    # with the depth behind it
    ring = ((uu - u) ** 2 + (vv - v) ** 2 <= (0.055 * px) ** 2) & ~hand
    fg[ring] = True
    depth = depth + rng.normal(0.0, noise_m, depth.shape)
    sp = rng.random(depth.shape) < speckle
    depth[sp] = rng.uniform(0.5, 3.0, sp.sum())
    depth[rng.random(depth.shape) < holes] = np.nan
    full_uv = (float(u / K), float(v / K))
    return depth, fg, full_uv


def _hand_z(depth, fg, uv, z_track, options=None):
    cal = _cal()
    bm = BodyModel(cal, options or BodyOptions())
    head = PartObservation((uv[0] - 60.0, uv[1] - 200.0), z_track - 0.05, 1.0,
                           width_px=cal.fx * 0.15 / z_track)
    out = bm.process(head, PartObservation(uv, z_track, 1.0), None,
                     images=BodyImages(depth, fg, K))
    return out["left_hand"][1][2]


@pytest.mark.parametrize("z", [0.9, 1.5, 2.2])
def test_stereo_hand_depth_from_the_hands_own_surface(z):
    """The tracker's depth is 6 cm too far (its box took in the forearm and the wall): with
    1.5 cm of depth noise the body model's hand lies within 1.5 cm (median; the nearer
    quantile costs about 0.8 noise deviations) and 2 cm (9 of
    10 frames) of the true one (surface + hand_behind_m)."""
    o = BodyOptions()
    rng = np.random.default_rng(11)
    errs, blind = [], []
    for _ in range(20):
        depth, fg, uv = _scene(_cal(), z, rng)
        errs.append(_hand_z(depth, fg, uv, z + 0.06) - (z + o.hand_behind_m))
        blind.append(_hand_z(depth, fg, uv, z + 0.06, BodyOptions(hand_surface=()))
                     - (z + o.hand_behind_m))
    errs = np.abs(errs)
    assert np.median(errs) <= 0.015 and np.mean(errs <= 0.02) >= 0.9, errs
    assert np.median(np.abs(blind)) > 0.05  # what the tracker's depth alone gives


def test_stereo_wall_and_holes_never_set_the_hand():
    """The wall close behind the hand (within the depth gate) is not the person: it is not
    used; a box that is all holes keeps the tracker's depth."""
    o = BodyOptions()
    rng = np.random.default_rng(5)
    z = 1.5
    depth, fg, uv = _scene(_cal(), z, rng, wall_m=0.12, speckle=0.0, holes=0.0)
    # the wall, 12 cm behind the hand (inside the depth gate), fills the box's right side
    got = _hand_z(depth, fg, uv, z + 0.06)
    assert abs(got - (z + o.hand_behind_m)) <= 0.015
    # holes everywhere in the box: the tracker's depth (plus the hand's depth behind it)
    depth[:] = np.nan
    assert _hand_z(depth, fg, uv, z + 0.06) == pytest.approx(z + 0.06 + o.hand_behind_m)
    # a box with only the wall's pixels (no foreground) is not used either
    depth2, fg2, uv2 = _scene(_cal(), z, rng, wall_m=0.12, speckle=0.0, holes=0.0)
    assert _hand_z(depth2, np.zeros_like(fg2), uv2, z + 0.06) == pytest.approx(
        z + 0.06 + o.hand_behind_m)


def test_near_speckles_are_rejected():
    """Spurious near matches (a quarter of the hand's rows 0.2 m in front of it, within the
    gate) are outliers: the nearer quantile does not follow them."""
    o = BodyOptions()
    rng = np.random.default_rng(8)
    z = 1.5
    depth, fg, uv = _scene(_cal(), z, rng, speckle=0.0, holes=0.0, noise_m=0.005)
    u, v = int(round(uv[0] * K)), int(round(uv[1] * K))
    near = rng.random(depth.shape) < 0.25
    near[:max(v - 8, 0)] = False
    near[v + 9:] = False
    depth[near] = z - 0.2
    got = _hand_z(depth, fg, uv, z)
    assert abs(got - (z + o.hand_behind_m)) <= 0.015
    # without the robust rejection the nearer quantile would follow them
    loose = BodyOptions(hand_mad_k=1e6)
    assert _hand_z(depth, fg, uv, z, loose) < z + o.hand_behind_m - 0.03


def test_hand_depth_smoothed_over_frames_and_jumps_taken_at_once():
    """Frame after frame of noisy depth (with a per-frame offset: stereo's errors are
    correlated over a region) the hand's depth is smoothed (its spread falls below the single
    frames'), and a hand that comes 0.3 m nearer is followed in the same frame."""
    cal = _cal()
    o = BodyOptions()
    z = 1.6

    def run(options, zs):
        rng = np.random.default_rng(21)  # the same frames for every run
        bm = BodyModel(cal, options)
        out = []
        for zz in zs:
            depth, fg, uv = _scene(cal, zz, rng, noise_m=0.02)
            depth += rng.normal(0.0, 0.015)  # stereo's errors are correlated: a frame's offset
            head = PartObservation((uv[0] - 60.0, uv[1] - 200.0), zz - 0.05, 1.0,
                                   width_px=cal.fx * 0.15 / zz)
            res = bm.process(head, PartObservation(uv, zz + 0.06, 1.0), None,
                             images=BodyImages(depth, fg, K))
            out.append(res["left_hand"][1][2] - (zz + o.hand_behind_m))
        return np.array(out)

    smooth = run(o, [z] * 30)
    single = run(BodyOptions(hand_smooth=1.0), [z] * 30)
    assert np.std(smooth[5:]) < 0.8 * np.std(single[5:])
    jump = run(o, [z] * 10 + [z - 0.3] * 3)
    assert abs(jump[10]) <= 0.05  # (a single frame: its offset and noise, not 0.15 m)


def test_rgbd_keeps_the_trackers_hand_depth_by_default():
    """``hand_surface`` lists the calibration kinds whose hands are measured again (stereo);
    an RGB-D camera's hand depth is the tracker's."""
    from dataclasses import replace

    rng = np.random.default_rng(2)
    z = 1.5
    depth, fg, uv = _scene(_cal(), z, rng)
    cal = replace(_cal(), kind="rgbd")
    o = BodyOptions()
    head = PartObservation((uv[0] - 60.0, uv[1] - 200.0), z - 0.05, 1.0,
                           width_px=cal.fx * 0.15 / z)
    for options, expect in ((o, z + 0.06 + o.hand_behind_m),
                            (BodyOptions(hand_surface=("rgbd",)), None)):
        out = BodyModel(cal, options).process(head, PartObservation(uv, z + 0.06, 1.0), None,
                                              images=BodyImages(depth, fg, K))
        got = out["left_hand"][1][2]
        if expect is not None:
            assert got == pytest.approx(expect)
        else:
            assert abs(got - (z + o.hand_behind_m)) <= 0.02
