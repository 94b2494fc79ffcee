"""Observability (Lin and Wonham): whether a supervisor that sees only the observable events
can still enforce a language.

``K`` is *observable* with respect to the plant, its observable events and its controllable
events when two strings of ``K̄`` that look the same never need different control or marking
decisions: for ``s, s' ∈ K̄`` with ``P(s) = P(s')`` and a controllable ``σ``, ``sσ ∈ K̄`` and
``s'σ ∈ L(plant)`` give ``s'σ ∈ K̄``; and ``s ∈ K``, ``s' ∈ K̄ ∩ Lm(plant)`` give ``s' ∈ K``.
A controllable and observable ``K`` (closed under ``Lm``) is exactly what a partially
observing supervisor can achieve; normal languages are observable, not conversely.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from supervisor.automaton import Automaton
from supervisor.composition import sync
from supervisor.errors import ModelError
from supervisor.reachability import accessible, trim

__all__ = ["ObservabilityViolation", "is_observable", "observability_violation"]


class ObservabilityViolation(NamedTuple):
    """Two strings of ``K̄`` that look the same, and the decision they disagree on: the
    controllable ``event`` that ``first`` may continue with and ``second`` may not although
    the plant allows it, or, with ``event`` ``None``, ``first`` in ``K`` and ``second`` a
    marked plant string outside ``K``."""

    first: tuple[str, ...]
    second: tuple[str, ...]
    event: str | None


def is_observable(plant: Automaton, candidate: Automaton, closed: bool = False) -> bool:
    """Whether ``K = Lm(plant) ∩ Lm(candidate)`` (``L(plant) ∩ L(candidate)`` with
    ``closed``, which drops the marking condition) is observable with respect to the plant,
    its observable and its controllable events.

    Examples
    --------
    The plant may do an unobservable ``u`` before the controllable ``a``; the spec allows
    ``a`` only without ``u``. Both look alike when ``a`` is decided:

    >>> plant = Automaton.from_transitions([(0, "u", 1), (0, "a", 2), (1, "a", 3)], 0,
    ...                                    [0, 1, 2, 3], ["a"], unobservable=["u"])
    >>> spec = Automaton.from_transitions([(0, "u", 1), (0, "a", 2)], 0, [0, 1, 2], ["a"])
    >>> is_observable(plant, spec)
    False
    >>> observability_violation(plant, spec)
    ObservabilityViolation(first=(), second=('u',), event='a')
    """
    return observability_violation(plant, candidate, closed) is None


def observability_violation(plant: Automaton, candidate: Automaton,
                            closed: bool = False) -> ObservabilityViolation | None:
    """A pair of look-alike strings that breaks observability, or ``None``.

    The search runs over pairs of states of the automaton of ``K`` reached by two strings
    with the same projection: an unobservable event moves one of them, an observable one
    both. Each pair is visited once; the strings are shortest.
    """
    outside = [e for e in candidate.events if e not in plant.events]
    if outside:
        raise ModelError(f"the candidate uses events outside the plant alphabet: {outside}")
    language = sync(plant, candidate)
    language = accessible(language).every_state_marked() if closed else trim(language)
    if language.n_states == 0:
        return None
    plant_state = language.state_tuples()[:, 0]
    table = language.table(plant.events)
    plant_table = plant.table(plant.events)
    check = _Decisions(table, plant_table, plant_state, language.marked, plant, closed)
    return _search(table, plant.observable, check, plant.events, language.init)


_CHUNK = 1 << 18
"""Pairs whose decisions are compared at once (bounds the boolean temporaries)."""


class _Decisions:
    """The two conditions at pairs of states ``(x, y)`` of ``K``'s automaton."""

    def __init__(self, table, plant_table, plant_state, marked, plant, closed):
        self.table, self.plant_table, self.plant_state = table, plant_table, plant_state
        self.marked, self.plant_marked, self.closed = marked, plant.marked, closed
        self.controllable = np.flatnonzero(plant.controllable)

    def first(self, xs: np.ndarray, ys: np.ndarray) -> tuple[int, int] | None:
        """The first pair (its position) that disagrees and on what: an event index, ``-1``
        for marking; ``None`` if no pair does."""
        c = self.controllable
        for lo in range(0, xs.size, _CHUNK):
            x, y = xs[lo:lo + _CHUNK], ys[lo:lo + _CHUNK]
            wrong = ((self.table[x][:, c] >= 0) & (self.table[y][:, c] < 0)
                     & (self.plant_table[self.plant_state[y]][:, c] >= 0))
            control = wrong.any(axis=1)
            marking = np.zeros(x.size, dtype=bool) if self.closed else (
                self.marked[x] & ~self.marked[y] & self.plant_marked[self.plant_state[y]])
            hit = np.flatnonzero(control | marking)
            if hit.size:
                k = int(hit[0])
                event = int(c[np.argmax(wrong[k])]) if control[k] else -1
                return lo + k, event
        return None


def _search(table, observable, check: _Decisions, names,
            init: int) -> ObservabilityViolation | None:
    """Breadth first over the look-alike pairs (plain lists: the search is Python), then
    every pair's decisions at once (numpy); the first disagreeing pair in breadth-first
    order has the shortest strings."""
    rows = table.tolist()
    seen = observable.tolist()
    start = (init, init)
    parent: dict[tuple[int, int], tuple | None] = {start: None}
    queue = [start]
    for pair in queue:
        x, y = pair
        row_x, row_y = rows[x], rows[y]
        for e, (dx, dy) in enumerate(zip(row_x, row_y)):
            if seen[e]:
                moves = [((dx, dy), 2)] if dx >= 0 and dy >= 0 else []
            else:
                moves = ([((dx, y), 0)] if dx >= 0 else []) + (
                    [((x, dy), 1)] if dy >= 0 else [])
            for nxt, moved in moves:
                if nxt not in parent:
                    parent[nxt] = (pair, e, moved)
                    queue.append(nxt)
    pairs = np.array(queue, dtype=np.int64)
    found = check.first(pairs[:, 0], pairs[:, 1])
    if found is None:
        return None
    k, event = found
    first, second = _strings(parent, queue[k], names)
    return ObservabilityViolation(first, second, None if event < 0 else names[event])


def _strings(parent, pair, names) -> tuple[tuple[str, ...], tuple[str, ...]]:
    first: list[str] = []
    second: list[str] = []
    while parent[pair] is not None:
        pair, e, moved = parent[pair]
        if moved != 1:
            first.append(names[e])
        if moved != 0:
            second.append(names[e])
    return tuple(reversed(first)), tuple(reversed(second))
