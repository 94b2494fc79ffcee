"""Simplifying a plan's paths within the collision margin.

A lattice plan (:mod:`models.lattice`) moves each joint at full speed or not at all, step by
step, so its paths zigzag: many knots, many speed changes. :func:`simplify_paths` replaces
each robot's path by fewer straight joint-space pieces over the same times (a
Ramer–Douglas–Peucker simplification of ``(time, alpha, beta)`` with a tolerance in joint
degrees), keeps the change only where it stays clear of every neighbour in continuous time
(:func:`models.sweep.clear_throughout` between frames), and tries a smaller tolerance where
it does not. Times stay as they are, so the plan's duration does not change; the pieces are
straight lines between poses of the path at the same times, so no joint moves faster than
before.
"""

from __future__ import annotations

import numpy as np

from models.focal_plane import FocalPlane
from models.geometry import clearance
from models.sweep import clear_throughout

__all__ = ["SIMPLIFY_TOLERANCES_DEG", "blocked_steps", "path_clear", "simplified_knots",
           "simplify_paths"]

SIMPLIFY_TOLERANCES_DEG = (10.0, 5.0, 2.0, 0.5)
"""Joint-space tolerances tried in turn for each robot (the first whose path stays clear).
Measured on an SDSS-V plane of 127 robots: knots 875 → 538 with 10° alone, 671 with 2°
alone, 834 with 0.5° alone, 515 with all four in turn (0.23 s)."""


def simplified_knots(path: np.ndarray, tolerance_deg: float) -> np.ndarray:
    """Frame indices of ``path`` (``(frames, 2)`` degrees, one per frame) that a piecewise
    linear path through them keeps within ``tolerance_deg`` of every frame's pose, at the
    same times (Ramer–Douglas–Peucker in time and joint space).

    Examples
    --------
    >>> path = np.array([[0, 0], [1, 0], [2, 0], [2, 1], [2, 2]], dtype=float)
    >>> simplified_knots(path, 0.1).tolist()
    [0, 2, 4]
    """
    keep = [0, len(path) - 1]
    stack = [(0, len(path) - 1)]
    while stack:
        a, b = stack.pop()
        if b - a < 2:
            continue
        share = (np.arange(a + 1, b) - a) / (b - a)
        chord = path[a] + share[:, None] * (path[b] - path[a])
        deviation = np.abs(path[a + 1:b] - chord).max(axis=1)
        worst = int(np.argmax(deviation))
        if deviation[worst] > tolerance_deg:
            k = a + 1 + worst
            keep.append(k)
            stack += [(a, k), (k, b)]
    return np.unique(keep)


def simplify_paths(plane: FocalPlane, trajectory: np.ndarray, robots,
                   tolerances=SIMPLIFY_TOLERANCES_DEG) -> np.ndarray:
    """``trajectory`` (``(frames, n, 2)``) with the paths of ``robots`` simplified, one robot
    after the other, each change kept only where it stays clear of every neighbour (at the
    frames and between them, both moving)."""
    out = np.array(trajectory, dtype=float)
    for i in np.asarray(robots, dtype=np.int64).tolist():
        for tolerance in tolerances:
            keep = simplified_knots(out[:, i], tolerance)
            frames = np.arange(len(out))
            path = np.column_stack([np.interp(frames, keep, out[keep, i, k]) for k in (0, 1)])
            if path_clear(plane, out, i, path):
                out[:, i] = path
                break
    return out


def path_clear(plane: FocalPlane, trajectory: np.ndarray, i: int, path: np.ndarray) -> bool:
    """Whether robot ``i`` on ``path`` stays clear of its neighbours on ``trajectory``
    wherever it differs from its own frames there (elsewhere nothing changed)."""
    return not blocked_steps(plane, trajectory, i, path).size


def blocked_steps(plane: FocalPlane, trajectory: np.ndarray, i: int,
                  path: np.ndarray) -> np.ndarray:
    """The steps (frame ``f`` to ``f + 1``) in which robot ``i`` on ``path`` is not certified
    clear of its neighbours on ``trajectory``, in continuous time; only steps where ``path``
    differs from the robot's own frames are checked (elsewhere nothing changed)."""
    changed = np.abs(path - trajectory[:, i]).max(axis=1) > 0
    steps = np.flatnonzero(changed[:-1] | changed[1:])        # frame f to f + 1
    j = plane.neighbours_of(i)
    k = j.size
    if not steps.size or not k:
        return np.zeros(0, dtype=np.int64)
    spec, d_c = plane.spec, 2 * plane.spec.safety_mm
    frames = np.union1d(steps, steps + 1)
    ci, cj = plane.centers[i], plane.centers[j]
    gap = clearance(spec, ci, path[frames][:, None], cj[None], trajectory[frames][:, j])
    at = {f: r for r, f in enumerate(frames.tolist())}
    g0 = gap[[at[f] for f in steps.tolist()]].reshape(-1)
    g1 = gap[[at[f + 1] for f in steps.tolist()]].reshape(-1)
    start_i = np.repeat(path[steps], k, axis=0)
    end_i = np.repeat(path[steps + 1], k, axis=0)
    start_j = trajectory[steps][:, j].reshape(-1, 2)
    end_j = trajectory[steps + 1][:, j].reshape(-1, 2)
    clear = (g0 >= d_c) & (g1 >= d_c)
    clear[clear] = clear_throughout(
        spec, np.broadcast_to(ci, start_i.shape)[clear], start_i[clear], end_i[clear],
        np.tile(cj, (steps.size, 1))[clear], start_j[clear], end_j[clear], d_c,
        ends=(g0[clear], g1[clear]))
    return steps[~clear.reshape(steps.size, k).all(axis=1)]
