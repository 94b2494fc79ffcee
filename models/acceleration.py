"""Acceleration limits: a plan whose joints change speed no faster than the spec allows.

A lattice plan (:mod:`models.lattice`), simplified or not, moves each joint at constant speed
between knots and changes speed at once. :func:`limit_acceleration` turns it into commands
every ``dt_s`` that respect ``alpha_accel_deg_s2`` and ``beta_accel_deg_s2``:

- **Averaging.** Each robot's path becomes its moving average over a window of frames (an
  odd number, centred). An average of speeds within the limits stays within them, and over
  a window of ``w`` frames the speed changes by at most the path's largest speed change
  across ``w`` frames over ``w``: the smallest window (per joint) that meets the limit is
  taken. The averaged path leaves the planned one by a fraction of the window's travel, so
  it is kept only where it stays clear of every neighbour in continuous time (the planner's
  certification, :class:`models.smoothing.CertifiedPaths`), robots taken one after the other,
  each against the others' paths as they are by then.
- **Slowing down.** Where a robot's averaged path meets a neighbour, the plan's steps
  around there (within half the widest window, narrowing as ``1/f²`` around a step
  already ``f`` times slower) are played 2, 4, 8, … times slower, every
  robot's: each step gets frames inserted on its straight joint lines, so every robot keeps
  its path and its timing relative to the others, and every clearance certified before
  still holds. Slower, a speed change spreads over more frames, so the averaging window
  deviates less there; every path is averaged again on the slowed plan (the speeds now
  change where the slowed stretches begin and end, too). Where a stretch is already as slow
  as it gets (``2 v / (a dt)`` times: there the planned path itself holds the limits), the
  robot keeps its planned path inside it, blended into its averaged path over half a window
  at its edges, if that holds the limits and stays clear (final poses a hair's breadth apart
  leave no room for any averaging of the approach); failing that, the whole plan is slowed
  (the window then narrows for the whole path). At that slowness everywhere no joint
  changes speed by more than ``a dt`` per frame and the planned paths themselves are kept,
  so the retiming always ends.

The plan first gets half the widest window of still frames before and after (a robot that
starts at full speed must start earlier to accelerate), and loses the still frames it does
not need. See docs/hybrid.md ("Acceleration limits") for what it costs.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view
from scipy.ndimage import distance_transform_edt

from models.focal_plane import FocalPlane
from models.geometry import joint_accelerations_deg_s2, joint_speeds_deg_s
from models.smoothing import CertifiedPaths

__all__ = ["ACCEL_SLACK", "AccelerationLimited", "box_average", "limit_acceleration",
           "max_acceleration"]

ACCEL_SLACK = 1e-9
"""Relative slack on the limits in the checks (floating-point rounding of the averages)."""


@dataclass(frozen=True)
class AccelerationLimited:
    """What :func:`limit_acceleration` made of a trajectory.

    ``trajectory``: ``(frames, n, 2)`` poses every ``dt_s``; ``slowed_s``: the seconds the
    slowed stretches added to the plan's motion; ``slowed``: the robots whose averaged paths
    needed them."""

    trajectory: np.ndarray
    slowed_s: float
    slowed: tuple


def box_average(path: np.ndarray, width: int) -> np.ndarray:
    """The centred moving average of ``path`` (``(frames, ...)``) over ``width`` frames (odd),
    the ends held; exact (equal to the path) where the window's poses are all equal.

    Examples
    --------
    >>> box_average(np.array([0.0, 0.0, 3.0, 6.0, 6.0]), 3).tolist()
    [0.0, 1.0, 3.0, 5.0, 6.0]
    """
    if width % 2 != 1:
        raise ValueError(f"width must be odd, got {width}")
    half = width // 2
    padded = np.concatenate([np.repeat(path[:1], half, axis=0), path,
                             np.repeat(path[-1:], half, axis=0)])
    windows = sliding_window_view(padded, width, axis=0)        # (frames, ..., width)
    return path + (windows - path[..., None]).mean(axis=-1)


def max_acceleration(trajectory: np.ndarray, dt_s: float) -> np.ndarray:
    """The largest acceleration (°/s², second differences) of each robot's joints in
    ``trajectory`` (``(frames, n, 2)``), shape ``(n, 2)``."""
    if len(trajectory) < 3:
        return np.zeros(trajectory.shape[1:])
    return np.abs(np.diff(trajectory, n=2, axis=0)).max(axis=0) / dt_s ** 2


def limit_acceleration(plane: FocalPlane, trajectory: np.ndarray,
                       robots) -> AccelerationLimited:
    """``trajectory`` (``(frames, n, 2)`` every ``plane.spec.dt_s``, joints linear between
    frames, certified clear between them) retimed so that the paths of ``robots`` respect
    the spec's acceleration limits (see the module's text). A spec without limits leaves
    the trajectory as it is."""
    spec = plane.spec
    accel = joint_accelerations_deg_s2(spec)
    robots = [int(i) for i in np.asarray(robots, dtype=np.int64).reshape(-1)]
    if accel is None or not robots:
        return AccelerationLimited(np.array(trajectory, dtype=float), 0.0, ())
    per_frame = accel * spec.dt_s ** 2                   # the limit on second differences
    step = joint_speeds_deg_s(spec) * spec.dt_s           # the limit on first differences
    ratio = float(np.max(2 * step / per_frame))
    slowest = max(1, math.ceil(ratio - 1e-9))    # this much slower, no frame needs averaging
    pad = _odd(ratio) // 2
    padded = np.concatenate([np.repeat(trajectory[:1], pad, axis=0), trajectory,
                             np.repeat(trajectory[-1:], pad, axis=0)]).astype(float)
    factors = np.ones(len(padded) - 1, dtype=np.int64)
    slowed: set = set()
    while True:
        planned, origin = _dilated(padded, factors)
        paths = CertifiedPaths(plane, planned)
        stuck = _average_clear(paths, robots, per_frame)
        stuck = _keep_where_slowest(paths, stuck, factors[origin] >= slowest, per_frame,
                                    step, pad)
        if not stuck:
            break
        slowed |= set(stuck)
        hit = np.unique(origin[np.concatenate(list(stuck.values()))])
        factors = _slowed(factors, hit, pad, slowest)
    moving = _moving(padded)
    return AccelerationLimited(_trimmed(paths.out),
                               float((factors - 1)[moving].sum() * spec.dt_s),
                               tuple(sorted(slowed)))


def _keep_where_slowest(paths: CertifiedPaths, stuck: dict, at_slowest: np.ndarray,
                        per_frame: np.ndarray, step: np.ndarray, ramp: int) -> dict:
    """Give each ``stuck`` robot (in ``paths.out``) its planned path where the plan is as
    slow as it gets (``at_slowest``, per step of ``planned``: there the planned path holds the
    limits itself) and its averaged path elsewhere, the two blended over ``ramp`` frames
    inside those stretches, where the result holds the limits and stays clear; returns the
    robots still stuck. (Final poses a hair's breadth apart leave no room for any averaging
    of the approach, however slow.)"""
    inside = np.concatenate([at_slowest, at_slowest[-1:]]) if at_slowest.size else at_slowest
    if not inside.any():
        return stuck
    depth = distance_transform_edt(inside)                  # frames to the nearest outside
    weight = np.clip((depth - 1) / (ramp + 1), 0.0, 1.0)[:, None]
    left = {}
    for i, steps in stuck.items():
        averaged = _averaged(paths.out[:, [i]], per_frame)[0]
        path = averaged + weight * (paths.planned[:, i] - averaged)
        fine = all(_within(path[:, [k]], per_frame[k])[0] for k in (0, 1)) and \
            (np.abs(np.diff(path, axis=0)) <= step * (1 + ACCEL_SLACK)).all()
        if not (fine and not paths.keep(i, path).size):
            left[i] = steps
    return left


def _slowed(factors: np.ndarray, hit: np.ndarray, reach: int, slowest: int) -> np.ndarray:
    """``factors`` doubled (at most ``slowest``) on the steps near a ``hit`` step, or
    everywhere once those are all ``slowest`` already. Near: within ``reach / f²`` steps (at
    least one) of a hit played ``f`` times slower; ``f`` times slower the averaging window
    needs ``f`` times fewer frames, each ``1/f`` of a step, so the averaged path leaves the
    planned one over ``f²`` times fewer steps. (Slowing the whole ``reach`` every time
    added 14.1 s to a 4.8 s two-robot placement stage of PAPER 116, random assignment;
    this adds 6.5 s.)"""
    near = np.zeros(len(factors), bool)
    for h in hit.tolist():
        r = max(1, reach // int(factors[h]) ** 2)
        near[max(0, h - r):h + r + 1] = True
    if (factors[near] >= slowest).all():
        near[:] = True
    return np.where(near, np.minimum(factors * 2, slowest), factors)


def _average_clear(paths: CertifiedPaths, robots: list, per_frame: np.ndarray) -> dict:
    """Average each robot's path in ``paths.out`` where it stays clear, passes over the
    robots until none more succeeds; returns the robots left as they were, each with the
    steps in which its averaged path was not clear."""
    first = paths.keep_in_order(robots, np.stack(_averaged(paths.out[:, robots], per_frame),
                                                 axis=1))
    if len(first) == len(robots):
        return first
    left = list(first)
    while left:
        stuck = {}
        for i, path in zip(left, _averaged(paths.out[:, left], per_frame)):
            steps = paths.keep(i, path)
            if steps.size:
                stuck[i] = steps
        if len(stuck) == len(left):
            return stuck
        left = list(stuck)
    return {}


def _averaged(paths: np.ndarray, per_frame: np.ndarray) -> list:
    """Each path of ``paths`` (``(frames, robots, 2)``) averaged per joint over the narrowest
    window that keeps its second differences within ``per_frame``."""
    out = np.array(paths)
    for k in (0, 1):
        todo = np.ones(paths.shape[1], bool)
        width = 1
        while todo.any():
            candidate = box_average(paths[:, todo, k], width) if width > 1 else paths[:, todo, k]
            fine = _within(candidate, per_frame[k])
            index = np.flatnonzero(todo)[fine]
            out[:, index, k] = candidate[:, fine]
            todo[index] = False
            width += 2
    return [out[:, r] for r in range(paths.shape[1])]


def _within(paths: np.ndarray, limit: float) -> np.ndarray:
    """Per path (columns of ``paths``), whether its second differences stay within
    ``limit``."""
    if len(paths) < 3:
        return np.ones(paths.shape[1], bool)
    return np.abs(np.diff(paths, n=2, axis=0)).max(axis=0) <= limit * (1 + ACCEL_SLACK)


def _dilated(trajectory: np.ndarray, factors: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``trajectory`` with ``factors[g] - 1`` frames put between frames ``g`` and ``g + 1``
    on the straight joint lines between them (that step played ``factors[g]`` times slower,
    on the same path), and the step of ``trajectory`` each new step lies in."""
    if len(trajectory) < 2:
        return trajectory.copy(), np.zeros(0, dtype=np.int64)
    origin = np.repeat(np.arange(len(factors)), factors)
    first = np.repeat(np.cumsum(factors) - factors, factors)
    share = (np.arange(len(origin)) - first) / np.repeat(factors, factors)
    start, end = trajectory[:-1][origin], trajectory[1:][origin]
    inner = start + share[:, None, None] * (end - start)
    return np.concatenate([inner, trajectory[-1:]]), origin


def _moving(trajectory: np.ndarray) -> np.ndarray:
    """Per step (frame ``f`` to ``f + 1``), whether any robot moves in it."""
    return np.any(trajectory[1:] != trajectory[:-1], axis=(1, 2))


def _trimmed(trajectory: np.ndarray) -> np.ndarray:
    """Without the still frames before the first move and after the last."""
    moving = np.flatnonzero(_moving(trajectory))
    if not moving.size:
        return trajectory[:1]
    return trajectory[moving[0]:moving[-1] + 2]


def _odd(value: float) -> int:
    """The smallest odd integer at least ``value``."""
    n = max(1, math.ceil(value - 1e-9))
    return n if n % 2 else n + 1
