"""Final-pose options and the conflicts between them: what the exact assigner packs.

An *option* is a (positioner, target, parity) triple that is reachable, with the final pose it
gives. Two options conflict when they share a positioner or a target, or when their final
poses collide (:func:`models.geometry.collides`, the safety margin of replay and hybrid). A
positioner left free stays at home, so an option whose pose collides with a neighbour's home
pose *needs* that neighbour to take an option that moves it away (and does not collide).
:func:`conflict_structure` turns a set of options into those constraints, already split into
the independent components of the option-conflict graph.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from assignment.result import default_parity, target_poses
from models.focal_plane import PARITY_MINUS, PARITY_PLUS, FocalPlane, Reachability
from models.geometry import collides
from models.targets import Targets

__all__ = ["PARITIES", "Component", "Options", "check_parities", "conflict_structure",
           "on_home_side", "reachable_options"]

PARITIES = ("home_side", "any")
"""Which elbow signs a final pose may take: only poses on the home pose's side of beta = 0
(``home_side``), or both (``any``)."""

def check_parities(parities: str) -> None:
    """ValueError naming a parity mode that is not one of :data:`PARITIES`."""
    if parities not in PARITIES:
        raise ValueError(f"parities must be one of {list(PARITIES)}, got {parities!r}")


_CHUNK = 200_000
"""Pose pairs per batch of collision tests (bounds the temporary arrays to a few hundred MB)."""


@dataclass(frozen=True, eq=False)
class Options:
    """Candidate final poses, one per (positioner, target, parity): parallel arrays.

    ``preferred`` marks the parity :func:`~assignment.result.default_parity` would choose for
    the pair (the shorter move from home): the last tie-breaker.
    """

    positioner: np.ndarray
    target: np.ndarray
    sign: np.ndarray
    pose: np.ndarray
    travel_mm: np.ndarray
    preferred: np.ndarray

    @property
    def size(self) -> int:
        return int(self.positioner.size)

    def take(self, keep: np.ndarray) -> Options:
        """The options selected by a boolean mask or an index array."""
        return Options(*(getattr(self, f.name)[keep] for f in fields(self)))

    @classmethod
    def build(cls, focal_plane: FocalPlane, targets: Targets, positioner, target, sign,
              preferred_sign=None) -> Options:
        """Options for the given triples, sorted by positioner (unreachable triples dropped)."""
        positioner = np.asarray(positioner, dtype=np.int64)
        target = np.asarray(target, dtype=np.int64)
        sign = np.asarray(sign, dtype=np.int64)
        pose = target_poses(focal_plane, targets, positioner, target, sign)
        keep = ~np.isnan(pose).any(axis=1)
        order = np.flatnonzero(keep)[np.lexsort((sign[keep], target[keep], positioner[keep]))]
        positioner, target, sign, pose = positioner[order], target[order], sign[order], \
            pose[order]
        travel = np.hypot(*(focal_plane.home_ferrules[positioner] - targets.xy[target]).T) \
            if order.size else np.zeros(0)
        preferred = np.ones(order.size, dtype=bool) if preferred_sign is None else \
            sign == np.asarray(preferred_sign, dtype=np.int64)[order]
        return cls(positioner, target, sign, pose.reshape(-1, 2), np.asarray(travel, float),
                   preferred)


def on_home_side(focal_plane: FocalPlane, positioner, pose) -> np.ndarray:
    """Whether each pose lies on its positioner's home side of the extended arm: beta turns
    from home to the pose without passing an extension (``beta = 360 k``; ending on one
    counts as the home side)."""
    home = np.asarray(focal_plane.home_poses, dtype=float)[np.asarray(positioner, np.int64)]
    beta = np.asarray(pose, dtype=float)[..., 1]
    low, high = np.minimum(beta, home[..., 1]), np.maximum(beta, home[..., 1])
    last_extension_below_high = 360.0 * (np.ceil(high / 360.0) - 1.0)
    return ~(last_extension_below_high > low)


def reachable_options(focal_plane: FocalPlane, targets: Targets, table: Reachability,
                      parities: str = "home_side") -> Options:
    """Every reachable (positioner, target, parity) of ``table`` as options.

    With ``parities="home_side"`` only poses on the home side of beta = 0 are kept (see
    :func:`~assignment.feasibility.resolve_final_collisions` for why).
    """
    check_parities(parities)
    pair = np.arange(table.n_pairs)
    positioner = table.positioner.astype(np.int64)
    target = table.target.astype(np.int64)
    preferred = default_parity(focal_plane, targets, positioner, target, table.parities)
    triples = [(pair[(table.parities & flag) > 0], sign)
               for sign, flag in ((1, PARITY_PLUS), (-1, PARITY_MINUS))]
    index = np.concatenate([k for k, _ in triples])
    sign = np.concatenate([np.full(k.size, s) for k, s in triples])
    options = Options.build(focal_plane, targets, positioner[index], target[index], sign,
                            preferred[index])
    if parities == "any":
        return options
    return options.take(on_home_side(focal_plane, options.positioner, options.pose))


@dataclass(frozen=True)
class Component:
    """One independent part of the problem, in global option indices.

    ``cliques``: sets of which at most one option is taken; ``implications``: ``(a, B)``,
    option ``a`` needs one of ``B``.
    """

    options: np.ndarray
    cliques: list
    implications: list


def _offsets(keys: np.ndarray, n: int) -> np.ndarray:
    """CSR offsets of sorted ``keys`` over 0..n-1."""
    return np.searchsorted(keys, np.arange(n + 1))


def _members(group: np.ndarray, offsets: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Every (k, item of group ``group[k]``), groups given by CSR ``offsets``."""
    count = offsets[group + 1] - offsets[group]
    k = np.repeat(np.arange(group.size), count)
    r = np.arange(int(count.sum())) - np.repeat(np.cumsum(count) - count, count)
    return k, offsets[group[k]] + r


def _colliding(focal_plane: FocalPlane, p_a, pose_a, p_b, pose_b) -> np.ndarray:
    centers, spec = focal_plane.centers, focal_plane.spec
    hit = np.zeros(p_a.size, dtype=bool)
    for lo in range(0, p_a.size, _CHUNK):
        part = slice(lo, lo + _CHUNK)
        hit[part] = collides(spec, centers[p_a[part]], pose_a[part], centers[p_b[part]],
                             pose_b[part])
    return hit


def conflict_structure(focal_plane: FocalPlane, options: Options
                       ) -> tuple[np.ndarray, list[Component]]:
    """The options that can be taken at all, and the independent components of the rest.

    Returns ``(alive, components)``. An option is dead when its pose collides with a
    neighbour's home pose and every option of that neighbour collides with it (or is dead
    itself): it could only be taken beside a collision. Each component holds the cliques
    (options of one positioner; of one target; an option with every option of one neighbour
    that its pose collides with) and implications (an option colliding with a neighbour at
    home needs one of the neighbour's options that it does not collide with) of its options.
    """
    n, m = focal_plane.n_positioners, options.size
    offsets = _offsets(options.positioner, n)
    pairs = focal_plane.neighbours
    # option pairs of neighbouring positioners whose final poses collide
    k, a = _members(pairs[:, 0], offsets)
    k, b = _members(pairs[k, 1], offsets)
    a = a[k]
    hit = _colliding(focal_plane, options.positioner[a], options.pose[a],
                     options.positioner[b], options.pose[b])
    a, b = a[hit], b[hit]
    conflict_a, conflict_b = np.concatenate([a, b]), np.concatenate([b, a])
    # options whose pose collides with a neighbour parked at home
    both = np.concatenate([pairs, pairs[:, ::-1]])
    k, owner = _members(both[:, 0], offsets)
    other = both[k, 1]
    home = np.asarray(focal_plane.home_poses, dtype=float)
    parked = _colliding(focal_plane, options.positioner[owner], options.pose[owner],
                        other, home[other])
    need_a, need_j = owner[parked], other[parked]
    # each need (a, j) is met by an option of j that does not collide with a
    h, support = _members(need_j, offsets)
    clash = np.isin(need_a[h] * max(m, 1) + support, conflict_a * max(m, 1) + conflict_b)
    h, support = h[~clash], support[~clash]
    alive = np.ones(m, dtype=bool)
    while True:                                   # drop options whose needs cannot be met
        met = np.bincount(h[alive[support]], minlength=need_a.size) > 0
        dead = need_a[~met & alive[need_a]]
        if dead.size == 0:
            break
        alive[dead] = False
    return alive, _components(options, alive, conflict_a, conflict_b, need_a, h, support)


def _groups(keys: np.ndarray, values: np.ndarray) -> list[np.ndarray]:
    """``values`` split by equal ``keys`` (any order of keys)."""
    if keys.size == 0:
        return []
    order = np.argsort(keys, kind="stable")
    keys, values = keys[order], values[order]
    cut = np.flatnonzero(np.diff(keys)) + 1
    return np.split(values, cut)


def _components(options: Options, alive, conflict_a, conflict_b, need_a, h, support):
    m = options.size
    live = np.flatnonzero(alive)
    # cliques: one positioner's options, one target's options, an option and the options of
    # one neighbour it collides with
    keep = alive[conflict_a] & alive[conflict_b]
    ca, cb = conflict_a[keep], conflict_b[keep]
    cliques = [g for g in _groups(options.positioner[live], live) if g.size > 1]
    cliques += [g for g in _groups(options.target[live], live) if g.size > 1]
    key = ca * (int(options.positioner.max(initial=0)) + 1) + options.positioner[cb]
    order = np.argsort(key, kind="stable")
    cut = np.flatnonzero(np.diff(key[order])) + 1
    for part in np.split(order, cut) if order.size else []:
        cliques.append(np.concatenate([[ca[part[0]]], cb[part]]))
    keep = alive[support] & alive[need_a[h]]
    implications = [(int(need_a[h[g[0]]]), support[g])
                    for g in _groups(h[keep], np.flatnonzero(keep))]
    # the option-conflict graph: a chain through each clique, an edge to each needed option
    starts = [c[:-1] for c in cliques] + [np.full(b.size, a) for a, b in implications]
    ends = [c[1:] for c in cliques] + [b for _, b in implications]
    rows = np.concatenate(starts) if starts else np.zeros(0, np.int64)
    cols = np.concatenate(ends) if ends else np.zeros(0, np.int64)
    graph = coo_matrix((np.ones(rows.size), (rows, cols)), shape=(m, m))
    _, label = connected_components(graph, directed=False)
    parts = {int(k): g for k, g in zip(np.unique(label[live]), _groups(label[live], live))}
    by_label: dict[int, Component] = {k: Component(g, [], []) for k, g in parts.items()}
    for clique in cliques:
        by_label[int(label[clique[0]])].cliques.append(clique)
    for a, needed in implications:
        by_label[int(label[a])].implications.append((a, needed))
    return [by_label[k] for k in sorted(by_label)]
