"""Comparisons of marked languages."""

from __future__ import annotations

import numpy as np

from supervisor.automaton import Automaton
from supervisor.composition import compose
from supervisor.reachability import accessible, trim

__all__ = ["complement", "language_equal", "language_included", "prefix_closure"]


def _completed(automaton: Automaton, events: tuple[str, ...], flags: np.ndarray) -> Automaton:
    """``automaton`` over ``events`` with a non-marked sink catching every undefined move."""
    n = automaton.n_states
    own = {e: i for i, e in enumerate(automaton.events)}
    table = np.full((n + 1, len(events)), n, dtype=np.int32)
    for j, e in enumerate(events):
        if e in own and n:
            column = automaton.table()[:, own[e]]
            table[:n, j] = np.where(column >= 0, column, n)
    src = np.repeat(np.arange(n + 1, dtype=np.int32), len(events))
    event = np.tile(np.arange(len(events), dtype=np.int32), n + 1)
    marked = np.concatenate([automaton.marked, [False]])
    init = automaton.init if n else 0
    return Automaton(n + 1, events, flags, src, event, table.reshape(-1), marked, init,
                     presorted=True)


def language_included(a: Automaton, b: Automaton, max_states: int | None = None) -> bool:
    """Whether Lm(a) ⊆ Lm(b) (strings over event names; controllability is ignored).

    The check explores the product of trim(a) with b completed by a sink state; ``max_states``
    bounds it (:class:`StateLimitError`).

    Examples
    --------
    >>> ab = Automaton.from_transitions([(0, "a", 1), (1, "b", 2)], 0, [2], ["a", "b"])
    >>> a_star_b = Automaton.from_transitions([(0, "a", 0), (0, "b", 1)], 0, [1], ["a", "b"])
    >>> language_included(ab, a_star_b), language_included(a_star_b, ab)
    (True, False)
    """
    a = trim(a)
    if a.n_states == 0:
        return True
    used = set(np.unique(a.event).tolist())
    if any(a.events[i] not in b.events for i in used):
        return False
    checker = _completed(b, a.events, a.controllable)
    pair = compose([a, checker], strict=True, max_states=max_states,
                   operation="language_included").automaton
    states = pair.state_tuples()
    accepted_by_b = checker.marked[states[:, 1]]
    return bool(np.all(accepted_by_b[a.marked[states[:, 0]]]))


def language_equal(a: Automaton, b: Automaton, max_states: int | None = None) -> bool:
    """Whether Lm(a) = Lm(b).

    Examples
    --------
    >>> one = Automaton.from_transitions([(0, "a", 0)], 0, [0], ["a"])
    >>> two = Automaton.from_transitions([(0, "a", 1), (1, "a", 0)], 0, [0, 1], ["a"])
    >>> language_equal(one, two)
    True
    """
    return (language_included(a, b, max_states=max_states)
            and language_included(b, a, max_states=max_states))


def complement(automaton: Automaton) -> Automaton:
    """The complement Σ* − Lm(automaton) over the automaton's alphabet (libFAUDES's
    ``LanguageComplement``): every undefined move goes to a new unmarked sink, then marked
    and unmarked states swap. The closed language of the result is Σ*.

    Examples
    --------
    >>> a = Automaton.from_transitions([(0, "a", 1)], 0, [1], ["a"])   # Lm = {a}
    >>> c = complement(a)
    >>> language_included(a, c), bool(c.marked[c.init])   # a is not in it; the empty string is
    (False, True)
    >>> language_equal(complement(c), a)
    True
    """
    completed = _completed(automaton, automaton.events, automaton.controllable)
    flipped = Automaton(completed.n_states, completed.events, completed.controllable,
                        completed.src, completed.event, completed.dst, ~completed.marked,
                        completed.init, presorted=True, check=False, name=automaton.name)
    return accessible(flipped)


def prefix_closure(automaton: Automaton) -> Automaton:
    """The automaton of the prefix closure of Lm(automaton) (libFAUDES's ``PrefixClosure``):
    the trim part with every state marked, so that its marked and closed languages are both
    the prefixes of Lm.

    Examples
    --------
    >>> a = Automaton.from_transitions([(0, "a", 1), (1, "b", 2), (0, "c", 3)], 0, [2],
    ...                                ["a", "b", "c"])
    >>> p = prefix_closure(a)
    >>> p.n_states, bool(p.marked.all())   # the dead end after c is gone
    (3, True)
    """
    trimmed = trim(automaton)
    return Automaton(trimmed.n_states, trimmed.events, trimmed.controllable, trimmed.src,
                     trimmed.event, trimmed.dst, np.ones(trimmed.n_states, dtype=bool),
                     trimmed.init, state_labels=trimmed.state_labels, presorted=True,
                     check=False, name=trimmed.name)
