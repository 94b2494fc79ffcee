"""Random assignment: each target to a uniformly random free positioner that reaches it."""

from __future__ import annotations

import numpy as np

from assignment.ordering import priority_order
from assignment.result import Assignment, default_parity
from models.focal_plane import FocalPlane, Reachability
from models.targets import Targets

__all__ = ["random_assignment"]


def random_assignment(focal_plane: FocalPlane, targets: Targets, *, seed=None,
                      reachability: Reachability | None = None) -> Assignment:
    """Targets in priority order (seeded ties), each to a uniformly random reachable free
    positioner; targets no free positioner reaches stay unassigned.

    Examples
    --------
    >>> from models.focal_plane import hex_focal_plane
    >>> from models.targets import random_targets
    >>> plane = hex_focal_plane(7)
    >>> field = random_targets(plane, 7, seed=3)
    >>> first = random_assignment(plane, field, seed=1)
    >>> first.pairs == random_assignment(plane, field, seed=1).pairs
    True
    """
    rng = np.random.default_rng(seed)
    table = reachability if reachability is not None else focal_plane.reachability(targets)
    free = np.ones(focal_plane.n_positioners, dtype=bool)
    offsets, candidates_of = table.target_offsets, table.positioner
    chosen: list[int] = []
    for t in priority_order(targets.priority, rng).tolist():
        pairs = np.arange(offsets[t], offsets[t + 1])
        pairs = pairs[free[candidates_of[pairs]]]
        if pairs.size == 0:
            continue
        k = int(pairs[rng.integers(pairs.size)])
        free[candidates_of[k]] = False
        chosen.append(k)
    picked = np.array(chosen, dtype=np.int64)
    positioner, target = table.positioner[picked], table.target[picked]
    parity = default_parity(focal_plane, targets, positioner, target, table.parities[picked])
    return Assignment.from_pairs(focal_plane, targets, zip(positioner, target), parity,
                                 method="random")
