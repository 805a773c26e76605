"""identity.sides_can_matter: exactly when some trusted arm-evidence pattern changes
assign_tips' answer (Tracker._tip_assignment skips HandFinder.arm_side otherwise)."""

import math

import numpy as np

from tracker.identity import assign_tips, sides_can_matter


def _patterns(n, near):
    for p in near:
        for m in near:
            if p != m:
                side = np.zeros(n)
                side[p], side[m] = 1.0, -1.0
                yield [side, -side]


def test_sides_can_matter_is_exact_on_random_layouts():
    rng = np.random.default_rng(3)
    seen = {True: 0, False: 0}
    for _ in range(400):
        half = float(rng.uniform(6, 14))
        gate, cost = 4 * half, half
        n = int(rng.integers(2, 5))
        preds = [tuple(rng.uniform(0, 80, 2)) for _ in range(2)]
        tips = [tuple(rng.uniform(0, 80, 2)) for _ in range(n)]
        near = [i for i, t in enumerate(tips) if any(math.dist(t, p) < gate for p in preds)]
        if len(near) < 2:
            continue
        base = assign_tips(preds, tips, gate)
        differs = any(assign_tips(preds, tips, gate, s, cost) != base
                      for s in _patterns(n, near))
        got = sides_can_matter(preds, tips, gate, near, cost)
        assert got == differs
        seen[got] += 1
    # both answers occur (the test sees skips and non-skips)
    assert seen[True] > 20 and seen[False] > 20


def test_sides_matter_for_hands_crossing_between_the_predictions():
    # two trackers each between the two points: the distances barely prefer one pairing
    preds = [(40.0, 50.0), (60.0, 50.0)]
    tips = [(49.0, 52.0), (51.0, 48.0)]
    assert sides_can_matter(preds, tips, 40.0, [0, 1], 10.0)
    # each point right at its own tracker and far from the other: nothing can change it
    tips = [(40.5, 50.0), (59.5, 50.0)]
    assert not sides_can_matter(preds, tips, 22.0, [0, 1], 5.0)
    assert assign_tips(preds, tips, 22.0) == [0, 1]


def test_no_side_cost_or_points_never_matters():
    assert not sides_can_matter([(0.0, 0.0), (10.0, 0.0)], [(0.0, 0.0), (10.0, 0.0)], 20.0,
                                [0, 1], 0.0)
    assert not sides_can_matter([(0.0, 0.0), (10.0, 0.0)], [], 20.0, [], 5.0)
