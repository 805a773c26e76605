"""The hand point is looked for round a box of the hand's size, not the hand tracker's own box.

A hand tracker's box shrinks inside the hand's skin to its smallest scale (a box wholly of skin
matches the skin histogram best): in the studio its half-side is 0.5-0.6 of the expected
hand's (``hand_size`` face widths) while the true hand's is 1.0-1.3. The palm's centre was
looked for, and gated, in that small box, so on a hand whose skin is one wide blob (fingers
together) it was refused and the box's centre, towards the fingers, was reported
(``TrackerOptions.palm_min_half``, docs/tracker.md Hands)."""

import math
from dataclasses import replace

import numpy as np
import pytest

from tracker.errors import ConfigError
from tracker.pipeline import Tracker, TrackerOptions


def _errors(cal, frames, gt, options):
    """{hand: [(frame, reported px error, true radius)]} and the tracker's box half-sides
    against its expected hand half-side, over the frames where a hand is visible."""
    tr = Tracker(cal, options, seed=0)
    out = {"left_hand": [], "right_hand": []}
    ratios = []
    for i, f in enumerate(frames):
        r = tr.process(f)
        for h in out:
            t, e = gt[i].joints.get(h), r.joints.get(h)
            if t is None or t.box is None or not t.visible or e is None:
                continue
            out[h].append((i, math.hypot(e.uv[0] - t.uv[0], e.uv[1] - t.uv[1]),
                           max(t.box[2], t.box[3]) / 2))
            trk = tr.hands[h]
            if trk.active and tr.head.active:
                b = trk.box()
                ratios.append(max(b[2], b[3]) / 2 / tr._hand_half())
    return out, ratios


@pytest.fixture(scope="module")
def gestures_runs():
    from tracker.synth import SyntheticSource

    n = 100
    src = SyntheticSource("gestures", kind="rgbd", frames=n, seed=7, present=True)
    frames = [src.render(i) for i in range(n)]
    gt = [src.ground_truth(i) for i in range(n)]
    on = _errors(src.calibration, frames, gt, TrackerOptions())
    off = _errors(src.calibration, frames, gt, replace(TrackerOptions(), palm_min_half=0.0))
    gated = _errors(src.calibration, frames, gt,
                    replace(TrackerOptions(), palm_min_half_kinds=("stereo",)))
    return on, off, gated


def _both_correct(a, b):
    """Errors of the frames on which both runs report the hand within the true radius."""
    bi = {i: e for i, e, _ in b}
    pairs = [(e, bi[i]) for i, e, rad in a if i in bi and e <= rad and bi[i] <= rad]
    return np.array(pairs)


@pytest.mark.slow
def test_the_hand_trackers_box_is_smaller_than_the_hand(gestures_runs):
    # why the option exists: the tracker's own box would gate the palm out
    (_, ratios), _, _ = gestures_runs
    assert len(ratios) > 100
    assert np.median(ratios) < 0.75


@pytest.mark.slow
def test_the_palm_of_a_wide_hand_blob_is_reported(gestures_runs):
    (on, _), (off, _), _ = gestures_runs
    # the left hand hangs with its fingers together: one wide blob of skin. Measured (640x480,
    # seed 7, 100 frames): median error on frames both runs get right 5.5 px with the hand's
    # size, 12.1 px with the tracker's box (its centre lies towards the fingertips)
    pairs = _both_correct(on["left_hand"], off["left_hand"])
    assert len(pairs) >= 60
    med_on, med_off = np.median(pairs[:, 0]), np.median(pairs[:, 1])
    assert med_on <= 8.0
    assert med_on <= 0.7 * med_off
    # the right hand (measured 6.4 px either way) is not made worse
    pairs = _both_correct(on["right_hand"], off["right_hand"])
    assert np.median(pairs[:, 0]) <= np.median(pairs[:, 1]) + 1.0


@pytest.mark.slow
def test_the_palm_floor_applies_to_its_kinds_only(gestures_runs):
    _, (off, _), (gated, _) = gestures_runs
    # RGB-D is not among ("stereo",): the same points as with the floor off
    for h in off:
        assert [e for _, e, _ in gated[h]] == pytest.approx([e for _, e, _ in off[h]])


def test_the_palm_floor_options_are_validated():
    with pytest.raises(ConfigError):
        TrackerOptions(palm_min_half=-1.0)
    with pytest.raises(ConfigError):
        TrackerOptions(palm_min_half_kinds=("kinect",))
    # measured and not taken on stereo and one camera (hand rates lower there)
    assert TrackerOptions().palm_min_half_kinds == ("rgbd",)
