"""A tracked hand that sits on a skin-coloured wall (TrackerOptions.track_min_changed): stereo's
block matching smears the person's depth onto the wall beside the body, so the mask holds
wall pixels there, and with a pink wall they are skin as well; a hand tracker that slipped
onto them saw skin, foreground and a region end, and stayed. Its box's skin is the learned
background's colour, which a hand come in front of the background is not: such a tracker
counts as off every hand point and is let go after notip_frames."""

from dataclasses import replace

import numpy as np
import pytest

from tracker.pipeline import Tracker, TrackerOptions
from tracker.synth import SyntheticSource

from ._fakes import hand_rate

FRAMES = 150


@pytest.fixture(scope="module")
def pink_wall():
    """Stereo ``fast`` at studio seed 0 (a pink wall behind the person): the walk-in and the
    first fast moves, with ground truth."""
    src = SyntheticSource("fast", kind="stereo", frames=300, seed=0)
    frames = [src.read() for _ in range(FRAMES)]
    gt = [src.ground_truth(i) for i in range(FRAMES)]
    cal = src.calibration
    src.close()
    return cal, frames, gt


def _hand_rate(pink_wall, k: float) -> float:
    """Share of the frames with a hand in view where the tracked hand is within half the
    larger side of its true box (the bench's rule), both hands together."""
    cal, frames, gt = pink_wall
    # (with notip_apart_frames off: a tracker off every arm's end is let go after 5 frames
    # on stereo since session 11, which lets this wall go too, 0.86 either way; the gate is
    # measured on its own)
    return hand_rate(Tracker(cal, replace(TrackerOptions(), track_min_changed=k,
                                          notip_apart_frames=0), seed=0), frames, gt)


def test_options_are_validated():
    from tracker.errors import ConfigError

    for bad in (-0.1, 1.5):
        with pytest.raises(ConfigError):
            TrackerOptions(track_min_changed=bad)


def test_the_gate_takes_its_own_bar():
    tr = Tracker(SyntheticSource("calm", kind="rgbd", frames=1).calibration, TrackerOptions())
    skin = np.zeros((240, 320), bool)
    skin[40:60, 60:80] = True
    vote = np.zeros((120, 160), bool)
    vote[20:25, 30:40] = True  # half of the patch's rows changed
    tr._color_vote = vote
    assert tr._colour_changed((70, 50), 10.0, skin, 0.4)
    assert not tr._colour_changed((70, 50), 10.0, skin, 0.6)


@pytest.mark.slow
def test_a_hand_tracker_on_a_pink_wall_is_let_go(pink_wall):
    off = _hand_rate(pink_wall, 0.0)
    on = _hand_rate(pink_wall, TrackerOptions().track_min_changed)
    assert TrackerOptions().track_min_changed > 0
    # measured: 0.21 off, 0.42 on (0.36 at the new-hand gate's own 0.3)
    assert on >= off + 0.15, (on, off)
