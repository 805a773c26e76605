"""Hands through crossings: which hand point each tracker takes (tracker.identity), and the far
end of a skin region with two ends as far (an X or a V of forearms) on one hand, not between.

Synthetic points and masks with known hands first; then the real signing hands' trajectories
(RWTH-BOSTON-104) crossing and meeting, replayed as hand points through the assignment."""

import math

import numpy as np
import pytest

from tracker.hands import arm_tip, cap_pieces
from tracker.identity import assign_tips

from ._fakes import disc as _disc
from ._fakes import hand_tracker
from ._fakes import line as _line


def test_assign_tips_follows_the_predictions_not_the_current_places():
    # two hands passing each other at 20 px a frame: after the crossing each point is nearer
    # the OTHER tracker's last place but nearer its own tracker's constant-velocity prediction
    last = {"l": (100.0, 100.0), "r": (120.0, 104.0)}
    vel = {"l": (20.0, 0.0), "r": (-20.0, 0.0)}
    tips = [(102.0, 104.0), (118.0, 100.0)]  # (the right hand's, the left hand's)
    preds = [(last[k][0] + vel[k][0], last[k][1] + vel[k][1]) for k in "lr"]
    assert assign_tips(preds, tips, gate=40.0) == [1, 0]
    # by the current places (no motion) the names would flip: the prediction is what counts
    assert assign_tips([last["l"], last["r"]], tips, gate=40.0) == [0, 1]


def test_assign_tips_never_puts_both_trackers_on_one_point():
    rng = np.random.default_rng(0)
    for _ in range(200):
        preds = [tuple(rng.uniform(0, 100, 2)), tuple(rng.uniform(0, 100, 2))]
        tips = [tuple(rng.uniform(0, 100, 2)) for _ in range(int(rng.integers(1, 4)))]
        got = assign_tips(preds, tips, gate=50.0)
        used = [g for g in got if g is not None]
        assert len(used) == len(set(used))
        for p, g in zip(preds, got):
            if g is not None:
                assert math.dist(p, tips[g]) < 50.0
        # it is the cheapest joint choice: brute force over all pairs agrees
        best = min((math.dist(preds[0], tips[a]) if a is not None else 50.0)
                   + (math.dist(preds[1], tips[b]) if b is not None else 50.0)
                   for a in [None, *range(len(tips))] for b in [None, *range(len(tips))]
                   if (a is None or b is None or a != b)
                   and (a is None or math.dist(preds[0], tips[a]) < 50)
                   and (b is None or math.dist(preds[1], tips[b]) < 50))
        cost = sum(math.dist(p, tips[g]) if g is not None else 50.0 for p, g in zip(preds, got))
        assert cost == pytest.approx(best)


def test_assign_tips_one_point_goes_to_the_nearer_and_far_points_to_none():
    assert assign_tips([(0.0, 0.0), (30.0, 0.0)], [(20.0, 0.0)], gate=40.0) == [None, 0]
    assert assign_tips([(0.0, 0.0), (30.0, 0.0)], [(200.0, 0.0)], gate=40.0) == [None, None]
    assert assign_tips([(0.0, 0.0), None], [(5.0, 0.0), (1.0, 0.0)], gate=40.0) == [1, None]
    assert assign_tips([(0.0, 0.0)], [], gate=40.0) == [None]


def test_assign_tips_arm_evidence_breaks_a_near_tie():
    # hands over each other: the points are about as far from both predictions; the arm
    # evidence (each point's forearm leads to one side's elbow) names them
    preds = [(100.0, 100.0), (104.0, 100.0)]
    tips = [(101.0, 100.0), (103.0, 100.0)]
    assert assign_tips(preds, tips, gate=40.0) == [0, 1]
    sides = [[-1, 1], [1, -1]]  # point 1 is on the left tracker's arm, point 0 on the right's
    assert assign_tips(preds, tips, gate=40.0, sides=sides, side_cost=10.0) == [1, 0]
    assert assign_tips(preds, tips, gate=40.0, sides=sides, side_cost=0.0) == [0, 1]


HALF = 9.0
LENGTH = 1.2 * 2 * HALF


@pytest.mark.parametrize("spread", [30, 45, 60])
def test_far_end_of_a_v_of_two_forearms_is_on_a_hand_not_between(spread):
    # two forearms from one place (both hands held out from a bare upper arm's end: the
    # region's two far ends are as far along it): the old far end was the mean of both ends'
    # last hand length, the empty space between the hands
    m = np.zeros((240, 320), bool)
    top = (160, 90)
    hands = [(160 - spread, 180), (160 + spread, 180)]
    for h in hands:
        _line(m, top, h, 9)
        _disc(m, h, 9)
    ys, xs = np.nonzero(m)
    pts = np.stack([xs, ys], axis=1).astype(np.float64)
    sh = {"left": (170.0, 80.0), "right": (150.0, 80.0)}
    tip = arm_tip(pts, tuple(pts.mean(axis=0)), LENGTH, 1.4, sh, geodesic=True)
    assert min(math.dist(tip, h) for h in hands) < HALF
    assert math.dist(tip, (160, 180)) > spread - HALF
    # the cap of the two ends is two pieces, largest first
    g = np.hypot(pts[:, 0] - top[0], pts[:, 1] - top[1])
    pieces = cap_pieces(pts, g >= g.max() - LENGTH)
    assert len(pieces) == 2
    assert pieces[0].sum() >= pieces[1].sum()
    assert not (pieces[0] & pieces[1]).any()


def test_far_end_of_one_forearm_is_unchanged():
    # one arm: one piece, the same point as before (the cap's mean)
    m = np.zeros((240, 320), bool)
    _line(m, (150, 90), (200, 180), 9)
    _disc(m, (200, 180), 9)
    ys, xs = np.nonzero(m)
    pts = np.stack([xs, ys], axis=1).astype(np.float64)
    sh = {"left": (170.0, 80.0), "right": (140.0, 80.0)}
    tip = arm_tip(pts, tuple(pts.mean(axis=0)), LENGTH, 1.4, sh, geodesic=True)
    assert math.dist(tip, (200, 180)) < HALF


# ----------------------------------------- real signing trajectories through the assignment
def _old_rule(preds, ests, tips, gate):
    """The rule before session 5: each tracker in turn takes its nearest point within the
    gate of its prediction, unless the point is nearer the other tracker's estimate."""
    out = [None, None]
    for k in (0, 1):
        p, oth = preds[k], ests[1 - k]
        for i in sorted(range(len(tips)), key=lambda i: math.dist(tips[i], p)):
            d = math.dist(tips[i], p)
            if d >= gate:
                break
            if math.dist(tips[i], oth) < d:
                continue
            out[k] = i
            break
    return out


def _replay(tracks, rule, half):
    """Two point trackers (constant velocity, velocity smoothed by half) fed each frame with
    the real hands' points in the given order; hands closer than a hand size are one skin
    region with one point (between them). Share of frames with the hands at least two hand
    sizes apart where the left tracker is nearer the right hand (named wrong)."""
    gate = 2.0 * 2 * half
    wrong = total = 0
    for seq in tracks:
        L, R = seq[:, 0:2], seq[:, 2:4]
        pos, vel = [L[0].copy(), R[0].copy()], [np.zeros(2), np.zeros(2)]
        for t in range(1, len(seq)):
            lt, rt = L[t], R[t]
            sep = math.dist(lt, rt)
            tips = [tuple((lt + rt) / 2)] if sep < 2 * half else [tuple(rt), tuple(lt)]
            preds = [tuple(pos[k] + vel[k]) for k in (0, 1)]
            got = rule(preds, [tuple(p) for p in pos], tips, gate)
            for k in (0, 1):
                new = np.asarray(tips[got[k]]) if got[k] is not None else pos[k] + vel[k]
                vel[k] = 0.5 * vel[k] + 0.5 * (new - pos[k])
                pos[k] = new
            if sep >= 4 * half:
                total += 1
                wrong += math.dist(pos[0], rt) < math.dist(pos[0], lt)
    return wrong / total


def test_real_signing_hands_keep_their_names_through_crossings_and_meetings(shared_data):
    """RWTH-BOSTON-104's real hand tracks (all videos; the hands cross, meet and part
    again): the joint assignment on constant-velocity predictions keeps the names, where
    the old greedy rule swapped them after meetings (measured 8.4 % vs 34.7 % of frames with
    the hands apart named wrong, face 36 px)."""
    import csv

    path = shared_data / "asl_rwth_boston104_hand_nose_tracks" / "hands_condensed.csv"
    with open(path, newline="") as fh:
        rows = np.array([[float(r[k]) for k in ("video", "frame", "left-x", "left-y",
                                               "right-x", "right-y")]
                         for r in csv.DictReader(fh)])
    tracks = []
    for v in np.unique(rows[:, 0]):
        seq = rows[rows[:, 0] == v]
        tracks.append(seq[np.argsort(seq[:, 1])][:, 2:6])
    half = 0.45 * 36.0
    joint = _replay(tracks, lambda p, e, t, g: assign_tips(p, t, g), half)
    old = _replay(tracks, _old_rule, half)
    assert joint <= 0.09  # measured 0.0838 (bound 0.12 before session 6)
    assert old >= 2 * joint


def test_crossed_hands_over_each_other_are_named_by_their_forearms_in_the_assignment():
    # two bare arms crossed in front of the belly (the person's left hand on the image's
    # left); the trackers' predictions lag half-way (both near the crossing, each nearer the
    # wrong hand): distance alone names the X's two ends the wrong way round; each end's
    # forearm leading to its own elbow names them right
    from tracker.hands import HandFinder

    m = np.zeros((240, 320), bool)
    lsh, rsh = (184, 95), (136, 95)
    for sh, el, hd in ((lsh, (192, 140), (135, 165)), (rsh, (128, 140), (185, 165))):
        _line(m, sh, el, 9)
        _line(m, el, hd, 9)
        _disc(m, hd, 9)
    lh, rh = (135, 165), (185, 165)
    f = HandFinder()
    f.last_mask = m  # (the pipeline's skin mask of this frame)
    sh = {"left": lsh, "right": rsh}
    preds = [(168.0, 162.0), (152.0, 162.0)]  # (left, right): each nearer the other's hand
    tips = f.tips(m, HALF, sh, preds)
    assert len(tips) == 2
    mid = 160.0
    side = np.array([f.arm_side(tuple(t), HALF, mid) for t in tips], float)
    il = int(np.argmin([math.dist(t, lh) for t in tips]))
    assert side[il] == 1 and side[1 - il] == -1
    gate = 2.0 * 2 * HALF
    plain = assign_tips(preds, tips, gate)
    assert plain[0] == 1 - il  # by distance: the left tracker on the right hand
    named = assign_tips(preds, tips, gate, [side, -side], 0.5 * 2 * HALF)
    assert named == [il, 1 - il]


# ------------------------------------- names swapped after a crossing, seen by the forearms
def _hanging_arms():
    """Both bare arms hanging on their own sides (uncrossed): the person's left hand on the
    image's right; face centre column 160, hand half-side 9 px."""
    m = np.zeros((240, 320), bool)
    for sh, el, hd in (((184, 95), (192, 138), (196, 194)), ((136, 95), (128, 138), (124, 194))):
        _line(m, sh, el, 9)
        _line(m, el, hd, 9)
        _disc(m, hd, 9)
    return m, (196.0, 194.0), (124.0, 194.0)


def _tracker(m, lh, rh, **kw):
    # the trackers came out of a crossing on each other's hands: crossed in the image
    return hand_tracker(m, rh, lh, HALF, **kw)


def test_crossed_hands_whose_forearms_both_lead_the_other_way_are_renamed_at_once():
    m, lh, rh = _hanging_arms()
    tr = _tracker(m, lh, rh)
    assert tr._arms_agree(*tr.hands.values()) == -2
    tr._check_sides()
    assert tr.hands["left_hand"].state.estimate[0] == rh[0]  # one frame is not enough
    tr._check_sides()
    assert tr.hands["left_hand"].state.estimate[0] == lh[0]  # swapped after 2 frames
    assert tr.hands["right_hand"].state.estimate[0] == rh[0]
    # off: they wait for swap_frames (a second), as before
    tr = _tracker(m, lh, rh, cross_wrong_frames=0, cross_one_sided_frames=0)
    for _ in range(tr.options.swap_frames - 1):
        tr._check_sides()
    assert tr.hands["left_hand"].state.estimate[0] == rh[0]


def test_crossed_hands_without_forearms_to_see_are_not_renamed_early():
    m = np.zeros((240, 320), bool)  # long sleeves: no forearm of skin, no evidence
    tr = _tracker(m, (196.0, 194.0), (124.0, 194.0))
    for _ in range(tr.options.swap_frames - 1):
        tr._check_sides()
    assert tr.hands["left_hand"].state.estimate[0] == 124.0  # a crossing, for all we know


def test_identity_options_are_validated_and_frozen():
    from dataclasses import FrozenInstanceError

    from tracker.hands import HandFinderOptions

    o = HandFinderOptions()
    assert (o.cross_wrong_frames, o.tip_side_cost, o.tip_side_apart) == (2, 0.5, 4.0)
    for bad in (dict(cross_wrong_frames=-1), dict(tip_side_cost=-0.1),
                dict(tip_side_apart=-1.0)):
        with pytest.raises(ValueError):
            HandFinderOptions(**bad)
    with pytest.raises(FrozenInstanceError):
        o.tip_side_cost = 1.0
