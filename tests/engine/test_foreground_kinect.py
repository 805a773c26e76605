"""Foreground stage on the real Kinect v1 recording (tier 2).

../shared/data/rgbd_kinect_person_upper_body_uva_cv2: 100 frames of one person turning round in
front of a wall; colour JPEG, depth PNG in mm, person masks. The masks are exactly
``0 < depth < 1.8 m`` in the *depth* image, which is not registered to colour. So:

- the depth model is checked against the mask as given;
- the colour model is checked against the mask moved into the colour image by a similarity
  transform fitted once to this recording (scale 1.01 about the centre, +3 px right, -2 px up:
  the transform that maximises the colour image's gradient along the mask's outline over every
  third frame; :func:`test_registration_fits_the_colour_edges` checks that it beats identity).

The person is in every frame, so nothing can be learned from empty frames. What is learned from
what: the stage sees the even frames with ``person_hint`` = the mask grown by 15 px (never
learned), so the background is learned and completed from what the turning person uncovers; then
it runs on the odd frames with no hint at all, and those are scored.
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest

from tracker.foreground import Foreground, ForegroundOptions

FOLDER = "rgbd_kinect_person_upper_body_uva_cv2"
W, H = 640, 480
REG = (1.01, 3.0, -2.0)  # scale about the image centre, dx, dy: depth image -> colour image
HINT_GROW = 15


def _affine(s: float, dx: float, dy: float) -> np.ndarray:
    return np.array([[s, 0, dx + (W / 2) * (1 - s)], [0, s, dy + (H / 2) * (1 - s)]], np.float32)


def to_color(img: np.ndarray, reg=REG) -> np.ndarray:
    return cv2.warpAffine(img, _affine(*reg), (W, H), flags=cv2.INTER_NEAREST,
                          borderMode=cv2.BORDER_CONSTANT, borderValue=0)


def iou(a: np.ndarray, b: np.ndarray, border: int = 0) -> float:
    if border:
        a, b = a[border:-border, border:-border], b[border:-border, border:-border]
    return float((a & b).sum()) / max(float((a | b).sum()), 1.0)


#: the registered masks are empty in the strip the warp shifts in: score inside it
BORDER = 8


def grow(m: np.ndarray, r: int) -> np.ndarray:
    k = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * r + 1, 2 * r + 1))
    return cv2.dilate(m.astype(np.uint8), k).astype(bool)


@pytest.fixture(scope="module")
def kinect(shared_data: Path):
    d = shared_data / FOLDER
    frames = []
    for i in range(100):
        stem = d / f"{i:010d}"
        color = cv2.imread(f"{stem}.jpg", cv2.IMREAD_COLOR)
        depth = cv2.imread(f"{stem}_depth.png", cv2.IMREAD_UNCHANGED)
        mask = cv2.imread(f"{stem}_mask.jpg", cv2.IMREAD_GRAYSCALE)
        assert color is not None and depth is not None and mask is not None, stem
        assert color.shape == (H, W, 3) and depth.dtype == np.uint16
        z = depth.astype(np.float32) * 0.001
        z[depth == 0] = np.nan
        frames.append((color, z, mask > 127))
    return frames


def test_masks_are_the_depth_band(kinect):
    # the premise of this file: the masks live in the depth image
    for _, z, m in kinect[::10]:
        with np.errstate(invalid="ignore"):
            assert iou(z < 1.8, m) > 0.999


def test_registration_fits_the_colour_edges(kinect):
    def score(reg):
        tot = 0.0
        for c, _, m in kinect[::9]:
            g = cv2.cvtColor(c, cv2.COLOR_BGR2GRAY).astype(np.float32)
            mag = cv2.GaussianBlur(np.hypot(cv2.Sobel(g, cv2.CV_32F, 1, 0),
                                            cv2.Sobel(g, cv2.CV_32F, 0, 1)), (0, 0), 1.5)
            e = cv2.morphologyEx(to_color(m.astype(np.uint8), reg), cv2.MORPH_GRADIENT,
                                 np.ones((3, 3), np.uint8)) > 0
            e[:8] = e[-8:] = False
            e[:, :8] = e[:, -8:] = False
            tot += float(mag[e].mean())
        return tot

    best = score(REG)
    assert best > 1.05 * score((1.0, 0.0, 0.0))
    for other in ((1.01, 7.0, -2.0), (1.01, -1.0, -2.0), (1.01, 3.0, 2.0), (1.04, 3.0, -2.0)):
        assert best > score(other)


def _learn_then_score(kinect, options: ForegroundOptions, *, color_frame: bool,
                      use_depth: bool, register_depth: bool = False):
    fg = Foreground(options, W, H)

    def inputs(c, z, m):
        if register_depth:
            z = to_color(np.nan_to_num(z, nan=0.0))
            z[z == 0] = np.nan
        truth = to_color(m.astype(np.uint8)).astype(bool) if color_frame else m
        return c, (z if use_depth else None), truth

    for c, z, m in kinect[0::2]:
        c, z, truth = inputs(c, z, m)
        fg.process(c, z, grow(truth, HINT_GROW))
    scores = []
    for c, z, m in kinect[1::2]:
        c, z, truth = inputs(c, z, m)
        r = fg.process(c, z, None)
        scores.append((r, truth))
    return fg, scores


def test_depth_model_against_the_mask(kinect):
    fg, scores = _learn_then_score(kinect, ForegroundOptions(use_color=False),
                                   color_frame=False, use_depth=True)
    ious = [iou(r.mask, t) for r, t in scores]
    raw = [iou(r.depth_mask, t) for r, t in scores]
    print(f"kinect depth model: mask IoU mean {np.mean(ious):.3f} min {np.min(ious):.3f}; "
          f"raw depth vote mean {np.mean(raw):.3f}")
    assert np.mean(ious) >= 0.95 and np.min(ious) >= 0.9


def test_color_model_against_the_registered_mask(kinect):
    fg, scores = _learn_then_score(kinect, ForegroundOptions(use_depth=False),
                                   color_frame=True, use_depth=False)
    # behind the turning person lies a strip no frame ever showed: there the colour-only rule
    # (no hint: "last known as the person") decides, so also score where a model exists
    known = fg.known_mask()
    ious = [iou(r.color_mask, t, BORDER) for r, t in scores]
    ious_known = [iou(r.color_mask & known, t & known, BORDER) for r, t in scores]
    print(f"kinect colour model: IoU mean {np.mean(ious):.3f} min {np.min(ious):.3f}; "
          f"where modelled ({known.mean():.0%} of the image) mean {np.mean(ious_known):.3f} "
          f"min {np.min(ious_known):.3f}")
    assert known.mean() > 0.8
    assert np.mean(ious) >= 0.85 and np.min(ious) >= 0.7
    assert np.mean(ious_known) >= 0.82 and np.min(ious_known) >= 0.65


def test_rgbd_with_depth_registered_by_the_fitted_transform(kinect):
    fg, scores = _learn_then_score(kinect, ForegroundOptions(), color_frame=True, use_depth=True,
                                   register_depth=True)
    ious = [iou(r.mask, t, BORDER) for r, t in scores]
    print(f"kinect rgbd (registered) mask IoU mean {np.mean(ious):.3f} min {np.min(ious):.3f}")
    assert np.mean(ious) >= 0.93 and np.min(ious) >= 0.88


def test_depth_model_with_a_coarse_box_hint_every_frame(kinect):
    # the realistic start: the person is there from frame 0 and the tracker can only say
    # "somewhere in this box" (the mask's bounding box grown by 25 px, down to the bottom)
    fg = Foreground(ForegroundOptions(use_color=False), W, H)
    ious = []
    for i, (c, z, m) in enumerate(kinect):
        ys, xs = np.nonzero(m)
        box = np.zeros((H, W), bool)
        box[max(ys.min() - 25, 0):, max(xs.min() - 25, 0):xs.max() + 26] = True
        r = fg.process(c, z, box)
        if i >= 10:
            ious.append(iou(r.mask, m))
    print(f"kinect depth model, box hint: IoU mean {np.mean(ious):.3f} min {np.min(ious):.3f}")
    assert np.mean(ious) >= 0.93 and np.min(ious) >= 0.88


def test_rgbd_with_a_coarse_box_hint_every_frame(kinect):
    # both models, depth warped into the colour image, the person there from frame 0 and only a
    # box for a hint (the registered mask's bounding box grown by 25 px, down to the bottom)
    fg = Foreground(ForegroundOptions(), W, H)
    ious = []
    for i, (c, z, m) in enumerate(kinect):
        zc = to_color(np.nan_to_num(z, nan=0.0))
        zc[zc == 0] = np.nan
        truth = to_color(m.astype(np.uint8)).astype(bool)
        ys, xs = np.nonzero(truth)
        box = np.zeros((H, W), bool)
        box[max(ys.min() - 25, 0):, max(xs.min() - 25, 0):xs.max() + 26] = True
        r = fg.process(c, zc, box)
        if i >= 10:
            ious.append(iou(r.mask, truth, BORDER))
    print(f"kinect rgbd (registered), box hint: IoU mean {np.mean(ious):.3f} "
          f"min {np.min(ious):.3f}")
    assert np.mean(ious) >= 0.92 and np.min(ious) >= 0.85
