"""Changing a certified plan's paths within the collision margin: checking, simplifying.

A lattice plan (:mod:`models.lattice`) moves each joint at full speed or not at all, step by
step, so its paths zigzag: many knots, many speed changes. :func:`simplify_paths` replaces
each robot's path by fewer straight joint-space pieces over the same times (a
Ramer–Douglas–Peucker simplification of ``(time, alpha, beta)`` with a tolerance in joint
degrees), keeps the change only where it stays clear of every neighbour in continuous time
(:func:`models.sweep.clear_throughout` between frames), and tries a smaller tolerance where
it does not. Times stay as they are, so the plan's duration does not change; the pieces are
straight lines between poses of the path at the same times, so no joint moves faster than
before.

:class:`CertifiedPaths` does the checking, here and for the retiming of
:mod:`models.acceleration`: a changed path is certified clear step by step, cheaply where it
stays near the certified plan (a bound from the plan's own clearances), exactly elsewhere.
:func:`blocked_steps` is the exact check alone, for one robot.
"""

from __future__ import annotations

import numpy as np

from models.focal_plane import FocalPlane
from models.geometry import arm_segments, clearance, segments_clearance
from models.sweep import clear_throughout, step_displacement_mm

__all__ = ["BOUND_CHUNK", "BOUND_SPAN", "SIMPLIFY_TOLERANCES_DEG", "CertifiedPaths",
           "blocked_pair_steps", "blocked_steps", "changed_steps", "simplified_knots",
           "simplify_paths"]

BOUND_CHUNK = 200_000
"""Frames × pairs whose clearances :class:`CertifiedPaths` computes at once."""
BOUND_SPAN = 4
"""Frames between the planned clearances :class:`CertifiedPaths` bounds a step from."""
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
    frames and between them, both moving; :class:`CertifiedPaths`)."""
    paths = CertifiedPaths(plane, trajectory)
    frames = np.arange(len(paths.out))
    for i in np.asarray(robots, dtype=np.int64).tolist():
        for tolerance in tolerances:
            keep = simplified_knots(paths.out[:, i], tolerance)
            path = np.column_stack([np.interp(frames, keep, paths.out[keep, i, k])
                                    for k in (0, 1)])
            if not paths.keep(i, path).size:
                break
    return paths.out


class CertifiedPaths:
    """A trajectory certified clear in continuous time (``planned``, ``(frames, n, 2)``,
    joints linear between frames), and its paths as they change (``out``), robot by robot,
    each change kept only where certified clear of the neighbours as they are by then.

    Checking a changed path is cheap where it stays near the planned paths: the planned
    pair's clearance over a step is at least ``(g0 + g1 − L_a − L_b) / 2`` (its clearances
    at the two frames and the farthest its arm points move, :mod:`models.sweep`), and a
    robot off its planned path by at most ``D`` mm (the largest joint deviation at the
    step's two ends, as a displacement: the deviation is linear within the step) changes
    it by at most ``D``. A step whose bound, less both robots' deviations, clears the
    collision distance is certified; the others are checked exactly, from each robot's arm
    segments computed once per frame.
    """

    def __init__(self, plane: FocalPlane, planned: np.ndarray):
        self.plane, self.spec = plane, plane.spec
        self.planned = np.asarray(planned, dtype=float)
        self.out = self.planned.copy()
        self.d_c = 2 * self.spec.safety_mm
        centers = plane.centers
        self.arms = arm_segments(self.spec, centers, self.planned[..., 0],
                                 self.planned[..., 1])          # (frames, n, 2, 2, 2)
        pairs = plane.neighbours
        self.low = _planned_bounds(self.spec, pairs, self.arms, self.planned)
        i = np.concatenate([pairs[:, 0], pairs[:, 1]])
        self._j = np.concatenate([pairs[:, 1], pairs[:, 0]])
        self._column = np.tile(np.arange(len(pairs)), 2)
        self._order = np.argsort(i, kind="stable")
        self._starts = np.searchsorted(i[self._order], np.arange(plane.n_positioners + 1))

    def blocked(self, i: int, path: np.ndarray) -> np.ndarray:
        """The steps in which robot ``i`` on ``path`` is not certified clear of its
        neighbours on ``out``; only steps where ``path`` differs from ``out``'s are checked
        (elsewhere nothing changed)."""
        column, edge_i, j, pair = self._edges([i])
        arms = self._arms_along([i], path[:, None])
        against_out, _ = self._both_cases([i], path[:, None], arms, column, edge_i, j, pair)
        return np.flatnonzero(against_out.any(axis=1))

    def keep(self, i: int, path: np.ndarray) -> np.ndarray:
        """Put ``path`` into ``out`` for robot ``i`` where it stays clear of the neighbours;
        returns the steps in which it does not (none where it was put)."""
        return self.keep_in_order([i], path[:, None]).get(i, np.zeros(0, dtype=np.int64))

    def keep_in_order(self, robots, paths: np.ndarray) -> dict:
        """:meth:`keep` for each robot of ``robots`` in turn (its path ``paths[:, r]``,
        ``(frames, len(robots), 2)``), each against the others as they are by then; both
        cases of every pair (the neighbour kept before it or not) are checked in one batch
        (:meth:`_both_cases`), then decided in order. Returns the robots not kept, with
        their blocked steps."""
        robots = [int(r) for r in robots]
        column, i, j, pair = self._edges(robots)
        arms = self._arms_along(robots, paths)
        against_out, against_kept = self._both_cases(robots, paths, arms, column, i, j, pair)
        starts = np.searchsorted(column[i], np.arange(len(robots) + 1))
        kept = np.zeros(self.plane.n_positioners, bool)
        stuck = {}
        for r, robot in enumerate(robots):
            e = slice(starts[r], starts[r + 1])
            blocked = np.where(kept[j[e]], against_kept[:, e], against_out[:, e])
            steps = np.flatnonzero(blocked.any(axis=1))
            if steps.size:
                stuck[robot] = steps
            else:
                kept[robot] = True
                self.out[:, robot], self.arms[:, robot] = paths[:, r], arms[:, r]
        return stuck

    def _edges(self, robots: list) -> tuple:
        """Each robot's column in ``robots`` (``-1`` for the others), and the neighbour
        pairs from ``robots`` (robot, neighbour, pair index in ``plane.neighbours``),
        grouped by robot in the order of ``robots``."""
        column = np.full(self.plane.n_positioners, -1, dtype=np.int64)
        column[robots] = np.arange(len(robots))
        starts = self._starts[robots]
        counts = self._starts[np.asarray(robots, dtype=np.int64) + 1] - starts
        first = np.repeat(np.cumsum(counts) - counts, counts)        # each robot's run
        edges = self._order[np.repeat(starts, counts) + np.arange(counts.sum()) - first]
        i = np.repeat(np.asarray(robots, dtype=np.int64), counts)
        return column, i, self._j[edges], self._column[edges]

    def _arms_along(self, robots: list, paths: np.ndarray) -> np.ndarray:
        """The arm segments of ``robots`` along ``paths`` (``(frames, len(robots), 2)``)."""
        return arm_segments(self.spec, self.plane.centers[robots], paths[..., 0],
                            paths[..., 1])

    def _both_cases(self, robots, paths, arms, column, i, j, pair):
        """The blocked steps (``(frames - 1, edges)``) of robot ``i[e]`` on its new path
        (``paths``, ``arms``: column ``column[i[e]]``) against ``j[e]`` on ``out``, and
        against ``j[e]`` on its new path where ``j[e]`` comes before ``i[e]``; only the
        changed steps whose bound does not certify them are checked exactly."""
        ci, cj = column[i], column[j]
        changed = changed_steps(paths, self.out[:, robots])[:, ci]
        off = _deviation_mm(self.spec, paths, self.planned[:, robots])
        near, at = np.unique(j, return_inverse=True)     # each neighbour's deviation once
        off_out = _deviation_mm(self.spec, self.out[:, near], self.planned[:, near])[:, at]
        room = self.low[:, pair] - off[:, ci] - self.d_c
        against_out = self._exact(i, j, (paths, arms, ci), (self.out, self.arms, j),
                                  changed & (room < off_out))
        earlier = np.flatnonzero((cj >= 0) & (cj < ci))
        against_kept = np.zeros_like(against_out)
        against_kept[:, earlier] = self._exact(
            i[earlier], j[earlier], (paths, arms, ci[earlier]), (paths, arms, cj[earlier]),
            changed[:, earlier] & (room[:, earlier] < off[:, cj[earlier]]))
        return against_out, against_kept

    def _exact(self, i, j, side_i, side_j, checked) -> np.ndarray:
        """:func:`blocked_pair_steps` of pairs ``(i[e], j[e])``, each side given as (paths,
        arm segments, the pair's column in them); only the pairs with a ``checked`` step
        are gathered."""
        blocked = np.zeros(checked.shape, bool)
        some = np.flatnonzero(checked.any(axis=0))
        if some.size:
            (paths_i, arms_i, col_i), (paths_j, arms_j, col_j) = side_i, side_j
            a, b = col_i[some], col_j[some]
            centers = self.plane.centers
            blocked[:, some] = blocked_pair_steps(
                self.spec, centers[i[some]], paths_i[:, a], centers[j[some]], paths_j[:, b],
                checked[:, some], arms=(arms_i[:, a], arms_j[:, b]))
        return blocked


def _planned_bounds(spec, pairs: np.ndarray, arms: np.ndarray,
                    planned: np.ndarray) -> np.ndarray:
    """``(frames - 1, pairs)``: a lower bound on each neighbour pair's clearance over each
    step of ``planned``: from the clearances every :data:`BOUND_SPAN` frames and the
    farthest the two robots' arm points move in between (the same bound for every step of
    a span; :data:`BOUND_CHUNK` frames × pairs computed at once)."""
    a, b = pairs[:, 0], pairs[:, 1]
    knots = np.unique(np.r_[np.arange(0, len(planned), BOUND_SPAN), len(planned) - 1])
    gap = np.empty((knots.size, len(pairs)))
    size = max(1, BOUND_CHUNK // max(len(pairs), 1))
    for start in range(0, knots.size, size):
        part = knots[start:start + size]
        gap[start:start + size] = segments_clearance(spec, arms[part][:, a], arms[part][:, b])
    move = step_displacement_mm(spec, planned[:-1], planned[1:])
    travel = np.add.reduceat(move, knots[:-1], axis=0) if knots.size > 1 else move
    span = (gap[:-1] + gap[1:] - travel[:, a] - travel[:, b]) / 2
    return np.repeat(span, np.diff(knots), axis=0)


def _deviation_mm(spec, paths: np.ndarray, planned: np.ndarray) -> np.ndarray:
    """Per step (``(frames - 1, ...)``), the farthest an arm point of ``paths`` is from the
    same robot's on ``planned`` at any time of the step."""
    off = np.abs(paths - planned)
    return step_displacement_mm(spec, np.zeros(2), np.maximum(off[:-1], off[1:]))


def blocked_steps(plane: FocalPlane, trajectory: np.ndarray, i: int,
                  path: np.ndarray) -> np.ndarray:
    """The steps (frame ``f`` to ``f + 1``) in which robot ``i`` on ``path`` is not certified
    clear of its neighbours on ``trajectory``, in continuous time; only steps where ``path``
    differs from the robot's own frames are checked (elsewhere nothing changed)."""
    j = plane.neighbours_of(i)
    changed = changed_steps(path[:, None], trajectory[:, [i]])[:, 0]
    if not changed.any() or not j.size:
        return np.zeros(0, dtype=np.int64)
    frames = len(path)
    blocked = blocked_pair_steps(plane.spec, np.broadcast_to(plane.centers[i], (j.size, 2)),
                                 np.broadcast_to(path[:, None], (frames, j.size, 2)),
                                 plane.centers[j], trajectory[:, j],
                                 np.repeat(changed[:, None], j.size, axis=1))
    return np.flatnonzero(blocked.any(axis=1))


def changed_steps(paths: np.ndarray, before: np.ndarray) -> np.ndarray:
    """``(frames - 1, m)``: the steps (frame ``f`` to ``f + 1``) in which ``paths``
    (``(frames, m, 2)``) differ from ``before`` at either end."""
    changed = np.abs(paths - before).max(axis=-1) > 0
    return changed[:-1] | changed[1:]


def blocked_pair_steps(spec, centers_a: np.ndarray, paths_a: np.ndarray,
                       centers_b: np.ndarray, paths_b: np.ndarray, checked: np.ndarray,
                       arms=None) -> np.ndarray:
    """``(frames - 1, m)``: the ``checked`` steps in which pair ``e`` (robot at
    ``centers_a[e]`` on ``paths_a[:, e]``, robot at ``centers_b[e]`` on ``paths_b[:, e]``,
    paths ``(frames, m, 2)``, joints linear within a step) is not certified clear in
    continuous time; the clearances at the frames are computed once for the two steps
    meeting there, from ``arms`` (the two robots' arm segments along their paths,
    ``(frames, m, 2, 2, 2)`` each, :func:`models.geometry.arm_segments`) where given."""
    d_c = 2 * spec.safety_mm
    blocked = np.zeros(checked.shape, bool)
    step, pair = np.nonzero(checked)
    if not step.size:
        return blocked
    at = np.full((checked.shape[0] + 1, checked.shape[1]), -1, dtype=np.int64)
    at[step, pair] = at[step + 1, pair] = 0
    frame, fpair = np.nonzero(at == 0)
    at[frame, fpair] = np.arange(frame.size)
    if arms is None:
        gap = clearance(spec, centers_a[fpair], paths_a[frame, fpair], centers_b[fpair],
                        paths_b[frame, fpair])
    else:
        gap = segments_clearance(spec, arms[0][frame, fpair], arms[1][frame, fpair])
    g0, g1 = gap[at[step, pair]], gap[at[step + 1, pair]]
    clear = (g0 >= d_c) & (g1 >= d_c)
    s, e = step[clear], pair[clear]
    clear[clear] = clear_throughout(spec, centers_a[e], paths_a[s, e], paths_a[s + 1, e],
                                    centers_b[e], paths_b[s, e], paths_b[s + 1, e], d_c,
                                    ends=(g0[clear], g1[clear]))
    blocked[step[~clear], pair[~clear]] = True
    return blocked
