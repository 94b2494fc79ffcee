"""Reachability restrictions: accessible, coaccessible and trim parts of an automaton."""

from __future__ import annotations

import math

import numpy as np
import scipy.sparse
from scipy.sparse.csgraph import breadth_first_order

from supervisor.automaton import Automaton

__all__ = ["accessible", "coaccessible", "trim", "reachable_mask", "group_by_key",
           "concatenated_ranges", "distance_to_marked", "shortest_accepted_string",
           "unwound"]


_LEVELS_IN_NUMPY = 512  # breadth-first levels searched with array operations before csgraph


def concatenated_ranges(starts: np.ndarray, lengths: np.ndarray) -> np.ndarray:
    """Concatenation of ``arange(starts[i], starts[i] + lengths[i])`` over all i (int64):
    the edge indices of CSR rows, for instance.

    Examples
    --------
    >>> concatenated_ranges(np.array([5, 0]), np.array([2, 3])).tolist()
    [5, 6, 0, 1, 2]
    """
    lengths = np.asarray(lengths, dtype=np.int64)
    total = int(lengths.sum())
    if total == 0:
        return np.empty(0, dtype=np.int64)
    ends = np.cumsum(lengths)
    shift = np.repeat(np.asarray(starts, np.int64) - (ends - lengths), lengths)
    return np.arange(total, dtype=np.int64) + shift


_SORT_SLICE = 1 << 16   # elements placed at once by the counting sort (bounds its temporaries)
_COUNT_SLICE = 1 << 22  # elements counted at once (each count pass costs the number of keys)


def group_by_key(n_keys: int, keys: np.ndarray, *values: np.ndarray
                 ) -> tuple[np.ndarray, list[np.ndarray]]:
    """Stable counting sort of ``values`` by ``keys`` (ints in ``0..n_keys-1``): the CSR row
    pointer (int64, ``n_keys + 1``) and each value array reordered by key.

    Runs a slice of edges at a time, so that the temporaries are those of one slice, never an
    int64 order of every element (``np.argsort`` of the whole array would cost 8 bytes per
    element more than the result).
    """
    keys = np.asarray(keys)
    counts = np.zeros(n_keys, dtype=np.int64)
    for lo in range(0, keys.size, _COUNT_SLICE):  # bincount casts to int64: by slices
        counts += np.bincount(keys[lo:lo + _COUNT_SLICE], minlength=n_keys)
    indptr = np.zeros(n_keys + 1, dtype=np.int64)
    np.cumsum(counts, out=indptr[1:])
    del counts
    out = [np.empty(keys.size, dtype=np.asarray(v).dtype) for v in values]
    if keys.size > 1 and not np.any(keys[1:] < keys[:-1]):  # sorted already
        for o, v in zip(out, values):
            o[:] = v
        return indptr, out
    fill = indptr[:-1].copy()  # next free slot of each key
    for lo in range(0, keys.size, _SORT_SLICE):
        k = keys[lo:lo + _SORT_SLICE]
        order = np.argsort(k, kind="stable")
        ordered = k[order]
        first = np.ones(ordered.size, dtype=bool)
        first[1:] = ordered[1:] != ordered[:-1]
        starts = np.flatnonzero(first)
        sizes = np.diff(np.append(starts, ordered.size))
        slot = fill[ordered] + (np.arange(ordered.size) - np.repeat(starts, sizes))
        for o, v in zip(out, values):
            o[slot] = np.asarray(v)[lo:lo + _SORT_SLICE][order]
        fill[ordered[starts]] += sizes
    return indptr, out


def reachable_mask(n_states: int, heads: np.ndarray, tails: np.ndarray,
                   seeds: np.ndarray) -> np.ndarray:
    """Boolean mask of the states reachable from ``seeds`` along the edges ``heads → tails``.

    The edges become an int32 CSR (a counting sort by head, skipped when the heads are
    sorted already, as an automaton's forward edges are). The search runs level by level
    with array operations, which needs nothing beyond the CSR; a graph still unfinished
    after a few hundred levels (a long chain) is finished by one compiled breadth-first
    search of ``scipy.sparse.csgraph``, linear in the edges whatever the depth.
    """
    seeds = np.asarray(seeds)
    if seeds.dtype == bool:
        seeds = np.flatnonzero(seeds)
    mask = np.zeros(n_states, dtype=bool)
    if seeds.size == 0:
        return mask
    mask[seeds] = True
    if np.asarray(heads).size == 0:
        return mask
    heads = np.asarray(heads)
    tails = np.asarray(tails)
    indptr, (indices,) = group_by_key(n_states, heads, tails.astype(np.int32, copy=False))
    frontier = np.unique(seeds).astype(np.int64)
    slot = np.empty(n_states, dtype=np.int32)  # deduplicates a level without sorting it
    for _ in range(_LEVELS_IN_NUMPY):
        starts = indptr[frontier]
        reached = indices[concatenated_ranges(starts, indptr[frontier + 1] - starts)]
        reached = reached[~mask[reached]]
        if reached.size == 0:
            return mask
        position = np.arange(reached.size, dtype=np.int32)
        slot[reached] = position                    # the last write of each state wins
        frontier = reached[slot[reached] == position].astype(np.int64)
        mask[frontier] = True
    # deep graph: one compiled search from a virtual source joined to the current frontier
    indices = np.concatenate([indices, frontier.astype(np.int32)])
    indptr = np.concatenate([indptr, [indices.size]])
    graph = scipy.sparse.csr_matrix(
        (np.ones(indices.size, dtype=np.float64), indices, indptr),
        shape=(n_states + 1, n_states + 1))
    order = breadth_first_order(graph, n_states, directed=True, return_predecessors=False)
    mask[order[order < n_states]] = True
    return mask


def accessible_mask(automaton: Automaton) -> np.ndarray:
    """Mask of the states reachable from the initial state."""
    if automaton.n_states == 0:
        return np.zeros(0, dtype=bool)
    return reachable_mask(automaton.n_states, automaton.src, automaton.dst,
                          np.array([automaton.init]))


def coaccessible_mask(automaton: Automaton) -> np.ndarray:
    """Mask of the states from which a marked state can be reached."""
    return reachable_mask(automaton.n_states, automaton.dst, automaton.src, automaton.marked)


def accessible(automaton: Automaton) -> Automaton:
    """Restrict an automaton to the states reachable from its initial state.

    Examples
    --------
    >>> a = Automaton.from_transitions([(0, "a", 1), (2, "b", 0)], init=0, marked=[1],
    ...                                controllable=["a"])
    >>> accessible(a).n_states
    2
    """
    return automaton.restrict(accessible_mask(automaton))


def coaccessible(automaton: Automaton) -> Automaton:
    """Restrict an automaton to the states from which a marked state can be reached.

    The initial state is kept only if it is coaccessible (otherwise the result is empty).

    Examples
    --------
    >>> a = Automaton.from_transitions([(0, "a", 1), (0, "b", 2)], init=0, marked=[1],
    ...                                controllable=["a", "b"])
    >>> coaccessible(a).n_states
    2
    """
    return automaton.restrict(coaccessible_mask(automaton))


def trim(automaton: Automaton) -> Automaton:
    """Restrict an automaton to its states that are both accessible and coaccessible.

    Examples
    --------
    >>> a = Automaton.from_transitions([(0, "a", 1), (0, "b", 2), (3, "a", 1)], init=0,
    ...                                marked=[1], controllable=["a", "b"])
    >>> trim(a).n_states, trim(a).n_transitions
    (2, 1)
    """
    return automaton.restrict(accessible_mask(automaton) & coaccessible_mask(automaton))


def shortest_accepted_string(automaton: Automaton) -> list[str]:
    """A shortest event string from the initial state to a marked state (breadth-first;
    among the shortest, the one found first with transitions in stored order).

    Raises ValueError when the automaton is empty or no marked state is reachable.

    Examples
    --------
    >>> a = Automaton.from_transitions([(0, "a", 1), (1, "b", 2), (0, "c", 2)], 0, [2])
    >>> shortest_accepted_string(a)
    ['c']
    """
    if automaton.n_states == 0:
        raise ValueError("an empty automaton accepts nothing")
    if automaton.marked[automaton.init]:
        return []
    graph = scipy.sparse.csr_matrix((np.ones(automaton.n_transitions),
                                     (automaton.src, automaton.dst)),
                                    shape=(automaton.n_states,) * 2)
    order, predecessor = breadth_first_order(graph, automaton.init, directed=True,
                                             return_predecessors=True)
    goal = next((int(s) for s in order if automaton.marked[s]), None)
    if goal is None:
        raise ValueError("no marked state is reachable")
    path = [goal]
    while path[-1] != automaton.init:
        path.append(int(predecessor[path[-1]]))
    path.reverse()
    events = []
    offsets = automaton.offsets
    for u, v in zip(path[:-1], path[1:]):
        row = slice(offsets[u], offsets[u + 1])
        k = int(np.flatnonzero(automaton.dst[row] == v)[0])
        events.append(automaton.events[int(automaton.event[row][k])])
    return events


def distance_to_marked(a: Automaton) -> np.ndarray:
    """Each state's fewest transitions to a marked state of ``a`` alone (inf: none)."""
    distance = np.full(a.n_states, math.inf)
    layer = np.flatnonzero(a.marked)
    distance[layer] = 0
    steps = 0
    while layer.size:
        steps += 1
        into = np.isin(a.dst, layer)
        layer = np.unique(a.src[into])
        layer = layer[distance[layer] == math.inf]
        distance[layer] = steps
    return distance


def unwound(came: dict, state) -> list:
    """The events of a search's path to ``state``: ``came`` maps each state reached to
    ``(previous state, event)``, the start to ``(None, None)``."""
    events = []
    while came[state][0] is not None:
        state, event = came[state]
        events.append(event)
    events.reverse()
    return events
