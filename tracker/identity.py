"""Which hand point belongs to which hand tracker: a joint assignment, never both on one.

Pure functions under the pipeline's hand tracking (``Tracker._track_hands``)."""

from __future__ import annotations

import itertools
import math
from typing import Sequence

import numpy as np


def assign_tips(preds: Sequence[tuple[float, float] | None],
                tips: Sequence[tuple[float, float]], gate: float,
                sides: Sequence[Sequence[int]] | None = None,
                side_cost: float = 0.0) -> list[int | None]:
    """The hand point (index into ``tips``) each tracker takes, or ``None``.

    ``preds`` are the trackers' predicted points (constant velocity; ``None``: the tracker is
    not running). A tracker may take a point within ``gate`` of its prediction; the trackers
    take different points; the assignment with the least total distance wins, a tracker left
    without a point costing ``gate`` (so a point is taken whenever one is in reach, and one
    point between two trackers goes to the nearer). ``sides[k][i]``: the arm evidence of point
    ``i`` for tracker ``k`` (+1 the point's forearm leads to that tracker's own side's elbow,
    -1 to the other side's, 0 unknown); each +-1 changes the cost by -+``side_cost``.
    Vectorised over the (few) points; the trackers are enumerated (two hands)."""
    n = len(tips)
    k = len(preds)
    out: list[int | None] = [None] * k
    if n == 0 or k == 0:
        return out
    t = np.asarray(tips, float).reshape(n, 2)
    cost = np.full((k, n), math.inf)
    for a, p in enumerate(preds):
        if p is None:
            continue
        d = np.hypot(t[:, 0] - p[0], t[:, 1] - p[1])
        c = np.where(d < gate, d, math.inf)
        if sides is not None and side_cost > 0:
            c = c - side_cost * np.asarray(sides[a], float)
        cost[a] = c
    best, best_cost = out, k * gate
    choices = [[None] + [i for i in range(n) if np.isfinite(cost[a, i])] for a in range(k)]
    for combo in itertools.product(*choices):
        used = [i for i in combo if i is not None]
        if len(used) != len(set(used)):
            continue  # never two trackers on one point
        c = sum(gate if i is None else float(cost[a, i]) for a, i in enumerate(combo))
        if c < best_cost - 1e-9:
            best, best_cost = list(combo), c
    return best
