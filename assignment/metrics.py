"""Quality measures of an assignment: completeness, use, travel, spread, final collisions."""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np
from scipy.spatial import cKDTree

from assignment.result import Assignment
from models.focal_plane import FocalPlane
from models.geometry import clearance, forward_kinematics
from models.targets import Targets

__all__ = ["AssignmentMetrics", "assignment_metrics", "final_pose_collisions"]


@dataclass(frozen=True)
class AssignmentMetrics:
    """Measures of one assignment (see :func:`assignment_metrics`)."""

    n_positioners: int
    n_targets: int
    n_assigned: int
    n_unreachable: int
    completeness: float
    weighted_completeness: float
    positioners_used: float
    total_travel_mm: float
    mean_travel_mm: float
    total_travel_deg: float
    mean_travel_deg: float
    spread_mm: float
    final_collisions: int
    final_collisions_assigned: int
    optimality_gap: float | None = None

    def as_dict(self) -> dict:
        return asdict(self)


def final_pose_collisions(focal_plane: FocalPlane, assignment: Assignment) -> np.ndarray:
    """Neighbour pairs ``(i, j)`` whose final poses collide (free positioners at home)."""
    pairs = focal_plane.neighbours
    if pairs.size == 0:
        return np.zeros((0, 2), dtype=np.int64)
    centers, poses = focal_plane.centers, assignment.poses
    gap = clearance(focal_plane.spec, centers[pairs[:, 0]], poses[pairs[:, 0]],
                    centers[pairs[:, 1]], poses[pairs[:, 1]])
    return pairs[gap < 2 * focal_plane.spec.safety_mm]


def assignment_metrics(focal_plane: FocalPlane, targets: Targets,
                       assignment: Assignment) -> AssignmentMetrics:
    """Completeness, positioner use, travel, spread and final-pose collisions.

    - ``completeness``: assigned targets / targets; ``weighted_completeness``: the same with
      each target counted by its priority (1.0 when every priority is 0 and all are assigned);
    - ``n_unreachable``: targets no positioner reaches at all (reported, never an error);
    - ``positioners_used``: positioners with a target / positioners;
    - travel: ferrule displacement from home (mm) and joint travel ``|Δα| + |Δβ|`` (degrees),
      total and mean over assigned positioners;
    - ``spread_mm``: mean distance from each assigned positioner's centre to the nearest other
      assigned one (NaN with fewer than two);
    - ``final_collisions``: neighbour pairs whose final poses collide (free positioners at
      home); ``final_collisions_assigned``: those between two assigned positioners;
    - ``optimality_gap``: the proven relative gap in total priority recorded by the exact
      assigner (``options["gap"]``; for a repaired assignment, its repair's), else None.

    Examples
    --------
    >>> from models.focal_plane import hex_focal_plane
    >>> from models.targets import random_targets
    >>> from assignment.registry import assign
    >>> plane = hex_focal_plane(7)
    >>> field = random_targets(plane, 7, seed=2)
    >>> m = assignment_metrics(plane, field, assign(plane, field, "matching"))
    >>> 0.0 <= m.completeness <= 1.0 and m.n_assigned <= 7
    True
    """
    n, m = focal_plane.n_positioners, len(targets)
    assigned = np.flatnonzero(assignment.assigned)
    reached = focal_plane.reachability(targets).reached_targets()
    weights = targets.priority
    total_weight = int(weights.sum())
    got_weight = int(weights[assignment.target_of[assigned]].sum())
    _, ferrule = forward_kinematics(focal_plane.spec, focal_plane.centers[assigned],
                                    assignment.poses[assigned, 0], assignment.poses[assigned, 1])
    travel_mm = np.hypot(*(ferrule - focal_plane.home_ferrules[assigned]).T) if assigned.size \
        else np.zeros(0)
    travel_deg = np.abs(assignment.poses[assigned] - focal_plane.home_poses[assigned]).sum(axis=1)
    hits = final_pose_collisions(focal_plane, assignment)
    if assigned.size >= 2:
        distance, _ = cKDTree(focal_plane.centers[assigned]).query(
            focal_plane.centers[assigned], k=2)
        spread = float(distance[:, 1].mean())
    else:
        spread = float("nan")
    return AssignmentMetrics(
        n_positioners=n, n_targets=m, n_assigned=int(assigned.size),
        n_unreachable=int(m - np.count_nonzero(reached)),
        completeness=assigned.size / m if m else 1.0,
        weighted_completeness=(got_weight / total_weight if total_weight
                               else (assigned.size / m if m else 1.0)),
        positioners_used=assigned.size / n if n else 0.0,
        total_travel_mm=float(travel_mm.sum()),
        mean_travel_mm=float(travel_mm.mean()) if assigned.size else 0.0,
        total_travel_deg=float(travel_deg.sum()),
        mean_travel_deg=float(travel_deg.mean()) if assigned.size else 0.0,
        spread_mm=spread,
        final_collisions=int(hits.shape[0]),
        final_collisions_assigned=int(np.count_nonzero(assignment.assigned[hits[:, 0]]
                                                       & assignment.assigned[hits[:, 1]])),
        optimality_gap=_gap(assignment))


def _gap(assignment: Assignment) -> float | None:
    """The proven gap an exact solve recorded in the assignment's options, if any."""
    record = assignment.options.get("repair", assignment.options)
    gap = record.get("gap")
    return None if gap is None else float(gap)
