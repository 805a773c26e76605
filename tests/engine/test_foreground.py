"""Foreground stage on synthetic scenes with a known person mask (tier 1)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np
import pytest

from tracker.errors import ConfigError, InputError
from tracker.foreground import (Foreground, ForegroundOptions, color_deviation, color_features,
                                depth_decision, estimate_gain_field, push_pull_fill)

W, H = 640, 480


def iou(a: np.ndarray, b: np.ndarray) -> float:
    return float((a & b).sum()) / max(float((a | b).sum()), 1.0)


@dataclass
class Scene:
    """A textured static room with depth and a moving 'person' nearer than it.

    Sensor noise comes from a bank of ``NOISE_BANK`` pre-drawn fields (cycled), to keep the
    tests fast; the person is drawn with OpenCV primitives.
    """

    rng: np.random.Generator
    holes: bool = False  # Kinect-like holes: a window, speckles, a shadow band beside the person
    person_depth: float = 1.3
    NOISE_BANK = 7

    def __post_init__(self) -> None:
        r = self.rng
        coarse = r.integers(30, 230, (12, 16, 3)).astype(np.uint8)
        bg = cv2.resize(coarse, (W, H), interpolation=cv2.INTER_CUBIC).astype(np.float32)
        fine = r.normal(0.0, 12.0, (H, W, 1)).astype(np.float32)
        bg = bg + cv2.GaussianBlur(fine, (0, 0), 1.5)[..., None]
        # a dark region, a grey (unsaturated) region and a saturated white lamp
        bg[300:400, 40:160] = (25, 22, 20)
        bg[60:160, 460:600] = (128, 128, 128)
        bg[20:60, 280:360] = 255
        self.bg = np.clip(bg, 0, 255).astype(np.float32)
        u = np.arange(W, dtype=np.float32)
        self.zbg = np.repeat((2.4 + 0.6 * u / W)[None, :], H, axis=0)  # tilted wall
        self.zbg[250:480, 420:560] = 1.9  # a cabinet
        self.window = np.zeros((H, W), bool)
        if self.holes:
            self.window[40:140, 40:200] = True  # glass: never measured
        self.yy = np.arange(H, dtype=np.float32)[:, None] * np.ones((1, W), np.float32)
        k = self.NOISE_BANK
        self.cnoise = [r.standard_normal((H, W, 3), dtype=np.float32) * 2.5 for _ in range(k)]
        self.znoise = [r.standard_normal((H, W), dtype=np.float32) for _ in range(k)]
        self.speckle = [r.random((H, W), dtype=np.float32) < 0.02 for _ in range(k)]

    def person(self, i: int, present: bool = True, cx0: float = 320.0,
               amplitude: float = 200.0, period: float = 60.0) -> np.ndarray:
        m = np.zeros((H, W), np.uint8)
        if not present:
            return m.astype(bool)
        cx = int(round(cx0 + amplitude * math.sin(2 * math.pi * i / period)))
        cv2.ellipse(m, (cx, 400), (95, 150), 0, 0, 360, 1, -1)  # torso
        cv2.ellipse(m, (cx, 190), (45, 58), 0, 0, 360, 1, -1)  # head
        hy = int(round(300 - 40 * math.sin(i / 7)))
        cv2.ellipse(m, (cx + 150, hy), (22, 26), 0, 0, 360, 1, -1)  # hand
        cv2.rectangle(m, (cx + 1, 317), (cx + 139, 343), 1, -1)  # arm
        return m.astype(bool)

    def frame(self, i: int, mask: np.ndarray, gain=(1.0, 1.0, 1.0)):
        k = i % self.NOISE_BANK
        img = self.bg.copy()
        cols = np.nonzero(mask.any(axis=0))[0]
        cx = cols.min() + 95.0 if cols.size else 0.0  # the torso ellipse's centre
        img[mask] = (150, 60, 40)  # bluish shirt
        skin = np.zeros((H, W), bool)
        skin[:250] = True
        skin[:, int(cx) + 100:] = True
        img[mask & skin] = (110, 140, 200)
        img *= np.asarray(gain, np.float32)
        img += self.cnoise[k]
        img = np.clip(img, 0, 255).astype(np.uint8)
        z = self.zbg.copy()
        z[mask] = self.person_depth + 0.05 * np.sin(self.yy[mask] / 40.0)
        z += self.znoise[k] * 0.0015 * z * z
        if self.holes:
            z[self.window] = np.nan
            z[self.speckle[k]] = np.nan
            if mask.any():
                # the depth camera's shadow: a band left of the person's silhouette
                left = cv2.dilate(mask.astype(np.uint8), np.ones((1, 15), np.uint8),
                                  anchor=(14, 0)).astype(bool) & ~mask
                z[left] = np.nan
                z[mask & (self.yy < 150)] = np.nan  # hair
        return img, z


def run(fg: Foreground, scene: Scene, frames: range, present_from: int, depth: bool = True,
        hint_margin: int | None = None, gain_at: int | None = None, gain=(1, 1, 1),
        present_until: int | None = None, **person_kw):
    ious = {}
    last = None
    for i in frames:
        present = i >= present_from and (present_until is None or i < present_until)
        m = scene.person(i, present, **person_kw)
        g = gain if gain_at is not None and i >= gain_at else (1.0, 1.0, 1.0)
        img, z = scene.frame(i, m, g)
        hint = None
        if hint_margin is not None and m.any():
            hint = cv2.dilate(m.astype(np.uint8), np.ones((hint_margin, hint_margin), np.uint8)
                              ).astype(bool)
        last = fg.process(img, z if depth else None, hint)
        ious[i] = (iou(last.mask, m) if m.any() else float(last.mask.mean()), last)
    return ious


# ------------------------------------------------------------------------------ pure pieces
def test_options_are_validated():
    with pytest.raises(ConfigError):
        ForegroundOptions(learn_frames=0)
    with pytest.raises(ConfigError):
        ForegroundOptions(use_depth=False, use_color=False)
    with pytest.raises(ConfigError):
        ForegroundOptions(strong_depth_margin_m=0.01, depth_margin_m=0.05)


def test_color_features_hue_is_circular_and_fades_with_saturation_and_darkness():
    # two reds on either side of hue 0 are close; grey of any "hue" has no chroma
    px = np.array([[[20, 0, 200], [0, 20, 200], [128, 128, 128], [130, 128, 126],
                    [2, 2, 8], [60, 60, 240]]], np.uint8)
    f = color_features(px, dark_intensity=0.12)[0]
    from tracker.color import bgr_to_hsi
    hue = bgr_to_hsi(px)[0, :2, 0]
    assert abs(float(hue[0] - hue[1])) > 0.9  # in raw hue they sit at opposite ends
    assert np.hypot(*(f[0, :2] - f[1, :2])) < 0.2  # 2 sin(5 deg) apart on the chroma plane
    assert np.hypot(*f[2, :2]) < 1e-6
    assert np.hypot(*f[3, :2]) < 0.02
    # a nearly black pixel with a "pure" hue is shrunk towards grey
    assert np.hypot(*f[4, :2]) < 0.2 * np.hypot(*f[5, :2]) + 0.05


def test_color_deviation_uses_sigma_floors():
    o = ForegroundOptions()
    mean = np.zeros((1, 3, 3), np.float32)
    var = np.zeros((1, 3, 3), np.float32)  # a zero variance must not make everything foreground
    feat = np.array([[[0.5 * o.min_sigma_chroma, 0, 0], [0, 0, 5 * o.min_sigma_intensity],
                      [4 * o.min_sigma_chroma, 0, 0]]], np.float32)
    assert color_deviation(feat, mean, var, o).tolist() == [[False, True, True]]


def test_depth_rules():
    o = ForegroundOptions(hole_radius=1, depth_margin_m=0.05, depth_margin_rel=0.0,
                          strong_depth_margin_m=0.5, max_person_distance_m=2.0)
    nan = np.nan
    z = np.array([[1.0, nan, 2.96, 5.0, nan, 1.5, 2.97, 2.97, nan]], np.float32)
    bg = np.array([[3.0, 3.0, 3.0, 3.0, 3.0, nan, 3.0, 3.0, 3.0]], np.float32)
    measured, holes, strong = depth_decision(z, bg, o)
    # 0: nearer by 2 m; 1: hole next to 0 (a candidate); 2: within the margin; 3: farther;
    # 4: hole next to 5 (a candidate); 5: no background, inside the distance band;
    # 6, 7: within the margin; 8: hole far from any foreground
    assert measured.tolist() == [[True, False, False, False, False, True, False, False, False]]
    assert holes.tolist() == [[False, True, False, False, True, False, False, False, False]]
    assert strong.tolist() == [[True, False, False, False, False, True, False, False, False]]


def test_gains_are_robust_to_a_foreground_blob_and_follow_a_side_light():
    rng = np.random.default_rng(1)
    bg = rng.uniform(30, 200, (60, 80, 3)).astype(np.float32)
    x = bg * np.array([0.6, 0.8, 1.3], np.float32)
    x[10:40, 10:40] = 250  # 19% of the image is a bright person
    usable = np.ones((60, 80), bool)
    g, tiles = estimate_gain_field(x, bg, usable, (1, 1), 50, 10, 4.0)
    assert np.allclose(g, [0.6, 0.8, 1.3], atol=0.02)
    # a light from the left: gain 1.5 at the left edge falling to 0.5 at the right
    ramp = np.linspace(1.5, 0.5, 80, dtype=np.float32)[None, :, None]
    g, tiles = estimate_gain_field(bg * ramp, bg, usable, (4, 3), 50, 10, 4.0)
    assert tiles.shape == (3, 4, 3)
    expect = np.linspace(1.5, 0.5, 80)[10::20]  # the tile centres
    assert np.allclose(tiles[1, :, 1], expect, atol=0.03)
    # too few usable samples: unit gains
    g, tiles = estimate_gain_field(x, bg, np.zeros((60, 80), bool), (4, 3), 50, 10, 4.0)
    assert (g == 1).all() and (tiles == 1).all()


def test_push_pull_fill_interpolates_a_wall():
    u = np.arange(64, dtype=np.float32)
    wall = np.repeat((2.0 + u / 64)[None], 48, axis=0)
    known = np.ones(wall.shape, bool)
    known[10:40, 20:40] = False
    filled = push_pull_fill(np.where(known, wall, np.nan), known)
    assert np.isfinite(filled).all()
    assert np.abs(filled - wall).max() < 0.15
    assert np.isnan(push_pull_fill(wall, np.zeros(wall.shape, bool))).all()


def test_bad_input_is_refused_with_a_message():
    fg = Foreground(ForegroundOptions(), W, H)
    with pytest.raises(InputError, match="640x480"):
        fg.process(np.zeros((240, 320, 3), np.uint8), None)
    with pytest.raises(InputError, match="depth"):
        fg.process(np.zeros((H, W, 3), np.uint8), np.zeros((10, 10), np.float32))
    with pytest.raises(InputError, match="person_hint"):
        fg.process(np.zeros((H, W, 3), np.uint8), None, np.zeros((10, 10), bool))
    # a hint at the processing size is accepted as it is
    pw, ph = fg.processing_size
    fg.process(np.full((H, W, 3), 90, np.uint8), None, np.zeros((ph, pw), bool))


def test_result_is_read_only_and_full_size():
    fg = Foreground(ForegroundOptions(learn_frames=2), W, H)
    for _ in range(3):
        r = fg.process(np.full((H, W, 3), 90, np.uint8), np.full((H, W), 2.0, np.float32))
    assert r.mask.shape == (H, W) and r.mask.dtype == bool
    assert r.color_mask.shape == (H, W) and r.depth_mask.shape == (H, W)
    assert not r.mask.flags.writeable
    assert r.ready and r.learned_fraction == 1.0
    assert not r.mask.any()
    assert r.mask_at(320, 240).shape == (240, 320) and not r.mask_at(320, 240).flags.writeable
    # black and saturated frames (with all-NaN depth, or none) give no foreground and do not
    # disturb the model
    for level, depth in ((0, np.full((H, W), np.nan, np.float32)), (255, None)):
        r = fg.process(np.full((H, W, 3), level, np.uint8), depth)
        assert not r.mask.any() and not r.color_mask.any()
    r = fg.process(np.full((H, W, 3), 90, np.uint8), np.full((H, W), 2.0, np.float32))
    assert not r.mask.any()


# ------------------------------------------------------------------------------- scenes
def test_rgbd_empty_start_segments_the_moving_person():
    scene = Scene(np.random.default_rng(2))
    fg = Foreground(ForegroundOptions(), W, H)
    res = run(fg, scene, range(0, 90), present_from=30)
    assert not res[29][1].mask.any() and res[29][1].ready
    vals = [res[i][0] for i in range(35, 90)]
    assert min(vals) >= 0.9, (min(vals), np.mean(vals))


def test_rgbd_depth_holes_follow_the_documented_rules():
    scene = Scene(np.random.default_rng(3), holes=True)
    fg = Foreground(ForegroundOptions(), W, H)
    res = run(fg, scene, range(0, 80), present_from=30)
    vals = [res[i][0] for i in range(35, 80)]
    assert min(vals) >= 0.9, (min(vals), np.mean(vals))
    r = res[79][1]
    assert not r.mask[scene.window].any()  # a never-measured window is not the person


SIDE_LIGHT = np.linspace(1.35, 0.7, W, dtype=np.float32)[None, :, None] * np.array(
    [0.9, 1.0, 1.1], np.float32)


@pytest.mark.parametrize("depth,gain", [(True, (0.65, 0.8, 1.05)), (False, (0.65, 0.8, 1.05)),
                                        (False, SIDE_LIGHT)],
                         ids=["rgbd-global", "mono-global", "mono-side-light"])
def test_lighting_change_does_not_flood_the_mask(depth, gain):
    # a sudden change of exposure and white balance (or a light from one side) at frame 50
    scene = Scene(np.random.default_rng(4))
    fg = Foreground(ForegroundOptions(), W, H)
    res = run(fg, scene, range(0, 75), present_from=30, depth=depth, gain_at=50, gain=gain)
    vals = [res[i][0] for i in range(50, 75)]
    assert min(vals) >= 0.85, (min(vals), np.mean(vals))
    assert res[50][1].color_mask.mean() < 0.3
    if not depth:  # the same check without the gain field floods the colour-only mask
        plain = Foreground(ForegroundOptions(normalize_illumination=False), W, H)
        res = run(plain, scene, range(0, 52), present_from=30, depth=depth, gain_at=50,
                  gain=gain)
        assert res[51][0] < 0.6


def test_mono_color_only():
    scene = Scene(np.random.default_rng(5))
    fg = Foreground(ForegroundOptions(), W, H)
    res = run(fg, scene, range(0, 80), present_from=30, depth=False)
    r = res[79][1]
    assert r.depth_mask is None
    vals = [res[i][0] for i in range(35, 80)]
    assert min(vals) >= 0.9, (min(vals), np.mean(vals))


@pytest.mark.parametrize("depth", [True, False])
def test_person_present_from_frame_zero_with_a_hint(depth):
    scene = Scene(np.random.default_rng(6))
    fg = Foreground(ForegroundOptions(), W, H)
    res = run(fg, scene, range(0, 96), present_from=0, depth=depth, hint_margin=25)
    # the hint is the person's region grown by ~12 px; early frames already give a mask
    assert res[5][0] >= 0.7
    late = [res[i][0] for i in range(76, 96)]
    assert min(late) >= 0.9, (min(late), np.mean(late))
    # the region behind the person got completed as the person moved
    assert res[95][1].learned_fraction > 0.97


@pytest.mark.parametrize("depth", [True, False])
def test_person_present_from_frame_zero_with_a_coarse_box_hint(depth):
    # what a tracker can give: a box around head and hands, grown by 20 px, every frame
    scene = Scene(np.random.default_rng(7))
    fg = Foreground(ForegroundOptions(), W, H)
    res = {}
    for i in range(72):
        m = scene.person(i, period=40)
        img, z = scene.frame(i, m)
        ys, xs = np.nonzero(m)
        box = np.zeros((H, W), bool)
        box[max(ys.min() - 20, 0):ys.max() + 21, max(xs.min() - 20, 0):xs.max() + 21] = True
        r = fg.process(img, z if depth else None, box)
        res[i] = iou(r.mask, m)
    late = [res[i] for i in range(56, 72)]
    assert min(late) >= 0.9, (min(late), np.mean(late))


def test_relearn_forgets_the_background():
    scene = Scene(np.random.default_rng(8))
    fg = Foreground(ForegroundOptions(learn_frames=10), W, H)
    run(fg, scene, range(0, 10), present_from=100)
    # the room is rearranged (a new wall texture): everything differs in colour and depth
    scene.bg = np.ascontiguousarray(scene.bg[::-1, ::-1])
    scene.zbg = scene.zbg - 0.5
    r = run(fg, scene, range(10, 12), present_from=100)[11][1]
    assert r.mask.mean() > 0.5
    fg.relearn()
    assert not fg.ready
    r = run(fg, scene, range(12, 23), present_from=100)[22][1]
    assert r.ready and r.mask.mean() < 0.01


def test_missing_depth_frames_fall_back_to_colour():
    scene = Scene(np.random.default_rng(9))
    fg = Foreground(ForegroundOptions(), W, H)
    run(fg, scene, range(0, 40), present_from=30)
    blank = np.full((H, W), np.nan, np.float32)
    for i in range(40, 56):  # depth drops out (missing, then all NaN), then comes back
        m = scene.person(i)
        img, z = scene.frame(i, m)
        r = fg.process(img, None if i < 45 else blank if i < 50 else z)
        assert iou(r.mask, m) >= 0.85, i
        assert (r.depth_mask is None) == (i < 50)


def test_person_present_from_frame_zero_without_any_hint_rgbd():
    # nobody says where the person is, and they sit still while the background is learned, so
    # they are learned into it; as they move they are recovered: nothing stands behind the
    # background, so a pixel measured farther than it for recede_frames frames takes the new
    # depth at once (slow adaptation alone needs ~50 frames)
    def replay(options):
        scene = Scene(np.random.default_rng(10))
        fg = Foreground(options, W, H)
        out = []
        for i in range(90):
            m = scene.person(max(i - 30, 0))
            img, z = scene.frame(i, m)
            out.append(iou(fg.process(img, z).mask, m))
            if i == 40:  # ten frames after the person started to move
                start = scene.person(0)
                left = cv2.resize(start.view(np.uint8), (fg.pw, fg.ph),
                                  interpolation=cv2.INTER_AREA) > 0
                vacated = ~cv2.resize(m.view(np.uint8), (fg.pw, fg.ph),
                                      interpolation=cv2.INTER_AREA).astype(bool) & left
                wall = cv2.resize(scene.zbg, (fg.pw, fg.ph), interpolation=cv2.INTER_NEAREST)
                err = np.abs(fg.background()[1] - wall)[vacated]
        return out, err

    res, err = replay(ForegroundOptions())
    assert min(res[70:]) >= 0.9, (min(res[70:]), np.mean(res[70:]))
    assert np.nanmedian(err) < 0.05
    res, err = replay(ForegroundOptions(recede_frames=0))
    assert np.nanmedian(err) > 0.5


def test_completion_waits_for_a_still_background():
    # a region hinted during learning has no model; outside the hint later, it is completed
    # only from samples that agree with each other (a limb passing by restarts the count)
    w, h = 160, 120
    fg = Foreground(ForegroundOptions(learn_frames=2, complete_samples=4), w, h)
    grey = np.full((h, w, 3), 120, np.uint8)
    hint = np.zeros((h, w), bool)
    hint[40:80, 60:100] = True
    elsewhere = np.zeros((h, w), bool)
    elsewhere[:5, :5] = True
    for _ in range(2):
        fg.process(grey, None, hint)
    assert not fg.known_mask()[60, 80]
    for i in range(10):  # the region flickers between two colours: it stays foreground
        img = grey.copy()
        img[40:80, 60:100] = (40, 160, 200) if i % 2 else (200, 60, 30)
        r = fg.process(img, None, elsewhere)
        if i:
            assert r.mask[60, 80], i
    for i in range(8):  # then it holds still: learned as background
        r = fg.process(grey, None, elsewhere)
    assert not r.mask[40:80, 60:100].any()
