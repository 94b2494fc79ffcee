"""Placing what a reverse hybrid plan gave up: sequential plans among still neighbours.

When the reverse planner gives a positioner up, it waits at home while the plan brings the
others to their targets. Afterwards everything else stands still, and the given-up ones are
placed one small group at a time: a lone positioner by a joint-space search around its still
neighbours (:func:`models.cspace.path_among_still`), a group of neighbours by the route
supervisor of that group with the others as still obstacles
(:func:`models.coordination.coordination_supervisor` with ``still_poses``) and its concurrent
plan. Passes repeat while one places something (a group placed may free another). What stays
home is reported with its blocking neighbours: those whose still pose collides with its
target, and the other given-up members of its group.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import networkx as nx
import numpy as np

from models.coordination import coordination_supervisor
from models.cspace import path_among_still
from models.focal_plane import FocalPlane
from models.geometry import collides, move_seconds

__all__ = ["MAX_GROUP", "Placement", "place_given_up"]

MAX_GROUP = 4
"""Largest group of given-up neighbours synthesized together (the route supervisor grows as
the power of the group size)."""

_GROUP_MAX_STATES = 2_000_000
_GROUP_RESOLUTION_DEG = 15.0


@dataclass
class Placement:
    """The stages that place given-up positioners, in order, and what could not be placed.

    Each stage is ``(members, knots)``: per member an array of rows ``(t_s, alpha_deg,
    beta_deg)`` from the stage's start, everyone else still. ``blocked`` maps each positioner
    left home to its blocking neighbours.
    """

    placed: np.ndarray
    stages: list = field(default_factory=list)
    blocked: dict = field(default_factory=dict)

    @property
    def duration_s(self) -> float:
        return float(sum(_stage_duration(knots) for _, knots in self.stages))


@dataclass(frozen=True)
class _Goal:
    """What :func:`coordination_supervisor` reads of an assignment."""

    target_of: np.ndarray
    poses: np.ndarray


def _stage_duration(knots: dict) -> float:
    return max(float(k[-1, 0]) for k in knots.values())


def _timed(spec, path: np.ndarray) -> np.ndarray:
    """A waypoint path as knots at the joint speeds (both joints linear per leg)."""
    seconds = move_seconds(spec, path[:-1], path[1:])
    return np.column_stack([np.concatenate([[0.0], np.cumsum(seconds)]), path])


def _group_plan(focal_plane, group, target, still):
    target_of = np.full(focal_plane.n_positioners, -1, dtype=np.int64)
    target_of[group] = 0
    poses = np.array(still)
    poses[group] = target[group]
    result = coordination_supervisor(focal_plane, _Goal(target_of, poses),
                                     resolution_deg=_GROUP_RESOLUTION_DEG, model="routes",
                                     max_states=_GROUP_MAX_STATES, engine="explicit",
                                     still_poses=still)
    if result.status != "ok":
        return None
    return result.plan().knots


def place_given_up(focal_plane: FocalPlane, target: np.ndarray, converged: np.ndarray,
                   given_up: np.ndarray, rank: np.ndarray) -> Placement:
    """Stages that bring given-up positioners from home to ``target`` after the plan, with
    the converged ones at their targets and everyone else at home (see the module)."""
    still = np.where(converged[:, None], target, np.asarray(focal_plane.home_poses, float))
    remaining = set(np.flatnonzero(given_up).tolist())
    placement = Placement(placed=np.zeros(focal_plane.n_positioners, dtype=bool))
    changed = set(remaining)       # a group is tried again only when something near it moved
    while changed and remaining:
        moved: set = set()
        graph = nx.Graph()
        graph.add_nodes_from(remaining)
        graph.add_edges_from((i, j) for i, j in focal_plane.neighbours.tolist()
                             if i in remaining and j in remaining)
        groups = sorted((sorted(g) for g in nx.connected_components(graph)),
                        key=lambda g: -max(rank[g]))
        for group in groups:
            near = set(group).union(*(focal_plane.neighbours_of(p).tolist() for p in group))
            if not near & changed:
                continue
            for members, knots in _attempts(focal_plane, group, target, still):
                placement.stages.append((members, knots))
                still[members] = target[members]
                placement.placed[members] = True
                remaining -= set(members)
                moved |= set(members)
        changed = moved
    for p in sorted(remaining):
        around = focal_plane.neighbours_of(p)
        hit = np.asarray(collides(focal_plane.spec, focal_plane.centers[p], target[p],
                                  focal_plane.centers[around], still[around]), dtype=bool)
        placement.blocked[p] = sorted(set(around[hit].tolist())
                                      | (remaining & set(around.tolist())))
    return placement


def _attempts(focal_plane, group, target, still):
    """Placements of a group: all of it by its route supervisor, else member by member."""
    if 1 < len(group) <= MAX_GROUP:
        knots = _group_plan(focal_plane, group, target, still)
        if knots is not None:
            yield list(group), knots
            return
    for p in sorted(group):
        path = path_among_still(focal_plane, p, still[p], target[p], still)
        if path is not None:
            still = still.copy()
            still[p] = target[p]
            yield [p], {p: _timed(focal_plane.spec, path)}
