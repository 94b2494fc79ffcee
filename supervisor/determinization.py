"""Subset construction: a deterministic automaton of a nondeterministic one with silent moves.

:func:`determinize` takes the transitions of a nondeterministic automaton (several initial
states, several successors per event, silent moves) and returns the :class:`Automaton` of the
same marked and generated languages. :func:`subsets` is the engine, shared with the natural
projection (:mod:`supervisor.projection`) and the language operations
(:mod:`supervisor.languages`): only the reachable subsets are built, and a subset is marked
when it holds a marked state.
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np

from supervisor.automaton import Automaton
from supervisor.budget import StateBudget
from supervisor.errors import ModelError

__all__ = ["SILENT", "determinize", "subsets"]

SILENT = None
"""The event of a silent (ε) transition in :func:`determinize`'s input."""


def _closure_of(silent: dict[int, list[int]]):
    def closure(states: Iterable[int]) -> frozenset[int]:
        seen = set(states)
        stack = list(seen)
        while stack:
            for d in silent.get(stack.pop(), ()):
                if d not in seen:
                    seen.add(d)
                    stack.append(d)
        return frozenset(seen)
    return closure


def subsets(init_states: Iterable[int], moves: dict[int, list[tuple[int, int]]],
            silent: dict[int, list[int]], marked: np.ndarray, names: tuple[str, ...],
            flags: np.ndarray, budget: StateBudget, name: str = "") -> Automaton:
    """The subset construction from ``init_states`` over ``moves`` (state → (event, state)
    pairs, events indexing ``names``) with the silent moves ``silent`` (state → states)."""
    closure = _closure_of(silent)
    start = closure(init_states)
    if not start:
        return Automaton.empty(names, flags)
    elements = len(start)  # a subset's members cost memory like transitions do
    index = {start: 0}
    queue = [start]
    src: list[int] = []
    ev: list[int] = []
    dst: list[int] = []
    while queue:
        current = queue.pop()
        successors: dict[int, set[int]] = {}
        for s in current:
            for e, d in moves.get(s, ()):
                successors.setdefault(e, set()).add(d)
        for e in sorted(successors):
            target = closure(successors[e])
            if target not in index:
                index[target] = len(index)
                elements += len(target)
                budget.check(len(index), len(src) + elements)
                queue.append(target)
            src.append(index[current])
            ev.append(e)
            dst.append(index[target])
    is_marked = np.array([bool(marked[list(s)].any()) for s in index], dtype=bool)
    return Automaton(len(index), names, flags, np.array(src, np.int64), np.array(ev, np.int64),
                     np.array(dst, np.int64), is_marked, 0, name=name)


def tables(n_states: int, src, event, dst, silent_event: int = -1):
    """``moves`` and ``silent`` of :func:`subsets` from transition arrays (``event`` equal to
    ``silent_event`` marks a silent move)."""
    src, event, dst = (np.asarray(x, np.int64).tolist() for x in (src, event, dst))
    moves: dict[int, list[tuple[int, int]]] = {}
    silent: dict[int, list[int]] = {}
    for s, e, d in zip(src, event, dst):
        if e == silent_event:
            silent.setdefault(s, []).append(d)
        else:
            moves.setdefault(s, []).append((e, d))
    return moves, silent


def determinize(transitions, init, marked, events=None, controllable=(), *,
                max_states: int | None = None, name: str = "") -> Automaton:
    """The deterministic automaton of a nondeterministic one.

    Parameters
    ----------
    transitions : iterable of (state, event, state)
        Any hashable state labels; several transitions may leave a state with one event, and
        ``event`` :data:`SILENT` (None) is a silent move.
    init : state or iterable of states
        The initial states (a list or set means several).
    marked : iterable of states
    events : sequence of str, optional
        The alphabet (default: the events of the transitions, in order of appearance).
    controllable : iterable of str
    max_states : int, optional
        :class:`StateLimitError` once the construction has more states.

    Examples
    --------
    >>> nfa = [(0, "a", 1), (0, "a", 2), (1, "b", 3), (2, "c", 3), (3, None, 0)]
    >>> d = determinize(nfa, init=0, marked=[3])
    >>> d.n_states, d.n_transitions, d.events
    (3, 4, ('a', 'b', 'c'))
    """
    rows = [tuple(t) for t in transitions]
    bad = next((r for r in rows if len(r) != 3), None)
    if bad is not None:
        raise ModelError(f"a transition must be (state, event, state), got {bad!r}")
    names = tuple(events) if events is not None else tuple(dict.fromkeys(
        str(e) for _, e, _ in rows if e is not SILENT))
    unknown = next((e for _, e, _ in rows if e is not SILENT and str(e) not in names), None)
    if unknown is not None:
        raise ModelError(f"event {unknown!r} of a transition is not in the alphabet {names}")
    wanted = set(map(str, controllable))
    stray = sorted(wanted - set(names))
    if stray:
        raise ModelError(f"controllable event {stray[0]!r} is not in the alphabet {names}")
    starts = list(init) if isinstance(init, (list, set, tuple, frozenset)) else [init]
    labels: dict = {}
    for state in [*starts, *(s for s, _, _ in rows), *(d for _, _, d in rows), *marked]:
        labels.setdefault(state, len(labels))
    event_index = {e: k for k, e in enumerate(names)}
    src = [labels[s] for s, _, _ in rows]
    ev = [-1 if e is SILENT else event_index[str(e)] for _, e, _ in rows]
    dst = [labels[d] for _, _, d in rows]
    moves, silent = tables(len(labels), src, ev, dst)
    is_marked = np.zeros(len(labels), dtype=bool)
    is_marked[[labels[m] for m in marked]] = True
    flags = np.array([e in wanted for e in names], dtype=bool)
    with StateBudget("determinize", max_states) as budget:
        return subsets([labels[s] for s in starts], moves, silent, is_marked, names, flags,
                       budget, name)
