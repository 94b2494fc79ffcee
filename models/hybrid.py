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

Formulas (``d`` the capsule clearance of a pair in mm, ``d_c = 2·safety_mm`` the collision
distance, ``D`` the avoidance distance, ``e = q − q_target`` in degrees):

    u_att = −k_att · e
    ψ_rep = (1/(d − d_c) − 1/(D − d_c))²  for d_c < d < D, else 0
    u_rep = −k_rep · ∂ψ_rep/∂q = 2 k_rep (1/(d − d_c) − 1/(D − d_c)) / (d − d_c)² · ∂d/∂q

``∂d/∂q`` is the analytic gradient of the exact clearance (closest points, envelope theorem).
``u_rep`` increases the clearance.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from models.focal_plane import FocalPlane
from models.geometry import (
    arm_segments, clearance, forward_kinematics, joint_speeds_deg_s, segments_clearance,
)

__all__ = ["HybridResult", "simulate"]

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


def simulate(focal_plane: FocalPlane, assignment, *, dt: float | None = None,
             t_max: float = 30.0, priorities=None, priority_layer: bool = True, seed=None,
             tolerance_mm: float = 0.1, attraction_gain: float = 40.0,
             repulsion_gain: float = 2.0, avoidance_mm: float = 2.0,
             zone_mm: float = 3.0, safety_brake: bool = True, deadlock_window_s: float = 1.0,
             escape_s: float = 2.0, record: bool = False) -> HybridResult:
    """Simulate hybrid coordination of every assigned positioner from home to its target.

    Parameters
    ----------
    focal_plane : FocalPlane
    assignment : Assignment
        Targets (its final ``poses``); free positioners stay home as obstacles.
    dt : float, optional
        Control step in seconds (default the spec's, 10 ms for ``PAPER``).
    t_max : float
        Time budget in seconds; the run stops earlier once every positioner has converged.
    priorities : array_like, optional
        One priority per positioner (larger first), e.g. ``targets.priority`` of the assigned
        targets; default equal for all. Ties are broken by a seeded order.
    priority_layer : bool
        The priority layer on or off.
    seed : int, optional
        Breaks ties between equal priorities.
    tolerance_mm : float
        Convergence: the ferrule within this distance of its target position.
    attraction_gain, repulsion_gain : float
        ``k_att`` (1/s) and ``k_rep``; avoidance_mm: ``D − d_c``, the clearance margin above
        the collision distance within which neighbours repel; zone_mm: the status zone of the
        priority layer (clearance margin above the collision distance).
    safety_brake : bool
        Undo any move that would collide (on by default).
    deadlock_window_s, escape_s : float
        A positioner slower than 2 % of its top speed on average over the window, away from
        its target, is deadlocked; it then outranks its neighbours for ``escape_s``.
    record : bool
        Keep the poses of every step (``trajectory``, shape ``(steps + 1, n, 2)``).

    Raises
    ------
    ValueError
        For ``dt <= 0``, ``t_max <= 0``, an assignment of another focal plane, arms that start
        in collision (coincident arms: the field is undefined there) or a field that becomes
        non-finite: the message names the positioners.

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
    dt = spec.dt_s if dt is None else float(dt)
    if not dt > 0:
        raise ValueError(f"dt must be positive seconds, got {dt}")
    if not t_max > 0:
        raise ValueError(f"t_max must be positive seconds, got {t_max}")
    if assignment.target_of.shape != (n,):
        raise ValueError(f"the assignment has {assignment.target_of.size} positioners, the "
                         f"focal plane {n}: an assignment of another focal plane")
    assigned = assignment.target_of >= 0
    target = np.array(assignment.poses, dtype=float)
    q = np.array(focal_plane.home_poses, dtype=float)
    speed = joint_speeds_deg_s(spec)
    centers = focal_plane.centers
    d_c = 2 * spec.safety_mm
    pairs = focal_plane.neighbours
    if pairs.size:
        pairs = pairs[assigned[pairs[:, 0]] | assigned[pairs[:, 1]]]
    i_of, j_of = (pairs[:, 0], pairs[:, 1]) if pairs.size else (np.zeros(0, int),) * 2
    rng = np.random.default_rng(seed)
    if priorities is None:
        base = np.ones(n)
    else:
        base = np.asarray(priorities, dtype=float).reshape(-1)
        if base.shape != (n,) or not np.isfinite(base).all():
            raise ValueError(f"priorities must be {n} finite numbers, one per positioner")
    # a seeded order among equal priorities: fractional offsets below one priority step
    priority_of_target = base + rng.permutation(n) / (2.0 * max(n, 1))
    rank_now = priority_of_target.copy()
    _, target_ferrule = forward_kinematics(spec, centers, target[:, 0], target[:, 1])

    if pairs.size:  # the field is undefined (infinite repulsion, NaN gradient) inside a collision
        start = clearance(spec, centers[i_of], q[i_of], centers[j_of], q[j_of])
        inside = ~np.isfinite(start) | (start < d_c)
        if inside.any():
            bad = sorted(set(i_of[inside].tolist()) | set(j_of[inside].tolist()))
            raise ValueError(f"positioners {bad} start with their arms closer than "
                             f"{d_c} mm (coincident arms?): the field is undefined; run stopped")
    # twice the farthest any arm point can move in one step: pairs farther apart than this
    # above the collision distance cannot collide within the step
    reach_mm = 2 * float(np.dot([spec.l1_mm + spec.l2_mm + max(spec.w1_mm, spec.w2_mm) / 2,
                                 spec.l2_mm + spec.w2_mm / 2], np.radians(speed * dt)))
    steps = int(np.ceil(t_max / dt - 1e-9))
    window = max(1, int(round(deadlock_window_s / dt)))
    speed_history = np.zeros((window, n))
    escape_until = np.full(n, -np.inf)
    time_to_converge = np.full(n, np.nan)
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
        at_target = assigned & (np.hypot(*(ferrule - target_ferrule).T) <= tolerance_mm)
        newly = at_target & np.isnan(time_to_converge)
        time_to_converge[newly] = t - dt
        if (at_target | ~assigned).all():
            step -= 1
            break
        error = q - target
        u = np.where(assigned[:, None], -attraction_gain * error, 0.0)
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
            if priority_layer:
                yielding = _yielding(n, i_of, j_of, d < d_c + zone_mm, rank_now, at_target,
                                     escape_until, t, assigned)
                u[yielding] = 0.0
            if close.any():
                u += _repulsion(i_of[close], j_of[close], d[close], grad_i[close],
                                grad_j[close], d_c, avoidance_mm, repulsion_gain, assigned, n)
        if not np.isfinite(u).all():
            bad = np.flatnonzero(~np.isfinite(u).all(axis=1)).tolist()
            raise ValueError(f"the field is not finite at t = {t:.2f} s for positioners {bad} "
                             "(coincident arms?); run stopped")
        u = np.clip(u, -speed, speed)
        u[~assigned] = 0.0
        proposal = q + u * dt
        proposal[:, 0] = np.clip(proposal[:, 0], *spec.alpha_limits_deg)
        proposal[:, 1] = np.clip(proposal[:, 1], *spec.beta_limits_deg)
        d_new = None
        if safety_brake and pairs.size:
            proposal, d_new, checked = _brake(spec, centers, q, proposal, i_of, j_of, d_c,
                                              rank_now, d, reach_mm)
        velocity = (proposal - q) / dt
        # deadlocks: both neighbours of a close pair reverse (approach → retreat) together
        toward = np.einsum("ij,ij->i", velocity, -error)
        moving = np.abs(velocity).max(axis=1) > 0.02 * speed.min()
        now_approaching = np.where(moving, toward > 0, approaching)
        reversed_now = approaching & ~now_approaching & assigned & ~at_target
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
        if priority_layer and step >= window:
            stuck = assigned & ~at_target & (speed_history.mean(axis=0) < 0.02) \
                & (escape_until < t)
            escape_until[stuck] = t + escape_s
        rank_now = np.where(escape_until >= t, priority_of_target + 1e6, priority_of_target)
        q = proposal
        if pairs.size:
            if d_new is None:
                segments = arm_segments(spec, centers, q[:, 0], q[:, 1])
                d_new = segments_clearance(spec, segments[i_of], segments[j_of])
                known = d_new
            else:  # exact where the brake checked, a lower bound elsewhere
                known = np.where(checked, d_new, d - reach_mm)
            hit = d_new < d_c
            onset = hit & ~colliding
            for p in np.flatnonzero(onset).tolist():
                collision_pairs.append((t, int(i_of[p]), int(j_of[p])))
            colliding = hit
        if record:
            trajectory.append(q.copy())
    _, ferrule = forward_kinematics(spec, centers, q[:, 0], q[:, 1])
    converged = assigned & (np.hypot(*(ferrule - target_ferrule).T) <= tolerance_mm)
    time_to_converge[~converged] = np.nan
    n_assigned = int(np.count_nonzero(assigned))
    return HybridResult(
        converged=converged,
        convergence_rate=float(np.count_nonzero(converged) / n_assigned) if n_assigned else 1.0,
        time_to_converge=time_to_converge, deadlocks=deadlocks,
        collisions=len(collision_pairs), collision_pairs=collision_pairs, steps=step,
        time_s=step * dt, final_poses=q,
        trajectory=np.array(trajectory) if record else None)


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


def _brake(spec, centers, q, proposal, i_of, j_of, d_c, rank, before, reach_mm):
    """Undo moves that would collide: the lower-ranked positioner of a violating pair goes
    back to its pose of the step before, then both if needed, until no pair violates (the
    previous configuration is collision-free, so this ends). Only pairs closer than
    ``d_c + reach_mm`` (``reach_mm``: the most a step can close a pair's clearance) can
    violate, so only those are checked. Returns the poses, the clearances of the checked pairs
    after the step, and which pairs were checked."""
    checked = before < d_c + reach_mm
    after = before.copy()
    candidates = np.flatnonzero(checked)
    if candidates.size == 0:
        return proposal, after, checked
    ci, cj = i_of[candidates], j_of[candidates]
    segments = arm_segments(spec, centers, proposal[:, 0], proposal[:, 1])
    now = segments_clearance(spec, segments[ci], segments[cj])
    held = np.zeros(centers.shape[0], dtype=bool)   # positioners already sent back
    for attempt in range(8):
        after[candidates] = now
        bad = (now < d_c) & (now < before[candidates])
        if not bad.any():
            return proposal, after, checked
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
    moved = np.unique(np.concatenate([ci, cj]))
    proposal[moved] = q[moved]
    after[candidates] = clearance(spec, centers[ci], proposal[ci], centers[cj], proposal[cj])
    return proposal, after, checked
