"""One positioner among still neighbours: a collision-free path through its joint space.

When every neighbour stands still (at its target or at home), a positioner's free poses are a
region of the (alpha, beta) rectangle, and a path exists exactly when home and the target lie
in one connected part of it. :func:`path_among_still` searches that region on a grid of
``step_deg`` cells, 8-connected, for the path of least joint time (Dijkstra on the spec's joint
speeds). A cell counts as free only when its clearance exceeds the collision distance by
:func:`cell_margin_mm` — the most any arm point moves within half a cell in each joint — so
every pose on a grid edge between two free cells is clear (clearance changes by at most the
arms' displacement). The ends are joined to the grid by straight joint moves checked densely.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

from models.automata import max_displacement_mm, sweep_samples
from models.focal_plane import FocalPlane
from models.geometry import arm_segments, move_seconds, segments_clear

__all__ = ["DEFAULT_STEP_DEG", "cell_margin_mm", "clear_of", "corner_cells", "grid_graph",
           "joint_grid", "path_among_still"]

DEFAULT_STEP_DEG = 2.0
"""Grid cell of the joint-space search (degrees in both joints)."""

_END_STEP_MM = 0.05
"""Sampling of the straight moves that join the ends to the grid."""


def cell_margin_mm(spec, step_deg: float) -> float:
    """Extra clearance a free cell needs so that the grid edges out of it are clear."""
    return max_displacement_mm(spec, (step_deg / 2, step_deg / 2))


def clear_of(focal_plane: FocalPlane, p: int, poses_p: np.ndarray, others: np.ndarray,
           other_poses: np.ndarray, extra_mm: float) -> np.ndarray:
    """Whether each pose of ``p`` keeps ``2·safety + extra_mm`` from every other positioner."""
    spec, centers = focal_plane.spec, focal_plane.centers
    ok = np.ones(poses_p.shape[0], dtype=bool)
    arms_p = arm_segments(spec, centers[p], poses_p[:, 0], poses_p[:, 1])   # once for all q
    for q, pose_q in zip(others.tolist(), other_poses):
        arms_q = np.broadcast_to(arm_segments(spec, centers[q], pose_q[0], pose_q[1]),
                                 arms_p.shape)
        ok &= segments_clear(spec, arms_p, arms_q, 2 * spec.safety_mm + extra_mm)
    return ok


def _segment_clear(focal_plane, p, a, b, others, other_poses) -> bool:
    samples = sweep_samples(focal_plane.spec, a, b, _END_STEP_MM)
    return bool(clear_of(focal_plane, p, samples, others, other_poses, 0.0).all())


def path_among_still(focal_plane: FocalPlane, p: int, start, goal, poses,
                     step_deg: float = DEFAULT_STEP_DEG) -> np.ndarray | None:
    """Waypoints ``(alpha_deg, beta_deg)`` from ``start`` to ``goal`` for positioner ``p``
    while every other positioner stands at ``poses[q]``, or None when the grid has no path.

    Moving linearly between consecutive waypoints keeps every arm at least ``2·safety_mm``
    from every neighbour. ``poses`` holds one pose per positioner (``p``'s is ignored).

    Examples
    --------
    >>> from models.focal_plane import hex_focal_plane
    >>> plane = hex_focal_plane(2)
    >>> home = np.asarray(plane.home_poses)
    >>> path = path_among_still(plane, 0, home[0], (60.0, -90.0), home)
    >>> path[0].tolist(), path[-1].tolist()
    ([0.0, -180.0], [60.0, -90.0])
    """
    spec = focal_plane.spec
    start, goal = np.asarray(start, dtype=float), np.asarray(goal, dtype=float)
    others = focal_plane.neighbours_of(p)
    other_poses = np.asarray(poses, dtype=float)[others]
    if np.abs(goal - start).max() < 1e-12:      # the cheap answers before the grid
        return np.array([start, goal])
    if _segment_clear(focal_plane, p, start, goal, others, other_poses):
        return np.array([start, goal])
    alphas, betas, grid, step = joint_grid(focal_plane, p, step_deg)
    free = clear_of(focal_plane, p, grid, others, other_poses, cell_margin_mm(spec, step))
    entries = _joins(focal_plane, p, start, grid, free, alphas, betas, others, other_poses)
    exits = _joins(focal_plane, p, goal, grid, free, alphas, betas, others, other_poses)
    if not entries or not exits:
        return None
    graph = grid_graph(free, alphas.size, betas.size, grid, spec)
    source = np.array(entries)
    times, predecessor, origin = dijkstra(graph, indices=source, return_predecessors=True,
                                          min_only=True)
    best = min(exits, key=lambda c: times[c])
    if not np.isfinite(times[best]):
        return None
    cells = [best]
    while predecessor[cells[-1]] >= 0:
        cells.append(int(predecessor[cells[-1]]))
    cells.reverse()
    return _simplify(np.vstack([start, grid[cells], goal]))


def joint_grid(focal_plane: FocalPlane, p: int, step_deg: float):
    """Positioner ``p``'s joint grid over its limits, cells at most ``step_deg`` wide:
    ``(alphas, betas, grid, step)`` with ``grid`` the ``(alphas × betas, 2)`` poses (alpha
    major) and ``step`` the wider cell side."""
    (a0, a1), (b0, b1) = focal_plane.joint_limits[p].tolist()
    alphas = np.linspace(a0, a1, max(2, math.ceil((a1 - a0) / step_deg) + 1))
    betas = np.linspace(b0, b1, max(2, math.ceil((b1 - b0) / step_deg) + 1))
    grid = np.stack(np.meshgrid(alphas, betas, indexing="ij"), axis=-1).reshape(-1, 2)
    return alphas, betas, grid, max(alphas[1] - alphas[0], betas[1] - betas[0])


def corner_cells(alphas: np.ndarray, betas: np.ndarray, pose) -> list[tuple[int, int]]:
    """The ``(alpha, beta)`` indices of the four grid corners around ``pose``."""
    ia = int(np.clip(np.searchsorted(alphas, pose[0]), 1, alphas.size - 1))
    ib = int(np.clip(np.searchsorted(betas, pose[1]), 1, betas.size - 1))
    return [(a, b) for a in (ia - 1, ia) for b in (ib - 1, ib)]


def _joins(focal_plane, p, pose, grid, free, alphas, betas, others, other_poses) -> list:
    """The free grid cells around ``pose`` that a straight clear move joins it to."""
    found = []
    for da, db in corner_cells(alphas, betas, pose):
        cell = da * betas.size + db
        if free[cell] and _segment_clear(focal_plane, p, pose, grid[cell], others, other_poses):
            found.append(cell)
    return found


def grid_graph(free: np.ndarray, na: int, nb: int, grid: np.ndarray, spec):
    """The sparse graph of 8-connected edges between free cells (``free`` flat over the
    ``na × nb`` grid of poses ``grid``), weighted by joint time."""
    index = np.arange(na * nb).reshape(na, nb)
    rows, cols = [], []
    for da, db in ((1, 0), (0, 1), (1, 1), (1, -1)):
        a_lo, a_hi = 0, na - da
        b_lo, b_hi = max(0, -db), nb - max(0, db)
        u = index[a_lo:a_hi, b_lo:b_hi].ravel()
        v = index[a_lo + da:a_hi + da, b_lo + db:b_hi + db].ravel()
        keep = free[u] & free[v]
        rows.append(u[keep])
        cols.append(v[keep])
    u, v = np.concatenate(rows), np.concatenate(cols)
    weight = move_seconds(spec, grid[u], grid[v])
    n = na * nb
    return coo_matrix((np.concatenate([weight, weight]), (np.concatenate([u, v]),
                                                          np.concatenate([v, u]))),
                      shape=(n, n)).tocsr()


def _simplify(path: np.ndarray) -> np.ndarray:
    """Drop the waypoints where a grid path goes straight on."""
    if path.shape[0] <= 2:
        return path
    keep = [0]
    for k in range(1, path.shape[0] - 1):
        d1 = path[k] - path[keep[-1]]
        d2 = path[k + 1] - path[k]
        cross = d1[0] * d2[1] - d1[1] * d2[0]
        if abs(cross) > 1e-9 or np.dot(d1, d2) < 0 or k in (1, path.shape[0] - 2):
            keep.append(k)
    keep.append(path.shape[0] - 1)
    return path[keep]
