"""Natural projection onto a sub-alphabet, made deterministic by subset construction."""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np

from supervisor.automaton import Automaton
from supervisor.budget import StateBudget
from supervisor.errors import ModelError

__all__ = ["project"]


def project(automaton: Automaton, events: Iterable[str],
            max_states: int | None = None) -> Automaton:
    """Natural projection P: Σ* → Σo* of the marked and closed languages onto ``events``.

    Events outside ``events`` are erased; the result is the deterministic automaton of the
    projected languages (subset construction; a subset is marked when it holds a marked
    state). Controllability of the kept events is kept.

    Parameters
    ----------
    automaton : Automaton
    events : iterable of str
        The events to keep; each must be in the automaton's alphabet.
    max_states : int, optional
        Raise :class:`StateLimitError` once the subset construction has more states.

    Examples
    --------
    >>> a = Automaton.from_transitions([(0, "tau", 1), (1, "a", 2), (0, "a", 3)], 0, [2],
    ...                                ["a", "tau"])
    >>> p = project(a, ["a"])
    >>> p.n_states, p.events
    (2, ('a',))
    """
    keep_names = [str(e) for e in events]
    for e in keep_names:
        if e not in automaton.events:
            raise ModelError(f"cannot project onto {e!r}: not in the alphabet {automaton.events}")
    kept = [i for i, e in enumerate(automaton.events) if e in set(keep_names)]
    names = tuple(automaton.events[i] for i in kept)
    flags = automaton.controllable[kept]
    if automaton.n_states == 0:
        return Automaton.empty(names, flags)
    new_index = np.full(len(automaton.events), -1, dtype=np.int64)
    new_index[kept] = np.arange(len(kept))
    observable = new_index[automaton.event] >= 0

    # silent closure of single states, through unobservable transitions
    silent_src = automaton.src[~observable].tolist()
    silent_dst = automaton.dst[~observable].tolist()
    silent: dict[int, list[int]] = {}
    for s, d in zip(silent_src, silent_dst):
        silent.setdefault(s, []).append(d)

    def closure(states: Iterable[int]) -> frozenset[int]:
        seen = set(states)
        stack = list(seen)
        while stack:
            for d in silent.get(stack.pop(), ()):
                if d not in seen:
                    seen.add(d)
                    stack.append(d)
        return frozenset(seen)

    moves: dict[int, list[tuple[int, int]]] = {}
    for s, e, d in zip(automaton.src[observable].tolist(),
                       new_index[automaton.event[observable]].tolist(),
                       automaton.dst[observable].tolist()):
        moves.setdefault(s, []).append((e, d))
    with StateBudget("project", max_states) as budget:
        return _subsets(automaton, names, flags, closure, moves, budget)


def _subsets(automaton, names, flags, closure, moves, budget: StateBudget) -> Automaton:
    """The subset construction over the observable moves (the reachable subsets only)."""
    marked = automaton.marked
    start = closure([automaton.init])
    elements = len(start)  # a subset's members cost memory like transitions do
    subsets = {start: 0}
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
            if target not in subsets:
                subsets[target] = len(subsets)
                elements += len(target)
                budget.check(len(subsets), len(src) + elements)
                queue.append(target)
            src.append(subsets[current])
            ev.append(e)
            dst.append(subsets[target])
    is_marked = np.array([bool(marked[list(s)].any()) for s in subsets], dtype=bool)
    return Automaton(len(subsets), names, flags, np.array(src, np.int64), np.array(ev, np.int64),
                     np.array(dst, np.int64), is_marked, 0,
                     name=automaton.name)
