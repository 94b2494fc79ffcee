"""Two positioners among still neighbours: a coupled search of their joint spaces.

Some pairs cannot be placed one after the other: each one's target pose is in the other's
way, whichever goes first (a target pose over the other's home, or an arm across the other's
only way out). :func:`pair_path_among_still` searches the product of the two joint grids
(A*, both positioners moving at once or one at a time, least plan time) with every other
positioner standing still.

Safety between grid nodes: against the still neighbours, a cell of one positioner is free
only with a clearance margin of the most its arms move within half a cell
(:func:`models.cspace.cell_margin_mm`), so every pose on an edge between free cells is clear
of them. Between the two, an edge (both moving linearly for the same time) is accepted when
the certified continuous-time bound of :func:`models.sweep.swept_clearance` stays above the
collision distance: cheaply, from the clearances at its two nodes and the arms'
displacements, and refined only for the tight edges. For an avoidance-zone envelope the
pair's own clearance is that of its capsule hull (:func:`models.geometry.capsule_hull`),
which covers every zone. The ends join the grid by straight
moves, one positioner at a time, checked densely.
"""

from __future__ import annotations

import heapq
import itertools
import weakref

import numpy as np
from scipy.sparse.csgraph import dijkstra

from models.automata import sweep_samples
from models.cspace import cell_margin_mm, clear_of, corner_cells, grid_graph, joint_grid
from models.focal_plane import FocalPlane
from models.geometry import capsule_hull, clearance, move_seconds
from models.sweep import SWEEP_TOLERANCE_MM, comes_below, step_displacement_mm, swept_clearance

__all__ = ["PAIR_STEP_DEG", "pair_path_among_still"]

PAIR_STEP_DEG = 2.0
"""Grid cell of the coupled search (degrees in both joints of both positioners)."""

MAX_EXPANSIONS = 1_500
"""Nodes the search expands before it gives up (a bound on its time: up to about 1.5 ms each)."""

_GREED = 2.0
"""Weight of the estimate (weighted A*): the plan found takes at most twice the grid's least
time, and the search does not widen over the many paths of nearly equal time that a grid of
joint steps at different speeds has."""

_END_STEP_MM = 0.05
"""Sampling of the straight moves that join the ends to the grid."""

_MOVES = np.array([m for m in itertools.product((-1, 0, 1), repeat=4) if any(m)])
"""Moves of a node: each joint of each positioner one cell either way or still."""


_REMEMBERED: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()
"""Searches and cell masks made, per focal plane: the rounds of a reverse plan and the
searches of one placement ask for the same ones again."""

_MAX_REMEMBERED = 256


def _remembered(focal_plane: FocalPlane, key, compute):
    """``compute()`` for ``key`` of ``focal_plane``, made once (at most
    :data:`_MAX_REMEMBERED` kept per plane)."""
    known = _REMEMBERED.setdefault(focal_plane, {})
    if key not in known:
        if len(known) >= _MAX_REMEMBERED:
            known.clear()
        known[key] = compute()
    return known[key]


def _clear_of_one(focal_plane, p: int, grid: np.ndarray, q: int, pose_q, margin_mm: float,
                  shape) -> np.ndarray:
    """The cells of ``p``'s grid clear of neighbour ``q`` standing at ``pose_q``, remembered
    per focal plane: the searches of one placement ask for the same neighbours again."""
    key = ("cells", p, q, np.asarray(pose_q, float).tobytes(), grid.shape, margin_mm)
    return _remembered(focal_plane, key, lambda: clear_of(
        focal_plane, p, grid, np.array([q]), np.asarray([pose_q], float),
        margin_mm).reshape(shape))


class _Grid:
    """One positioner's grid: its joint values, and which cells keep the margin from its
    still neighbours (the pair's other member excluded)."""

    def __init__(self, focal_plane: FocalPlane, p: int, partner: int, poses, step_deg: float):
        self.alphas, self.betas, self.grid, step = joint_grid(focal_plane, p, step_deg)
        self.shape = (self.alphas.size, self.betas.size)
        self.margin_mm = cell_margin_mm(focal_plane.spec, step)
        self.others = np.array([q for q in focal_plane.neighbours_of(p).tolist()
                                if q != partner], dtype=np.int64)
        self.other_poses = np.asarray(poses, dtype=float)[self.others]
        self.free = np.ones(self.shape, dtype=bool)
        for q, pose_q in zip(self.others.tolist(), self.other_poses):
            self.free &= _clear_of_one(focal_plane, p, self.grid, q, pose_q, self.margin_mm,
                                       self.shape)
        self.spec = focal_plane.spec

    def times_to(self, cell) -> np.ndarray:
        """Least joint time from every cell to ``cell`` among the still neighbours alone
        (``inf`` where none): the partner only adds constraints, so this never
        overestimates."""
        graph = grid_graph(self.free.ravel(), *self.shape, self.grid, self.spec)
        times = dijkstra(graph, indices=cell[0] * self.shape[1] + cell[1])
        return times.reshape(self.shape)

    def pose(self, cell) -> np.ndarray:
        return np.array([self.alphas[cell[0]], self.betas[cell[1]]])

    def near(self, pose) -> list[tuple[int, int]]:
        """The free cells at the corners of the grid square holding ``pose``."""
        return [c for c in corner_cells(self.alphas, self.betas, pose) if self.free[c]]


def pair_path_among_still(focal_plane: FocalPlane, p: int, q: int, starts, goals, poses,
                          step_deg: float = PAIR_STEP_DEG) -> np.ndarray | None:
    """A coordinated path of positioners ``p`` and ``q`` from ``starts`` to ``goals`` (two
    poses each) while every other positioner stands at ``poses``, or None when the search
    finds none within :data:`MAX_EXPANSIONS` nodes.

    Returns knots ``(k, 2, 2)``: at each knot the poses of ``p`` and ``q``; both move linearly
    from one knot to the next over the same time, and every pose on the way keeps
    ``2·safety_mm`` from every other arm.

    Examples
    --------
    >>> from models.focal_plane import hex_focal_plane
    >>> plane = hex_focal_plane(2)
    >>> home = np.asarray(plane.home_poses)
    >>> path = pair_path_among_still(plane, 0, 1, home, [(0.0, -90.0), (180.0, -90.0)], home)
    >>> path[0].tolist() == home.tolist(), path[-1].tolist()
    (True, [[0.0, -90.0], [180.0, -90.0]])
    """
    starts, goals = np.asarray(starts, dtype=float), np.asarray(goals, dtype=float)
    poses = np.asarray(poses, dtype=float)
    around = np.union1d(focal_plane.neighbours_of(p), focal_plane.neighbours_of(q))
    key = (p, q, starts.tobytes(), goals.tobytes(), poses[around].tobytes(), step_deg)
    return _remembered(focal_plane, key,
                       lambda: _search(focal_plane, p, q, starts, goals, poses, step_deg))


def _search(focal_plane, p, q, starts, goals, poses, step_deg):
    spec, centers = focal_plane.spec, focal_plane.centers
    gp = _Grid(focal_plane, p, q, poses, step_deg)
    gq = _Grid(focal_plane, q, p, poses, step_deg)
    d_c = 2 * spec.safety_mm
    entry = _join(focal_plane, (p, q), (gp, gq), starts, poses)
    exit_ = _join(focal_plane, (p, q), (gp, gq), goals, poses)
    if entry is None or exit_ is None:
        return None
    (cell_p, cell_q), lead_in = entry
    (goal_p, goal_q), lead_out = exit_
    to_goal_p, to_goal_q = gp.times_to(goal_p), gq.times_to(goal_q)

    def estimate(node) -> tuple[float, float]:
        """The slower positioner's least time to its goal among the still neighbours
        (admissible), and the sum of both, which breaks the ties of the first."""
        tp, tq = to_goal_p[node[0], node[1]], to_goal_q[node[2], node[3]]
        return float(max(tp, tq)), float(tp + tq)

    start, goal = (*cell_p, *cell_q), (*goal_p, *goal_q)
    shape = np.array([*gp.shape, *gq.shape])
    came: dict = {start: None}
    cost = {start: 0.0}
    # the pair's own clearance by the capsule hull of an avoidance-zone envelope: it covers
    # every zone (conservative) and costs a fraction of the zone kernel, which the many
    # edges of a search cannot afford (a failed MOONS search took 30 s with zones)
    pair_spec = capsule_hull(spec)

    def pair_gap(pose_p, pose_q) -> np.ndarray:
        return np.atleast_1d(clearance(pair_spec, centers[p], pose_p, centers[q], pose_q))

    gap = {start: float(pair_gap(gp.pose(cell_p), gq.pose(cell_q))[0])}
    frontier = [(_GREED * estimate(start)[0], estimate(start)[1], 0.0, start)]
    for _ in range(MAX_EXPANSIONS):
        if not frontier:
            return None
        _, _, g, node = heapq.heappop(frontier)
        if node == goal:
            cells = _walk(came, node)
            knots = [np.array([gp.pose(c[:2]), gq.pose(c[2:])]) for c in cells]
            return np.array([*lead_in, *knots[1:], *lead_out[::-1][1:]])
        if g > cost[node]:
            continue
        nxt = _moves(node, shape, gp, gq)
        nxt = nxt[np.isfinite(to_goal_p[nxt[:, 0], nxt[:, 1]])
                  & np.isfinite(to_goal_q[nxt[:, 2], nxt[:, 3]])]
        if not nxt.shape[0]:
            continue
        here_p, here_q = gp.pose(node[:2]), gq.pose(node[2:])
        pose_p = np.column_stack([gp.alphas[nxt[:, 0]], gp.betas[nxt[:, 1]]])
        pose_q = np.column_stack([gq.alphas[nxt[:, 2]], gq.betas[nxt[:, 3]]])
        ends = pair_gap(pose_p, pose_q)
        ok = _edges_clear(pair_spec, centers[[p, q]], (here_p, pose_p), (here_q, pose_q),
                          gap[node], ends, d_c)
        steps = np.maximum(move_seconds(spec, here_p, pose_p),
                           move_seconds(spec, here_q, pose_q))
        for move, step, end in zip(map(tuple, nxt[ok].tolist()), steps[ok], ends[ok]):
            total = g + float(step)
            if total < cost.get(move, np.inf):
                cost[move] = total
                came[move] = node
                gap[move] = float(end)
                slowest, every = estimate(move)
                # rounded: sums of step times differ in the last bits, and the tie-break by
                # the sum of every joint's remaining time must see equal times as equal
                heapq.heappush(frontier, (round(total + _GREED * slowest, 9), every, total,
                                          move))
    return None


def _edges_clear(spec, centers, moves_p, moves_q, start_gap: float, ends: np.ndarray,
                 d_c: float) -> np.ndarray:
    """Whether the pair stays above ``d_c`` along each edge: the bound from both ends'
    clearances and the displacements, else the refined bound of the sweep."""
    (here_p, pose_p), (here_q, pose_q) = moves_p, moves_q
    reach = (step_displacement_mm(spec, here_p, pose_p)
             + step_displacement_mm(spec, here_q, pose_q))
    ok = (start_gap + ends - reach) / 2 > d_c
    # the sweep certifies its threshold to within SWEEP_TOLERANCE_MM: ask that much more
    above = d_c + SWEEP_TOLERANCE_MM
    tight = np.flatnonzero(~ok & (ends > above))
    if tight.size:
        m = tight.size
        swept = swept_clearance(spec, np.repeat(centers[:1], m, axis=0),
                                np.repeat(here_p[None], m, axis=0), pose_p[tight],
                                np.repeat(centers[1:], m, axis=0),
                                np.repeat(here_q[None], m, axis=0), pose_q[tight], above)
        ok[tight] = ~comes_below(ends[tight], swept, above)
    return ok


def _moves(node, shape, gp: _Grid, gq: _Grid) -> np.ndarray:
    """The neighbouring nodes inside both grids whose cells are free."""
    nxt = np.asarray(node) + _MOVES
    inside = ((nxt >= 0) & (nxt < shape)).all(axis=1)
    nxt = nxt[inside]
    free = gp.free[nxt[:, 0], nxt[:, 1]] & gq.free[nxt[:, 2], nxt[:, 3]]
    return nxt[free]


def _walk(came: dict, node) -> list:
    cells = [node]
    while came[cells[-1]] is not None:
        cells.append(came[cells[-1]])
    return cells[::-1]


def _join(focal_plane, pair, grids, ends, poses):
    """Grid cells for both positioners near ``ends`` and the knots that join them, one
    positioner moving at a time (the first with the second at its end pose, then the second
    with the first on its cell): ``((cell_p, cell_q), knots)`` or None."""
    (p, q), (gp, gq) = pair, grids
    need = 2 * focal_plane.spec.safety_mm
    for cell_p in gp.near(ends[0]):
        pose_p = gp.pose(cell_p)
        if not _straight_clear(focal_plane, p, ends[0], pose_p, gp, q, ends[1], need):
            continue
        for cell_q in gq.near(ends[1]):
            pose_q = gq.pose(cell_q)
            if _straight_clear(focal_plane, q, ends[1], pose_q, gq, p, pose_p, need):
                knots = [np.array([ends[0], ends[1]]), np.array([pose_p, ends[1]]),
                         np.array([pose_p, pose_q])]
                return (cell_p, cell_q), knots
    return None


def _straight_clear(focal_plane, p, a, b, grid: _Grid, partner: int, partner_pose,
                    need: float) -> bool:
    """Whether ``p`` moving straight from ``a`` to ``b`` keeps clear of its still neighbours
    and of ``partner`` standing at ``partner_pose``."""
    # no arm point moves more than _END_STEP_MM between samples: clearing the distance by
    # that much at every sample keeps it clear between them
    samples = sweep_samples(focal_plane.spec, a, b, _END_STEP_MM)
    if not clear_of(focal_plane, p, samples, grid.others, grid.other_poses,
                    _END_STEP_MM).all():
        return False
    gap = clearance(focal_plane.spec, focal_plane.centers[p], samples,
                    focal_plane.centers[partner], partner_pose)
    return bool((gap > need + _END_STEP_MM).all())
