"""End to end on a short studio scene: the tracker's hands against the renderer's ground truth."""

import pytest

from tracker.evaluation import evaluate
from tracker.pipeline import Tracker
from tracker.synth import SyntheticSource


@pytest.mark.slow
def test_calm_scene_hands_are_tracked_end_to_end():
    # the person is in view from the first frame (no background to learn from), 5 s at 30 fps,
    # rendered small (the tracker works at 320 px wide anyway)
    n = 150
    src = SyntheticSource("calm", kind="rgbd", frames=n, seed=0, width=320, height=240,
                          present=True)
    frames = [src.render(i) for i in range(n)]
    gt = [src.ground_truth(i) for i in range(n)]
    tr = Tracker(src.calibration, seed=0)
    rep = evaluate(gt, [tr.process(f) for f in frames], fps=30.0, image_size=(320, 240))
    assert rep.accuracy("head") >= 0.98
    # the bar for both hands (measured 0.985 / 1.0 with the hand at the face kept by
    # depth and the palm point; 0.82 / 0.95 before)
    assert rep.accuracy("right_hand") >= 0.95
    assert rep.accuracy("left_hand") >= 0.95
    for j in ("head", "left_hand", "right_hand"):  # measured 1.0 / 6.3 / 2.4 px (was <= 12)
        assert rep.mean_px(j) <= 8.0, j
