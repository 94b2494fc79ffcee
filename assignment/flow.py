"""Network-flow assignment (after Blanton et al. 2003, AJ 125, 2276)."""

from __future__ import annotations

import networkx as nx
import numpy as np

from assignment.result import Assignment, default_parity
from models.focal_plane import FocalPlane, Reachability
from models.targets import Targets

__all__ = ["flow"]

_TRAVEL_UNIT_MM = 0.01  # travel costs are integers in these units (network simplex is exact)


def flow(focal_plane: FocalPlane, targets: Targets, *, seed=None,
         reachability: Reachability | None = None) -> Assignment:
    """Maximum flow source → positioners → targets → sink, every capacity 1 (networkx).

    The flow assigns as many targets as any assignment can. Among maximum flows it takes one
    of least cost, where a target edge costs ``-priority · M`` and a positioner→target edge its
    ferrule travel from home (0.01 mm units), ``M`` larger than any total travel: so the flow
    is maximum first, then of largest total priority, then of least travel. ``seed`` is
    accepted for a uniform signature; the result does not depend on it.

    Examples
    --------
    >>> from models.focal_plane import hex_focal_plane
    >>> plane = hex_focal_plane(2)
    >>> field = Targets([[-6.0, 12.0], [0.0, -15.0]])
    >>> flow(plane, field).pairs
    [(0, 1), (1, 0)]
    """
    table = reachability if reachability is not None else focal_plane.reachability(targets)
    if table.n_pairs == 0:
        return Assignment.from_pairs(focal_plane, targets, [], np.zeros(0), method="flow")
    positioner, target = table.positioner.astype(np.int64), table.target.astype(np.int64)
    travel = np.hypot(*(focal_plane.home_ferrules[positioner] - targets.xy[target]).T)
    travel_cost = np.rint(travel / _TRAVEL_UNIT_MM).astype(np.int64)
    big = int(travel_cost.max()) * min(focal_plane.n_positioners, len(targets)) + 1
    graph = nx.DiGraph()
    reached = np.unique(target)
    used = np.unique(positioner)
    graph.add_edges_from((("s", ("p", p)) for p in used.tolist()), capacity=1, weight=0)
    graph.add_edges_from(((("p", p), ("t", t), {"capacity": 1, "weight": c})
                          for p, t, c in zip(positioner.tolist(), target.tolist(),
                                             travel_cost.tolist())))
    graph.add_edges_from((("t", t), "z", {"capacity": 1,
                                           "weight": -int(targets.priority[t]) * big})
                          for t in reached.tolist())
    flow_dict = nx.max_flow_min_cost(graph, "s", "z")
    pairs = [(p, t) for p, t in zip(positioner.tolist(), target.tolist())
             if flow_dict[("p", p)].get(("t", t), 0) > 0]
    chosen = np.array([table.pair_index(p, t) for p, t in pairs], dtype=np.int64)
    parity = default_parity(focal_plane, targets, positioner[chosen], target[chosen],
                            table.parities[chosen])
    return Assignment.from_pairs(focal_plane, targets, pairs, parity, method="flow")
