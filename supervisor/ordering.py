"""Variable orders for the symbolic engine: which component's bits come where.

The order of the components matters more than anything else to the size of the BDDs
(docs/symbolic.md measures it). Every order here is computed on the *interaction graph*
of the components, two of them joined when they share an event or an exclusion:

- ``"shared"`` (:func:`shared_event_order`, the default): a reversed depth-first walk over
  plants and specs together;
- ``"rcm"``, ``"bfs"``, ``"index"`` (:func:`plant_order`): reverse Cuthill–McKee,
  breadth-first (:func:`breadth_first_graph_order`) or index order of the plant
  components, each spec right after the last plant it shares an event with;
- ``"width"`` (:func:`width_order`): the order whose prefixes leave the fewest distinct
  constraints on the components after them, counted from the exclusions' matrices — for
  positioners on a focal plane it measured 10–30× faster than ``"rcm"``
  (docs/symbolic.md).

:func:`state_codes` chooses, inside a component, which state gets which binary code.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from typing import Any

import networkx as nx
import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import depth_first_order

from supervisor.automaton import Automaton

__all__ = ["ORDERS", "breadth_first_graph_order", "component_order", "order_cost",
           "plant_order", "shared_event_order", "state_codes", "width_order"]

ORDERS = ("shared", "rcm", "bfs", "index", "width")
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
    return _specs_after(plants_first, plants, specs)


def _specs_after(plants_first: list[int], plants: Sequence[Automaton],
                 specs: Sequence[Automaton]) -> list[int]:
    """The plant order with each spec (numbered after the plants) right after the last plant
    that shares an event with it (first when it shares none)."""
    owners, n = _owners(plants), len(plants)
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


WIDTH_BEAM = 256
"""Prefixes :func:`width_order` keeps per length. On 19-positioner route planes 64 found the
optimum of an exact search over all subsets; on 37-positioner ones 64 left one order 1.7×
costlier than 256, and 1024 was within 4 % of 256 at three times the time (3.7 s)."""


def width_order(plants: Sequence[Automaton], specs: Sequence[Automaton] = (),
                exclusions: Sequence[tuple[int, int, Any]] = (), beam: int = WIDTH_BEAM
                ) -> list[int]:
    """The plant order whose prefixes are cheapest to cut, then each spec after its last
    plant (as :func:`plant_order`).

    Below a prefix of the order, a BDD over the components needs at most as many nodes as
    there are distinct ways the prefix's states constrain the components after it. A plant
    ``u`` of the prefix constrains its partners after it through its *classes*: its states
    grouped by their rows in the exclusion matrices against those partners (a partner that
    shares an event with ``u``, or an exclusion without a matrix, tells every state apart).
    The width of a prefix is the product of its plants' class counts; a beam search over
    prefixes (``beam`` kept per length, each grown by every unplaced plant) minimises the
    sum of the widths, :func:`order_cost`.

    Examples
    --------
    >>> chain = [Automaton.from_transitions([(0, f"e{k}", 1)], 0, [1]) for k in range(4)]
    >>> apart = np.array([[False, False], [False, True]])
    >>> width_order(chain, exclusions=[(0, 2, apart), (2, 1, apart), (1, 3, apart)])
    [0, 2, 1, 3]
    """
    cost = _PrefixCost(plants, exclusions)
    layer: dict[int, tuple[float, float, tuple[int, ...]]] = {0: (0.0, 0.0, ())}
    for _ in range(len(plants)):
        grown: dict[int, tuple[float, float, tuple[int, ...]]] = {}
        for placed, (total, width_log, order) in layer.items():
            for v in cost.candidates(placed):
                after = cost.added(placed, v, width_log)
                key = placed | (1 << v)
                entry = (total + 2.0 ** after, after, order + (v,))
                if key not in grown or entry < grown[key]:
                    grown[key] = entry
        layer = dict(sorted(grown.items(), key=lambda item: item[1])[:beam])
    (_, _, best), = layer.values()      # every plant placed: one prefix is left
    return _specs_after(list(best), plants, specs)


def order_cost(plants: Sequence[Automaton], exclusions: Sequence[tuple[int, int, Any]],
               order: Sequence[int]) -> float:
    """The sum over the prefixes of a plant order of their widths (see :func:`width_order`):
    an estimate of the BDD nodes at the boundaries between components."""
    cost = _PrefixCost(plants, exclusions)
    placed, width_log, total = 0, 0.0, 0.0
    for v in order:
        width_log = cost.added(placed, int(v), width_log)
        placed |= 1 << int(v)
        total += 2.0 ** width_log
    return total


class _PrefixCost:
    """The log2-width of prefixes (bit masks of placed plants), updated a plant at a time."""

    def __init__(self, plants: Sequence[Automaton], exclusions):
        n = len(plants)
        self.n = n
        self.labels: list[dict[int, np.ndarray]] = [{} for _ in range(n)]
        every = [np.arange(a.n_states) for a in plants]
        for u, v, rows in _each_side(exclusions):
            self._join(u, v, every[u] if rows is None else
                       np.unique(rows, axis=0, return_inverse=True)[1].reshape(-1))
        for ks in _owners(plants).values():
            for k in ks:
                for l in ks:
                    if k != l:
                        self._join(k, l, every[k])
        self.partners = [sum(1 << v for v in self.labels[u]) for u in range(n)]
        self.memo: dict[tuple[int, int], float] = {}

    def _join(self, u: int, v: int, labels: np.ndarray) -> None:
        if v in self.labels[u]:
            both = np.stack([self.labels[u][v], labels], axis=1)
            labels = np.unique(both, axis=0, return_inverse=True)[1].reshape(-1)
        self.labels[u][v] = labels

    def term(self, u: int, outside: int) -> float:
        """log2 of the classes of ``u``'s states as seen by its partners in ``outside``."""
        key = (u, outside & self.partners[u])
        if key not in self.memo:
            columns = [labels for v, labels in self.labels[u].items() if (key[1] >> v) & 1]
            self.memo[key] = 0.0 if not columns else math.log2(
                len(np.unique(np.stack(columns, axis=1), axis=0)))
        return self.memo[key]

    def added(self, placed: int, v: int, width_log: float) -> float:
        """The log2-width once ``v`` joins the prefix ``placed`` (of log2-width
        ``width_log``): ``v``'s own term, and its placed partners now see one fewer."""
        grown = placed | (1 << v)
        outside = ~grown
        width_log += self.term(v, outside)
        for u in self.labels[v]:
            if (placed >> u) & 1:
                width_log += self.term(u, outside) - self.term(u, ~placed)
        return width_log

    def candidates(self, placed: int) -> list[int]:
        """The unplaced plants."""
        return [v for v in range(self.n) if not (placed >> v) & 1]


def state_codes(components: Sequence[Automaton],
                exclusions: Sequence[tuple[int, int, Any]] = ()) -> list[np.ndarray]:
    """Per component, the binary code of each of its states (a permutation of its state
    indices): states sorted by their rows in the component's exclusion matrices, so that
    states the exclusions treat alike get neighbouring codes and share the BDD's nodes
    above their last bits (on the 19-positioner route planes: 31 % fewer nodes in the
    reachable set, half the time). A component without exclusions keeps its numbering.

    Examples
    --------
    >>> a = Automaton.from_transitions([(0, "e", 1), (1, "f", 2)], 0, [2])
    >>> rows = np.array([[True], [False], [True]])    # states 0 and 2 alike
    >>> [c.tolist() for c in state_codes([a, a], [(0, 1, np.hstack([rows, rows, rows]))])]
    [[1, 0, 2], [0, 1, 2]]
    """
    rows: list[list[np.ndarray]] = [[] for _ in components]
    for u, _, matrix in _each_side(exclusions):
        if matrix is not None:
            rows[u].append(matrix)
    codes = []
    for a, mine in zip(components, rows):
        if not mine:
            codes.append(np.arange(a.n_states))
            continue
        keys = np.concatenate(mine, axis=1)
        by_rows = np.lexsort(keys.T[::-1])       # first column most significant; stable
        codes.append(np.argsort(by_rows))
    return codes


def _each_side(exclusions: Sequence[tuple[int, int, Any]]):
    """Each exclusion seen from both of its components: ``(u, v, rows)``, ``rows`` its matrix
    with ``u``'s states as rows (None for an exclusion without a matrix)."""
    for k, l, forbidden in exclusions:
        matrix = None if forbidden is None else np.asarray(forbidden, dtype=bool)
        yield int(k), int(l), matrix
        yield int(l), int(k), None if matrix is None else matrix.T


def component_order(plants: Sequence[Automaton], specs: Sequence[Automaton] = (),
                    exclusions: Sequence[tuple[int, int, Any]] = (), method: str = "shared"
                    ) -> list[int]:
    """The order named ``method`` (one of :data:`ORDERS`) of plants and specs, plants
    numbered first."""
    if method == "shared":
        return shared_event_order(list(plants) + list(specs), exclusions)
    if method == "width":
        return width_order(plants, specs, exclusions)
    if method not in ORDERS:
        raise ValueError(f"order must be one of {', '.join(ORDERS)}, got {method!r}")
    return plant_order(plants, specs, exclusions, method)
