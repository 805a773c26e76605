"""The foreground stage's cheaper code paths give exactly what the plain formulas give.

Speed work replaced a few per-frame computations by cheaper ones (the person hint from box
bounds instead of a full-size image, the colour features in place on contiguous planes, the
gain medians by partition, the RGB-D conversion without the table): each is compared here with
a plain reference on synthetic inputs with known answers, bit for bit.
"""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from tracker.calib import Calibration
from tracker.depth.rgbd import RGBDDepth, RGBDOptions, depth_units_to_m
from tracker.foreground import Foreground, ForegroundOptions, color_features, estimate_gain_field
from tracker.types import Frame


def _full_hint(boxes, w, h):
    full = np.zeros((h, w), bool)
    for x0, y0, x1, y1 in boxes:
        full[max(0, y0):max(0, min(h, y1)), max(0, x0):max(0, min(w, x1))] = True
    return full


@pytest.mark.parametrize("size,pw", [((640, 480), 160), ((320, 240), 160), ((640, 480), 320),
                                     ((640, 480), 128), ((637, 480), 160), ((64, 48), 64)])
def test_box_hint_equals_the_shrunk_full_size_mask(size, pw):
    w, h = size
    fg = Foreground(ForegroundOptions(processing_width=pw), w, h)
    rng = np.random.default_rng(pw + w)
    for _ in range(150):
        boxes = []
        for _ in range(int(rng.integers(0, 6))):  # up to 5: the fallback path too
            x0, y0 = int(rng.integers(-40, w)), int(rng.integers(-40, h))
            boxes.append((x0, y0, x0 + int(rng.integers(0, w)), y0 + int(rng.integers(0, h))))
        want = fg._hint(_full_hint(boxes, w, h))
        got = fg.box_hint(boxes)
        assert got.shape == (fg.ph, fg.pw) and got.dtype == bool
        np.testing.assert_array_equal(got, want)


def test_box_hint_marks_blocks_more_than_half_covered():
    fg = Foreground(ForegroundOptions(processing_width=160), 640, 480)
    # a box covering block rows 10..19 fully and 3 of the 4 pixel rows of block row 20
    m = fg.box_hint([(40, 40, 80, 83)])
    assert m[10:21, 10:20].all() and not m[21:].any() and not m[:, 20:].any()
    # two boxes each covering half of the same block: together all of it
    assert not fg.box_hint([(0, 0, 2, 4)])[0, 0]
    assert fg.box_hint([(0, 0, 2, 4), (2, 0, 4, 4)])[0, 0]
    assert not fg.box_hint([]).any()


def _color_features_reference(bgr, dark):
    a = np.asarray(bgr, np.float32)
    b, g, r = a[..., 0], a[..., 1], a[..., 2]
    gb = g + b
    i = (r + gb) * np.float32(1.0 / (3.0 * 255.0))
    mn = np.minimum(np.minimum(r, g), b) * np.float32(1.0 / 255.0)
    den = r - np.float32(0.5) * gb
    num = np.float32(0.8660254) * (g - b)
    norm = np.sqrt(den * den + num * num)
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.where(i > 1e-6, 1.0 - mn / np.maximum(i, np.float32(1e-6)), np.float32(0.0))
        w = np.where((s > 1e-6) & (norm > 0), s / norm, np.float32(0.0))
    w *= np.minimum(i * np.float32(1.0 / dark), np.float32(1.0))
    return np.stack([w * den, w * num, i], axis=-1)


@pytest.mark.parametrize("shape", [(120, 160, 3), (1, 7, 3), (9, 3)])
def test_color_features_equal_the_plain_formulas(shape):
    rng = np.random.default_rng(1)
    x = (rng.random(shape) * 300 - 20).clip(0, 255).astype(np.float32)
    x.reshape(-1, 3)[rng.random(x.reshape(-1, 3).shape[0]) < 0.1] = 0  # black pixels
    x.reshape(-1, 3)[::5] = x.reshape(-1, 3)[::5, :1]  # grey pixels
    got = color_features(x, 0.12)
    assert got.shape == x.shape and got.dtype == np.float32
    np.testing.assert_array_equal(got, _color_features_reference(x, 0.12))
    u8 = x.astype(np.uint8)
    np.testing.assert_array_equal(color_features(u8, 0.2), _color_features_reference(u8, 0.2))


def test_gain_field_medians_are_the_usable_samples_medians():
    rng = np.random.default_rng(2)
    for trial in range(40):
        bg = rng.uniform(20, 230, (39, 52, 3)).astype(np.float32)
        gain = rng.uniform(0.6, 1.6, 3).astype(np.float32)
        x = (bg * gain + rng.normal(0, 3, bg.shape)).clip(0, 253).astype(np.float32)
        usable = rng.random((39, 52)) < rng.uniform(0.2, 1.0)
        g, tiles = estimate_gain_field(x, bg, usable, (4, 3), 100, 12, 4.0)
        r = (x / bg)[usable]
        # the exact median of each channel over the usable samples, in float32
        want = np.array([0.5 * (np.sort(r[:, c])[(len(r) - 1) // 2] + np.sort(r[:, c])[len(r) // 2])
                         for c in range(3)], np.float32)
        np.testing.assert_array_equal(g, want)
        assert np.abs(g - gain).max() < 0.05 and tiles.shape == (3, 4, 3)
        t = (x / bg).reshape(3, 13, 4, 13, 3)[1, :, 2, :][usable.reshape(3, 13, 4, 13)[1, :, 2, :]]
        if len(t) >= 12:
            want_t = np.float32(0.5) * (np.sort(t[:, 0])[(len(t) - 1) // 2] + np.sort(t[:, 0])[len(t) // 2])
            assert tiles[1, 2, 0] == want_t


def test_rgbd_direct_conversion_equals_the_table():
    cal = Calibration.from_fov("rgbd", 256, 256, depth_scale=0.001)
    depth = np.arange(65536, dtype=np.uint16).reshape(256, 256)
    color = np.zeros((256, 256, 3), np.uint8)
    stage = RGBDDepth(cal)
    got = stage.process(Frame(0, 0.0, color, depth=depth)).depth_m
    np.testing.assert_array_equal(got, np.take(stage._lut, depth))  # NaN where NaN
    assert np.isnan(got[0, 0]) and got[0, 1] == np.float32(1) * np.float32(0.001)
    ranged = RGBDDepth(cal, RGBDOptions(min_depth_m=0.5, max_depth_m=4.0))
    np.testing.assert_array_equal(ranged.process(Frame(0, 0.0, color, depth=depth)).depth_m,
                                  depth_units_to_m(depth, 0.001, 0.5, 4.0))


def test_area_threshold_matches_opencv():
    from tracker.foreground import _area_threshold

    for f in (2, 3, 4, 5):
        thr = _area_threshold(f)
        for c in range(f * f + 1):
            blk = np.zeros(f * f, np.uint8)
            blk[:c] = 1
            img = np.tile(blk.reshape(f, f), (3, 3))
            out = cv2.resize(img, (3, 3), interpolation=cv2.INTER_AREA)
            assert bool(out[1, 1]) == (c >= thr)
