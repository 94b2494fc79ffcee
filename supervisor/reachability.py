"""Reachability restrictions: accessible, coaccessible and trim parts of an automaton."""

from __future__ import annotations

import numpy as np
import scipy.sparse
from scipy.sparse.csgraph import breadth_first_order

from supervisor.automaton import Automaton

__all__ = ["accessible", "coaccessible", "trim", "reachable_mask"]


def reachable_mask(n_states: int, heads: np.ndarray, tails: np.ndarray,
                   seeds: np.ndarray) -> np.ndarray:
    """Boolean mask of the states reachable from ``seeds`` along the edges ``heads → tails``.

    One breadth-first search in compiled code from a virtual source joined to every seed, so
    the cost is linear in the edges whatever the depth of the graph.
    """
    seeds = np.asarray(seeds)
    if seeds.dtype == bool:
        seeds = np.flatnonzero(seeds)
    mask = np.zeros(n_states, dtype=bool)
    if seeds.size == 0:
        return mask
    if heads.size == 0:
        mask[seeds] = True
        return mask
    heads = np.asarray(heads)
    tails = np.asarray(tails)
    m = heads.size
    # CSR rows by head: a stable counting sort unless the heads are sorted already (the
    # forward edges of an automaton are), plus one virtual row that points at every seed
    if m > 1 and np.any(heads[1:] < heads[:-1]):
        order = np.argsort(heads, kind="stable")
        indices = np.empty(m + seeds.size, dtype=np.int32)
        np.take(tails, order, out=indices[:m])
        del order
    else:
        indices = np.empty(m + seeds.size, dtype=np.int32)
        indices[:m] = tails
    indices[m:] = seeds
    indptr = np.empty(n_states + 2, dtype=np.int64)
    indptr[0] = 0
    np.cumsum(np.bincount(heads, minlength=n_states), out=indptr[1:n_states + 1])
    indptr[n_states + 1] = m + seeds.size
    if m + seeds.size < 2 ** 31:
        indptr = indptr.astype(np.int32)
    graph = scipy.sparse.csr_matrix(  # float64 data: what csgraph would convert to anyway
        (np.ones(indices.size, dtype=np.float64), indices, indptr),
        shape=(n_states + 1, n_states + 1))
    order = breadth_first_order(graph, n_states, directed=True, return_predecessors=False)
    mask[order[order < n_states]] = True
    return mask


def accessible_mask(automaton: Automaton) -> np.ndarray:
    """Mask of the states reachable from the initial state."""
    if automaton.n_states == 0:
        return np.zeros(0, dtype=bool)
    return reachable_mask(automaton.n_states, automaton.src, automaton.dst, [automaton.init])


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
