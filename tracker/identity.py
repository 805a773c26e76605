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




def _winner(cost: list[list[float]], choices: list[list[int | None]],
            gate: float) -> list[int | None]:
    """:func:`assign_tips`' search over a cost table (lists of floats, the same arithmetic)."""
    best, best_cost = [None] * len(cost), len(cost) * gate
    for combo in itertools.product(*choices):
        used = [i for i in combo if i is not None]
        if len(used) != len(set(used)):
            continue
        c = sum(gate if i is None else cost[a][i] for a, i in enumerate(combo))
        if c < best_cost - 1e-9:
            best, best_cost = list(combo), c
    return best


def sides_can_matter(preds: Sequence[tuple[float, float] | None],
                     tips: Sequence[tuple[float, float]], gate: float,
                     near: Sequence[int], side_cost: float) -> bool:
    """Whether arm evidence could change :func:`assign_tips`' answer, for two trackers whose
    ``sides`` are trusted only as one point ``+1`` and one ``-1`` among the points ``near``
    (the rest ``0``) for the first tracker and the opposite for the second
    (``Tracker._tip_assignment``): ``False`` when every such pattern gives the answer without
    sides, so the (costly) evidence need not be looked at. Exact: each pattern is tried, with
    :func:`assign_tips`' own float arithmetic (its cost table, its sums, its tie rule)."""
    n, k = len(tips), len(preds)
    if n == 0 or k == 0 or side_cost <= 0:
        return False
    t = np.asarray(tips, float).reshape(n, 2)
    cost = np.full((k, n), math.inf)
    for a, p in enumerate(preds):
        if p is not None:
            d = np.hypot(t[:, 0] - p[0], t[:, 1] - p[1])
            cost[a] = np.where(d < gate, d, math.inf)
    choices = [[None] + [i for i in range(n) if np.isfinite(cost[a, i])] for a in range(k)]
    base = _winner(cost.tolist(), choices, gate)
    signs = [1.0] + [-1.0] * (k - 1)  # the first tracker's evidence +side, the other's -side
    for p in near:
        for m in near:
            if p == m:
                continue
            side = np.zeros(n)
            side[p], side[m] = 1.0, -1.0
            # = assign_tips' c - side_cost * sides[a] for sides [side, -side]
            sided = [(cost[a] - side_cost * (signs[a] * side)).tolist()
                     for a in range(k)]
            if _winner(sided, choices, gate) != base:
                return True
    return False
