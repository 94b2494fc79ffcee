"""Natural projection onto a sub-alphabet, made deterministic by subset construction
(:mod:`supervisor.determinization`)."""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np

from supervisor.automaton import Automaton
from supervisor.budget import StateBudget
from supervisor.determinization import subsets, tables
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
        return Automaton.empty(names, flags, **automaton.event_flags(kept))
    new_index = np.full(len(automaton.events), -1, dtype=np.int64)
    new_index[kept] = np.arange(len(kept))
    observable = new_index[automaton.event] >= 0

    moves, silent = tables(automaton.n_states, automaton.src,
                           np.where(observable, new_index[automaton.event], -1), automaton.dst)
    with StateBudget("project", max_states) as budget:
        return subsets([automaton.init], moves, silent, automaton.marked, names, flags,
                       budget, automaton.name, event_flags=automaton.event_flags(kept))
