"""A lattice planner in reverse: every robot starts at its target and steps home.

The scheme of SDSS-V's kaiju, written for this project: time runs backwards from the
targets, where the robots stand collision-free, to the home poses, where every robot is
folded and no two collide. Each step lasts :data:`LATTICE_STEP_S`, and every robot still away
from home chooses one of nine joint moves — each joint one step of its top speed down,
none, or up, landing on home rather than overshooting it — the move of lowest cost among
those that keep it clear of its neighbours for the whole step:

- the cost is the number of steps still to go (beta weighted by :data:`FOLD_WEIGHT`, so a
  robot folds its arm in first) plus a repulsion from neighbours closer than
  :data:`REPULSION_MM` beyond the collision distance;
- "clear" is certified in continuous time (:func:`models.sweep.clear_throughout`): first
  against every neighbour standing still, then, for neighbours that move in the same step,
  both moves together; of two robots whose moves meet, the one of lower priority stays;
- a robot that has not come nearer home for :data:`PATIENCE` steps wanders for
  :data:`WANDER_STEPS` steps (the repulsion alone, no pull home) with the highest priority,
  which breaks most standoffs.

Played forwards, the steps are a plan from home to the targets in which robots move at once
wherever they do not meet. Robots whose final poses collide are not planned: of each such
pair the one of lower priority stays home (as does any robot whose target pose meets a
neighbour at home), reported with the neighbours in its way. Robots still away from home
when a run stalls (:data:`STALL_STEPS` without progress) or at ``t_max`` are planned again
once ahead of every other robot; still away then, they are given up the same way, and the
others are planned again without them (a robot given up stands at home
from the start, so the plan never passes through it); nothing is raised.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from models.acceleration import limit_acceleration
from models.automata import outside_limits
from models.focal_plane import FocalPlane
from models.geometry import (
    arm_segments,
    clearance,
    collides,
    joint_speeds_deg_s,
    move_seconds,
    rest_to_rest_seconds,
    segments_clearance,
)
from models.plans import Plan
from models.smoothing import simplify_paths
from models.sweep import clear_throughout, step_displacement_mm

__all__ = ["FOLD_WEIGHT", "LATTICE_STEP_S", "PATIENCE", "REPULSION_MM", "STALL_STEPS",
           "WANDER_STEPS", "LatticePlan", "plan_lattice"]

FOLD_WEIGHT = 2.0
"""A beta step counts this many alpha steps in the cost: robots fold their arms first."""

REPULSION_MM = 3.0
"""Neighbours closer than this beyond the collision distance push a robot away."""

REPULSION_GAIN = 1.0
"""Steps of cost a neighbour at the collision distance adds (falling linearly to zero at
:data:`REPULSION_MM` beyond it)."""

PATIENCE = 25
"""Steps without coming nearer home before a robot wanders."""

WANDER_STEPS = 15
"""Steps a stuck robot spends pushed by its neighbours alone."""

LATTICE_STEP_S = 0.03
"""Seconds per planning step (rounded to whole frames of the spec's ``dt_s``): 5.4° per
joint at 30 rpm. Each step is certified in continuous time, so the step sets the lattice's
resolution, not its safety; on SDSS-V planes 0.01, 0.02 and 0.03 s gave the same
completions and plan lengths within 3 %, at 2.6× less CPU from 0.01 to 0.03 s."""

STALL_STEPS = 4 * (PATIENCE + WANDER_STEPS)
"""Steps of a run in which no robot comes nearer home (or gets there) before it ends: the
robots still away are then given up and the rest planned again without them."""

_MOVES = np.array([(a, b) for a in (-1, 0, 1) for b in (-1, 0, 1)], dtype=float)
_STAY = 4   # the index of (0, 0) in _MOVES


@dataclass
class LatticePlan:
    """The outcome of :func:`plan_lattice`, in forward time (home first)."""

    reached: np.ndarray          # bool per robot: planned from home to its target
    trajectory: np.ndarray       # (steps + 1, n, 2) poses, degrees, home first
    dt_s: float
    blocked: dict = field(default_factory=dict)   # robot left home -> neighbours in its way
    #                                                (indices, as in HybridResult)
    lower_bound_s: float = 0.0   # the slowest planned robot's solo move
    slowed_s: float = 0.0        # seconds the acceleration limits' slowed stretches added

    def plan(self) -> Plan:
        """The planned robots' timed waypoints (:class:`models.plans.Plan`): a knot where a
        robot starts, stops or changes its joint speeds; :func:`models.plans.replay_plan`
        checks it in continuous time."""
        times = np.arange(len(self.trajectory)) * self.dt_s
        knots = {}
        for i in np.flatnonzero(self.reached).tolist():
            path = self.trajectory[:, i]
            turn = np.flatnonzero(np.abs(np.diff(path, n=2, axis=0)).max(axis=1) > 1e-9) + 1
            keep = np.unique(np.r_[0, turn, len(path) - 1])
            knots[i] = np.column_stack([times[keep], path[keep]])
        moving = sum(float(np.diff(k[:, 0])[np.abs(np.diff(k[:, 1:], axis=0)).max(axis=1)
                                            > 0].sum()) for k in knots.values())
        return Plan(knots, self.duration_s, self.lower_bound_s, moving)

    @property
    def duration_s(self) -> float:
        """Seconds from the first move to the last arrival."""
        moving = np.any(np.abs(np.diff(self.trajectory, axis=0)) > 0, axis=(1, 2))
        last = np.flatnonzero(moving)
        return float((last[-1] + 1) * self.dt_s) if last.size else 0.0


def plan_lattice(plane: FocalPlane, targets_deg, *, active=None, priorities=None,
                 t_max: float = 30.0, seed: int | None = 0,
                 step_s: float = LATTICE_STEP_S, simplify: bool = False,
                 acceleration: bool = True) -> LatticePlan:
    """Plan every robot from its home pose to ``targets_deg`` (``(n, 2)`` kinematic degrees)
    by stepping backwards from the targets (see the module's text).

    Parameters
    ----------
    plane : FocalPlane
    targets_deg : array (n, 2)
        Each robot's target pose, inside its joint limits (rows of inactive robots are
        not read).
    active : array of bool, optional
        The robots to plan (default all); the others stay home.
    priorities : array, optional
        One number per robot, larger first when two moves meet (default equal); ties are
        broken by a seeded order.
    t_max : float
        Seconds of plan after which robots still away from home are given up.
    seed : int
        Seeds the random priorities.
    step_s : float
        Seconds per planning step (:data:`LATTICE_STEP_S`); the plan is given at the
        spec's ``dt_s``, joints moving linearly within a step.
    simplify : bool
        Replace each path by fewer straight pieces over the same times where they stay
        clear (:func:`models.smoothing.simplify_paths`): fewer knots, the same duration.
    acceleration : bool
        Respect the spec's acceleration limits, where it has them
        (:func:`models.acceleration.limit_acceleration`, after any simplification); the
        lower bound is then the slowest solo move from rest to rest. ``False`` keeps the
        speed-limited plan, whose joints change speed at once.

    Examples
    --------
    >>> from models import SDSS_V, hex_focal_plane
    >>> plane = hex_focal_plane(7, SDSS_V)
    >>> targets = plane.home_poses + [[90.0, -90.0]] * 7       # every beta half open
    >>> plan = plan_lattice(plane, targets)
    >>> bool(plan.reached.all()), plan.trajectory.shape[1:]
    (True, (7, 2))
    """
    n = plane.n_positioners
    active = np.ones(n, bool) if active is None else np.asarray(active, bool).reshape(-1)
    if active.shape != (n,):
        raise ValueError(f"active must hold one flag per positioner ({n})")
    targets = np.asarray(targets_deg, dtype=float)
    if targets.shape != (n, 2):
        raise ValueError(f"targets_deg must have shape ({n}, 2), got {targets.shape}")
    targets = _checked(plane, np.where(active[:, None], targets, plane.home_poses))
    if not step_s > 0:
        raise ValueError(f"step_s must be positive, got {step_s!r}")
    rng = np.random.default_rng(seed)
    rank = _ranks(n, priorities, rng)
    frames = max(1, round(step_s / plane.spec.dt_s))         # frames per step
    steps = int(np.ceil(t_max / (frames * plane.spec.dt_s)))
    given_up: dict[int, list[int]] = {}
    retried: set[int] = set()
    while True:
        run = _Reverse(plane, targets, active, rank, rng, frames * plane.spec.dt_s)
        poses = _steps_home(run, steps)
        failed = np.flatnonzero(run.planned & run.away)
        if not failed.size:
            break
        fresh = [i for i in failed.tolist() if i not in retried]
        if fresh:                          # once more, ahead of every other robot
            retried.update(fresh)
            rank = rank.copy()
            rank[fresh] += rank.max() + 1.0
            continue
        for i in failed.tolist():          # left home; the others planned again without it
            given_up[i] = run.in_the_way(i)
        active = active.copy()
        active[failed] = False
    trajectory = _frames(poses[::-1], frames)
    reached = run.planned & ~run.away
    if simplify:
        trajectory = simplify_paths(plane, trajectory, np.flatnonzero(reached))
    slowed_s = 0.0
    if acceleration:
        limited = limit_acceleration(plane, trajectory, np.flatnonzero(reached))
        trajectory, slowed_s = limited.trajectory, limited.slowed_s
    solo = rest_to_rest_seconds if acceleration else move_seconds
    bound = solo(plane.spec, run.home[reached], targets[reached])
    return LatticePlan(reached, trajectory, plane.spec.dt_s, run.blocked | given_up,
                       float(bound.max()) if bound.size else 0.0, slowed_s)


def _steps_home(run: _Reverse, steps: int) -> np.ndarray:
    """Poses from the targets until every planned robot is home, ``steps`` pass, or
    :data:`STALL_STEPS` pass without the steps left to go (summed over the robots) falling
    below their lowest sum so far."""
    poses = [run.q.copy()]
    lowest, since = np.inf, 0
    for _ in range(steps):
        if not run.away.any() or since >= STALL_STEPS:
            break
        run.step()
        poses.append(run.q.copy())
        left = float(run.to_go().sum())
        since = 0 if left < lowest - 1.0 else since + 1
        lowest = min(lowest, left)
    return np.array(poses)


def _ranks(n: int, priorities, rng: np.random.Generator) -> np.ndarray:
    """Priorities with ties broken by a seeded order (fractions below one step)."""
    base = np.zeros(n) if priorities is None else np.asarray(priorities, float).reshape(-1)
    if base.shape != (n,) or not np.isfinite(base).all():
        raise ValueError(f"priorities must be {n} finite numbers, one per positioner")
    levels = np.unique(base, return_inverse=True)[1]
    return levels + rng.permutation(n) / (2.0 * max(n, 1))


def _frames(steps: np.ndarray, frames: int) -> np.ndarray:
    """Poses at every frame: ``frames`` per step, joints moving linearly within a step."""
    if frames == 1 or len(steps) < 2:
        return steps
    share = (np.arange(frames) / frames)[None, :, None, None]
    inner = steps[:-1, None] + share * (steps[1:] - steps[:-1])[:, None]
    return np.concatenate([inner.reshape(-1, *steps.shape[1:]), steps[-1:]])


def _checked(plane: FocalPlane, targets: np.ndarray) -> np.ndarray:
    """``targets``, each inside its positioner's joint limits (``ValueError`` naming the
    first positioner and joint outside)."""
    for i in range(plane.n_positioners):
        outside = outside_limits(plane, i, targets[i])
        if outside is not None:
            joint, value, low, high = outside
            raise ValueError(f"positioner {int(plane.ids[i])}: target pose "
                             f"{targets[i].tolist()} has {joint} {value} outside its limits "
                             f"[{low}, {high}]")
    return targets


class _Reverse:
    """The state of a reverse run: poses, who is still away, priorities, wandering."""

    def __init__(self, plane: FocalPlane, targets: np.ndarray, active: np.ndarray,
                 rank: np.ndarray, rng: np.random.Generator, step_s: float):
        self.plane, self.spec, self.rng = plane, plane.spec, rng
        self.home = np.asarray(plane.home_poses, float)
        self.d_c = 2 * self.spec.safety_mm
        pairs = plane.neighbours
        self.i_of = np.concatenate([pairs[:, 0], pairs[:, 1]])   # both directions
        self.j_of = np.concatenate([pairs[:, 1], pairs[:, 0]])
        self.step_deg = joint_speeds_deg_s(self.spec) * step_s
        # the farthest any arm point moves in one step (a bound, sweep.step_displacement_mm)
        self.step_mm = float(step_displacement_mm(self.spec, np.zeros(2), self.step_deg))
        self.rank = rank
        self.planned, self.blocked = self._start(targets, active)
        self.q = np.where(self.planned[:, None], targets, self.home)
        self.away = self.planned & (self.q != self.home).any(axis=1)
        self.best = self._to_go(self.q)
        self.since = np.zeros(plane.n_positioners, int)
        self.wander = np.zeros(plane.n_positioners, int)
        self.limits = plane.joint_limits

    def _start(self, targets, active) -> tuple[np.ndarray, dict]:
        """Robots planned: the active ones but the lower ranked of each colliding pair of
        final poses, and any whose target meets a neighbour left home."""
        planned = active.copy()
        blocked: dict[int, list[int]] = {}
        centers = self.plane.centers
        while True:
            q = np.where(planned[:, None], targets, self.home)
            i, j = self.i_of, self.j_of
            hit = np.asarray(collides(self.spec, centers[i], q[i], centers[j], q[j]), bool)
            hit &= planned[i] & (~planned[j] | (self.rank[i] < self.rank[j]))
            if not hit.any():
                return planned, blocked
            for a, b in zip(i[hit].tolist(), j[hit].tolist()):
                if planned[a]:
                    planned[a] = False
                    blocked[a] = [b]

    def to_go(self) -> np.ndarray:
        """Steps left per planned robot (beta weighted), 0 at home."""
        return np.where(self.planned, self._to_go(self.q), 0.0)

    def _to_go(self, q: np.ndarray) -> np.ndarray:
        home = self.home if q.ndim == 2 else self.home[:, None, :]
        left = np.abs(q - home) / self.step_deg
        return left[..., 0] + FOLD_WEIGHT * left[..., 1]

    def candidates(self) -> np.ndarray:
        """``(n, 9, 2)`` poses one step away, home not overshot, inside the limits."""
        delta = self.home - self.q
        step = np.minimum(self.step_deg, np.abs(delta))            # land on home
        toward = np.where(delta >= 0, 1.0, -1.0)
        up = np.where(toward > 0, step, self.step_deg)             # upward move size
        down = np.where(toward < 0, step, self.step_deg)
        size = np.where(_MOVES[None] > 0, up[:, None], down[:, None])
        proposal = self.q[:, None] + _MOVES[None] * size
        low, high = self.limits[:, None, :, 0], self.limits[:, None, :, 1]
        return np.clip(proposal, low, high)

    def step(self) -> None:
        proposal = self.candidates()                                 # (n, 9, 2)
        centers = self.plane.centers
        arms_now = arm_segments(self.spec, centers, self.q[:, 0], self.q[:, 1])
        arms = arm_segments(self.spec, centers[:, None], proposal[..., 0], proposal[..., 1])
        moving = self.away
        a, b = self.plane.neighbours[:, 0], self.plane.neighbours[:, 1]
        gap_now = segments_clearance(self.spec, arms_now[a], arms_now[b])   # per pair
        ok, near = self._clear_of_still(proposal, arms, arms_now, moving, gap_now)
        cost = np.where(self.wander[:, None] > 0, 0.0, self._to_go(proposal))
        cost = cost + REPULSION_GAIN * near + self.rng.uniform(0, 1e-3, cost.shape)
        cost[~ok] = np.inf
        cost[~moving] = np.inf
        cost[:, _STAY] = np.where(moving, cost[:, _STAY], -np.inf)
        choice = np.argmin(cost, axis=1)
        rows = np.arange(len(choice))
        self.q = self._resolve(proposal[rows, choice], arms[rows, choice], arms_now, gap_now)
        self._progress()

    def _clear_of_still(self, proposal, arms, arms_now, moving, gap_now):
        """Per robot and move: clear of every neighbour standing still for the step, and
        the repulsion the move meets. ``arms``: the moves' arm segments, ``arms_now``
        the current ones (each robot's kinematics once, gathered by pair), ``gap_now`` the
        pairs' clearances now (``plane.neighbours`` order)."""
        n, k = proposal.shape[:2]
        ok = np.ones((n, k), bool)
        near = np.zeros((n, k))
        edges = np.flatnonzero(moving[self.i_of])
        if not edges.size:
            return ok, near
        i, j = self.i_of[edges], self.j_of[edges]
        spec, centers = self.spec, self.plane.centers
        now = np.concatenate([gap_now, gap_now])[edges]            # both directions
        # farther apart than a step can close, every move stays clear and unrepelled
        near_pair = now < self.d_c + REPULSION_MM + self.step_mm
        i, j, now = i[near_pair], j[near_pair], now[near_pair]
        g1 = segments_clearance(spec, arms[i], arms_now[j][:, None]).reshape(-1)
        g0 = np.repeat(now, k)
        still = np.repeat(self.q[j], k, 0)
        bad = ~clear_throughout(spec, np.repeat(centers[i], k, 0), np.repeat(self.q[i], k, 0),
                                proposal[i].reshape(-1, 2), np.repeat(centers[j], k, 0),
                                still, still, self.d_c, ends=(g0, g1)).reshape(-1, k)
        push = np.clip((self.d_c + REPULSION_MM - g1) / REPULSION_MM, 0, None).reshape(-1, k)
        np.logical_and.at(ok, i, ~bad)
        np.add.at(near, i, push)
        ok[:, _STAY] = True      # standing still keeps every pair as it was
        return ok, near

    def _resolve(self, new: np.ndarray, arms_new: np.ndarray, arms_now,
                 gap_now: np.ndarray) -> np.ndarray:
        """Both robots of a neighbour pair moving in one step: where their moves meet, the
        one of lower priority stays (staying was checked against every moving neighbour).
        Pairs farther apart now (``gap_now``) than two steps can close cannot meet."""
        # a wandering robot first, then the longer stuck, then the given priorities
        priority = (self.rank / (self.rank.max() + 1) + self.since / PATIENCE
                    + 2.0 * (self.wander > 0))
        centers = self.plane.centers
        close = gap_now < self.d_c + 2 * self.step_mm
        while True:
            moves = (new != self.q).any(axis=1)
            a, b = self.plane.neighbours[:, 0], self.plane.neighbours[:, 1]
            both = np.flatnonzero(moves[a] & moves[b] & close)
            if not both.size:
                return new
            a, b, g0 = a[both], b[both], gap_now[both]
            g1 = segments_clearance(self.spec, arms_new[a], arms_new[b])
            meet = ~clear_throughout(self.spec, centers[a], self.q[a], new[a], centers[b],
                                     self.q[b], new[b], self.d_c, ends=(g0, g1))
            if not meet.any():
                return new
            loser = np.where(priority[a[meet]] < priority[b[meet]], a[meet], b[meet])
            new[loser] = self.q[loser]
            arms_new[loser] = arms_now[loser]

    def _progress(self) -> None:
        self.away = self.planned & (np.abs(self.q - self.home) > 1e-9).any(axis=1)
        to_go = self._to_go(self.q)
        better = to_go < self.best - 1e-9
        self.best = np.minimum(self.best, to_go)
        self.since = np.where(better | ~self.away, 0, self.since + 1)
        self.wander = np.maximum(self.wander - 1, 0)
        stuck = (self.since >= PATIENCE) & (self.wander == 0) & self.away
        self.wander[stuck] = WANDER_STEPS
        self.since[stuck] = 0
        self.best[stuck] = np.inf          # judged afresh after wandering

    def in_the_way(self, i: int) -> list[int]:
        """Neighbours within reach of robot ``i``'s pose at the end (the ones it waits on)."""
        j = self.plane.neighbours_of(i)
        g = clearance(self.spec, self.plane.centers[i], self.q[i], self.plane.centers[j],
                      self.q[j])
        return sorted(j[g < self.d_c + REPULSION_MM].tolist())
