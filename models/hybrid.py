"""Hybrid coordination: a decentralized navigation function with a priority layer.

Every assigned positioner follows ``u = −∇ψ`` in joint space (degrees), saturated at its
joint speeds, with ``ψ`` the attraction to its target pose plus a repulsion from each
neighbour whose arms come within the avoidance distance (after Makarem et al. 2014; the
repulsion is written so that it pushes apart — the paper's printed sign attracts). A priority
layer (after Tao et al. 2018) switches off the attraction of a positioner that is inside the
zone of a higher-priority neighbour still on its way, and a deadlock detector swaps priorities
for a while when a positioner stays slow away from its target. A safety brake undoes, within
the step, any move that would bring two arms closer than the collision distance, so that no
collision can happen while it is on (it can be switched off to show the collision counter).
All positioners are advanced together, with array operations over all neighbour pairs.

``direction="reverse"`` plans backwards: the same field drives every positioner from its
target to home (retract, rotate, extend), in rounds that retry and then give up positioners
that do not get home, and the last round played backwards is the coordination.

Formulas (``d`` the capsule clearance of a pair in mm, ``d_c = 2·safety_mm`` the collision
distance, ``D`` the avoidance distance, ``e = q − q_target`` in degrees):

    u_att = −k_att · e
    ψ_rep = (1/(d − d_c) − 1/(D − d_c))²  for d_c < d < D, else 0
    u_rep = −k_rep · ∂ψ_rep/∂q = 2 k_rep (1/(d − d_c) − 1/(D − d_c)) / (d − d_c)² · ∂d/∂q

``∂d/∂q`` is the analytic gradient of the exact clearance (closest points, envelope theorem).
``u_rep`` increases the clearance.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field, replace

import numpy as np

from models.acceleration import limit_acceleration
from models.focal_plane import FocalPlane
from models.geometry import (
    arm_segments,
    clearance,
    collides,
    forward_kinematics,
    joint_speeds_deg_s,
    segments_clearance,
)
from models.lattice import plan_lattice
from models.placement import place_given_up
from models.sweep import comes_below, swept_clearance

__all__ = ["APPROACHES", "DEFAULT_ZONE_MM", "DIRECTIONS", "HybridResult", "simulate"]

DIRECTIONS = ("forward", "reverse", "lattice")
"""``forward``: the field drives each positioner from home to its target (the paper's scheme);
``reverse``: planned from the targets to home and played backwards (see :func:`simulate`);
``lattice``: the lattice planner, also backwards from the targets (:mod:`models.lattice`)."""
APPROACHES = ("line", "fold")
"""The attraction's path: the straight joint-space line, or retract–rotate–extend."""

DEFAULT_ZONE_MM = 3.0
"""The priority layer's status zone: the clearance margin above the collision distance
within which a lower-ranked neighbour yields."""

_REFRESH_STEPS = 50  # every so many steps all pair clearances are recomputed exactly


@dataclass
class HybridResult:
    """The outcome of one hybrid coordination run (see :func:`simulate`)."""

    converged: np.ndarray            # bool per positioner (False for free ones)
    convergence_rate: float          # converged / assigned (1.0 with nothing assigned)
    time_to_converge: np.ndarray     # seconds per positioner, NaN if it never converged
    deadlocks: int                   # back-and-forth episodes of blocking neighbour pairs
    collisions: int                  # collision episodes (a pair going below d_c)
    collision_pairs: list            # (time, i, j) of each episode
    steps: int
    time_s: float
    final_poses: np.ndarray
    trajectory: np.ndarray | None = field(default=None, repr=False)
    dropped: np.ndarray | None = None  # reverse plans: assigned positioners given up
    rounds: int = 1                    # reverse plans: runs made until every kept one got home
    placed: np.ndarray | None = None   # reverse plans: given up, then placed after the plan
    held: np.ndarray | None = None     # reverse plans: held at their targets, placed before
    blocked: dict = field(default_factory=dict)  # reverse plans: left home -> blocking nbrs
    fibre_error_mm: np.ndarray = field(default_factory=lambda: np.zeros(0))  # final ferrule
    # to target position, mm (NaN for free positioners)


def _check_numbers(positive: dict, non_negative: dict) -> None:
    """Finite numbers, > 0 or >= 0 (``ValueError`` naming the parameter at fault)."""
    for name, value in [*positive.items(), *non_negative.items()]:
        if isinstance(value, bool) or not isinstance(value, (int, float, np.floating,
                                                             np.integer)):
            raise ValueError(f"{name} must be a number, got {value!r}")
        low_ok = value > 0 if name in positive else value >= 0
        if not (np.isfinite(value) and low_ok):
            kind = "positive" if name in positive else "non-negative"
            raise ValueError(f"{name} must be a {kind} finite number, got {value!r}")


RoundObserver = Callable[[int, np.ndarray, "np.ndarray | None"], None]
"""``simulate(…, on_round=)``: called with a reverse round's number, who it brought home and
its poses (with ``record``)."""


def simulate(focal_plane: FocalPlane, assignment, *, dt: float | None = None,
             t_max: float = 30.0, priorities=None, priority_layer: bool = True, seed=None,
             tolerance_mm: float | None = None, attraction_gain: float = 40.0,
             repulsion_gain: float = 2.0, avoidance_mm: float = 2.0,
             zone_mm: float = DEFAULT_ZONE_MM, safety_brake: bool = True,
             deadlock_window_s: float = 1.0,
             escape_s: float = 2.0, direction: str = "forward", approach: str | None = None,
             free_positioners: str = "yield", record: bool = False,
             on_round: RoundObserver | None = None) -> HybridResult:
    """Simulate hybrid coordination of every assigned positioner from home to its target.

    Parameters
    ----------
    focal_plane : FocalPlane
    assignment : Assignment
        Targets (its final ``poses``); free positioners start home.
    dt : float, optional
        Control step in seconds (default the spec's, 10 ms for ``PAPER``).
    t_max : float
        Time budget in seconds; the run stops earlier once every positioner has converged.
    priorities : array_like, optional
        One priority per positioner (larger first), e.g. ``targets.priority`` of the assigned
        targets; default equal for all. Ties are broken by a seeded order; free positioners
        rank below every assigned one.
    priority_layer : bool
        The priority layer on or off.
    seed : int, optional
        Breaks ties between equal priorities.
    tolerance_mm : float, optional
        Convergence: the ferrule within this distance of its target position (default the
        spec's ``tolerance_mm``: 0.1 mm for ``PAPER``, 20 µm for ``MOONS``).
    attraction_gain, repulsion_gain : float
        ``k_att`` (1/s) and ``k_rep``; avoidance_mm: ``D − d_c``, the clearance margin above
        the collision distance within which neighbours repel; zone_mm: the status zone of the
        priority layer (clearance margin above the collision distance).
    safety_brake : bool
        Undo any move that would collide (on by default).
    deadlock_window_s, escape_s : float
        A positioner slower than 2 % of its top speed on average over the window, away from
        its target, is deadlocked; it then outranks its neighbours for ``escape_s``.
    direction : {"forward", "reverse", "lattice"}
        ``"forward"`` (the paper's scheme): the field drives every positioner from home to
        its target. ``"lattice"``: not the field but the lattice planner
        (:func:`models.lattice.plan_lattice`: every robot steps home from its target,
        choosing among nine joint moves, each step certified in continuous time), played
        backwards and retimed within the spec's acceleration limits (as are the stages that
        place what it leaves home); the field's options do not apply
        (``approach`` must be left out), and a positioner it cannot bring home stays there,
        reported in ``blocked``.
        ``"reverse"``: plan backwards — the field drives every positioner from
        its target to home, and the run played backwards is the coordination (see
        docs/hybrid.md). A positioner that does not get home is retried once with the top
        priority by the other approach, then held at its target while the others plan
        around it (``held``), and placed before the plan with everyone else home; one that
        cannot be placed so is given up (it stays home and counts as not converged) and the
        plan is made again without it. Free positioners may be pushed aside but must be home again
        when a round ends; one that is not stays fixed in the rounds after. Final poses that
        collide are not an error: the lower-ranked positioner of such a pair waits at home.
        After the plan, the given-up positioners are placed among still neighbours where they
        can be (``placed``); the rest are reported in ``blocked`` with their blocking
        neighbours.
    approach : {"line", "fold"}, optional
        The attraction's path: ``"line"`` the straight joint-space line to the target (the
        navigation function of Makarem et al.); ``"fold"`` rotate alpha with the beta arm
        folded, then turn beta (retract, rotate, extend). Default ``"line"`` forward,
        ``"fold"`` in reverse.
    free_positioners : {"yield", "fixed"}
        Forward only: free positioners are pulled home but pushed aside by the repulsion
        (``"yield"``, the default), or never move (``"fixed"``).
    record : bool
        Keep the poses of every step (``trajectory``, shape ``(steps + 1, n, 2)``), in
        forward time for both directions.
    on_round : callable, optional
        Reverse only: called after each round as ``on_round(number, home, poses)``, with
        the round's number (from 1), a boolean per positioner that this round brought home
        (from its target, moving) and, with ``record``, the round's poses in forward time
        (``(steps + 1, n, 2)``: each positioner that got home starts there and ends at its
        target; None without ``record``). An exception it raises stops the simulation and
        reaches the caller: a planner that needs only some positioners' paths stops at the
        first round that brings them (:func:`models.planned_routes.planned_routes`).

    Raises
    ------
    ValueError
        For ``dt <= 0``, ``t_max <= 0``, an assignment of another focal plane, an unknown
        option value, arms that start in collision (forward: the field is undefined there;
        reverse: only positioners left home, such as coincident centres) or a field that
        becomes non-finite: the message names the positioners.

    Examples
    --------
    >>> from models.focal_plane import hex_focal_plane
    >>> from models.targets import Targets
    >>> from assignment import Assignment
    >>> plane = hex_focal_plane(1)
    >>> a = Assignment.from_pairs(plane, Targets([[0.0, 20.0]]), [(0, 0)])
    >>> result = simulate(plane, a, t_max=5)
    >>> bool(result.converged[0]), result.collisions
    (True, 0)
    """
    spec = focal_plane.spec
    n = focal_plane.n_positioners
    dt = spec.dt_s if dt is None else dt
    tolerance_mm = spec.tolerance_mm if tolerance_mm is None else tolerance_mm
    _check_numbers(dict(dt=dt, t_max=t_max, tolerance_mm=tolerance_mm,
                        deadlock_window_s=deadlock_window_s),
                   dict(attraction_gain=attraction_gain, repulsion_gain=repulsion_gain,
                        avoidance_mm=avoidance_mm, zone_mm=zone_mm, escape_s=escape_s))
    dt = float(dt)
    if assignment.target_of.shape != (n,):
        raise ValueError(f"the assignment has {assignment.target_of.size} positioners, the "
                         f"focal plane {n}: an assignment of another focal plane")
    bad_pose = np.flatnonzero(~np.isfinite(np.asarray(assignment.poses, float)).all(axis=1))
    if bad_pose.size:
        raise ValueError(f"positioners {bad_pose[:10].tolist()} have non-finite target poses "
                         f"(NaN or inf joint angles)")
    for name, value, allowed in (("direction", direction, DIRECTIONS),
                                 ("approach", approach, (None, *APPROACHES)),
                                 ("free_positioners", free_positioners, ("yield", "fixed"))):
        if value not in allowed:
            raise ValueError(f"{name} must be one of {[v for v in allowed if v]}, got {value!r}")
    if direction == "lattice" and approach is not None:
        raise ValueError("approach applies to the field's directions, not to 'lattice'")
    if on_round is not None and direction != "reverse":
        raise ValueError(f"on_round observes the rounds of direction='reverse', not of "
                         f"direction={direction!r}")
    if approach is None:
        approach = "line" if direction == "forward" else "fold"
    assigned = assignment.target_of >= 0
    rng = np.random.default_rng(seed)
    if priorities is None:
        base = np.ones(n)
    else:
        base = np.asarray(priorities, dtype=float).reshape(-1)
        if base.shape != (n,) or not np.isfinite(base).all():
            raise ValueError(f"priorities must be {n} finite numbers, one per positioner")
    if assigned.any():  # free positioners give way to every assigned one
        base = np.where(assigned, base, base[assigned].min() - 1.0)
    # a seeded order among equal priorities: fractional offsets below one priority step
    rank = base + rng.permutation(n) / (2.0 * max(n, 1))
    if direction == "lattice":
        return _lattice(focal_plane, assignment, rank, t_max, tolerance_mm, record)
    field = _Field(dt=dt, tolerance_mm=tolerance_mm, attraction_gain=attraction_gain,
                   repulsion_gain=repulsion_gain, avoidance_mm=avoidance_mm, zone_mm=zone_mm,
                   priority_layer=priority_layer, safety_brake=safety_brake,
                   deadlock_window_s=deadlock_window_s, escape_s=escape_s, approach=approach)
    home = np.array(focal_plane.home_poses, dtype=float)
    target = np.array(assignment.poses, dtype=float)
    if direction == "forward":
        run = _run(focal_plane, home, target, assigned | (free_positioners == "yield"),
                   assigned, rank, field, t_max, record=record)
        converged = run.arrived
        time_to_converge = np.where(converged, run.arrival_s, np.nan)
        dropped = np.zeros(n, dtype=bool)
        rounds = 1
        placed, blocked, held = None, {}, None
        trajectory = np.array(run.trajectory) if record else None
        final_poses = run.final_poses
    else:
        run, keep, held, first, rounds = _reverse_rounds(focal_plane, home, target, assigned,
                                                         rank, field, t_max, record, on_round)
        time_to_converge = np.full(n, np.nan)
        start_s, frames = _play_placement(focal_plane, first, 0.0, home.copy(), target, dt,
                                          tolerance_mm, time_to_converge, record)
        # forward arrival = the plan's length minus the last time it stood at its target
        moved = keep & ~held
        time_to_converge[moved] = start_s + (run.time_s - run.left_start_s)[moved]
        trajectory = None
        if record:
            played = np.array(run.trajectory[::-1])
            played[0, ~held] = home[~held]   # the run ends within a micrometre of home
            if frames:   # home, the held ones placed, then the run (its first frame is
                #          the placement's last)
                trajectory = np.concatenate([home[None], np.array(frames), played[1:]])
            else:
                trajectory = played
        placement = place_given_up(focal_plane, target, keep, assigned & ~keep, rank)
        time_s, frames = _play_placement(focal_plane, placement, start_s + run.time_s,
                                         np.where(keep[:, None], target, home), target, dt,
                                         tolerance_mm, time_to_converge, record)
        converged = keep | placement.placed
        if record and frames:
            trajectory = np.concatenate([trajectory, np.array(frames)])
        run = replace(run, time_s=time_s, steps=int(round(time_s / dt)))
        dropped = assigned & ~converged
        final_poses = np.where(converged[:, None], target, home)
        placed, blocked = placement.placed, placement.blocked
    return HybridResult(
        converged=converged, convergence_rate=_rate(converged, assigned),
        time_to_converge=time_to_converge, deadlocks=run.deadlocks,
        collisions=len(run.collision_pairs), collision_pairs=run.collision_pairs,
        steps=run.steps, time_s=run.time_s, final_poses=final_poses, trajectory=trajectory,
        dropped=dropped, rounds=rounds, placed=placed, blocked=blocked,
        held=held,
        fibre_error_mm=_fibre_errors(focal_plane, final_poses, target, assigned))


def _lattice(focal_plane, assignment, rank, t_max, tolerance_mm, record) -> HybridResult:
    """:func:`simulate`'s result for the lattice planner: its plan, then the stages that
    place the robots it left home (as for the reverse field, ``placed``); arrivals from the
    frames; collisions by its certified steps (none); fibre errors as for the field."""
    assigned = assignment.target_of >= 0
    target = np.array(assignment.poses, dtype=float)
    # not simplified: retimed plans are commands every frame anyway, and the simplified
    # paths' sharper corners cost more slowing (docs/hybrid.md, "Acceleration limits")
    plan = plan_lattice(focal_plane, target, active=assigned, priorities=rank, t_max=t_max)
    reached, dt = plan.reached, plan.dt_s
    trajectory = plan.trajectory
    away = np.abs(trajectory - trajectory[-1]).max(axis=2) > 0       # frames × robots
    last_away = np.where(away.any(axis=0), len(away) - 1 - np.argmax(away[::-1], axis=0), -1)
    arrival = np.where(reached, (last_away + 1) * dt, np.nan)
    home = np.array(focal_plane.home_poses, dtype=float)
    placement = place_given_up(focal_plane, target, reached, assigned & ~reached, rank)
    time_s, frames = _play_placement(focal_plane, placement, (len(trajectory) - 1) * dt,
                                     np.where(reached[:, None], target, home), target, dt,
                                     tolerance_mm, arrival, record, acceleration=True)
    if record and frames:
        trajectory = np.concatenate([trajectory, np.array(frames)])
    converged = reached | placement.placed
    final_poses = np.where(converged[:, None], target, home)
    time_s = time_s if placement.stages else plan.duration_s
    return HybridResult(
        converged=converged, convergence_rate=_rate(converged, assigned),
        time_to_converge=arrival, deadlocks=0, collisions=0, collision_pairs=[],
        steps=int(round(time_s / dt)), time_s=time_s, final_poses=final_poses,
        trajectory=trajectory if record else None, dropped=assigned & ~converged,
        placed=placement.placed, blocked=placement.blocked,
        fibre_error_mm=_fibre_errors(focal_plane, final_poses, target, assigned))


def _rate(converged: np.ndarray, assigned: np.ndarray) -> float:
    """Converged over assigned (1.0 with nothing assigned)."""
    n_assigned = int(np.count_nonzero(assigned))
    return float(np.count_nonzero(converged) / n_assigned) if n_assigned else 1.0


def _fibre_errors(focal_plane, final_poses, target, assigned) -> np.ndarray:
    """Each assigned positioner's final ferrule distance to its target position, mm (NaN
    for free ones)."""
    spec, centers = focal_plane.spec, focal_plane.centers
    _, ferrule = forward_kinematics(spec, centers, final_poses[:, 0], final_poses[:, 1])
    _, wanted = forward_kinematics(spec, centers, target[:, 0], target[:, 1])
    return np.where(assigned, np.hypot(*(ferrule - wanted).T), np.nan)


def _play_placement(focal_plane, placement, start_s, poses, target, dt, tolerance_mm,
                    time_to_converge, record, acceleration=False):
    """Play the placement's stages from ``start_s`` with everyone at ``poses``, each stage
    starting on a frame: the frame from which each member's ferrule stays within
    ``tolerance_mm`` of its target goes into ``time_to_converge`` (unless it ends elsewhere:
    a neighbour that made way and went back home), and (``record``) the frames every ``dt``
    with the others still. ``acceleration``: each stage's frames retimed within the spec's
    acceleration limits (:func:`models.acceleration.limit_acceleration`). Returns the time
    the stages end and the frames."""
    t0, frames = start_s, []
    for members, knots in placement.stages:
        stage = _stage_frames(poses, members, knots, dt)
        if acceleration:
            stage = limit_acceleration(focal_plane, np.concatenate([poses[None], stage]),
                                       members).trajectory[1:]
        for p in members:
            _arrival(focal_plane, p, stage[:, p], knots[p][-1, 1:], target[p], t0, dt,
                     tolerance_mm, time_to_converge)
        if record:
            frames.extend(stage)
        poses[members] = stage[-1, members]
        t0 += len(stage) * dt
    return t0, frames


def _stage_frames(poses, members, knots, dt) -> np.ndarray:
    """A stage's frames every ``dt`` after its start (its last at its end), the members on
    their knots and everyone else still at ``poses``."""
    length = max(float(k[-1, 0]) for k in knots.values())
    count = max(1, int(np.ceil(length / dt - 1e-9)))
    times = np.minimum(np.arange(1, count + 1) * dt, length)
    stage = np.repeat(poses[None], count, axis=0)
    for p in members:
        k = knots[p]
        stage[:, p] = np.column_stack([np.interp(times, k[:, 0], k[:, 1]),
                                       np.interp(times, k[:, 0], k[:, 2])])
        stage[-1, p] = k[-1, 1:]
    return stage


def _arrival(focal_plane, p, path, end, target, t0, dt, tolerance_mm, time_to_converge):
    """Member ``p``'s arrival on its stage's ``path`` (frames from ``t0 + dt``) into
    ``time_to_converge``: the frame from which its ferrule stays within ``tolerance_mm`` of
    its target, unless it ends elsewhere (a neighbour that made way and went back home) or
    had been there all along."""
    spec, centers = focal_plane.spec, focal_plane.centers
    _, ferrule = forward_kinematics(spec, centers[p], path[:, 0], path[:, 1])
    _, goal = forward_kinematics(spec, centers[p], target[0], target[1])
    away = np.flatnonzero(np.hypot(*(ferrule - goal).T) > tolerance_mm)
    if np.abs(end - target).max() > 1e-9 or \
            (not away.size and np.isfinite(time_to_converge[p])):
        return
    # from when it stays there: a neighbour that made way had been there before
    time_to_converge[p] = t0 + ((int(away[-1]) + 1) if away.size else 0) * dt + dt


_REVERSE_TOLERANCE_MM = 1e-3   # "home" in a reverse plan: the forward plan starts exactly there


def _reverse_rounds(focal_plane, home, target, assigned, rank, field, t_max, record,
                    on_round: RoundObserver | None = None):
    """Plan from the targets to home until every kept positioner gets home or is held.

    A positioner stuck once is retried ahead of its neighbours by the other approach; stuck
    again, it is *held* at its target while the others plan around it, and placed before the
    plan, with everyone else home (:func:`~models.placement.place_given_up`). One that cannot
    be placed so is given up (home) and the plan made again. Returns the last run, the kept
    positioners (held ones included), the held ones, their placement and the rounds."""
    spec, centers = focal_plane.spec, focal_plane.centers
    pairs = focal_plane.neighbours.reshape(-1, 2)
    i, j = pairs[:, 0], pairs[:, 1]
    keep = _plannable(focal_plane, home, target, assigned, rank)
    # precedence: a target pose that overlaps a neighbour's home must be left first
    blocks = np.zeros(len(pairs), dtype=bool), np.zeros(len(pairs), dtype=bool)
    if pairs.size:
        blocks = (collides(spec, centers[i], target[i], centers[j], home[j]),
                  collides(spec, centers[j], target[j], centers[i], home[i]))
    boost = np.zeros_like(rank)
    promoted = np.zeros_like(assigned)
    held = np.zeros_like(assigned)       # kept at their targets, placed before the plan
    pinned = np.zeros_like(assigned)     # free positioners that must not move
    # home is reached within a micrometre; "still at the target" keeps the run's tolerance,
    # the forward convergence criterion
    back = replace(field, tolerance_mm=_REVERSE_TOLERANCE_MM,
                   start_tolerance_mm=field.tolerance_mm)
    rounds = 0
    while True:
        rounds += 1
        level = _precedence_levels(i, j, blocks, keep, rank)
        start = np.where(keep[:, None], target, home)
        moving, free = keep & ~held, ~keep & ~pinned
        run = _run(focal_plane, start, home, moving | free, moving, rank + 10 * level + boost,
                   back, t_max, record=record, stop_when_stalled=True, finish=moving | free,
                   switched=promoted)
        if on_round is not None:
            on_round(rounds, moving & run.arrived,
                     None if run.trajectory is None else np.array(run.trajectory[::-1]))
        stuck = moving & ~run.arrived
        astray = free & ~run.at_goal
        if not stuck.any() and not astray.any():
            first = place_given_up(focal_plane, target, np.zeros_like(held), held, rank)
            unplaced = held & ~first.placed
            if not unplaced.any():
                return run, keep, held, first, rounds
            held &= ~unplaced            # given up: home, and the plan made again
            keep = _plannable(focal_plane, home, target, keep & ~unplaced, rank)
            continue
        pinned |= astray
        retry = stuck & ~promoted  # once more, ahead of every neighbour, by the other approach
        boost[retry] = 1e6
        promoted |= retry
        held |= stuck & ~retry


def _precedence_levels(i, j, blocks, keep, rank) -> np.ndarray:
    """Per positioner, the longest chain of kept neighbours that must leave their targets
    after it (its target pose overlaps their home), cycles cut at 8."""
    level = np.zeros_like(rank)
    if not i.size:
        return level
    first_i = blocks[0] & keep[i] & keep[j]
    first_j = blocks[1] & keep[i] & keep[j]
    for _ in range(8):
        new = level.copy()
        np.maximum.at(new, i[first_i], level[j[first_i]] + 1)
        np.maximum.at(new, j[first_j], level[i[first_j]] + 1)
        if (new == level).all():
            break
        level = new
    return level


def _plannable(focal_plane, home, target, assigned, rank) -> np.ndarray:
    """The assigned positioners a reverse plan can start from: while two final poses collide
    (or one collides with a neighbour left home), the lower-ranked assigned positioner of the
    pair waits at home instead (it may be placed after the plan)."""
    keep = assigned.copy()
    pairs = focal_plane.neighbours.reshape(-1, 2)
    if not pairs.size:
        return keep
    i, j = pairs[:, 0], pairs[:, 1]
    while True:
        poses = np.where(keep[:, None], target, home)
        hit = collides(focal_plane.spec, focal_plane.centers[i], poses[i],
                       focal_plane.centers[j], poses[j]) & (keep[i] | keep[j])
        if not hit.any():
            return keep
        both = hit & keep[i] & keep[j]
        lower = np.where(rank[i] < rank[j], i, j)
        out = np.concatenate([lower[both], i[hit & keep[i] & ~keep[j]],
                              j[hit & keep[j] & ~keep[i]]])
        keep[np.unique(out)] = False


@dataclass(frozen=True)
class _Field:
    """The tuning of the field, the priority layer and the brake (see :func:`simulate`)."""

    dt: float
    tolerance_mm: float
    attraction_gain: float
    repulsion_gain: float
    avoidance_mm: float
    zone_mm: float
    priority_layer: bool
    safety_brake: bool
    deadlock_window_s: float
    escape_s: float
    approach: str
    start_tolerance_mm: float | None = None   # "still at the start" (default tolerance_mm)


@dataclass
class _Run:
    arrived: np.ndarray
    at_goal: np.ndarray          # every positioner, counted or not
    arrival_s: np.ndarray        # first time within tolerance of the goal
    left_start_s: np.ndarray     # last time within tolerance of the start
    deadlocks: int
    collision_pairs: list
    steps: int
    time_s: float
    final_poses: np.ndarray
    trajectory: list | None


_STALL_S = 1.0
"""A reverse round ends when nothing on its way got 0.5° closer in this long. Measured
against 5 s (docs/hybrid.md): the same positioners reached on 5 SDSS-V planes of 127, 6
PAPER planes of 37 and 116 and 10 MOONS planes of 19, and the stuck rounds' CPU cut by up to
three quarters."""


def _run(focal_plane, start, goal, active, counted, priority, field: _Field, t_max: float,
         record: bool = False, stop_when_stalled: bool = False, finish=None,
         switched=None) -> _Run:
    """One run of the field from ``start`` to ``goal`` for the ``active`` positioners (the
    others stay where they start); convergence and deadlocks are those of ``counted``; the run
    ends when every one of ``finish`` (default ``counted``) is at its goal. The positioners of
    ``switched`` take the other approach than the field's ("line" for "fold" and back)."""
    finish = counted if finish is None else finish
    folding = np.full(focal_plane.n_positioners, field.approach == "fold")
    if switched is not None:
        folding ^= switched
    spec = focal_plane.spec
    n = focal_plane.n_positioners
    dt = field.dt
    q = np.array(start, dtype=float)
    target = goal
    speed = joint_speeds_deg_s(spec)
    # the attraction closes at most the whole error in one step: no overshoot at any dt
    k_att = min(field.attraction_gain, 1.0 / dt)
    fold_beta = float(np.asarray(focal_plane.home_poses)[0, 1]) if n else 0.0
    centers = focal_plane.centers
    d_c = 2 * spec.safety_mm
    alpha_limits, beta_limits = focal_plane.alpha_limits, focal_plane.beta_limits
    zone_mm, avoidance_mm = field.zone_mm, field.avoidance_mm
    pairs = focal_plane.neighbours
    if pairs.size:
        pairs = pairs[active[pairs[:, 0]] | active[pairs[:, 1]]]
    i_of, j_of = (pairs[:, 0], pairs[:, 1]) if pairs.size else (np.zeros(0, int),) * 2
    rank_now = priority.copy()
    _, target_ferrule = forward_kinematics(spec, centers, target[:, 0], target[:, 1])
    _, start_ferrule = forward_kinematics(spec, centers, q[:, 0], q[:, 1])

    if pairs.size:  # the field is undefined (infinite repulsion, NaN gradient) inside a collision
        gap = clearance(spec, centers[i_of], q[i_of], centers[j_of], q[j_of])
        inside = ~np.isfinite(gap) | (gap < d_c)
        if inside.any():
            bad = sorted(set(i_of[inside].tolist()) | set(j_of[inside].tolist()))
            raise ValueError(f"positioners {bad} start with their arms closer than "
                             f"{d_c} mm (coincident arms?): the field is undefined; run stopped")
    # twice the farthest any arm point can move in one step: pairs farther apart than this
    # above the collision distance cannot collide within the step
    reach_mm = 2 * float(np.dot([spec.alpha_reach_mm, spec.beta_reach_mm],
                                np.radians(speed * dt)))
    steps = int(np.ceil(t_max / dt - 1e-9))
    window = max(1, int(round(field.deadlock_window_s / dt)))
    stall_steps = max(1, int(round(_STALL_S / dt)))
    closest = np.abs(q - target).max(axis=1)     # each positioner's best approach so far
    closest_before = closest.copy()
    speed_history = np.zeros((window, n))
    escape_until = np.full(n, -np.inf)
    arrival_s = np.full(n, np.nan)
    left_start_s = np.zeros(n)
    start_tolerance_mm = (field.tolerance_mm if field.start_tolerance_mm is None
                          else field.start_tolerance_mm)
    colliding = np.zeros(pairs.shape[0], dtype=bool)
    collision_pairs: list = []
    last_reversal = np.full(n, -10 ** 9)
    counted_until = np.full(pairs.shape[0], -10 ** 9)
    approaching = np.ones(n, dtype=bool)
    deadlocks = 0
    trajectory = [q.copy()] if record else None
    step = 0
    for step in range(1, steps + 1):
        t = step * dt
        _, ferrule = forward_kinematics(spec, centers, q[:, 0], q[:, 1])
        at_goal = np.hypot(*(ferrule - target_ferrule).T) <= field.tolerance_mm
        at_target = counted & at_goal
        at_start = np.hypot(*(ferrule - start_ferrule).T) <= start_tolerance_mm
        left_start_s[at_start] = t - dt
        newly = at_target & np.isnan(arrival_s)
        arrival_s[newly] = t - dt
        if (at_goal | ~finish).all():
            step -= 1
            break
        if stop_when_stalled:
            closest = np.minimum(closest, np.abs(q - target).max(axis=1))
            if step % stall_steps == 0:
                on_way = finish & ~at_goal
                if ((closest_before - closest)[on_way].max(initial=0.0) < 0.5):
                    step -= 1
                    break
                closest_before = closest.copy()
        error = q - target
        pull = error
        if folding.any():
            # retract, rotate, extend: alpha turns only with beta folded
            goal_now = target.copy()
            turning = folding & (np.abs(q[:, 0] - target[:, 0]) > 1.0)
            folded = np.abs(q[:, 1] - fold_beta) <= 3.0
            goal_now[turning, 1] = fold_beta
            goal_now[turning & ~folded, 0] = q[turning & ~folded, 0]
            pull = q - goal_now
        u = np.where(active[:, None], -k_att * pull, 0.0)
        if pairs.size:
            # exact clearances (and gradients) only for the pairs that may be inside the zone;
            # the others keep a lower bound (the last exact value minus what a step can close)
            segments = arm_segments(spec, centers, q[:, 0], q[:, 1])  # once per positioner
            if step % _REFRESH_STEPS == 1:
                known = segments_clearance(spec, segments[i_of], segments[j_of])
            near = np.flatnonzero(known < d_c + max(zone_mm, avoidance_mm) + reach_mm)
            d = known.copy()
            grad_i = np.zeros((pairs.shape[0], 2))
            grad_j = np.zeros((pairs.shape[0], 2))
            if near.size:
                d[near], grad_i[near], grad_j[near] = segments_clearance(
                    spec, segments[i_of[near]], segments[j_of[near]], gradient=True)
            close = d < d_c + avoidance_mm
            if field.priority_layer:
                yielding = _yielding(n, i_of, j_of, d < d_c + zone_mm, rank_now, at_target,
                                     escape_until, t, counted)
                u[yielding] = 0.0
            if close.any():
                u += _repulsion(i_of[close], j_of[close], d[close], grad_i[close],
                                grad_j[close], d_c, avoidance_mm, field.repulsion_gain,
                                active, n)
        if not np.isfinite(u).all():
            bad = np.flatnonzero(~np.isfinite(u).all(axis=1)).tolist()
            raise ValueError(f"the field is not finite at t = {t:.2f} s for positioners {bad} "
                             "(coincident arms?); run stopped")
        u = np.clip(u, -speed, speed)
        u[~active] = 0.0
        proposal = q + u * dt
        proposal[:, 0] = np.clip(proposal[:, 0], alpha_limits[:, 0], alpha_limits[:, 1])
        proposal[:, 1] = np.clip(proposal[:, 1], beta_limits[:, 0], beta_limits[:, 1])
        d_new = None
        if field.safety_brake and pairs.size:
            proposal, d_new, d_low, checked = _brake(spec, centers, q, proposal, i_of, j_of,
                                                     d_c, rank_now, d, reach_mm)
        velocity = (proposal - q) / dt
        # deadlocks: both neighbours of a close pair reverse (approach → retreat) together
        toward = np.einsum("ij,ij->i", velocity, -error)
        moving = np.abs(velocity).max(axis=1) > 0.02 * speed.min()
        now_approaching = np.where(moving, toward > 0, approaching)
        reversed_now = approaching & ~now_approaching & counted & ~at_target
        last_reversal[reversed_now] = step
        approaching = now_approaching
        if pairs.size:
            recent = window // 4
            both = ((step - last_reversal[i_of]) <= recent) & ((step - last_reversal[j_of])
                                                               <= recent)
            fresh = both & (np.minimum(last_reversal[i_of], last_reversal[j_of])
                            > counted_until) & (d < d_c + avoidance_mm)
            deadlocks += int(np.count_nonzero(fresh))
            counted_until[fresh] = step
        # deadlock escape: slow for a whole window, away from the target
        speed_history[step % window] = np.abs(velocity).max(axis=1) / speed.max()
        if field.priority_layer and step >= window:
            stuck = counted & ~at_target & (speed_history.mean(axis=0) < 0.02) \
                & (escape_until < t)
            escape_until[stuck] = t + field.escape_s
        rank_now = np.where(escape_until >= t, priority + 1e6, priority)
        if pairs.size:
            if d_new is None:
                segments = arm_segments(spec, centers, proposal[:, 0], proposal[:, 1])
                d_new = segments_clearance(spec, segments[i_of], segments[j_of])
                known = d_new
                d_low = d_new.copy()
                near = np.flatnonzero(np.minimum(d, d_new) < d_c + reach_mm)
                if near.size:   # the smallest clearance between the frames, not only at them
                    d_low[near] = _over_step(spec, centers, q, proposal, i_of[near],
                                             j_of[near], d_c, d[near], d_new[near])
            else:  # exact where the brake checked, a lower bound elsewhere
                known = np.where(checked, d_new, d - reach_mm)
                d_low = np.where(checked, d_low, d - reach_mm)
            hit = comes_below(d_new, d_low, d_c)
            onset = hit & ~colliding
            for p in np.flatnonzero(onset).tolist():
                collision_pairs.append((t, int(i_of[p]), int(j_of[p])))
            colliding = hit
        q = proposal
        if trajectory is not None:
            trajectory.append(q.copy())
    _, ferrule = forward_kinematics(spec, centers, q[:, 0], q[:, 1])
    at_goal = np.hypot(*(ferrule - target_ferrule).T) <= field.tolerance_mm
    return _Run(arrived=counted & at_goal, at_goal=at_goal, arrival_s=arrival_s,
                left_start_s=left_start_s,
                deadlocks=deadlocks, collision_pairs=collision_pairs, steps=step,
                time_s=step * dt, final_poses=q, trajectory=trajectory)


def _yielding(n, i_of, j_of, in_zone, rank, at_target, escape_until, t, assigned):
    """Positioners whose attraction is off: inside the zone of a higher-ranked neighbour that
    is still on its way."""
    off = np.zeros(n, dtype=bool)
    lower_i = in_zone & (rank[i_of] < rank[j_of]) & ~at_target[j_of] & assigned[j_of]
    lower_j = in_zone & (rank[j_of] < rank[i_of]) & ~at_target[i_of] & assigned[i_of]
    off[i_of[lower_i]] = True
    off[j_of[lower_j]] = True
    return off & (escape_until < t)


def _repulsion(i_of, j_of, d, grad_i, grad_j, d_c, avoidance_mm, gain, assigned, n):
    """Joint velocities (degrees/s) that push every close pair apart (the analytic gradient
    of the capsule clearance, :func:`models.geometry.clearance_gradient`)."""
    margin = np.maximum(d - d_c, 1e-3)
    strength = 2 * gain * (1 / margin - 1 / avoidance_mm) / margin ** 2  # −∂ψ/∂d, > 0
    u = np.zeros((n, 2))
    np.add.at(u, i_of, strength[:, None] * grad_i)
    np.add.at(u, j_of, strength[:, None] * grad_j)
    u[~assigned] = 0.0
    return u


def _over_step(spec, centers, q, proposal, a, b, d_c, start, end):
    """The clearance of pairs ``(a, b)`` over the step ``q → proposal``
    (:func:`models.sweep.swept_clearance`), given its values at both ends."""
    return swept_clearance(spec, centers[a], q[a], proposal[a], centers[b], q[b], proposal[b],
                           d_c, ends=(start, end))


def _brake(spec, centers, q, proposal, i_of, j_of, d_c, rank, before, reach_mm):
    """Undo moves that would collide at any time of the step: the lower-ranked positioner of a
    violating pair goes back to its pose of the step before, then both if needed, until no
    pair violates (the previous configuration is collision-free, so this ends).

    A pair violates when its clearance at the new frame is below ``d_c``, or its clearance
    over the step (:func:`models.sweep.swept_clearance`, a certified bound between the
    frames) is more than ``SWEEP_TOLERANCE_MM`` below, unless it was already below and is
    opening. Only pairs closer than ``d_c + reach_mm`` (``reach_mm``: the most a step can
    close a pair's clearance) can violate, so only those are checked. Returns the poses, the
    clearances of the checked pairs after the step and their smallest over the step, and
    which pairs were checked."""
    checked = before < d_c + reach_mm
    after = before.copy()
    lowest = before.copy()
    candidates = np.flatnonzero(checked)
    if candidates.size == 0:
        return proposal, after, lowest, checked
    ci, cj = i_of[candidates], j_of[candidates]
    start = before[candidates]
    segments = arm_segments(spec, centers, proposal[:, 0], proposal[:, 1])
    now = segments_clearance(spec, segments[ci], segments[cj])

    def over_step(pick):
        return _over_step(spec, centers, q, proposal, ci[pick], cj[pick], d_c, start[pick],
                          now[pick])

    low = over_step(np.arange(candidates.size))
    held = np.zeros(centers.shape[0], dtype=bool)   # positioners already sent back
    for _ in range(8):
        after[candidates], lowest[candidates] = now, low
        bad = comes_below(now, low, d_c) & ((start >= d_c) | (now < start))
        if not bad.any():
            return proposal, after, lowest, checked
        bi, bj = ci[bad], cj[bad]
        lower = np.where(rank[bi] < rank[bj], bi, bj)
        higher = np.where(rank[bi] < rank[bj], bj, bi)
        # the lower-ranked one goes back; if it already did, the other one too
        back = np.unique(np.where(held[lower], higher, lower))
        back = back[~held[back]]
        if back.size == 0:
            break
        proposal[back] = q[back]
        segments[back] = arm_segments(spec, centers[back], proposal[back, 0],
                                      proposal[back, 1])
        moved_now = np.zeros(centers.shape[0], dtype=bool)
        moved_now[back] = True
        held |= moved_now
        affected = np.flatnonzero(moved_now[ci] | moved_now[cj])  # only these pairs changed
        now[affected] = segments_clearance(spec, segments[ci[affected]], segments[cj[affected]])
        low[affected] = over_step(affected)
    moved = np.unique(np.concatenate([ci, cj]))
    proposal[moved] = q[moved]
    after[candidates] = clearance(spec, centers[ci], proposal[ci], centers[cj], proposal[cj])
    lowest[candidates] = np.minimum(after[candidates], start)
    return proposal, after, lowest, checked
