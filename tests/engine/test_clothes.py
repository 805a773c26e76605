"""Clothing of the skin's colours is removed on the torso only (tracker.clothes): a hand in
front of the shirt or beside the body stays, the shirt goes (synthetic ground truth, then a
real person's Kinect depth)."""

from dataclasses import replace

import numpy as np
import pytest

from tracker.clothes import robust_plane, torso_surface
from tracker.hands import HandFinder, HandFinderOptions
from tracker.histogram import colour_index
from tracker.skin import SkinModel

from ._blobs import SKIN, background, draw_blob

FACE = (142.0, 38.0, 36.0, 44.0)  # x, y, w, h (working pixels): the face drawn at (160, 60)
BEIGE = (105, 138, 196)  # a shirt of the skin's colours (BGR), a shade off the face's
# the torso rule on every chest (by default it runs only where the chest is of the skin's
# colours: torso_skin_chest_only; docs/tracker.md, Hands)
ON = HandFinderOptions(torso_clothes=True, torso_skin_chest_only=False)


def _person(rng, z_head=1.5, z_body=1.58, slant=0.0):
    """A face and a beige torso (inside the torso's column: +-1 face width) whose depth is
    ``z_body`` at its middle and changes by ``slant`` metres a pixel across (a person turned)."""
    img = background(rng)
    fg = np.zeros(img.shape[:2], bool)
    depth = np.full(img.shape[:2], 3.0)
    body = draw_blob(img, (160, 165), (32, 75), BEIGE, rng, fg, depth, z_body)
    xx = np.arange(img.shape[1])[None, :].repeat(img.shape[0], 0)
    depth[body] = z_body + slant * (xx[body] - 160)
    draw_blob(img, (160, 60), (18, 22), SKIN, rng, fg, depth, z_head)
    return img, fg, depth, body


def _learned(img, fg, depth, options, z_head=1.5, frames=5):
    """A finder that has seen the person without hands for a few frames (the clothing is
    learned), and its skin model."""
    skin = SkinModel.from_face(img, FACE)
    lut, index = skin.lut(5), colour_index(img, 5)
    finder = HandFinder(options)
    for _ in range(frames):
        finder.skin_mask(lut, index, fg, FACE, depth=depth, head_depth=z_head)
    return finder, lut


@pytest.mark.parametrize("slant", [0.0, 0.004])
def test_hands_of_the_shirts_colours_before_and_beside_the_torso_are_kept(rng, slant):
    img, fg, depth, body = _person(rng, slant=slant)
    finder, lut = _learned(img, fg, depth, ON)
    old, _ = _learned(img, fg, depth, HandFinderOptions(torso_clothes=False))
    # a hand 12 cm in front of the chest (its surface there: the slanted plane) and one
    # hanging beside the hip at the body's depth, both of the shirt's colours
    zc = 1.58 + slant * (150 - 160)
    front = draw_blob(img, (150, 150), (8, 10), BEIGE, rng, fg, depth, zc - 0.12)
    side = draw_blob(img, (222, 200), (8, 10), BEIGE, rng, fg, depth, 1.58)
    shirt = body & ~front
    index = colour_index(img, 5)
    assert lut[index][shirt].mean() > 0.5  # the shirt passes the face's skin model
    hands = [(150.0, 150.0), (222.0, 200.0)]
    m = finder.skin_mask(lut, index, fg, FACE, depth=depth, head_depth=1.5, hands=hands)
    assert m[shirt].mean() < 0.05  # the torso's surface is no hand, whatever its colour
    assert m[front].mean() > 0.8 and m[side].mean() > 0.8
    # colour alone (the rule before): the hands go with the shirt
    m = old.skin_mask(lut, index, fg, FACE, depth=depth, head_depth=1.5, hands=hands)
    assert m[front].mean() < 0.3 and m[side].mean() < 0.3
    # without depth nothing changes: the colour rule everywhere
    m = HandFinder(ON).skin_mask(lut, index, fg, FACE)
    assert m[side].mean() < 0.3


def test_only_the_clothings_colours_go_when_any_colour_is_off(rng):
    img, fg, depth, body = _person(rng)
    # a patch of the face's own colour on the chest (what the clothing rule leaves of a shirt
    # of the skin's colours), at the torso's depth
    speck = draw_blob(img, (165, 185), (6, 6), SKIN, rng, fg, depth, 1.58)
    finder, lut = _learned(img, fg, depth, replace(ON, torso_any_colour=False))
    index = colour_index(img, 5)
    m = finder.skin_mask(lut, index, fg, FACE, depth=depth, head_depth=1.5)
    assert m[speck].mean() > 0.5
    finder, lut = _learned(img, fg, depth, ON)
    m = finder.skin_mask(lut, index, fg, FACE, depth=depth, head_depth=1.5)
    assert m[speck].mean() < 0.05


def test_robust_plane_ignores_a_hand_in_front_and_widens_its_gap_with_noise(rng):
    ys, xs = np.mgrid[100:200, 120:200]
    xs, ys = xs.ravel(), ys.ravel()
    true = 1.6 + 0.002 * (xs - 160) - 0.001 * (ys - 150)
    hand = (xs - 150) ** 2 + (ys - 140) ** 2 < 15 ** 2  # 9 % of the torso, 10 cm nearer
    for sd, gap_lo, gap_hi in ((0.003, 0.05, 0.05), (0.03, 0.06, 0.09)):
        z = true + rng.normal(0, sd, xs.size)
        z[hand] -= 0.10
        coef, gap = robust_plane(xs, ys, z, 0.05, 2.5)
        fit = coef[0] + coef[1] * xs + coef[2] * ys
        assert np.abs(fit - true)[~hand].max() < max(0.01, sd)
        assert gap_lo <= gap <= gap_hi
    assert robust_plane(xs[:5], ys[:5], true[:5], 0.05, 2.5) is None


def test_torso_surface_column_and_rows():
    depth = np.full((240, 320), 2.0)
    t = torso_surface(depth, None, FACE, 1.0, 100.0, (126.0, 192.0), 0.05, 2.5, 500)
    xs = np.array([160, 160, 110, 210, 160, 160])
    ys = np.array([150, 90, 150, 150, 230, 150])
    z = np.array([2.0, 2.0, 2.0, 2.0, 2.0, 1.9])
    # the middle; above the column's top; left and right of it; below the hips (the legs);
    # 10 cm in front
    assert t.on_torso(xs, ys, z).tolist() == [True, False, False, False, True, False]
    assert t.on_torso(xs, ys, None).tolist() == [True, False, False, False, True, True]
    z[0] = np.nan  # no depth inside the column: the torso (clothing, as without the rule)
    assert t.on_torso(xs, ys, z)[0]


def test_torso_options_are_validated():
    for bad in ({"torso_half_width": 0}, {"torso_gap_m": 0}, {"torso_gap_sd": -1},
                {"torso_points": 5}, {"torso_skin_share": 1.5}):
        with pytest.raises(ValueError):
            HandFinderOptions(**bad)


def _skeltrack(shared_data):
    folder = shared_data / "kinect_depth_upper_body_skeltrack"
    files = sorted(folder.glob("depth-data-*.u16le.raw"))
    assert len(files) == 12
    for f in files:
        mm = np.fromfile(f, "<u2").reshape(480, 640)[::2, ::2]  # working size, 320x240
        z = np.where(mm > 0, mm / 1000.0, np.nan)
        yield f.name, z


def test_a_real_torso_is_its_own_surface_and_a_hand_before_it_is_not(shared_data):
    """Real Kinect depth of a person (arms down, raised, 'hands up'): the torso's planes hold
    most of the chest and belly (a real torso is flat enough for the 5 cm gap), and a hand
    10 cm in front of the chest (pasted into the real depth) is off the surface."""
    f = 525.0 / 2  # Kinect v1 focal length at the working size
    checked = 0
    for name, z in _skeltrack(shared_data):
        # the nearest person (two frames show a second one 0.6 m behind); the body's middle
        # column from the lowest rows (the torso), the head's top above it (hands may be
        # raised higher)
        with np.errstate(invalid="ignore"):
            fg = np.abs(z - np.nanmedian(z)) < 0.4
        low = np.nonzero(fg[-30:])[1]
        cx = float(np.median(low))
        top = int(np.nonzero(fg[:, int(cx) - 3:int(cx) + 4].any(axis=1))[0][0])
        head_z = float(np.nanmedian(np.where(fg, z, np.nan)[top:top + 20,
                                                             int(cx) - 5:int(cx) + 6]))
        w = 0.15 * f / head_z  # a 15 cm face
        face = (cx - w / 2, top + 0.2 * w, w, 1.2 * w)
        x, y, fw, fh = face
        chest0 = y + 2 * fh
        # the chest rows' person pixels inside the column
        r0, r1, c0, c1 = int(chest0), int(chest0 + 1.5 * fh), int(cx - w) + 1, int(cx + w)
        ys, xs = np.nonzero(fg[r0:r1, c0:c1])
        ys, xs = ys + r0, xs + c0
        if xs.size < 200:
            continue  # the chest is out of view
        # a hand (a 9 cm disc) 10 cm in front of the chest's middle, in the depth the
        # surface is fitted to
        hy, hx = int(np.median(ys)), int(np.median(xs))
        r = 0.045 * f / head_z
        hand = (xs - hx) ** 2 + (ys - hy) ** 2 <= r * r
        z2 = z.copy()
        z2[ys[hand], xs[hand]] -= 0.10
        t = torso_surface(z2, fg, face, 1.0, y + fh / 2 + 1.8 * fh * 0.75,
                          (chest0, chest0 + 1.5 * fh), 0.05, 2.5, 1500)
        assert t.planes[0] is not None, name
        assert t.gaps[0] < 0.08, name  # real torso depth: a residual spread of 1-3 cm
        on = t.on_torso(xs, ys, z2[ys, xs])
        assert on[~hand].mean() > 0.8, name
        assert on[hand].mean() < 0.1, name
        checked += 1
    assert checked >= 8


def test_a_hand_resting_on_a_shirt_not_of_the_skins_colours_is_kept(rng):
    """Every colour is removed on the torso's surface only when the torso is mostly of the
    skin's colours: against a blue shirt a hand resting on the belly (at the surface's depth)
    is kept."""
    img = background(rng)
    fg = np.zeros(img.shape[:2], bool)
    depth = np.full(img.shape[:2], 3.0)
    draw_blob(img, (160, 165), (32, 75), (150, 60, 40), rng, fg, depth, 1.58)
    draw_blob(img, (160, 60), (18, 22), SKIN, rng, fg, depth, 1.5)
    finder, lut = _learned(img, fg, depth, ON)
    hand = draw_blob(img, (165, 200), (8, 10), SKIN, rng, fg, depth, 1.57)
    m = finder.skin_mask(lut, colour_index(img, 5), fg, FACE, depth=depth, head_depth=1.5)
    assert m[hand].mean() > 0.8
    # the gate off (any share): the hand on the surface goes
    finder, lut = _learned(img, fg, depth, replace(ON, torso_skin_share=0.0))
    m = finder.skin_mask(lut, colour_index(img, 5), fg, FACE, depth=depth, head_depth=1.5)
    assert m[hand].mean() < 0.2


def test_chest_only_keeps_the_colour_rule_everywhere_when_the_chest_is_not_skin(rng):
    """``torso_skin_chest_only``: the torso rule where the chest is of the skin's colours, and
    on any other chest the clothing's colours go anywhere, as with the rule off (a blue shirt
    with beige patches: a beige patch beside the body goes)."""
    img = background(rng)
    fg = np.zeros(img.shape[:2], bool)
    depth = np.full(img.shape[:2], 3.0)
    draw_blob(img, (160, 165), (32, 75), (150, 60, 40), rng, fg, depth, 1.58)
    for cx in (142, 178):  # the shirt's pattern: beige, less than half the chest
        draw_blob(img, (cx, 155), (11, 14), BEIGE, rng, fg, depth, 1.58)
    draw_blob(img, (160, 60), (18, 22), SKIN, rng, fg, depth, 1.5)
    side = draw_blob(img, (228, 200), (8, 10), BEIGE, rng, fg, depth, 1.58)
    index = colour_index(img, 5)
    only = replace(ON, torso_skin_chest_only=True)
    kept = {}
    assert HandFinderOptions().torso_clothes and HandFinderOptions().torso_skin_chest_only
    off, on_any = (HandFinderOptions(torso_clothes=False),
                   HandFinderOptions(torso_skin_chest_only=False))
    for name, o in (("off", off), ("torso", on_any), ("chest only", only)):
        finder, lut = _learned(img, fg, depth, o)
        assert lut[index][side].mean() > 0.5  # the patch passes the face's skin model
        kept[name] = finder.skin_mask(lut, index, fg, FACE, depth=depth,
                                      head_depth=1.5)[side].mean()
    assert kept["torso"] > 0.8  # off the torso's surface the rule keeps it
    assert kept["off"] < 0.2 and kept["chest only"] < 0.2, kept
    # on a chest of the skin's colours chest-only is the torso rule
    img, fg, depth, body = _person(rng)
    side = draw_blob(img, (222, 200), (8, 10), BEIGE, rng, fg, depth, 1.58)
    index = colour_index(img, 5)
    a, lut = _learned(img, fg, depth, ON)
    b, _ = _learned(img, fg, depth, only)
    ma = a.skin_mask(lut, index, fg, FACE, depth=depth, head_depth=1.5)
    mb = b.skin_mask(lut, index, fg, FACE, depth=depth, head_depth=1.5)
    assert np.array_equal(ma, mb) and ma[side].mean() > 0.8
