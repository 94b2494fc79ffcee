"""The optimal assignment: maximum priority weight, then least travel (the upper bound)."""

from __future__ import annotations

import numpy as np
from scipy.optimize import linear_sum_assignment
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from assignment.result import Assignment, default_parity
from models.focal_plane import FocalPlane, Reachability
from models.targets import Targets

__all__ = ["matching"]


def matching(focal_plane: FocalPlane, targets: Targets, *, seed=None,
             reachability: Reachability | None = None) -> Assignment:
    """The one-to-one assignment of largest total priority; among those, of most targets;
    among those, of least total ferrule travel from home.

    Solved exactly per connected component of the reachability graph with
    ``scipy.optimize.linear_sum_assignment`` on the cost ``-(priority · (N + 1) + 1) +
    travel / (max travel · (N + 1))`` (N the largest possible number of pairs in the
    component): the travel term of a whole assignment stays below one count unit and the
    count term below one priority unit, so the three goals are ordered. Unreachable pairs
    cost 0 (the same as leaving both free). ``seed`` is accepted for a uniform signature.

    Examples
    --------
    >>> from models.focal_plane import hex_focal_plane
    >>> plane = hex_focal_plane(2)
    >>> field = Targets([[-6.0, 12.0], [0.0, -15.0]], priority=[1, 1])
    >>> matching(plane, field).pairs
    [(0, 1), (1, 0)]
    """
    table = reachability if reachability is not None else focal_plane.reachability(targets)
    n, m = focal_plane.n_positioners, len(targets)
    positioner, target = table.positioner.astype(np.int64), table.target.astype(np.int64)
    chosen: list[int] = []
    if table.n_pairs:
        travel = np.hypot(*(focal_plane.home_ferrules[positioner] - targets.xy[target]).T)
        graph = coo_matrix((np.ones(table.n_pairs), (positioner, n + target)),
                           shape=(n + m, n + m))
        _, label = connected_components(graph, directed=False)
        pair_label = label[positioner]
        order = np.argsort(pair_label, kind="stable")
        bounds = np.flatnonzero(np.diff(np.concatenate([[-1], pair_label[order], [-2]])))
        for lo, hi in zip(bounds[:-1], bounds[1:]):
            pairs = order[lo:hi]
            rows, row_of = np.unique(positioner[pairs], return_inverse=True)
            cols, col_of = np.unique(target[pairs], return_inverse=True)
            units = min(rows.size, cols.size) + 1
            cost = np.zeros((rows.size, cols.size))
            scale = max(float(travel[pairs].max()), 1e-9) * units
            cost[row_of, col_of] = -(targets.priority[target[pairs]] * units + 1.0) \
                + travel[pairs] / scale
            r, c = linear_sum_assignment(cost)
            real = cost[r, c] < 0
            for p, t in zip(rows[r[real]].tolist(), cols[c[real]].tolist()):
                chosen.append(table.pair_index(p, t))
    picked = np.array(chosen, dtype=np.int64)
    parity = default_parity(focal_plane, targets, positioner[picked], target[picked],
                            table.parities[picked])
    return Assignment.from_pairs(focal_plane, targets,
                                 zip(positioner[picked], target[picked]), parity,
                                 method="matching")
