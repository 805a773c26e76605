"""The head box's centre column from the silhouette's head outline at the head's depth
(tracker.head.outline_centre): a turned head's colour is not symmetric, its outline is
(synthetic ground truth; then a rendered studio scene)."""

import numpy as np
import pytest

from tracker.head import HeadBoxOptions, outline_centre


def _scene(cx=100.0, cy=80.0, a=16.0, b=21.0, h=200, w=220):
    """A head ellipse (half-axes a, b) on a neck and shoulders, at 1.5 m before a wall at 3 m."""
    yy, xx = np.mgrid[0:h, 0:w]
    head = (xx - cx) ** 2 / a ** 2 + (yy - cy) ** 2 / b ** 2 <= 1
    neck = (np.abs(xx - cx) <= 0.45 * a) & (yy >= cy) & (yy <= cy + 1.4 * b)
    body = (np.abs(xx - cx) <= 3 * a) & (yy >= cy + 1.3 * b)
    mask = head | neck | body
    depth = np.full((h, w), 3.0, np.float32)
    depth[mask] = 1.5
    return mask, depth, yy, xx


def test_outline_centre_finds_the_heads_middle_from_an_off_centre_box():
    mask, depth, _, _ = _scene()
    for off in (-6.0, -2.0, 0.0, 3.0, 7.0):  # the tracked box slid to one side
        got = outline_centre(mask, depth, 1.5, (100.0 + off, 80.0 + 0.3 * off), 34.0, 44.0, 0.15)
        assert got == pytest.approx(100.0, abs=0.75)


def test_outline_centre_ignores_a_hand_at_the_head_and_wall_at_another_depth():
    mask, depth, yy, xx = _scene()
    # a hand beside the head at its height and depth: those rows are too wide, left out
    hand = (np.abs(xx - 124) <= 8) & (np.abs(yy - 78) <= 4)
    m2, d2 = mask | hand, depth.copy()
    d2[hand] = 1.45
    assert outline_centre(m2, d2, 1.5, (96.0, 80.0), 34.0, 44.0, 0.15) == pytest.approx(100.0, abs=1.0)
    # the mask holds wall beside the head (stereo's smear) at the wall's depth: not the head
    wall = (xx >= 60) & (xx < 84) & (yy < 110)
    m3 = mask | wall
    assert outline_centre(m3, depth, 1.5, (96.0, 80.0), 34.0, 44.0, 0.15) == pytest.approx(100.0, abs=1.0)


def test_outline_centre_refuses_what_has_no_clear_head_outline():
    mask, depth, yy, xx = _scene()
    # a slab at the head's depth reaching above the window (a wall blob joined to the head)
    slab = (np.abs(xx - 100) <= 40) & (yy < 80)
    m2 = mask | slab
    d2 = depth.copy()
    d2[slab] = 1.5
    assert outline_centre(m2, d2, 1.5, (100.0, 80.0), 34.0, 44.0, 0.15) is None
    # nothing at the head's depth
    assert outline_centre(mask, depth, 2.2, (100.0, 80.0), 34.0, 44.0, 0.15) is None
    # both forearms raised beside the head at its depth: every upper row too wide
    arms = (np.abs(xx - 100) <= 34) & (yy >= 55) & (yy <= 90)
    m4, d4 = mask | arms, depth.copy()
    d4[arms] = 1.45
    assert outline_centre(m4, d4, 1.5, (100.0, 80.0), 34.0, 44.0, 0.15) is None


def test_outline_gain_validates():
    with pytest.raises(ValueError):
        HeadBoxOptions(outline_gain=1.5)
