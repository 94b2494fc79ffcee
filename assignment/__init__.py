"""Target assigners: which positioner observes which target.

``assign(focal_plane, targets, method, seed=...)`` with ``method`` one of ``ASSIGNERS``:
``oas`` (the paper), ``random``, ``drainage``, ``target_based``, ``flow``, ``matching``,
``optimal`` (the exact collision-aware optimum).
``resolve_final_collisions`` repairs an assignment whose final poses collide.
"""

from assignment.drainage import drainage
from assignment.feasibility import resolve_final_collisions
from assignment.flow import flow
from assignment.matching import matching
from assignment.metrics import AssignmentMetrics, assignment_metrics, final_pose_collisions
from assignment.oas import oas
from assignment.optimal import optimal
from assignment.random_assignment import random_assignment
from assignment.registry import ASSIGNERS, assign
from assignment.result import Assignment, default_parity
from assignment.target_based import target_based

__all__ = [
    "ASSIGNERS", "Assignment", "AssignmentMetrics", "assign", "assignment_metrics",
    "default_parity", "drainage", "final_pose_collisions", "flow", "matching", "oas",
    "optimal", "random_assignment", "resolve_final_collisions", "target_based",
]
