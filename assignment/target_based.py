"""Target-based assignment with the parity mechanism (after Schaefer et al. 2016)."""

from __future__ import annotations

import heapq

import numpy as np

from assignment.ordering import tie_ranks
from assignment.result import Assignment, target_poses
from models.focal_plane import FocalPlane, Reachability
from models.geometry import collides, move_seconds
from models.targets import Targets

__all__ = ["target_based"]


def target_based(focal_plane: FocalPlane, targets: Targets, *, seed=None,
                 reachability: Reachability | None = None) -> Assignment:
    """Positioners to targets, most constrained target first, parity chosen to stay clear.

    Targets are taken by descending priority; within a priority, the target with the fewest
    free positioners that reach it goes first (counts are updated as positioners are taken;
    equal counts in a seeded random order). For the chosen target every (free positioner,
    parity) that reaches it is an option; options whose final pose collides with a
    neighbour's pose are discarded — the final pose already assigned to it, or its home pose
    while it is free (a positioner left free stays home, an obstacle) — and of the rest the
    shortest move from home wins (ties: lower positioner index, then parity -1). A target
    whose options all collide stays unassigned: no coordination can end in a colliding
    configuration, so no assigned final pose collides with anything.

    Examples
    --------
    >>> from models.focal_plane import hex_focal_plane
    >>> plane = hex_focal_plane(2)
    >>> field = Targets([[-6.0, 12.0], [0.0, -15.0]])
    >>> target_based(plane, field, seed=0).pairs   # target 1 has one candidate: first
    [(0, 1), (1, 0)]
    """
    rng = np.random.default_rng(seed)
    table = reachability if reachability is not None else focal_plane.reachability(targets)
    spec, centers = focal_plane.spec, focal_plane.centers
    n, m = focal_plane.n_positioners, len(targets)
    rank = tie_ranks(m, rng)
    free = np.ones(n, dtype=bool)
    done = np.zeros(m, dtype=bool)
    candidates = np.diff(table.target_offsets).astype(np.int64)
    final_pose = np.array(focal_plane.home_poses, dtype=float)   # free ones stay home
    heap = [(-int(targets.priority[t]), int(candidates[t]), int(rank[t]), t)
            for t in range(m) if candidates[t] > 0]
    heapq.heapify(heap)
    chosen, chosen_parity = [], []
    while heap:
        _, count, _, t = heapq.heappop(heap)
        if done[t] or count != candidates[t]:
            continue
        done[t] = True
        if count == 0:
            continue
        pairs = np.arange(table.target_offsets[t], table.target_offsets[t + 1])
        pairs = pairs[free[table.positioner[pairs]]]
        options = [(int(k), sign) for k in pairs.tolist() for sign, flag in ((-1, 2), (1, 1))
                   if table.parities[k] & flag]
        option_pair = np.array([k for k, _ in options], dtype=np.int64)
        option_sign = np.array([s for _, s in options], dtype=np.int64)
        option_p = table.positioner[option_pair].astype(np.int64)
        pose = target_poses(focal_plane, targets, option_p, np.full(option_p.size, t),
                            option_sign)
        # every (option, neighbour) pair at once, the neighbour placed or at home
        owners: list[int] = []
        others: list[int] = []
        for o, p in enumerate(option_p.tolist()):
            around = focal_plane.neighbours_of(p)
            owners.extend([o] * around.size)
            others.extend(around.tolist())
        clear = np.ones(len(options), dtype=bool)
        if owners:
            owner, other = np.array(owners), np.array(others)
            hit = collides(spec, centers[option_p[owner]], pose[owner], centers[other],
                           final_pose[other])
            clear[owner[hit]] = False
        if not clear.any():
            continue
        seconds = move_seconds(spec, focal_plane.home_poses[option_p], pose)
        order = np.lexsort((option_sign, option_p, seconds, ~clear))
        o = int(order[0])
        p = int(option_p[o])
        free[p] = False
        final_pose[p] = pose[o]
        chosen.append((p, t))
        chosen_parity.append(int(option_sign[o]))
        for k in table.pairs_of_positioner(p).tolist():
            rival = int(table.target[k])
            if not done[rival]:
                candidates[rival] -= 1
                heapq.heappush(heap, (-int(targets.priority[rival]), int(candidates[rival]),
                                      int(rank[rival]), rival))
    return Assignment.from_pairs(focal_plane, targets, chosen, np.array(chosen_parity),
                                 method="target_based")
