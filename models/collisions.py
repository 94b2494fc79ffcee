"""Collision specifications: which joint states of neighbouring positioners may coexist.

A pair specification's states are the collision-free pairs of the two positioners' states (a
moving state occupies its swept region), its transitions the product transitions that stay
inside. An obstacle specification restricts one positioner to the states clear of static
neighbours (unassigned positioners at home). Collision tests run on the cached region capsules
of :class:`~models.automata.PositionerAutomaton`: a shapely STRtree of the capsules' centre
lines proposes the pairs within reach, the exact segment distance decides. The region pairs
found touching with a sweep among them are decided again as with the sweeps sampled
``REFINE_FACTOR ** REFINE_LEVELS`` times finer (``REFINE_FACTOR ** STANDING_LEVELS`` against
a region that stands), level by level, only inside the capsules that met at the level
before.
"""

from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import shapely

from models.automata import PositionerAutomaton
from models.focal_plane import FocalPlane
from models.geometry import arm_segments, capsule_hull
from models.segments import segment_distance
from supervisor import Automaton, sync

__all__ = ["REFINE_FACTOR", "REFINE_LEVELS", "STANDING_LEVELS", "MASK_THREADS",
           "collision_mask", "collision_masks", "collision_spec", "obstacle_mask", "obstacle_spec"]


_CHUNK = 1 << 16
"""Candidate capsule pairs measured at once (bounds the memory of a mask)."""
REFINE_FACTOR = 5
"""Each level of a mask samples sweeps this many times finer than the level before (odd, so
that each fine capsule lies inside one of the level before)."""
REFINE_LEVELS = 2
"""Levels after the coarse one. A sweep's capsules are padded by half its sample step (0.125 mm
at the automata's default step, half the safety margin), so the coarse test finds arms
touching up to a step beyond the margin. Region pairs it finds touching with a sweep among
them are decided as with sweeps sampled 25 times finer (padding 0.005 mm at the default):
on a fully assigned 37-positioner plane the coarse padding blocked two positioners whose
targets are 1.12 mm apart (the collision threshold is 1.0 mm), and on a 19-positioner one a
target 0.0079 mm from the margin around a neighbour's alpha arm needed the second level."""
STANDING_LEVELS = 4
"""Levels after the coarse one for a sweep against a region that stands (a waypoint, or a
static neighbour): 625 times finer, padding 0.0002 mm at the default step. Every
coordination ends with each positioner arriving next to neighbours standing at their
targets, and targets count as clear by the exact test however near the margin: on a
19-positioner plane two targets 0.0026 mm clear of it blocked each other's arrival at 25
times. A standing side has one capsule, so each level costs about what the last did; where
both move, the supervisor can order the moves instead, and five times more capsules per
level on each side make deeper levels cost far more."""


def _groups(capsules, arms_per_sample: int):
    """The capsules of each (region, arm) as a group: its order (capsules sorted by group),
    CSR offsets, and a bounding capsule — the group's middle capsule with a radius grown by
    how far any capsule of the group strays from it (the larger end-point distance bounds
    the Hausdorff distance between two segments). Capsules come a sample at a time, one per
    arm, so a capsule's arm is its position modulo ``arms_per_sample``."""
    segments, radius, labels = capsules
    arms = np.arange(labels.size) % arms_per_sample
    key = labels * arms_per_sample + arms
    order = np.argsort(key, kind="stable")
    key_sorted = key[order]
    starts = np.flatnonzero(np.r_[True, key_sorted[1:] != key_sorted[:-1]])
    offsets = np.r_[starts, key_sorted.size]
    middle = order[starts + (offsets[1:] - starts) // 2]
    owner = np.repeat(np.arange(starts.size), np.diff(offsets))
    stray = np.maximum(np.hypot(*(segments[order, 0] - segments[middle[owner], 0]).T),
                       np.hypot(*(segments[order, 1] - segments[middle[owner], 1]).T))
    grown = np.zeros(starts.size)
    np.maximum.at(grown, owner, stray + radius[order])
    return order, offsets, segments[middle], radius[middle], grown, labels[middle]


def _closer(seg_a, reach_a, seg_b, reach_b, a, b):
    """Which capsule pairs ``(a[k], b[k])`` are closer than their radii add up to, and the
    distances of their centre lines."""
    gap = segment_distance(seg_a[a, 0], seg_a[a, 1], seg_b[b, 0], seg_b[b, 1])
    return gap < reach_a[a] + reach_b[b], gap


def _near_pairs(seg_a, reach_a, seg_b, reach_b):
    """Index pairs of capsules closer than ``reach_a + reach_b`` (STRtree on B's lines, the
    exact segment distance), with that distance."""
    tree = shapely.STRtree(shapely.linestrings(seg_b))
    grow = reach_a + float(reach_b.max())
    low, high = seg_a.min(axis=1) - grow[:, None], seg_a.max(axis=1) + grow[:, None]
    found_a, found_b = tree.query(shapely.box(low[:, 0], low[:, 1], high[:, 0], high[:, 1]))
    out_a, out_b, out_gap = [], [], []
    for start in range(0, found_a.size, _CHUNK):
        a, b = found_a[start:start + _CHUNK], found_b[start:start + _CHUNK]
        near, gap = _closer(seg_a, reach_a, seg_b, reach_b, a, b)
        out_a.append(a[near])
        out_b.append(b[near])
        out_gap.append(gap[near])
    if not out_a:
        return np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(0)
    return np.concatenate(out_a), np.concatenate(out_b), np.concatenate(out_gap)


def _region_hits(capsules_a, capsules_b, arms_per_sample: int,
                 shape: tuple[int, int]) -> np.ndarray:
    """Boolean matrix: region r of A meets region s of B (some capsule of r is closer to some
    capsule of s than their radii add up to).

    ``capsules_*`` are ``(segments, radii, labels)``. Coarse first: each region's capsules of
    one arm are bounded by one capsule; bounding capsules apart clear the whole group pair, and
    middle capsules that meet decide it as a hit. Only the group pairs left in between have
    their capsules compared pair by pair — the same answer as comparing every pair. ``shape``:
    the matrix's, at least one more than the largest labels.
    """
    (seg_a, rad_a, label_a), (seg_b, rad_b, label_b) = capsules_a, capsules_b
    hits = np.zeros(shape, dtype=bool)
    if not (seg_a.size and seg_b.size):
        return hits
    order_a, offsets_a, mid_a, mid_rad_a, grown_a, region_a = _groups(capsules_a,
                                                                       arms_per_sample)
    order_b, offsets_b, mid_b, mid_rad_b, grown_b, region_b = _groups(capsules_b,
                                                                       arms_per_sample)
    ga, gb, gap = _near_pairs(mid_a, grown_a, mid_b, grown_b)
    sure = gap < mid_rad_a[ga] + mid_rad_b[gb]
    hits[region_a[ga[sure]], region_b[gb[sure]]] = True
    ga, gb = ga[~sure], gb[~sure]
    undecided = ~hits[region_a[ga], region_b[gb]]
    for a, b in _expand(ga[undecided], gb[undecided], order_a, offsets_a, order_b, offsets_b):
        near, _ = _closer(seg_a, rad_a, seg_b, rad_b, a, b)
        hits[label_a[a[near]], label_b[b[near]]] = True
    return hits


def _expand(ga, gb, order_a, offsets_a, order_b, offsets_b):
    """Every capsule pair of the group pairs ``(ga, gb)``, in chunks of about ``_CHUNK``."""
    size_a = offsets_a[ga + 1] - offsets_a[ga]
    size_b = offsets_b[gb + 1] - offsets_b[gb]
    counts = size_a * size_b
    ends = np.cumsum(counts)
    begin = 0
    while begin < ga.size:
        stop = int(np.searchsorted(ends, (ends[begin - 1] if begin else 0) + _CHUNK,
                                   side="right"))
        stop = max(stop, begin + 1)
        pick = np.arange(begin, stop)
        total = counts[pick]
        pair = np.repeat(pick, total)
        within = np.arange(total.sum()) - np.repeat(np.cumsum(total) - total, total)
        sb = size_b[pair]
        yield (order_a[offsets_a[ga[pair]] + within // sb],
               order_b[offsets_b[gb[pair]] + within % sb])
        begin = stop


def _subset(capsules, regions: np.ndarray):
    """The capsules of ``regions`` (their indices into ``capsules``)."""
    return np.flatnonzero(np.isin(capsules[2], regions))


def _shrunk(automaton: PositionerAutomaton, regions: np.ndarray, subdivide: int):
    """The capsules of ``regions`` with sweeps padded as at ``subdivide`` times finer
    sampling: the coarse samples are fine samples, so these capsules meeting is a fine hit."""
    segments, _, labels = automaton.region_capsules
    keep = _subset(automaton.region_capsules, regions)
    return segments[keep], automaton.fine_radius(keep, subdivide), labels[keep]


def _fine_gaps(fine_a, fine_b) -> np.ndarray:
    """For capsule pairs given by their fine capsules (``(segments (P, u, 2, 2), radii
    (P,))`` each side), the distances of the fine centre lines: ``(P, u, v)``."""
    (seg_a, _), (seg_b, _) = fine_a, fine_b
    out = np.empty((seg_a.shape[0], seg_a.shape[1], seg_b.shape[1]))
    size = max(1, _CHUNK // (seg_a.shape[1] * seg_b.shape[1]))
    for begin in range(0, seg_a.shape[0], size):
        a, b = seg_a[begin:begin + size, :, None], seg_b[begin:begin + size, None, :]
        out[begin:begin + size] = segment_distance(a[..., 0, :], a[..., 1, :],
                                                   b[..., 0, :], b[..., 1, :])
    return out


def _radius_at(automaton: PositionerAutomaton | None, capsules, index, subdivide: int):
    """The radii of capsules ``index`` padded as at ``subdivide`` times finer sampling
    (static capsules keep theirs)."""
    if automaton is None:
        return capsules[1][index]
    return automaton.fine_radius(index, subdivide)


def _refined(hits: np.ndarray, automaton_a: PositionerAutomaton,
             automaton_b: PositionerAutomaton | None, static_capsules=None) -> np.ndarray:
    """``hits`` (regions of A by regions of B, or by the static capsules' labels when
    ``automaton_b`` is None) decided as with every sweep sampled finer — ``REFINE_FACTOR **
    REFINE_LEVELS`` times where both regions are sweeps, ``REFINE_FACTOR ** STANDING_LEVELS``
    times where one stands (a waypoint or a static neighbour) — the fine work only where the
    coarse test hits.

    Only hits with a sweep among them can change. Those whose coarse samples meet at the
    finest padding stay (coarse samples are fine samples). For the rest, every coarse capsule
    pair that meets is replaced by the capsules of the first level inside it
    (:meth:`~models.automata.PositionerAutomaton.finer_capsules`; a standing side stays one
    capsule); a pair of those that meets at the finest padding decides its region pair as a
    hit, and the others that meet are replaced by the capsules of the next level inside
    them, and so on. Capsules of a level meet only inside capsules of the level before that
    do, so this is the finest test's answer. Each region pair's closest coarse capsule pair
    goes first: it decides most of them."""
    sides = (automaton_a, automaton_a.region_capsules), (automaton_b, (
        static_capsules if automaton_b is None else automaton_b.region_capsules))
    swept_a = np.arange(hits.shape[0]) >= automaton_a.waypoints.shape[0]
    swept_b = (np.zeros(hits.shape[1], dtype=bool) if automaton_b is None
               else np.arange(hits.shape[1]) >= automaton_b.waypoints.shape[0])
    out = hits.copy()
    for moves in ((True, True), (True, False), (False, True)):
        kind = hits & (swept_a == moves[0])[:, None] & (swept_b == moves[1])[None, :]
        levels = REFINE_LEVELS if all(moves) else STANDING_LEVELS
        _refine_kind(out, kind, sides, moves, levels)
    return out


def _refine_kind(out: np.ndarray, kind: np.ndarray, sides, moves: tuple[bool, bool],
                 levels: int) -> None:
    """:func:`_refined` for the region pairs ``kind`` of one kind (which sides are sweeps:
    ``moves``), ``levels`` levels deep, written into ``out``."""
    (automaton_a, capsules_a), (automaton_b, capsules_b) = sides
    r, s = _doubtful(kind, automaton_a, automaton_b, capsules_b, REFINE_FACTOR ** levels)
    if r.size == 0:
        return
    ca, cb, gap = _meeting_capsules(kind, r, s, capsules_a, capsules_b)
    out[r, s] = False
    region = capsules_a[2][ca] * kind.shape[1] + capsules_b[2][cb]
    order = np.lexsort((gap, region))
    closest = order[np.r_[True, region[order][1:] != region[order][:-1]]]
    _descend(out, sides, moves, levels, ca[closest], cb[closest])
    left = ~out.reshape(-1)[region]
    left[closest] = False
    _descend(out, sides, moves, levels, ca[left], cb[left])


def _descend(out: np.ndarray, sides, moves: tuple[bool, bool], levels: int, ca: np.ndarray,
             cb: np.ndarray) -> None:
    """Mark in ``out`` the region pairs whose coarse capsule pairs ``(ca, cb)`` hold, level
    by level down to ``levels``, fine capsules that meet at the finest padding (a side that
    does not move, ``moves``, keeps its one capsule)."""
    (automaton_a, capsules_a), (automaton_b, capsules_b) = sides
    finest = REFINE_FACTOR ** levels
    sure = (_radius_at(automaton_a, capsules_a, ca, finest)
            + _radius_at(automaton_b, capsules_b, cb, finest))
    start = np.zeros(ca.size, dtype=np.int64)       # fine offsets at the level before
    _descend_from(out, sides, moves, levels, 1, (ca, cb, start, start, sure))


def _descend_from(out: np.ndarray, sides, moves: tuple[bool, bool], levels: int, level: int,
                  pairs) -> None:
    """:func:`_descend` from ``level`` on, for capsule ``pairs`` ``(ca, cb, at_a, at_b,
    sure)``: the capsules of that level inside them, at most ``_CHUNK`` pairs at a time,
    depth first (what meets at a level can be many times what met at the one before)."""
    (automaton_a, capsules_a), (automaton_b, capsules_b) = sides
    m_a, m_b = (REFINE_FACTOR if moving else 1 for moving in moves)
    for begin in range(0, pairs[0].size, _CHUNK):
        ca, cb, at_a, at_b, sure = (x[begin:begin + _CHUNK] for x in pairs)
        fine_a = _fine_once(automaton_a, capsules_a, ca, at_a, m_a, level)
        fine_b = _fine_once(automaton_b, capsules_b, cb, at_b, m_b, level)
        gap = _fine_gaps(fine_a, fine_b)
        decided = (gap < sure[:, None, None]).any(axis=(1, 2))
        out[capsules_a[2][ca[decided]], capsules_b[2][cb[decided]]] = True
        if level == levels:
            continue
        meet = gap < (fine_a[1] + fine_b[1])[:, None, None]
        meet &= ~out[capsules_a[2][ca], capsules_b[2][cb]][:, None, None]
        p, u, v = np.nonzero(meet)
        if p.size:
            _descend_from(out, sides, moves, levels, level + 1,
                          (ca[p], cb[p], at_a[p] * m_a + u - m_a // 2,
                           at_b[p] * m_b + v - m_b // 2, sure[p]))


def _fine_once(automaton: PositionerAutomaton | None, capsules, index, at, factor: int,
               level: int):
    """The capsules of level ``level`` inside capsules ``index`` around their fine offsets
    ``at`` of the level before (``factor`` per level; 1: the capsules themselves), each
    distinct (capsule, offset) built once: ``(segments (P, factor, 2, 2), radii (P,))``."""
    if automaton is None or factor == 1:     # static or standing capsules stay themselves
        return capsules[0][index][:, None], capsules[1][index]
    span = factor ** (level - 1)               # offsets at the level before: |at| <= span / 2
    distinct_key, back = np.unique(index * (span + 1) + at + span // 2, return_inverse=True)
    distinct = np.stack([distinct_key // (span + 1), distinct_key % (span + 1) - span // 2],
                        axis=1)
    back = back.reshape(-1)
    offsets = distinct[:, 1:] * factor + np.arange(-(factor // 2), factor // 2 + 1)
    segments, radius = automaton.finer_capsules(distinct[:, 0], factor ** level, offsets)
    return segments[back], radius[back]


def _meeting_capsules(hits, r, s, capsules_a, capsules_b):
    """The coarse capsule pairs (indices into each side's capsules) that meet, within the
    region pairs ``(r, s)``, with the distances of their centre lines."""
    (seg_a, rad_a, label_a), (seg_b, rad_b, label_b) = capsules_a, capsules_b
    pick_a = _subset(capsules_a, np.unique(r))
    pick_b = _subset(capsules_b, np.unique(s))
    ca, cb, gap = _near_pairs(seg_a[pick_a], rad_a[pick_a], seg_b[pick_b], rad_b[pick_b])
    ca, cb = pick_a[ca], pick_b[cb]
    wanted = np.zeros(hits.shape, dtype=bool)
    wanted[r, s] = True
    keep = wanted[label_a[ca], label_b[cb]]
    return ca[keep], cb[keep], gap[keep]


def _doubtful(kind: np.ndarray, automaton_a: PositionerAutomaton,
              automaton_b: PositionerAutomaton | None, capsules_b, subdivide: int):
    """The region pairs of ``kind`` whose coarse samples do not meet at the padding of
    ``subdivide`` times finer sampling (``(rows, columns)``): only they may be cleared
    finer. ``capsules_b``: B's capsules (the static ones when ``automaton_b`` is None)."""
    r, s = np.nonzero(kind)
    if r.size == 0:
        return r, s
    core_b = (capsules_b if automaton_b is None
              else _shrunk(automaton_b, np.unique(s), subdivide))
    core = _region_hits(_shrunk(automaton_a, np.unique(r), subdivide), core_b,
                        len(automaton_a.spec.colliding_arms), kind.shape)
    doubtful = ~core[r, s]
    return r[doubtful], s[doubtful]


def collision_mask(automaton_i: PositionerAutomaton, automaton_j: PositionerAutomaton
                   ) -> np.ndarray:
    """``(n_i, n_j)`` boolean matrix: state s of i and state t of j collide (the regions'
    capsules meet; for a sweep, at the finest level: :data:`REFINE_LEVELS`, or
    :data:`STANDING_LEVELS` against a waypoint)."""
    shape = (automaton_i.n_regions, automaton_j.n_regions)
    hits = _region_hits(automaton_i.region_capsules, automaton_j.region_capsules,
                        len(automaton_i.spec.colliding_arms), shape)
    hits = _refined(hits, automaton_i, automaton_j)
    return hits[np.ix_(automaton_i.state_region, automaton_j.state_region)]


MASK_THREADS = 2
"""Threads that measure a plane's pair masks at once (at most the cores): numpy's and
shapely's kernels release the GIL, and two threads measured the 231 masks of a
37-positioner plane in 3.0–3.9 s against 5.0–6.0 s in one (2 cores)."""


def collision_masks(pairs: list[tuple[PositionerAutomaton, PositionerAutomaton]],
                    threads: int | None = None) -> list[np.ndarray]:
    """:func:`collision_mask` of each pair of automata, in order, measured by ``threads``
    threads (default :data:`MASK_THREADS`, at most the cores). Each mask is the same as
    alone: the threads share nothing but the automata's cached geometry, which must be
    built first (:attr:`~models.automata.PositionerAutomaton.region_capsules`)."""
    threads = min(MASK_THREADS, os.cpu_count() or 1) if threads is None else threads
    if threads < 1:
        raise ValueError(f"threads must be at least 1, got {threads}")
    for a, b in pairs:
        _ = a.region_capsules, b.region_capsules    # (a cached_property: built here, once)
    if threads == 1 or len(pairs) < 2:
        return [collision_mask(a, b) for a, b in pairs]
    with ThreadPoolExecutor(threads) as pool:
        return list(pool.map(lambda pair: collision_mask(*pair), pairs))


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
    segments = arm_segments(spec, focal_plane.centers[static], home[:, 0], home[:, 1])
    radius = np.array([spec.w1_mm, spec.w2_mm]) / 2 + spec.safety_mm
    static_capsules = (np.ascontiguousarray(segments[:, arms].reshape(-1, 2, 2)),
                       np.tile(radius[arms], static.size), np.zeros(static.size * len(arms),
                                                                    np.int64))
    hits = _region_hits(automaton_i.region_capsules, static_capsules, len(arms),
                        (automaton_i.n_regions, 1))
    blocked = np.asarray(_refined(hits, automaton_i, None, static_capsules).any(axis=1))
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
