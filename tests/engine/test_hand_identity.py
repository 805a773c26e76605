"""Hand identity and (re)acquisition: which skin is a hand, and which hand it is.

Synthetic masks with known hands (no renderer): a hand with skin-coloured specks below it
(the studio's stereo `calm`: speckles between the legs at the walk-in), ..."""

from dataclasses import replace

import numpy as np
import pytest

from tracker.hands import HandFinder, HandFinderOptions, region_candidates
from tracker.skin import reducing_kmeans

SHOULDERS = {"left": (200.0, 95.0), "right": (120.0, 95.0)}


def _disc(m, c, r):
    yy, xx = np.mgrid[0:m.shape[0], 0:m.shape[1]]
    m |= (xx - c[0]) ** 2 + (yy - c[1]) ** 2 <= r * r


def _hand_and_specks(rng, hand=(150, 130), n_specks=25):
    m = np.zeros((240, 320), bool)
    _disc(m, hand, 9)
    # single-pixel specks scattered over the legs, far below the hand: each region is far
    # too small to be a hand, together they outnumber no hand but stretch the one cluster
    ys = rng.integers(190, 238, n_specks)
    xs = rng.integers(130, 175, n_specks)
    m[ys, xs] = True
    return m


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_candidate_is_the_hand_not_the_specks_its_cluster_took_along(seed):
    rng = np.random.default_rng(seed)
    m = _hand_and_specks(rng)
    f = HandFinder()
    cands = f.process(m, 9.0, SHOULDERS, np.random.default_rng(seed))
    assert len(cands) == 1
    c = cands[0].centre
    assert np.hypot(c[0] - 150, c[1] - 130) < 3
    assert cands[0].cluster.size == int(np.count_nonzero(m[100:160, 120:180]))
    # the old rule (the tip of the K = 1 cluster, specks included) put it among the specks
    old = HandFinder(HandFinderOptions(region_candidates=False))
    oc = old.process(m, 9.0, SHOULDERS, np.random.default_rng(seed))
    assert len(oc) == 1 and np.hypot(oc[0].centre[0] - 150, oc[0].centre[1] - 130) > 20


def test_region_candidates_one_per_region_and_no_specks():
    import cv2

    m = np.zeros((240, 320), bool)
    _disc(m, (80, 150), 9)
    _disc(m, (240, 150), 9)
    m[200, 100] = m[210, 220] = True  # specks
    _, lab = cv2.connectedComponents(m.view(np.uint8), connectivity=8)
    ys, xs = np.nonzero(m)
    pts = np.stack([xs, ys], axis=1).astype(float)
    cl = reducing_kmeans(pts, 1, np.random.default_rng(0))  # one cluster over everything
    got = region_candidates(cl, lab, 20, 2, lambda p, c: c)
    assert len(got) == 1  # a cluster stands for one region: the largest it covers
    cl3 = reducing_kmeans(pts, 3, np.random.default_rng(0), regions=lab[ys, xs])
    got = region_candidates(cl3 + cl3, lab, 20, 2, lambda p, c: c)  # a region taken once
    cs = sorted(g.centre for g in got)
    assert len(cs) == 2
    assert np.allclose(cs[0], (80, 150), atol=0.5) and np.allclose(cs[1], (240, 150), atol=0.5)
    # a region under min_size pixels is no hand
    assert region_candidates(cl3, lab, 10_000, 2, lambda p, c: c) == []


def test_region_candidates_option_is_validated_frozen():
    o = HandFinderOptions()
    assert o.region_candidates is True
    with pytest.raises(Exception):
        o.region_candidates = False  # frozen
    assert replace(o, region_candidates=False).region_candidates is False


# ---------------------------------------------------------------- two arms in one region
MID = 160.0  # the face's centre column
HALF = 9.0  # hand box half-side: a hand length (tip_length boxes) is 21.6 px
# the person's left shoulder is on the image's right; 24 px = 1.2 face widths of 20 px
LEFT_SH, RIGHT_SH = (184, 95), (136, 95)


def _arm(m, shoulder, elbow, hand, width=9):
    import cv2

    u = np.zeros(m.shape, np.uint8)
    cv2.line(u, shoulder, elbow, 1, width)
    cv2.line(u, elbow, hand, 1, width)
    m |= u > 0
    _disc(m, hand, 9)


def _crossed(crossed=True):
    """Two bare arms (upper arms 2 hand lengths, elbow to hand centre 2.6); with ``crossed``
    the forearms cross in front of the belly (the left hand on the image's left), else both
    hang on their own side."""
    m = np.zeros((240, 320), bool)
    if crossed:
        _arm(m, LEFT_SH, (192, 140), (135, 165))
        _arm(m, RIGHT_SH, (128, 140), (185, 165))
        return m, (135, 165), (185, 165)
    _arm(m, LEFT_SH, (192, 138), (196, 194))
    _arm(m, RIGHT_SH, (128, 138), (124, 194))
    return m, (196, 194), (124, 194)


def test_arm_ends_finds_both_hands_of_crossed_bare_arms():
    from tracker.hands import arm_ends

    m, lh, rh = _crossed()
    ys, xs = np.nonzero(m)
    pts = np.stack([xs, ys], axis=1)
    sh = {"left": LEFT_SH, "right": RIGHT_SH}
    ends = arm_ends(pts, 1.2 * 2 * HALF, sh)
    assert len(ends) == 2
    for h in (lh, rh):
        assert min(np.hypot(e[0] - h[0], e[1] - h[1]) for e in ends) < HALF
    assert len(arm_ends(pts, 1.2 * 2 * HALF, sh, both_shoulders=True)) == 2
    # one arm stretched out or hanging has one hand: no pair
    for elbow, hand in (((215, 120), (250, 150)), ((192, 138), (196, 194))):
        one = np.zeros_like(m)
        _arm(one, LEFT_SH, elbow, hand)
        ys, xs = np.nonzero(one)
        assert arm_ends(np.stack([xs, ys], axis=1), 1.2 * 2 * HALF, sh) == []
    # one arm folded with the hand at the chin: its elbow's corner is as long a branch as a
    # crossed hand (the known limit); asking for both arms up to the shoulders refuses it,
    # and crossed forearms without their upper arms (short sleeves)
    fold = np.zeros_like(m)
    _arm(fold, LEFT_SH, (205, 140), (172, 105))
    fore = np.zeros_like(m)
    _arm(fore, (192, 140), (192, 140), (135, 165))
    _arm(fore, (128, 140), (128, 140), (185, 165))
    for one in (fold, fore):
        ys, xs = np.nonzero(one)
        assert arm_ends(np.stack([xs, ys], axis=1), 1.2 * 2 * HALF, sh,
                        both_shoulders=True) == []


def _strands():
    """One arm's skin as a freshly learned skin model sees it on a motion-blurred walk-in
    frame (the studio's RGB-D `gestures` seed 11, frame 57): a blob and two thin strands of
    its outline hanging from it 6 px apart, each longer than a hand."""
    import cv2

    m = np.zeros((240, 320), bool)
    u = np.zeros(m.shape, np.uint8)
    cv2.line(u, (117, 136), (118, 180), 1, 2)
    cv2.line(u, (124, 136), (123, 180), 1, 2)
    m |= u > 0
    _disc(m, (120, 130), 7)
    return m


def test_two_ends_of_one_hand_are_not_two_hands():
    from tracker.hands import arm_ends

    m = _strands()
    ys, xs = np.nonzero(m)
    pts = np.stack([xs, ys], axis=1)
    sh = {"left": LEFT_SH, "right": RIGHT_SH}
    pair = arm_ends(pts, 1.2 * 2 * HALF, sh)
    # without the distance test the strands' ends are a "pair" a quarter hand length apart
    assert len(pair) == 2 and np.hypot(*np.subtract(pair[0], pair[1])) < 0.5 * 1.2 * 2 * HALF
    assert arm_ends(pts, 1.2 * 2 * HALF, sh, min_apart=0.5) == []
    # the finder's acquisition candidates: one hand there, not both hands' starts
    cands = HandFinder().process(m, HALF, sh, np.random.default_rng(0))
    assert len(cands) == 1
    off = HandFinder(HandFinderOptions(two_hand_apart=0.0))
    assert len(off.process(m, HALF, sh, np.random.default_rng(0))) == 2
    # crossed bare arms' hands lie far apart: still a pair
    m, lh, rh = _crossed()
    ys, xs = np.nonzero(m)
    assert len(arm_ends(np.stack([xs, ys], axis=1), 1.2 * 2 * HALF, sh, min_apart=0.5)) == 2
    with pytest.raises(ValueError):
        HandFinderOptions(two_hand_apart=-0.1)


def test_tips_gives_each_crossed_hand_its_point_when_both_hands_are_there():
    m, lh, rh = _crossed()
    f = HandFinder()
    sh = {"left": LEFT_SH, "right": RIGHT_SH}
    near = [(140.0, 160.0), (180.0, 160.0)]  # both hands' predicted points
    tips = f.tips(m, HALF, sh, near)
    assert len(tips) == 2
    for h in (lh, rh):
        assert min(np.hypot(t[0] - h[0], t[1] - h[1]) for t in tips) < HALF
    # without both hands there the region keeps its one far end (the old rule)
    assert len(f.tips(m, HALF, sh, near[:1])) == 1
    off = HandFinder(HandFinderOptions(two_hand_ends=False))
    assert len(off.tips(m, HALF, sh, near)) == 1
    # and the K-means candidates (re-detection) give both hands too
    cands = f.process(m, HALF, sh, np.random.default_rng(0))
    assert len(cands) == 2
    for h in (lh, rh):
        assert min(np.hypot(c.centre[0] - h[0], c.centre[1] - h[1]) for c in cands) < HALF


@pytest.mark.parametrize("crossed", [True, False])
def test_arm_side_names_a_hand_by_its_forearm_not_its_image_side(crossed):
    m, lh, rh = _crossed(crossed)
    f = HandFinder()
    f.last_mask = m
    assert f.arm_side(lh, HALF, MID) == 1  # the person's left arm, crossed or not
    assert f.arm_side(rh, HALF, MID) == -1
    # image position alone would name the crossed hands the wrong way round
    assert (lh[0] > MID) == (not crossed)


def test_arm_side_is_unknown_without_a_forearm_or_off_skin():
    m = np.zeros((240, 320), bool)
    _disc(m, (130, 190), 9)  # a hand, long sleeves: no forearm of skin
    f = HandFinder()
    f.last_mask = m
    assert f.arm_side((130, 190), HALF, MID) == 0
    assert f.arm_side((60, 60), HALF, MID) == 0  # not on skin
    f.last_mask = None
    assert f.arm_side((130, 190), HALF, MID) == 0
    f = HandFinder(HandFinderOptions(arm_sides=False))
    f.last_mask = _crossed()[0]
    assert f.arm_side((135, 165), HALF, MID) == 0


# ------------------------------------------------- real signing: crossed hands named by arm
def _asl_crossed(shared_data, n, seed=0):
    """``n`` frames of RWTH-BOSTON-104's real hand/nose tracks where the hands are crossed
    (the person's left hand on the image's left of the right one)."""
    import csv

    path = shared_data / "asl_rwth_boston104_hand_nose_tracks" / "hands_condensed.csv"
    with open(path, newline="") as fh:
        a = np.array([[float(r[k]) for k in ("left-x", "left-y", "right-x", "right-y",
                                            "nose-x", "nose-y")] for r in csv.DictReader(fh)])
    crossed = np.flatnonzero(a[:, 0] < a[:, 2])
    return a[np.random.default_rng(seed).choice(crossed, n, replace=False)]


def _elbow(shoulder, hand, side, upper, fore):
    """The elbow of a two-bone arm from ``shoulder`` to ``hand``, out to its own ``side``
    (+1: image right) and down."""
    s, h = np.asarray(shoulder, float), np.asarray(hand, float)
    d = h - s
    r = float(np.clip(np.hypot(*d), 1e-3, upper + fore - 1e-3))
    u = d / max(float(np.hypot(*d)), 1e-6)
    x = (upper ** 2 - fore ** 2 + r * r) / (2 * r)
    n = np.array([-u[1], u[0]]) * np.sqrt(max(upper ** 2 - x * x, 0.0))
    return max((s + x * u + n, s + x * u - n),
               key=lambda c: side * (c[0] - s[0]) + 0.5 * (c[1] - s[1]))


def test_real_signing_crossed_hands_are_named_by_their_forearms(shared_data):
    """Real signing hand positions (crossed in 15 % of the database's frames), bare arms put
    on them with adult proportions (face 36 px, upper arm 2 face widths, elbow to hand 2.3):
    position names every one of these hands the wrong way round; the forearm almost never
    does, and names most hands that are apart."""
    import cv2

    fw = 36.0
    half = 0.45 * fw
    frames = _asl_crossed(shared_data, 300)
    f = HandFinder()
    got = []
    for lx, ly, rx, ry, nx, ny in frames:
        m = np.zeros((300, 340), np.uint8)
        for hand, side in (((lx, ly), 1), ((rx, ry), -1)):
            s = (nx + side * 1.2 * fw, ny + 1.3 * fw)
            e = _elbow(s, hand, side, 2.0 * fw, 2.3 * fw)
            p = [tuple(int(round(v)) for v in q) for q in (s, e, hand)]
            cv2.line(m, p[0], p[1], 1, 11)
            cv2.line(m, p[1], p[2], 1, 9)
            cv2.circle(m, p[2], int(0.7 * half), 1, -1)
        f.last_mask = m > 0
        got.append((f.arm_side((lx, ly), half, nx), -f.arm_side((rx, ry), half, nx)))
    got = np.array(got)  # +1: named right, -1: wrong, 0: unknown
    apart = np.hypot(frames[:, 0] - frames[:, 2], frames[:, 1] - frames[:, 3]) >= 4 * half
    assert np.mean(got == -1) <= 0.06  # measured 0.0 / 0.03 (left / right)
    assert np.mean(got == 1) >= 0.3  # measured 0.38 / 0.38 (touching hands: unknown)
    assert np.mean(got[apart] == 1) >= 0.65  # measured 0.78 / 0.79 (80 frames)


def test_sleeved_forearm_in_front_of_the_chest_names_a_crossed_hand_with_depth():
    """Long sleeves: only the hand is skin; with depth the forearm is the foreground in
    front of the chest's surface, and it leads the crossed hand to its own elbow."""
    import cv2

    H, W = 240, 320
    depth = np.full((H, W), 2.5, np.float32)  # the wall
    fg = np.zeros((H, W), bool)
    body = np.zeros((H, W), np.uint8)
    cv2.ellipse(body, (160, 160), (55, 90), 0, 0, 360, 1, -1)
    fg |= body > 0
    depth[body > 0] = 1.5  # the chest
    arm = np.zeros((H, W), np.uint8)
    cv2.line(arm, (192, 140), (140, 168), 1, 11)  # the left forearm, sleeved, across the body
    fg |= arm > 0
    depth[arm > 0] = 1.40
    skin = np.zeros((H, W), bool)
    _disc(skin, (135, 170), 9)  # the left hand, image-left of the midline
    fg |= skin
    depth[skin] = 1.38
    f = HandFinder()
    f.last_mask = skin
    head_box = (142.0, 38.0, 36.0, 44.0)
    assert f.arm_side((135, 170), HALF, MID) == 0  # skin alone: no forearm
    arms = f.arm_mask(depth, fg, head_box)
    assert arms is not None and arms[150, 170] and not arms[200, 160]  # forearm, not chest
    assert f.arm_side((135, 170), HALF, MID, arms) == 1
    # without depth, or with the rule off, no sleeve evidence
    assert f.arm_mask(None, fg, head_box) is None
    assert HandFinder(HandFinderOptions(arm_front_m=0)).arm_mask(depth, fg, head_box) is None
    # a forearm lying on the chest at its depth is no evidence
    flat = depth.copy()
    flat[arm > 0] = 1.5
    assert f.arm_side((135, 170), HALF, MID, f.arm_mask(flat, fg, head_box)) == 0
