"""One observation from instrument files: a configuration, a target list, a coordination plan.

:func:`plan_observation` reads a configuration file and a target list
(:mod:`models.instrument`), repairs colliding final poses if asked, plans the motion with the
hybrid planner (:func:`models.hybrid.simulate`) and returns one row per positioner (its target,
whether it got there, the final fibre error) and the trajectory in the instrument's own angles
(beta from its datum). ``fibersct plan`` writes both as CSV files.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from assignment import Assignment, resolve_final_collisions
from models.geometry import to_instrument
from models.hybrid import DEFAULT_ZONE_MM, HybridResult, simulate
from models.instrument import Configuration, read_configuration, read_target_list, xy_to_polar
from models.targets import Targets

__all__ = ["PLAN_COLUMNS", "ObservationPlan", "plan_observation"]

PLAN_COLUMNS = ("id", "r_mm", "theta_deg", "parity", "priority", "status", "fibre_error_um",
                "arrival_s", "blocked_by")
"""The columns of ``plan.csv``: one row per positioner."""


@dataclass(frozen=True, eq=False)
class ObservationPlan:
    """A planned observation: the configuration, the assignment coordinated and the run."""

    configuration: Configuration
    targets: Targets              # the list's targets (the assignment's indices)
    assignment: Assignment
    result: HybridResult

    def rows(self) -> list[dict]:
        """One dict per positioner with the :data:`PLAN_COLUMNS`."""
        plane = self.configuration.focal_plane
        a, result, targets = self.assignment, self.result, self.targets
        rows = []
        for p in range(plane.n_positioners):
            t = int(a.target_of[p])
            row: dict = dict(id=int(plane.ids[p]), r_mm=None, theta_deg=None, parity=None,
                             priority=None, status="free", fibre_error_um=None,
                             arrival_s=None)
            if self.configuration.locked[p]:
                row["status"] = "locked"
            if t >= 0:
                r, theta = xy_to_polar(targets.xy[t])
                reached = bool(result.converged[p])
                row.update(r_mm=round(float(r), 6), theta_deg=round(float(theta), 6),
                           parity="R" if a.parity[p] > 0 else "L",
                           priority=int(targets.priority[t]),
                           status="reached" if reached else "blocked",
                           fibre_error_um=round(float(result.fibre_error_mm[p]) * 1000, 3)
                           if reached else None,
                           arrival_s=round(float(result.time_to_converge[p]), 3)
                           if reached else None,
                           blocked_by=None if reached else " ".join(
                               str(int(plane.ids[q])) for q in result.blocked.get(p, [])))
            rows.append(row)
        return rows

    def trajectory_rows(self):
        """``(time_s, id, alpha_deg, beta_deg)`` of every frame, instrument angles."""
        plane = self.configuration.focal_plane
        frames = self.result.trajectory
        if frames is None:
            return
        dt = self.result.time_s / max(frames.shape[0] - 1, 1)
        poses = to_instrument(plane.spec, frames)
        for k in range(frames.shape[0]):
            for p in range(plane.n_positioners):
                yield (round(k * dt, 6), int(plane.ids[p]), round(float(poses[k, p, 0]), 6),
                       round(float(poses[k, p, 1]), 6))


def plan_observation(configuration: str | Path, target_list: str | Path, *,
                     direction: str = "reverse", t_max_s: float = 120.0,
                     final_collisions: str = "keep", seed: int = 0,
                     approach: str | None = None,
                     zone_mm: float = DEFAULT_ZONE_MM) -> ObservationPlan:
    """Plan the observation of ``target_list`` on the instrument of ``configuration``.

    ``final_collisions="resolve"`` first drops the fewest targets (lowest total priority) so
    that no final poses collide, flipping parities where that helps; ``"keep"`` plans as
    given (the reverse planner then leaves blocked positioners home and reports them).
    ``approach`` and ``zone_mm`` tune the planner (:func:`models.hybrid.simulate`).
    Locked positioners may not be given targets: ``ValueError`` names them.

    Examples
    --------
    >>> plan = plan_observation("examples/moons_7.cfg", "examples/moons_7_targets.txt")
    >>> sorted({row["status"] for row in plan.rows()})
    ['reached']
    """
    if final_collisions not in ("keep", "resolve"):
        raise ValueError(f"final_collisions must be 'keep' or 'resolve', got "
                         f"{final_collisions!r}")
    config = read_configuration(configuration)
    plane = config.focal_plane
    wanted = read_target_list(target_list, plane)
    locked = [int(plane.ids[p]) for p in wanted.positioner.tolist() if config.locked[p]]
    if locked:
        raise ValueError(f"{target_list}: positioner {locked[0]} is locked "
                         f"({configuration}) and cannot take a target")
    assignment = Assignment.from_pairs(plane, wanted.targets, wanted.pairs,
                                       parity=wanted.parity, method="target list")
    if final_collisions == "resolve":
        assignment = resolve_final_collisions(plane, wanted.targets, assignment,
                                              parities="any")
    priorities = np.where(assignment.assigned, wanted.targets.priority[
        np.maximum(assignment.target_of, 0)], 0)
    result = simulate(plane, assignment, direction=direction, t_max=t_max_s,
                      priorities=priorities, seed=seed, record=True, approach=approach,
                      zone_mm=zone_mm)
    return ObservationPlan(config, wanted.targets, assignment, result)
