"""The Optimal Assignment Solver (OAS) of Macktoobian, Gillet and Kneib (2020)."""

from __future__ import annotations

import numpy as np

from assignment.ordering import priority_order
from assignment.result import Assignment, default_parity
from models.focal_plane import FocalPlane, Reachability
from models.targets import Targets

__all__ = ["oas"]

NUMERATORS = ("ferrule", "base")
CRITERIA = ("bound", "exact")


def oas(focal_plane: FocalPlane, targets: Targets, *, seed=None,
        reachability: Reachability | None = None, numerator: str = "ferrule",
        criterion: str = "bound") -> Assignment:
    """Assign targets by the paper's algorithm box.

    Targets are visited by descending priority (equal priorities in a seeded random order).
    Each goes to the free positioner ``i`` that reaches it and minimizes

        ‖q_i − q_t‖ / ‖q_i − mean(Q)‖           (``criterion="bound"``, the paper's eq. opt)
        ‖q_i − q_t‖ / Σ_{j∈Q} ‖q_i − q_j‖       (``criterion="exact"``, eq. MD kept
                                                  incrementally)

    with ``Q`` the positioners already allocated (their centres). The numerator measures from
    the positioner's home ferrule position (``numerator="ferrule"``, as the paper says: "initial
    ferrule's coordinate") or from its centre (``"base"``). Decisions where the paper is
    silent (docs/assignment.md):

    - first target (``Q`` empty): the denominator is undefined; the closest candidate wins;
    - zero denominator (a candidate at the centroid): cost +∞, so it wins only when it is the
      only candidate;
    - ties: the smaller numerator, then the lower positioner index;
    - a target no free positioner reaches stays unassigned.

    Parities follow :func:`assignment.result.default_parity` (the shorter move from home).
    Cost: O(Σ_t |Γ_t|) for the bound and O(n·k) for the exact sum (n targets, k positioners).

    Examples
    --------
    >>> from models.focal_plane import hex_focal_plane
    >>> plane = hex_focal_plane(2)                      # centres (0, 0) and (-12.5, 21.7)
    >>> field = Targets([[-6.0, 12.0], [0.0, -15.0]], priority=[2, 1])
    >>> oas(plane, field, seed=0).pairs    # target 1 only positioner 0 reaches: taken first
    [(0, 0)]
    """
    if numerator not in NUMERATORS:
        raise ValueError(f"numerator must be one of {NUMERATORS}, got {numerator!r}")
    if criterion not in CRITERIA:
        raise ValueError(f"criterion must be one of {CRITERIA}, got {criterion!r}")
    rng = np.random.default_rng(seed)
    table = reachability if reachability is not None else focal_plane.reachability(targets)
    centers = focal_plane.centers
    origin = focal_plane.home_ferrules if numerator == "ferrule" else centers
    free = np.ones(focal_plane.n_positioners, dtype=bool)
    allocated_sum = np.zeros(2)
    n_allocated = 0
    distance_sum = np.zeros(focal_plane.n_positioners) if criterion == "exact" else None
    offsets, candidates_of = table.target_offsets, table.positioner
    chosen_positioner, chosen_target, chosen_flags = [], [], []
    for t in priority_order(targets.priority, rng).tolist():
        pairs = np.arange(offsets[t], offsets[t + 1])
        pairs = pairs[free[candidates_of[pairs]]]
        if pairs.size == 0:
            continue
        candidates = candidates_of[pairs].astype(np.int64)
        near = np.hypot(*(origin[candidates] - targets.xy[t]).T)
        if n_allocated == 0 or pairs.size == 1:
            cost = near
        else:
            if distance_sum is None:
                spread = np.hypot(*(centers[candidates] - allocated_sum / n_allocated).T)
            else:
                spread = distance_sum[candidates]
            with np.errstate(divide="ignore", invalid="ignore"):
                cost = np.where(spread > 0, near / spread, np.inf)
        best = int(np.lexsort((candidates, near, cost))[0])
        p = int(candidates[best])
        free[p] = False
        allocated_sum += centers[p]
        n_allocated += 1
        if distance_sum is not None:
            distance_sum += np.hypot(*(centers - centers[p]).T)
        chosen_positioner.append(p)
        chosen_target.append(t)
        chosen_flags.append(int(table.parities[pairs[best]]))
    parity = default_parity(focal_plane, targets, chosen_positioner, chosen_target,
                            chosen_flags)
    return Assignment.from_pairs(focal_plane, targets, zip(chosen_positioner, chosen_target),
                                 parity, method="oas",
                                 options=dict(numerator=numerator, criterion=criterion))
