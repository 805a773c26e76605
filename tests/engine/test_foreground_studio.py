"""Foreground stage on the synthetic studio (tracker.synth), at 320x240 to stay quick.

The studio gives joints, not a person mask, so the reference mask is derived from its depth: the
scenarios start with 30 empty frames, whose median depth is the room; afterwards the person is
every measured pixel nearer than the room by 10 cm, after a 3x3 opening that removes the depth
sensor's isolated outliers. Pixels without a measurement are left out of the score (the
reference cannot say what they are).
"""

from __future__ import annotations

import warnings

import cv2
import numpy as np
import pytest

from tracker.foreground import Foreground, ForegroundOptions
from tracker.synth import SyntheticSource

W, H = 320, 240
EMPTY = 30
OPEN3 = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (3, 3))


def _frames(scenario: str, n: int, present: bool = False):
    src = SyntheticSource(scenario, kind="rgbd", frames=n, seed=0, width=W, height=H,
                          present=present)
    out = []
    for i in range(n):
        f = src.render(i)
        z = f.depth.astype(np.float32) * np.float32(src.calibration.depth_scale)
        z[f.depth == 0] = np.nan
        out.append((f.color, z, src.ground_truth(i)))
    return out


def _room(frames) -> np.ndarray:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # all-NaN pixels stay NaN
        return np.nanmedian(np.stack([z for _, z, _ in frames[:EMPTY]]), axis=0)


def _scores(frames, room, options: ForegroundOptions, depth: bool):
    fg = Foreground(options, W, H)
    ious = []
    for i, (c, z, gt) in enumerate(frames):
        r = fg.process(c, z if depth else None)
        with np.errstate(invalid="ignore"):
            ref = np.isfinite(z) & (z < room - 0.1)
        ref = cv2.morphologyEx(ref.view(np.uint8), cv2.MORPH_OPEN, OPEN3).view(bool)
        if i >= EMPTY and gt.person and ref.sum() > 0.03 * ref.size:
            valid = np.isfinite(z)
            a = r.mask & valid
            ious.append(float((a & ref).sum()) / max(float((a | ref).sum()), 1.0))
    return ious


@pytest.fixture(scope="module")
def calm():
    fr = _frames("calm", 90)
    return fr, _room(fr)


@pytest.fixture(scope="module")
def lights():
    fr = _frames("lights", 170)
    return fr, _room(fr)


def test_studio_calm_rgbd_and_mono(calm):
    frames, room = calm
    rgbd = _scores(frames, room, ForegroundOptions(), depth=True)
    mono = _scores(frames, room, ForegroundOptions(), depth=False)
    print(f"studio calm: rgbd IoU mean {np.mean(rgbd):.3f} min {np.min(rgbd):.3f} "
          f"(n={len(rgbd)}); mono mean {np.mean(mono):.3f} min {np.min(mono):.3f}")
    assert len(rgbd) >= 30
    assert np.mean(rgbd) >= 0.93 and np.median(rgbd) >= 0.94
    assert np.mean(mono) >= 0.85


@pytest.mark.slow
def test_studio_lights_do_not_flood_the_mask(lights):
    # a light goes off at 40% (exposure and white balance recover in part), a cool light comes
    # on from one side at 72%
    frames, room = lights
    rgbd = _scores(frames, room, ForegroundOptions(), depth=True)
    mono = _scores(frames, room, ForegroundOptions(), depth=False)
    plain = _scores(frames, room, ForegroundOptions(normalize_illumination=False), depth=False)
    print(f"studio lights: rgbd IoU mean {np.mean(rgbd):.3f} min {np.min(rgbd):.3f}; mono "
          f"mean {np.mean(mono):.3f} min {np.min(mono):.3f}; mono without the gain field "
          f"mean {np.mean(plain):.3f} min {np.min(plain):.3f}")
    assert np.mean(rgbd) >= 0.93 and np.min(rgbd) >= 0.85
    # colour only, this person's dark trousers on the dark carpet are lost with or without a
    # light change; what matters is that the change does not flood the mask
    assert np.mean(mono) >= 0.75 and np.min(mono) >= 0.6
    assert np.mean(plain) < np.mean(mono) - 0.3


def test_studio_person_present_from_the_start():
    # no empty frame: the hint is a box around the ground-truth joints (what a face + hands
    # tracker can give), grown by a head width and extended to the bottom of the image
    frames = _frames("calm", 60, present=True)
    fg = Foreground(ForegroundOptions(), W, H)
    for c, z, gt in frames:
        uv = np.array([j.uv for j in gt.joints.values()])
        head = gt.joints["head"].box
        m = int(head[2]) if head else 20
        box = np.zeros((H, W), bool)
        x0, y0 = np.floor(uv.min(axis=0)).astype(int) - m
        x1 = int(np.ceil(uv[:, 0].max())) + m
        box[max(y0 - m, 0):, max(x0, 0):x1 + 1] = True
        r = fg.process(c, z, box)
    # the joints are inside the mask, and the mask stays inside the hint box
    inside = [bool(r.mask[int(round(j.uv[1])), int(round(j.uv[0]))])
              for name, j in gt.joints.items() if name in ("head", "torso", "left_shoulder",
                                                           "right_shoulder")]
    assert all(inside), inside
    assert r.mask.sum() > 0.03 * r.mask.size
    assert (r.mask & ~box).sum() < 0.02 * r.mask.sum()
