"""Final poses that do not collide: parity flips first, then the fewest dropped targets.

An assigner that ignores geometry (OAS, random, drainage, flow, matching) often gives two
neighbours final poses whose arms overlap; no coordination can end there. A survey pipeline
does not send fibers to such targets: :func:`resolve_final_collisions` repairs an assignment
before coordination, the way a researcher would — it keeps every target it can.
"""

from __future__ import annotations

import numpy as np

from assignment.ordering import tie_ranks
from assignment.result import Assignment, target_poses
from models.focal_plane import FocalPlane
from models.geometry import collides, reachable
from models.targets import Targets

__all__ = ["PARITIES", "resolve_final_collisions"]


PARITIES = ("home_side", "any")
"""Which elbow signs a flip may take: only poses on the home pose's side of beta = 0
(``home_side``), or both (``any``)."""


def resolve_final_collisions(focal_plane: FocalPlane, targets: Targets,
                             assignment: Assignment, *, seed=None,
                             parities: str = "home_side") -> Assignment:
    """The assignment with every final-pose collision removed.

    Two steps, both deterministic for a given ``seed``:

    1. **Parity flips.** A positioner in a colliding pair whose target is reachable with
       both elbow signs takes the other parity when that strictly lowers the number of
       colliding pairs it is in; rounds repeat until no flip helps (each flip lowers the total,
       so this ends). With ``parities="home_side"`` (the default) a flip may only land on
       the side of beta = 0 where the folded home pose is (beta < 0 for ``PAPER``): the beta
       joint cannot wrap, so a pose on the other side is reached only by turning the beta arm
       through full extension, and in docs/hybrid.md such poses almost never get coordinated.
       ``parities="any"`` allows both sides.
    2. **Drops.** While pairs collide, the assigned positioner in a colliding pair with the
       lowest target priority gives up its target and stays home (ties: the one in more
       colliding pairs, then a seeded order). Each drop lowers the number of assigned
       positioners, so this ends; a dropped positioner is an obstacle at home like any free
       one. Last, every
       dropped target whose pose (either parity) no longer collides with anything is given
       back, highest priority first: no single dropped target can be restored.

    Returns a new :class:`Assignment` (same ``method``; ``options`` gain
    ``final_collisions="resolved"`` and the counts ``flipped`` and ``dropped``) in which no
    assigned positioner's final pose collides with a neighbour's
    (:func:`~assignment.metrics.final_pose_collisions` is empty on a regular grid, whose home
    poses never touch; two home poses of an irregular, denser layout may, and stay).

    Examples
    --------
    >>> plane = FocalPlane([[0.0, 0.0], [25.0, 0.0]])
    >>> field = Targets([[12.5, 10.0], [13.5, 10.0]], priority=[2, 1])
    >>> a = Assignment.from_pairs(plane, field, [(0, 0), (1, 1)])
    >>> b = resolve_final_collisions(plane, field, a)
    >>> b.pairs, b.options["dropped"]             # the ferrules 1 mm apart cannot both stay
    ([(0, 0)], 1)
    """
    spec, centers = focal_plane.spec, focal_plane.centers
    n = focal_plane.n_positioners
    if assignment.target_of.shape != (n,):
        raise ValueError(f"the assignment has {assignment.target_of.size} positioners, the "
                         f"focal plane {n}: an assignment of another focal plane")
    if parities not in PARITIES:
        raise ValueError(f"parities must be one of {list(PARITIES)}, got {parities!r}")
    original = np.array(assignment.target_of)
    original_parity = np.array(assignment.parity, dtype=np.int64)
    target_of = original.copy()
    parity = original_parity.copy()
    poses = np.array(assignment.poses, dtype=float)
    home = np.asarray(focal_plane.home_poses, dtype=float)
    home_side = np.sign(home[:, 1]) if n else np.zeros(0)

    def allowed(p: int, pose: np.ndarray) -> bool:
        """Whether a flip may put positioner ``p`` in ``pose``."""
        return parities == "any" or np.sign(pose[1]) in (0.0, home_side[p])
    pairs = focal_plane.neighbours.reshape(-1, 2)
    # each positioner's pairs, for local re-evaluation
    owner = np.concatenate([pairs[:, 0], pairs[:, 1]])
    order = np.argsort(owner, kind="stable")
    pair_index = np.concatenate([np.arange(len(pairs))] * 2)[order]
    offsets = np.searchsorted(owner[order], np.arange(n + 1))

    def pairs_of(p: int) -> np.ndarray:
        return pair_index[offsets[p]:offsets[p + 1]]

    def colliding(index: np.ndarray, pose_table: np.ndarray) -> np.ndarray:
        """Colliding pairs with an assigned positioner (two home poses are left alone)."""
        i, j = pairs[index, 0], pairs[index, 1]
        hits = collides(spec, centers[i], pose_table[i], centers[j], pose_table[j])
        return hits & ((target_of[i] >= 0) | (target_of[j] >= 0))

    hit = colliding(np.arange(len(pairs)), poses) if len(pairs) else np.zeros(0, bool)
    flipped = 0
    assigned = np.flatnonzero(target_of >= 0)
    both = np.zeros(n, dtype=bool)
    if assigned.size:
        both[assigned] = reachable(spec, centers[assigned], targets.xy[target_of[assigned]]) == 3
    improved = True
    while improved and hit.any():
        improved = False
        involved = np.unique(pairs[hit].ravel())
        for p in involved[both[involved]].tolist():
            mine = pairs_of(p)
            now = int(np.count_nonzero(hit[mine]))
            if now == 0:
                continue
            other = target_poses(focal_plane, targets, [p], [target_of[p]], [-parity[p]])[0]
            if not allowed(p, other):
                continue
            trial = poses.copy()
            trial[p] = other
            after = colliding(mine, trial)
            if np.count_nonzero(after) < now:
                poses[p], parity[p] = other, -parity[p]
                hit[mine] = after
                flipped += 1
                improved = True
    dropped = 0
    if hit.any():
        priority = np.full(n, -np.inf)
        priority[assigned] = targets.priority[target_of[assigned]]
        tie = tie_ranks(n, np.random.default_rng(seed))
        while hit.any():
            count = np.bincount(pairs[hit].ravel(), minlength=n)
            candidates = np.flatnonzero((count > 0) & (target_of >= 0))
            pick = candidates[np.lexsort((tie[candidates], -count[candidates],
                                          priority[candidates]))[0]]
            target_of[pick], parity[pick], poses[pick] = -1, -1, home[pick]
            mine = pairs_of(int(pick))
            hit[mine] = colliding(mine, poses)
            dropped += 1
        # a later drop may have freed room: give back, by priority, every dropped target whose
        # pose now collides with nothing; a target given back leaves its home pose, which may
        # free a neighbour, so passes repeat until none gives anything back
        restored = True
        while restored:
            restored = False
            lost = np.flatnonzero((original >= 0) & (target_of < 0))
            for p in lost[np.lexsort((tie[lost], -priority[lost]))].tolist():
                mine = pairs_of(p)
                target_of[p] = original[p]       # assigned while its pairs are tested
                for sign in (original_parity[p], -original_parity[p]):
                    pose = target_poses(focal_plane, targets, [p], [original[p]], [sign])[0]
                    if np.isnan(pose).any() or (sign != original_parity[p]
                                                and not allowed(p, pose)):
                        continue
                    trial = poses.copy()
                    trial[p] = pose
                    if not colliding(mine, trial).any():
                        parity[p], poses[p] = sign, pose
                        dropped -= 1
                        restored = True
                        break
                else:
                    target_of[p] = -1
    keep = np.flatnonzero(target_of >= 0)
    options = dict(assignment.options, final_collisions="resolved", flipped=flipped,
                   dropped=dropped)
    return Assignment.from_pairs(focal_plane, targets,
                                 list(zip(keep.tolist(), target_of[keep].tolist())),
                                 parity=parity[keep], method=assignment.method, options=options)
