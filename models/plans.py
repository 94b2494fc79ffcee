"""Concurrent timed plans from a supervisor's event string, and their replay in time.

A supervisor accepts strings: one event at a time. A focal plane moves every positioner at
once. :func:`timed_plan` turns an accepted string into a plan in which positioners move
together: each move (a controllable start, completed by its ``arrive``) starts as soon as
its positioner is free and every earlier event of a *conflicting* neighbour (a pair with a
collision constraint) has happened; moves last what the spec's joint speeds allow (both
joints interpolated linearly, the slower one at full speed). Events of positioners without a
constraint between them are independent and overlap freely.

Why this is safe: for every conflicting pair the plan keeps the string's order of starts,
and a start is never earlier than in that order. Arrivals may come earlier than the string
has them; an early arrival only shrinks what a positioner occupies (a waypoint lies inside
the sweep it ends), so every pair of regions the plan passes through is covered by a pair of
states the supervisor allowed. :func:`replay_plan` checks the result in continuous
geometry, independently of the supervisor's polygons.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from models.automata import PositionerAutomaton, max_displacement_mm
from models.focal_plane import FocalPlane
from models.geometry import clearance, joint_speeds_deg_s, move_seconds
from models.sweep import SWEEP_TOLERANCE_MM, step_displacement_mm, swept_clearance

__all__ = ["Plan", "PlanReplay", "replay_plan", "timed_plan"]


@dataclass(frozen=True)
class Plan:
    """Per positioner, timed waypoints ``(t_s, alpha_deg, beta_deg)``: it moves linearly
    between consecutive knots and stands still where two knots share a pose.

    ``lower_bound_s`` is the longest solo move: the most time any one positioner spends
    moving, which no plan of the same moves can beat.
    """

    knots: dict
    duration_s: float
    lower_bound_s: float
    sequential_s: float

    def poses_at(self, t: float) -> dict:
        """Each positioner's pose at time ``t`` (clamped to the plan)."""
        out = {}
        for i, knots in self.knots.items():
            times = knots[:, 0]
            out[i] = np.array([np.interp(t, times, knots[:, 1]),
                               np.interp(t, times, knots[:, 2])])
        return out

    @property
    def ratio(self) -> float:
        """Duration over the lower bound (1.0 is as short as the moves allow)."""
        return self.duration_s / self.lower_bound_s if self.lower_bound_s > 0 else 1.0


def timed_plan(events, automata: dict[int, PositionerAutomaton], conflicts,
               masks: dict | None = None) -> Plan:
    """The concurrent plan of an accepted event string (see the module docstring).

    ``conflicts`` are the positioner pairs with a collision constraint (their order is kept);
    ``automata`` give each event its positioner, move and poses. ``masks`` (the collision
    masks of those pairs, ``{(i, j): (n_i, n_j) bool}``) refine the order to states: a move
    then waits only until each neighbour has left the last state, earlier in the string,
    that collides with it (see :func:`_wait_for`).

    Examples
    --------
    >>> from models.focal_plane import hex_focal_plane
    >>> from models.automata import positioner_automaton
    >>> plane = hex_focal_plane(7)
    >>> automata = {i: positioner_automaton(plane, i, (40.0, -120.0), 30.0) for i in (1, 4)}
    >>> events = ["fwd_1", "arrive_1", "fwd_1", "arrive_1", "fwd_4", "arrive_4", "fwd_4",
    ...           "arrive_4"]
    >>> plan = timed_plan(events, automata, conflicts=[])      # no constraint: both at once
    >>> round(plan.duration_s, 3), round(plan.sequential_s, 3)
    (0.5, 1.0)
    """
    owner = {e: i for i, a in automata.items() for e in a.automaton.events}
    neighbours = _neighbours(automata, list(conflicts) + list(masks or ()))
    oriented = _oriented(masks)
    state = {i: a.home_state for i, a in automata.items()}
    free_at = dict.fromkeys(automata, 0.0)       # when the positioner's current move ends
    last = dict.fromkeys(automata, 0.0)          # time of its latest event
    history: dict = {i: ([], []) for i in automata}   # states left, and when
    knots = {i: [(0.0, *a.waypoints[a.state_region[a.home_state]])] for i, a in automata.items()}
    moving = dict.fromkeys(automata, 0.0)
    sequential = 0.0
    for k, event in enumerate(events):
        if event not in owner:
            raise ValueError(f"event {k} {event!r} belongs to no positioner of the plan")
        i = owner[event]
        a = automata[i]
        left = state[i]
        state[i] = _next_state(a, left, event, k, i)
        move = a.move_of_state[state[i]]
        if move[0] >= 0:                          # a move starts
            start = max([free_at[i]] + [_wait_for(i, j, state[i], history[j], last[j],
                                                  oriented) for j in neighbours[i]])
            seconds = float(move_seconds(a.spec, a.waypoints[move[0]], a.waypoints[move[1]]))
            knots[i].append((start, *a.waypoints[move[0]]))
            knots[i].append((start + seconds, *a.waypoints[move[1]]))
            free_at[i] = start + seconds
            last[i] = start
            moving[i] += seconds
            sequential += seconds
        else:                                     # the move completes
            last[i] = free_at[i]
        history[i][0].append(left)
        history[i][1].append(last[i])
    duration = max(free_at.values(), default=0.0)
    arrays = {i: _knots(k, duration) for i, k in knots.items()}
    return Plan(arrays, duration, max(moving.values(), default=0.0), sequential)


def _neighbours(automata, pairs) -> dict[int, set]:
    neighbours: dict[int, set] = {i: set() for i in automata}
    for i, j in pairs:
        if i in neighbours and j in neighbours:
            neighbours[i].add(j)
            neighbours[j].add(i)
    return neighbours


def _oriented(masks) -> dict | None:
    """Each pair's mask both ways round: ``[(i, j)][state of i, state of j]``."""
    if masks is None:
        return None
    out = {}
    for (i, j), mask in masks.items():
        out[(i, j)] = np.asarray(mask, dtype=bool)
        out[(j, i)] = out[(i, j)].T
    return out


def _wait_for(i: int, j: int, entered: int, history, last_j: float, oriented) -> float:
    """When positioner ``i`` may start the move into state ``entered``, as far as neighbour
    ``j`` is concerned.

    Without masks: after ``j``'s latest event. With them: once ``j`` has left the latest of
    its past states (in string order) that collides with ``entered``. That is safe: the
    string puts ``i``'s move beside ``j``'s current state, which the supervisor allows;
    ``j``'s later states wait for ``i`` in turn (the same rule from ``j``'s side); and a
    past state of ``j`` that does not collide with the move does not collide with where it
    ends (a waypoint lies inside the sweep that ends there)."""
    if oriented is None or (i, j) not in oriented:
        return last_j
    states, times = history
    if not states:
        return 0.0
    hits = np.flatnonzero(oriented[(i, j)][entered, states])
    return times[hits[-1]] if hits.size else 0.0


def _next_state(a: PositionerAutomaton, state: int, event: str, k: int, i: int) -> int:
    automaton = a.automaton
    row = slice(automaton.offsets[state], automaton.offsets[state + 1])
    found = np.flatnonzero(automaton.event[row] == automaton.event_index(event))
    if found.size == 0:
        raise ValueError(f"event {k} {event!r} is not possible for positioner {i} in "
                         f"state {state}")
    return int(automaton.dst[row][found[0]])


def _knots(knots: list, duration: float) -> np.ndarray:
    array = np.array(knots + [(duration, *knots[-1][1:])], dtype=float)
    keep = np.concatenate([[True], np.diff(array[:, 0]) > 0]) | \
        np.concatenate([[True], np.abs(np.diff(array[:, 1:], axis=0)).max(axis=1) > 0])
    return array[keep]


@dataclass(frozen=True)
class PlanReplay:
    """What :func:`replay_plan` saw: the smallest clearance (mm) at the samples and the time,
    pair and clearance of every sample — or stretch between samples — where two arms came
    closer than ``2 * safety_mm``."""

    min_clearance_mm: float
    collisions: list
    samples: int
    at_target: bool


def _between_samples(spec, centers, chunk, i, j, gap, d_c):
    """``(sample, pair, clearance)`` of the stretches between consecutive samples, clear at
    both ends, that the certified bound cannot keep above the collision distance."""
    if chunk.shape[0] < 2:
        return []
    ends_ok = (gap[:-1] >= d_c) & (gap[1:] >= d_c)
    spread = (step_displacement_mm(spec, chunk[:-1, i], chunk[1:, i])
              + step_displacement_mm(spec, chunk[:-1, j], chunk[1:, j]))
    doubt = ends_ok & ((gap[:-1] + gap[1:] - spread) / 2 < d_c - SWEEP_TOLERANCE_MM)
    s, p = np.nonzero(doubt)
    if not s.size:
        return []
    low = swept_clearance(spec, centers[i[p]], chunk[s, i[p]], chunk[s + 1, i[p]],
                          centers[j[p]], chunk[s, j[p]], chunk[s + 1, j[p]], d_c,
                          ends=(gap[s, p], gap[s + 1, p]))
    bad = low < d_c - SWEEP_TOLERANCE_MM
    return list(zip(s[bad].tolist(), p[bad].tolist(), low[bad].tolist()))


def replay_plan(focal_plane: FocalPlane, plan: Plan, target_poses=None,
                step_mm: float = 0.05) -> PlanReplay:
    """Execute a plan in continuous geometry: every neighbour pair at times close enough that
    no arm point moves more than ``step_mm`` between samples, by the exact clearance (free
    positioners at home), and between the samples by the certified bound of
    :func:`models.sweep.swept_clearance` (a stretch more than ``SWEEP_TOLERANCE_MM`` below the
    collision distance is a collision too). ``target_poses`` (all positioners) checks that
    every planned positioner ends there."""
    spec = focal_plane.spec
    pairs = focal_plane.neighbours
    planned = np.zeros(focal_plane.n_positioners, dtype=bool)
    planned[list(plan.knots)] = True
    pairs = pairs[planned[pairs[:, 0]] | planned[pairs[:, 1]]] if pairs.size else pairs
    fastest = max_displacement_mm(spec, joint_speeds_deg_s(spec))   # mm per second at most
    count = max(2, math.ceil(plan.duration_s * fastest / step_mm) + 1)
    times = np.linspace(0.0, plan.duration_s, count)
    poses = np.repeat(np.asarray(focal_plane.home_poses, dtype=float)[None], count, axis=0)
    for i, knots in plan.knots.items():
        poses[:, i, 0] = np.interp(times, knots[:, 0], knots[:, 1])
        poses[:, i, 1] = np.interp(times, knots[:, 0], knots[:, 2])
    minimum, collisions = math.inf, []
    centers = focal_plane.centers
    d_c = 2 * spec.safety_mm
    if pairs.size:
        i, j = pairs[:, 0], pairs[:, 1]
        for lo in range(0, count, 256):
            chunk = poses[lo:lo + 257]             # one sample of overlap: the stretches join
            gap = clearance(spec, centers[i], chunk[:, i], centers[j], chunk[:, j])
            minimum = min(minimum, float(gap.min()))
            for s, p in zip(*np.nonzero(gap[:256] < d_c)):
                collisions.append((float(times[lo + s]), int(i[p]), int(j[p]),
                                   float(gap[s, p])))
            between = _between_samples(spec, centers, chunk, i, j, gap, d_c)
            for s, p, low in between:
                collisions.append((float(times[lo + s]), int(i[p]), int(j[p]), low))
    at_target = True
    if target_poses is not None:
        goal = np.asarray(target_poses, dtype=float)
        at_target = all(np.abs(poses[-1, i] - goal[i]).max() < 1e-9 for i in plan.knots)
    return PlanReplay(minimum, collisions, count, at_target)
