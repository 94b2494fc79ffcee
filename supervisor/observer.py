"""The observer property of a natural projection (Wong and Wonham).

The natural projection ``P`` onto high-level events ``Σo`` is an *Lm-observer* of an automaton
when every high-level continuation the abstraction offers can be realised from every string
that looks the same: for each ``s`` of ``L`` and high-level string ``t`` with
``P(s) t ∈ P(Lm)``, some ``u`` has ``s u ∈ Lm`` and ``P(s u) = P(s) t``. The *L-observer* is
the same with ``L`` in place of ``Lm``. Abstractions by observer projections keep
nonblocking: it is the condition under which hierarchical and modular results carry over
from the abstraction to the plant.
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np

from supervisor.automaton import Automaton
from supervisor.determinization import silent_closure, tables
from supervisor.errors import ModelError
from supervisor.reachability import accessible, reachable_mask, unwound

__all__ = ["OBSERVER_LANGUAGES", "is_observer", "observer_violation"]

OBSERVER_LANGUAGES = ("marked", "generated", "both")
"""The languages :func:`is_observer` can test: Lm-observer, L-observer, or both (libFAUDES's
*natural observer*)."""

Witness = tuple[tuple[str, ...], tuple[str, ...]]


def is_observer(automaton: Automaton, events: Iterable[str], language: str = "marked") -> bool:
    """Whether the natural projection onto ``events`` is an observer of ``automaton``.

    Parameters
    ----------
    automaton : Automaton
    events : iterable of str
        The high-level (kept) events.
    language : {"marked", "generated", "both"}
        Lm-observer (the default), L-observer, or both: libFAUDES's ``IsNaturalObserver``,
        which agrees with ``language="both"`` on accessible automata (tested) and checks the
        unreachable states too.

    Examples
    --------
    After the silent ``tau`` the plant can always still finish, so the abstraction onto
    ``done`` tells the truth; after ``tau2`` it cannot:

    >>> ok = Automaton.from_transitions([(0, "tau", 1), (1, "done", 2), (1, "fail", 0)],
    ...                                 0, [2])
    >>> is_observer(ok, ["done", "fail"])
    True
    >>> dead = Automaton.from_transitions([(0, "tau", 1), (0, "tau2", 3), (1, "done", 2)],
    ...                                   0, [2])
    >>> is_observer(dead, ["done"]), observer_violation(dead, ["done"])
    (False, (('tau2',), ('done',)))
    """
    return observer_violation(automaton, events, language) is None


def observer_violation(automaton: Automaton, events: Iterable[str],
                       language: str = "marked") -> Witness | None:
    """A witness ``(s, t)`` that the projection onto ``events`` is not an observer, or
    ``None``: ``s`` is a string of ``L``, ``t`` a high-level string with ``P(s) t`` in
    ``P(Lm)`` (``P(L)`` for ``language="generated"``), and no ``u`` has ``s u`` in ``Lm``
    (``L``) with ``P(s u) = P(s) t``.

    The search runs over pairs ``(Y, X)``: ``X`` is a state of the projected automaton (the
    states that look alike) and ``Y ⊆ X`` the states reachable from one of them with the same
    observation since; a pair where ``X`` holds a marked state and ``Y`` does not is a
    violation. Pairs are shared between the starting states, so each is visited once.
    """
    if language not in OBSERVER_LANGUAGES:
        raise ModelError(f"language={language!r}: expected one of {OBSERVER_LANGUAGES}")
    names = [str(e) for e in events]
    unknown = [e for e in names if e not in automaton.events]
    if unknown:
        raise ModelError(f"cannot project onto {unknown}: not in the alphabet "
                         f"{automaton.events}")
    kinds = ["marked", "generated"] if language == "both" else [language]
    for kind in kinds:
        found = _violation(_with_marking(automaton, kind), set(names))
        if found is not None:
            return found
    return None


def _with_marking(automaton: Automaton, kind: str) -> Automaton:
    """The accessible part, every state marked for the generated language."""
    reach = accessible(automaton)
    return reach if kind == "marked" else reach.every_state_marked()


def _violation(automaton: Automaton, high: set[str]) -> Witness | None:
    if automaton.n_states == 0:
        return None
    keep = np.array([e in high for e in automaton.events], dtype=bool)
    moves, silent = tables(automaton.n_states, automaton.src,
                           np.where(keep[automaton.event], automaton.event, -1), automaton.dst)
    closure = silent_closure(silent)
    step = _stepper(moves, closure)
    completes = _completing(closure({automaton.init}), step, automaton.marked)
    seen: set[tuple[frozenset[int], frozenset[int]]] = set()
    name = automaton.events.__getitem__
    for state, alike, s in _looks(automaton, keep, closure):
        t = _incomplete(closure({state}), alike, step, automaton.marked, completes, seen)
        if t is not None:
            return tuple(map(name, s)), tuple(map(name, t))
    return None


def _stepper(moves, closure):
    """``step(states)``: for each event, the silent closure of the successors. Each subset
    is stepped once and kept as one shared object (the searches meet the same subsets
    again and again: recomputed, each visit held a fresh copy of its members)."""
    shared: dict[frozenset[int], frozenset[int]] = {}
    stepped: dict[frozenset[int], dict[int, frozenset[int]]] = {}

    def step(states: frozenset[int]) -> dict[int, frozenset[int]]:
        known = stepped.get(states)
        if known is not None:
            return known
        out: dict[int, set[int]] = {}
        for s in states:
            for e, d in moves.get(s, ()):
                out.setdefault(e, set()).add(d)
        result = {}
        for e, d in out.items():
            target = closure(d)
            result[e] = shared.setdefault(target, target)
        stepped[states] = result
        return result
    return step


def _completing(start, step, marked) -> set[frozenset[int]]:
    """The subsets of the projected automaton that can reach one holding a marked state."""
    index = {start: 0}
    src: list[int] = []
    dst: list[int] = []
    queue = [start]
    while queue:
        current = queue.pop()
        for target in step(current).values():
            if target not in index:
                index[target] = len(index)
                queue.append(target)
            src.append(index[current])
            dst.append(index[target])
    holds_mark = np.array([_holds(s, marked) for s in index], dtype=bool)
    able = reachable_mask(len(index), np.array(dst, np.int64), np.array(src, np.int64),
                          holds_mark)
    return {s for s, k in index.items() if able[k]}


def _looks(automaton: Automaton, keep: np.ndarray, closure):
    """Every reachable ``(state, X, s)``: ``s`` leads to ``state`` and ``X`` is the set of
    states the strings observed as ``P(s)`` lead to (breadth first, so ``s`` is short)."""
    start = closure({automaton.init})
    first = (automaton.init, start)
    parent: dict[tuple[int, frozenset[int]], tuple] = {first: (None, None)}
    queue = [first]
    for state, alike in queue:
        yield state, alike, tuple(unwound(parent, (state, alike)))
        successors: dict[int, set[int]] = {}
        for q in alike:
            for k in range(automaton.offsets[q], automaton.offsets[q + 1]):
                if keep[automaton.event[k]]:
                    successors.setdefault(int(automaton.event[k]), set()).add(
                        int(automaton.dst[k]))
        for k in range(automaton.offsets[state], automaton.offsets[state + 1]):
            e, d = int(automaton.event[k]), int(automaton.dst[k])
            nxt = (d, closure(successors[e])) if keep[e] else (d, alike)
            if nxt not in parent:
                parent[nxt] = ((state, alike), e)
                queue.append(nxt)


def _incomplete(start, looks_alike, step, marked, completes, seen):
    """The high-level string (event indices) from ``(start, looks_alike)`` to a pair where
    the look-alikes hold a marked state and the states reached do not; ``None`` if there is
    none among the pairs not yet ``seen``. Depth first; each pair is pushed once and keeps
    only the pair and event it came from (a string per pending pair made the memory grow
    with the square of the depth: 11.5 GiB at 786,432 states)."""
    first = (start, looks_alike)
    if first in seen:
        return None
    seen.add(first)
    came: dict[tuple, tuple] = {first: (None, None)}
    stack = [first]
    while stack:
        pair = stack.pop()
        reached, alike = pair
        if _holds(alike, marked) and not _holds(reached, marked):
            return tuple(unwound(came, pair))
        ours = step(reached)
        for e, target in step(alike).items():
            if target in completes:
                following = (ours.get(e, frozenset()), target)
                if following not in seen:
                    seen.add(following)
                    came[following] = (pair, e)
                    stack.append(following)
    return None


def _holds(states: frozenset[int], marked: np.ndarray) -> bool:
    return any(marked[s] for s in states)
