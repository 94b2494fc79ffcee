"""Variable orders for the symbolic engine: which component's bits come where.

The order of the components matters more than anything else to the size of the BDDs
(docs/symbolic.md measures it). Every order here is computed on the *interaction graph*
of the components, two of them joined when they share an event or an exclusion:

- ``"shared"`` (:func:`shared_event_order`, the default): a reversed depth-first walk over
  plants and specs together;
- ``"rcm"``, ``"bfs"``, ``"index"`` (:func:`plant_order`): reverse Cuthill–McKee,
  breadth-first (:func:`breadth_first_graph_order`) or index order of the plant
  components, each spec right after the last plant it shares an event with. For plants
  that interact along a sparse graph (positioners on a focal plane) ``"rcm"`` measured
  fastest.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from typing import Any

import networkx as nx
import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import depth_first_order

from supervisor.automaton import Automaton

__all__ = ["ORDERS", "breadth_first_graph_order", "component_order", "plant_order",
           "shared_event_order"]

ORDERS = ("shared", "rcm", "bfs", "index")
"""The named orders of :func:`component_order`."""


def shared_event_order(components: Sequence[Automaton],
                       exclusions: Sequence[tuple[int, int, Any]] = ()) -> list[int]:
    """The default variable order of the components: a depth-first walk of the graph that
    joins two components when they share an event or an exclusion, each connected part
    from its least connected component, then reversed, so that components that interact sit
    close: a chain of machines and buffers interleaves, a ring of philosophers and forks is
    walked around.

    Measured (``symbolic_supcon``, the issue's hand orders beside): Wonham's factory chain
    of 40 machines, 16.1 s against 14.8 s; 30 dining philosophers, 1.1 s against 1.3 s. The
    walk unreversed ran the philosophers in 29.7 s (each philosopher then follows its left
    fork instead of preceding it), and reverse Cuthill–McKee, which folds the ring, in 8.7 s.

    Examples
    --------
    >>> m = [Automaton.from_transitions([(0, f"s{k}", 1), (1, f"f{k}", 0)], 0, [0])
    ...      for k in range(3)]
    >>> b = [Automaton.from_transitions([(0, f"f{k}", 1), (1, f"s{k + 1}", 0)], 0, [0])
    ...      for k in range(2)]
    >>> shared_event_order(m + b)     # machines 0 1 2, buffers 3 4: interleaved
    [2, 4, 1, 3, 0]
    """
    n = len(components)
    owners = _owners(components)
    pairs = {(i, j) for ks in owners.values() for i in ks for j in ks if i != j}
    pairs |= {(int(k), int(l)) for k, l, _ in exclusions} | {(int(l), int(k))
                                                            for k, l, _ in exclusions}
    if not pairs:
        return list(range(n))
    rows, cols = zip(*sorted(pairs))
    graph = csr_matrix((np.ones(len(rows)), (rows, cols)), shape=(n, n))
    degree = np.diff(graph.indptr)
    order: list[int] = []
    placed = np.zeros(n, dtype=bool)
    for start in sorted(range(n), key=lambda k: (degree[k], k)):
        if not placed[start]:
            walk = depth_first_order(graph, start, directed=False,
                                     return_predecessors=False).tolist()
            order += walk
            placed[walk] = True
    return order[::-1]


def breadth_first_graph_order(nodes: Iterable[Any], edges: Iterable[tuple[Any, Any]]
                              ) -> list[Any]:
    """A breadth-first order of a graph: from a node of least degree (the least node among
    ties), neighbours in sorted order, every connected part in turn. Nodes that are joined
    end up close in the order.

    Examples
    --------
    >>> breadth_first_graph_order([0, 1, 2, 3, 4], [(0, 1), (1, 3), (0, 2)])
    [4, 2, 0, 1, 3]
    """
    graph = nx.Graph()
    graph.add_nodes_from(nodes)
    graph.add_edges_from(edges)
    order: list[Any] = []
    seen: set = set()
    while len(order) < graph.number_of_nodes():
        start = min((v for v in graph if v not in seen), key=lambda v: (graph.degree(v), v))
        layer = [start]
        seen.add(start)
        while layer:
            order += layer
            following = []
            for v in layer:
                for w in sorted(graph.neighbors(v)):
                    if w not in seen:
                        seen.add(w)
                        following.append(w)
            layer = following
    return order


def plant_order(plants: Sequence[Automaton], specs: Sequence[Automaton] = (),
                exclusions: Sequence[tuple[int, int, Any]] = (), method: str = "rcm"
                ) -> list[int]:
    """A variable order from the plant components' interaction graph (shared events and
    exclusions): ``method`` ``"rcm"`` (reverse Cuthill–McKee, networkx's), ``"bfs"``
    (:func:`breadth_first_graph_order`) or ``"index"``; each spec (numbered after the
    plants) right after the last plant, in that order, that shares an event with it (first
    when it shares none).

    Examples
    --------
    >>> ring = [Automaton.from_transitions([(0, f"e{k}", 1), (1, f"e{(k + 1) % 4}", 0)],
    ...                                    0, [0]) for k in range(4)]
    >>> plant_order(ring, method="bfs"), plant_order(ring, method="index")
    ([0, 1, 3, 2], [0, 1, 2, 3])
    """
    n = len(plants)
    owners = _owners(plants)
    edges = [(int(k), int(l)) for k, l, _ in exclusions]
    edges += [(ks[0], k) for ks in owners.values() for k in ks[1:] if k != ks[0]]
    if method == "rcm":
        graph = nx.Graph()
        graph.add_nodes_from(range(n))
        graph.add_edges_from(edges)
        plants_first = [int(k) for k in nx.utils.reverse_cuthill_mckee_ordering(graph)]
    elif method == "bfs":
        plants_first = breadth_first_graph_order(range(n), edges)
    elif method == "index":
        plants_first = list(range(n))
    else:
        raise ValueError(f"method must be 'rcm', 'bfs' or 'index', got {method!r}")
    place = {k: x for x, k in enumerate(plants_first)}
    after: dict[int, list[int]] = {}
    for x, s in enumerate(specs):
        shared = [place[k] for e in s.events for k in owners.get(e, ())]
        after.setdefault(max(shared, default=-1), []).append(n + x)
    order = after.get(-1, [])
    for x, k in enumerate(plants_first):
        order += [k] + after.get(x, [])
    return order


def _owners(components: Sequence[Automaton]) -> dict[str, list[int]]:
    """Each event's components, in order."""
    owners: dict[str, list[int]] = {}
    for k, a in enumerate(components):
        for e in a.events:
            owners.setdefault(e, []).append(k)
    return owners


def component_order(plants: Sequence[Automaton], specs: Sequence[Automaton] = (),
                    exclusions: Sequence[tuple[int, int, Any]] = (), method: str = "shared"
                    ) -> list[int]:
    """The order named ``method`` (one of :data:`ORDERS`) of plants and specs, plants
    numbered first."""
    if method == "shared":
        return shared_event_order(list(plants) + list(specs), exclusions)
    if method not in ORDERS:
        raise ValueError(f"order must be one of {', '.join(ORDERS)}, got {method!r}")
    return plant_order(plants, specs, exclusions, method)
