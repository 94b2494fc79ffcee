"""Collision specifications: which joint states of neighbouring positioners may coexist.

A pair specification's states are the collision-free pairs of the two positioners' states (a
moving state occupies its swept region), its transitions the product transitions that stay
inside. An obstacle specification restricts one positioner to the states clear of static
neighbours (unassigned positioners at home). Collision tests run on the cached region
geometries of :class:`~models.automata.PositionerAutomaton` with a shapely STRtree, all pairs of
regions at once.
"""

from __future__ import annotations

import numpy as np
import shapely

from models.automata import POLYGON_TOLERANCE_MM, PositionerAutomaton
from models.focal_plane import FocalPlane
from models.geometry import arm_polygons, capsule_hull
from supervisor import Automaton, sync

__all__ = ["collision_mask", "collision_spec", "obstacle_mask", "obstacle_spec"]


def _region_hits(parts_a, parts_b) -> np.ndarray:
    """Boolean matrix: region r of A meets region s of B.

    ``parts_*`` are ``(polygons, region labels)``: one STRtree query over all polygon pairs.
    """
    (polygons_a, label_a), (polygons_b, label_b) = parts_a, parts_b
    n_a = int(label_a.max()) + 1 if label_a.size else 0
    n_b = int(label_b.max()) + 1 if label_b.size else 0
    hits = np.zeros((n_a, n_b), dtype=bool)
    if polygons_a.size and polygons_b.size:
        a, b = shapely.STRtree(polygons_b).query(polygons_a, predicate="intersects")
        hits[label_a[a], label_b[b]] = True
    return hits


def collision_mask(automaton_i: PositionerAutomaton, automaton_j: PositionerAutomaton
                   ) -> np.ndarray:
    """``(n_i, n_j)`` boolean matrix: state s of i and state t of j collide."""
    hits = _region_hits(automaton_i.region_parts, automaton_j.region_parts)
    return hits[np.ix_(automaton_i.state_region, automaton_j.state_region)]


def collision_spec(focal_plane: FocalPlane, i: int, j: int, automaton_i: PositionerAutomaton,
                   automaton_j: PositionerAutomaton, mask: np.ndarray | None = None
                   ) -> Automaton:
    """The specification of neighbours ``i`` and ``j``: never in colliding states.

    States are the pairs of states that do not collide; transitions are those of the
    synchronous product (the alphabets are disjoint: the moves interleave) between such pairs.
    Every state is marked (the spec forbids, it does not require). ``mask`` may pass a
    precomputed :func:`collision_mask`.
    """
    if (automaton_i.positioner, automaton_j.positioner) != (i, j):
        raise ValueError(f"automata of positioners {automaton_i.positioner} and "
                         f"{automaton_j.positioner} given for the pair ({i}, {j})")
    if mask is None:
        mask = collision_mask(automaton_i, automaton_j)
    product = sync(automaton_i.automaton, automaton_j.automaton)
    pairs = product.state_tuples()
    free = ~mask[pairs[:, 0], pairs[:, 1]]
    spec = product.restrict(free)
    return Automaton(spec.n_states, spec.events, spec.controllable, spec.src, spec.event,
                     spec.dst, np.ones(spec.n_states, dtype=bool), spec.init,
                     product_states=spec.product_states, name=f"C{i}_{j}", presorted=True,
                     check=False)


def obstacle_mask(focal_plane: FocalPlane, automaton_i: PositionerAutomaton,
                  static: np.ndarray | list[int], poses=None) -> np.ndarray:
    """Boolean per state of ``automaton_i``: it collides with a static neighbour standing at
    home (or at ``poses[j]``, one pose per positioner of the plane, when given)."""
    static = np.asarray(static, dtype=np.int64)
    if static.size == 0:
        return np.zeros(automaton_i.automaton.n_states, dtype=bool)
    spec = capsule_hull(focal_plane.spec)   # as the automata's swept regions
    home = (focal_plane.home_poses if poses is None else np.asarray(poses, float))[static]
    arms = list(spec.colliding_arms)
    polygons = arm_polygons(spec, focal_plane.centers[static], home[:, 0], home[:, 1],
                            spec.safety_mm + POLYGON_TOLERANCE_MM)[:, arms].reshape(-1)
    hits = _region_hits(automaton_i.region_parts, (polygons, np.zeros(polygons.size, np.int64)))
    blocked = np.zeros(automaton_i.n_regions, dtype=bool)
    blocked[:hits.shape[0]] = hits.any(axis=1)
    return blocked[automaton_i.state_region]


def obstacle_spec(focal_plane: FocalPlane, i: int, automaton_i: PositionerAutomaton,
                  static: np.ndarray | list[int], poses=None) -> Automaton:
    """Positioner ``i``'s automaton restricted to the states clear of the static positioners
    ``static`` (unassigned neighbours at home, or at ``poses``), every state marked. Empty
    when the home state itself collides (then no coordination exists)."""
    blocked = obstacle_mask(focal_plane, automaton_i, static, poses)
    kept = automaton_i.automaton.restrict(~blocked)
    return Automaton(kept.n_states, kept.events, kept.controllable, kept.src, kept.event,
                     kept.dst, np.ones(kept.n_states, dtype=bool), kept.init,
                     name=f"O{i}", presorted=True, check=False)
