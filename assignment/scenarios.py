"""Fully assigned scenarios: every positioner gets a random target, final poses clear.

The coordination benchmarks need planes where every positioner moves and a complete
coordination can exist (no two final poses collide); a uniform field assigned by a greedy
method rarely gives that (see docs/assignment.md), so such scenarios are drawn directly.
"""

from __future__ import annotations

import numpy as np

from assignment.result import Assignment, target_poses
from models.focal_plane import FocalPlane
from models.geometry import arm_segments, clearance, segment_distance
from models.targets import Targets

__all__ = ["fibre_separated", "fully_assigned"]


def fully_assigned(focal_plane: FocalPlane, seed=None, max_tries: int = 1000
                   ) -> tuple[Targets, Assignment]:
    """A field of one target per positioner, assigned one-to-one, no final poses colliding.

    Positioner by positioner, a target is drawn uniformly over its workspace annulus (parity
    -1, the folded side, so the whole annulus is reachable), rejecting draws whose final pose
    collides with a neighbour's already placed, or enters the disc that the alpha arm of a
    neighbour not yet placed covers in every pose (which would leave that neighbour no
    target). After ``max_tries`` rejections the draw raises ValueError naming the positioner.

    Examples
    --------
    >>> from models.focal_plane import hex_focal_plane
    >>> field, a = fully_assigned(hex_focal_plane(7), seed=0)
    >>> a.n_assigned
    7
    """
    rng = np.random.default_rng(seed)
    spec = focal_plane.spec
    n = focal_plane.n_positioners
    xy = np.zeros((n, 2))
    poses = np.full((n, 2), np.nan)
    alpha_disc = spec.l1_mm + spec.w1_mm / 2
    for p in range(n):
        placed = focal_plane.neighbours_of(p)
        later = placed[np.isnan(poses[placed, 0])]
        placed = placed[~np.isnan(poses[placed, 0])]
        for _ in range(max_tries):
            r = np.sqrt(rng.uniform(spec.r_min_mm ** 2, spec.r_max_mm ** 2))
            angle = rng.uniform(-np.pi, np.pi)
            point = focal_plane.centers[p] + r * np.array([np.cos(angle), np.sin(angle)])
            pose = target_poses(focal_plane, Targets(point[None, :]), [p], [0], [-1])[0]
            if np.isnan(pose).any():
                continue
            if placed.size and np.any(clearance(spec, focal_plane.centers[p], pose,
                                                focal_plane.centers[placed], poses[placed])
                                      < 2 * spec.safety_mm):
                continue
            if later.size and spec.alpha_arm_collides:
                arms = arm_segments(spec, focal_plane.centers[p], pose[0], pose[1])
                centers = focal_plane.centers[later]
                gap = np.min([segment_distance(arms[k, 0], arms[k, 1], centers, centers)
                              - width / 2 for k, width in enumerate((spec.w1_mm, spec.w2_mm))],
                             axis=0)
                if np.any(gap < alpha_disc + 2 * spec.safety_mm):
                    continue
            xy[p], poses[p] = point, pose
            break
        else:
            raise ValueError(f"positioner {p}: no collision-free target in {max_tries} draws")
    field = Targets(xy)
    return field, Assignment.from_pairs(focal_plane, field, [(p, p) for p in range(n)],
                                        parity=np.full(n, -1), method="fully_assigned")


def fibre_separated(focal_plane: FocalPlane, min_separation_mm: float = 4.0, seed=None,
                    priorities: int = 4, max_tries: int = 1000) -> tuple[Targets, Assignment]:
    """A field of one target per positioner with a random parity and priority, every pair of
    fibres at least ``min_separation_mm`` apart: how an observation preparation tool hands
    out targets (MOONS: ``INS.POS.MINDIST``), blind to the arms.

    Final poses may still collide; counting how often they do measures an envelope (see
    docs/geometry.md). Targets are drawn uniformly over each workspace annulus, the parity
    among those that reach (uniformly), priorities uniform over ``1..priorities``.

    Examples
    --------
    >>> from models import MOONS, hex_focal_plane
    >>> field, a = fibre_separated(hex_focal_plane(7, MOONS), seed=1)
    >>> a.n_assigned, bool(np.all(np.isin(a.parity, (-1, 1))))
    (7, True)
    """
    if not min_separation_mm >= 0:
        raise ValueError(f"min_separation_mm must be ≥ 0, got {min_separation_mm!r}")
    rng = np.random.default_rng(seed)
    spec = focal_plane.spec
    n = focal_plane.n_positioners
    xy = np.full((n, 2), np.nan)
    parity = np.zeros(n, dtype=np.int64)
    for p in range(n):
        for _ in range(max_tries):
            r = np.sqrt(rng.uniform(spec.r_min_mm ** 2, spec.r_max_mm ** 2))
            angle = rng.uniform(-np.pi, np.pi)
            point = focal_plane.centers[p] + r * np.array([np.cos(angle), np.sin(angle)])
            placed = ~np.isnan(xy[:, 0])
            if placed.any() and np.hypot(*(xy[placed] - point).T).min() < min_separation_mm:
                continue
            signs = [s for s in (1, -1) if not np.isnan(
                target_poses(focal_plane, Targets(point[None, :]), [p], [0], [s])[0, 0])]
            if not signs:
                continue
            xy[p], parity[p] = point, rng.choice(signs)
            break
        else:
            raise ValueError(f"positioner {p}: no target {min_separation_mm} mm from the "
                             f"others in {max_tries} draws")
    field = Targets(xy, rng.integers(1, priorities + 1, size=n))
    return field, Assignment.from_pairs(focal_plane, field, [(p, p) for p in range(n)],
                                        parity=parity, method="fibre_separated")
