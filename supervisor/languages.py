"""Marked languages: comparisons and the regular operations (complement, prefix closure,
union, concatenation, Kleene star)."""

from __future__ import annotations

import numpy as np

from supervisor.automaton import Automaton
from supervisor.budget import StateBudget
from supervisor.composition import compose, union_flags
from supervisor.determinization import table_subsets
from supervisor.errors import ModelError
from supervisor.reachability import accessible, trim

__all__ = ["complement", "concatenation", "kleene_star", "language_equal", "language_included",
           "prefix_closure", "union"]


def _completed(automaton: Automaton, events: tuple[str, ...], flags: np.ndarray) -> Automaton:
    """``automaton`` over ``events`` with a non-marked sink catching every undefined move."""
    n = automaton.n_states
    table = np.full((n + 1, len(events)), n, dtype=np.int32)
    own = automaton.table(events)
    table[:n] = np.where(own >= 0, own, n)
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
                        completed.init, presorted=True, check=False, name=automaton.name,
                        **automaton.event_flags())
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
    return trim(automaton).every_state_marked()


def _alphabet(*automata: Automaton) -> tuple[tuple[str, ...], np.ndarray]:
    """The union of the alphabets (in order of first appearance) with controllability, which
    must agree where an event is shared."""
    names: dict[str, bool] = {}
    for automaton in automata:
        for e, flag in zip(automaton.events, automaton.controllable.tolist()):
            if e in names and names[e] != flag:
                raise ModelError(f"event {e!r} is controllable in one automaton and not in "
                                 f"the other")
            names.setdefault(e, bool(flag))
    return tuple(names), np.array(list(names.values()), dtype=bool)


def union(a: Automaton, b: Automaton, max_states: int | None = None) -> Automaton:
    """The deterministic automaton of Lm(a) ∪ Lm(b) and L(a) ∪ L(b) over the union of the
    alphabets (libFAUDES's ``LanguageUnion``).

    The subset construction of the two side by side only ever holds one state of each (or
    none once one has no move), so it is built as a product: the reachable pairs ``(p, q)``
    with ``p`` or ``q`` "gone", breadth-first over the transition tables, a level at a time.
    A pair is marked when either member is.

    Examples
    --------
    >>> a = Automaton.from_transitions([(0, "a", 1)], 0, [1], ["a"])
    >>> b = Automaton.from_transitions([(0, "b", 1)], 0, [1], ["b"])
    >>> u = union(a, b)
    >>> u.n_states, u.events, language_included(a, u) and language_included(b, u)
    (3, ('a', 'b'), True)
    """
    names, flags = _alphabet(a, b)
    attributes = union_flags([a, b], names)
    if not (a.n_states or b.n_states):
        return Automaton.empty(names, flags, **attributes)
    table_a, table_b = _table_over(a, names), _table_over(b, names)
    width = b.n_states + 1                       # pair code: (p + 1) · width + (q + 1)
    start = (a.init + 1 if a.n_states else 0) * width + (b.init + 1 if b.n_states else 0)
    # states are numbered in the order found (level by level, codes ascending in a level):
    # sources come out sorted, as the Automaton stores them
    seen = np.array([start], dtype=np.int64)          # every code found, sorted
    number_of_seen = np.zeros(1, dtype=np.int64)      # their state numbers
    frontier, frontier_numbers = seen.copy(), number_of_seen.copy()
    found = [seen.copy()]
    src, event, dst = [], [], []
    with StateBudget("union", max_states) as budget:
        while frontier.size:
            p, q = frontier // width - 1, frontier % width - 1
            next_p = np.where(p[:, None] >= 0, table_a[np.maximum(p, 0)], -1)
            next_q = np.where(q[:, None] >= 0, table_b[np.maximum(q, 0)], -1)
            row, col = np.nonzero((next_p >= 0) | (next_q >= 0))
            codes = (next_p[row, col] + 1) * width + (next_q[row, col] + 1)
            src.append(frontier_numbers[row])
            event.append(col)
            dst.append(codes)
            fresh = np.unique(codes)
            at = np.searchsorted(seen, fresh)
            known = seen[np.minimum(at, seen.size - 1)] == fresh
            fresh, at = fresh[~known], at[~known]
            fresh_numbers = np.arange(seen.size, seen.size + fresh.size, dtype=np.int64)
            seen = np.insert(seen, at, fresh)         # stays sorted: a copy, no sort
            number_of_seen = np.insert(number_of_seen, at, fresh_numbers)
            found.append(fresh)
            budget.check(seen.size, sum(x.size for x in src))
            frontier, frontier_numbers = fresh, fresh_numbers
    codes_in_order = np.concatenate(found)
    state_dst = number_of_seen[np.searchsorted(seen, np.concatenate(dst))]
    return Automaton(seen.size, names, flags, np.concatenate(src), np.concatenate(event),
                     state_dst, _pair_marked(codes_in_order, width, a.marked, b.marked), 0,
                     presorted=True, **attributes)


def _table_over(automaton: Automaton, names: tuple[str, ...]) -> np.ndarray:
    """``automaton.table(names)`` in int64: pair codes and shifted states overflow int32."""
    return automaton.table(names).astype(np.int64)


def _pair_marked(codes: np.ndarray, width: int, marked_a, marked_b) -> np.ndarray:
    p, q = codes // width - 1, codes % width - 1
    in_a = (p >= 0) & np.asarray(marked_a, bool)[np.maximum(p, 0)] if len(marked_a) else \
        np.zeros(codes.size, bool)
    in_b = (q >= 0) & np.asarray(marked_b, bool)[np.maximum(q, 0)] if len(marked_b) else \
        np.zeros(codes.size, bool)
    return in_a | in_b


def concatenation(a: Automaton, b: Automaton, max_states: int | None = None) -> Automaton:
    """The deterministic automaton of Lm(a)·Lm(b) (libFAUDES's ``LanguageConcatenate``):
    silent moves from every marked state of ``a`` to the initial state of ``b``, only ``b``'s
    marked states marked. Its closed language is L(a) ∪ Lm(a)·L(b).

    Examples
    --------
    >>> a = Automaton.from_transitions([(0, "a", 1)], 0, [1], ["a"])
    >>> b = Automaton.from_transitions([(0, "b", 1)], 0, [1], ["b"])
    >>> ab = concatenation(a, b)
    >>> ab.n_states, [ab.events[e] for e in ab.event.tolist()]
    (3, ['a', 'b'])
    """
    names, flags = _alphabet(a, b)
    attributes = union_flags([a, b], names)
    if not (a.n_states and b.n_states):
        return Automaton.empty(names, flags, **attributes)
    table = np.vstack([_table_over(a, names), _shifted(_table_over(b, names), a.n_states)])
    marked_a = np.flatnonzero(a.marked)
    marked = np.concatenate([np.zeros(a.n_states, bool), b.marked])
    with StateBudget("concatenation", max_states) as budget:
        return table_subsets(table, [a.init], marked_a, np.full(marked_a.size,
                                                                a.n_states + b.init),
                             marked, names, flags, budget, event_flags=attributes)


def _shifted(table: np.ndarray, offset: int) -> np.ndarray:
    return np.where(table >= 0, table + offset, -1)


def kleene_star(automaton: Automaton, max_states: int | None = None) -> Automaton:
    """The deterministic automaton of Lm(automaton)* (libFAUDES's ``KleeneClosure``): a new
    marked initial state with a silent move to the old one, and silent moves back to it from
    every marked state.

    Examples
    --------
    >>> ab = Automaton.from_transitions([(0, "a", 1), (1, "b", 2)], 0, [2], ["a", "b"])
    >>> star = kleene_star(ab)                     # (ab)*: ε, ab, abab, …
    >>> from supervisor import minimize
    >>> star.n_states, minimize(star).n_states, bool(star.marked[star.init])
    (3, 2, True)
    """
    names, flags = automaton.events, automaton.controllable
    if not automaton.n_states:
        return Automaton(1, names, flags, np.zeros(0, np.int64), np.zeros(0, np.int64),
                         np.zeros(0, np.int64), np.array([True]), 0, **automaton.event_flags())
    new = automaton.n_states
    table = np.vstack([_table_over(automaton, names), np.full((1, len(names)), -1)])
    marked_states = np.flatnonzero(automaton.marked)
    with StateBudget("kleene_star", max_states) as budget:
        return table_subsets(table, [new], np.r_[new, marked_states],
                             np.r_[automaton.init, np.full(marked_states.size, new)],
                             np.concatenate([automaton.marked, [True]]), names, flags, budget,
                             event_flags=automaton.event_flags())
