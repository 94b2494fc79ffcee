"""Isomorphism of deterministic automata: the same machine up to the names of its states.

Two deterministic automata are isomorphic when a bijection of their accessible states maps
the initial state to the initial state, every transition to a transition with the same event,
and marked states to marked states, over the same alphabet with the same controllability.
Determinism makes the bijection unique when it exists: it is found by walking both automata
from their initial states at once, one breadth-first level at a time over the transition
tables, in time linear in the transitions.
"""

from __future__ import annotations

import numpy as np

from supervisor.automaton import Automaton
from supervisor.reachability import accessible

__all__ = ["isomorphic", "isomorphism_map"]


def isomorphism_map(a: Automaton, b: Automaton) -> np.ndarray | None:
    """The state map ``m`` (``m[s]`` is the state of ``accessible(b)`` that state ``s`` of
    ``accessible(a)`` corresponds to) of an isomorphism of the accessible parts, or None.

    Events are matched by name; both alphabets must hold the same events with the same
    controllability (their order may differ).

    Examples
    --------
    >>> a = Automaton.from_transitions([(0, "x", 1), (1, "y", 0)], 0, [0], ["x"])
    >>> b = Automaton.from_transitions([("p", "y", "q"), ("q", "x", "p")], "q", ["q"], ["x"])
    >>> from supervisor import accessible
    >>> [accessible(b).state_labels[k] for k in isomorphism_map(a, b)]   # 0 → q, 1 → p
    ['q', 'p']
    >>> isomorphic(a, Automaton.from_transitions([(0, "x", 1), (1, "y", 0)], 0, [1], ["x"]))
    False
    """
    if set(a.events) != set(b.events) or set(a.controllable_events) != set(
            b.controllable_events):
        return None
    a, b = accessible(a), accessible(b)
    if a.n_states != b.n_states or a.n_transitions != b.n_transitions:
        return None
    if a.n_states == 0:
        return np.zeros(0, dtype=np.int64)
    table_a, table_b = a.table(), b.table(a.events)
    forward = np.full(a.n_states, -1, dtype=np.int64)
    backward = np.full(b.n_states, -1, dtype=np.int64)
    forward[a.init], backward[b.init] = b.init, a.init
    frontier = np.array([a.init], dtype=np.int64)
    while frontier.size:
        next_a, next_b = table_a[frontier], table_b[forward[frontier]]
        if ((next_a >= 0) != (next_b >= 0)).any():
            return None                   # an event defined in one and not in the other
        defined = next_a >= 0
        sa, sb = next_a[defined], next_b[defined]
        known = forward[sa] >= 0
        if (forward[sa[known]] != sb[known]).any():
            return None
        new_a, first = np.unique(sa[~known], return_index=True)
        new_b = sb[~known][first]
        if len(np.unique(new_b)) != new_b.size or (backward[new_b] >= 0).any():
            return None                   # two states of a would map to one of b
        # the same new state of a reached twice in this level must map to one state of b
        again = np.unique(np.column_stack([sa[~known], sb[~known]]), axis=0)
        if again.shape[0] != new_a.size:
            return None
        forward[new_a], backward[new_b] = new_b, new_a
        frontier = new_a
    if (forward < 0).any() or (a.marked != b.marked[forward]).any():
        return None
    return forward


def isomorphic(a: Automaton, b: Automaton) -> bool:
    """Whether the accessible parts of ``a`` and ``b`` are isomorphic (:func:`isomorphism_map`)."""
    return isomorphism_map(a, b) is not None
