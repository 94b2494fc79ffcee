"""The drainage assigner of Morales et al. (2012, MNRAS 419, 1187)."""

from __future__ import annotations

import heapq

import numpy as np

from assignment.ordering import tie_ranks
from assignment.result import Assignment, default_parity
from models.focal_plane import FocalPlane, Reachability
from models.targets import Targets

__all__ = ["drainage"]


def drainage(focal_plane: FocalPlane, targets: Targets, *, seed=None,
             reachability: Reachability | None = None) -> Assignment:
    """Drain the most constrained positioners first.

    Repeatedly take the free positioner that sees the fewest (but at least one) unassigned
    targets, give it the highest-priority target it sees (ties: the target nearest its home
    ferrule, then the lower index), and remove both; positioners with equal counts are taken
    in a seeded random order. Positioners that see nothing left are never drained.

    Examples
    --------
    >>> from models.focal_plane import hex_focal_plane
    >>> plane = hex_focal_plane(2)
    >>> field = Targets([[-6.0, 12.0], [0.0, -15.0]])
    >>> drainage(plane, field, seed=0).pairs         # positioner 1 sees one target: served first
    [(0, 1), (1, 0)]
    """
    rng = np.random.default_rng(seed)
    table = reachability if reachability is not None else focal_plane.reachability(targets)
    n = focal_plane.n_positioners
    rank = tie_ranks(n, rng)
    taken = np.zeros(len(targets), dtype=bool)
    free = np.ones(n, dtype=bool)
    visible = np.bincount(table.positioner, minlength=n).astype(np.int64)
    near = np.hypot(*(focal_plane.home_ferrules[table.positioner] - targets.xy[table.target]).T) \
        if table.n_pairs else np.zeros(0)
    heap = [(int(visible[p]), int(rank[p]), p) for p in range(n) if visible[p] > 0]
    heapq.heapify(heap)
    chosen: list[int] = []
    while heap:
        count, _, p = heapq.heappop(heap)
        if not free[p] or count != visible[p] or count == 0:
            continue  # stale entry: the count changed since it was pushed
        pairs = table.pairs_of_positioner(p)
        pairs = pairs[~taken[table.target[pairs]]]
        best = pairs[np.lexsort((table.target[pairs], near[pairs],
                                 -targets.priority[table.target[pairs]]))[0]]
        t = int(table.target[best])
        chosen.append(int(best))
        free[p] = False
        taken[t] = True
        for q in table.positioners_of(t).tolist():
            if free[q]:
                visible[q] -= 1
                if visible[q] > 0:
                    heapq.heappush(heap, (int(visible[q]), int(rank[q]), q))
    picked = np.array(chosen, dtype=np.int64)
    positioner, target = table.positioner[picked], table.target[picked]
    parity = default_parity(focal_plane, targets, positioner, target, table.parities[picked])
    return Assignment.from_pairs(focal_plane, targets, zip(positioner, target), parity,
                                 method="drainage")
