"""Partial observation: normality of a language with respect to a plant.

The plant's :attr:`~supervisor.automaton.Automaton.observable` flags define the natural
projection ``P`` onto its observable events. A sublanguage ``K`` of ``L`` is *normal* when
the observations alone decide membership: ``K = L ∩ P⁻¹(P(K))`` — every string of ``L`` that
looks like a string of ``K`` is one.
"""

from __future__ import annotations

import numpy as np

from supervisor.automaton import Automaton
from supervisor.composition import product
from supervisor.errors import ModelError
from supervisor.languages import language_equal, prefix_closure
from supervisor.projection import project

__all__ = ["is_normal", "observable_events"]


def observable_events(automaton: Automaton) -> tuple[str, ...]:
    """The events of ``automaton`` flagged observable."""
    return tuple(e for e, o in zip(automaton.events, automaton.observable.tolist()) if o)


def is_normal(plant: Automaton, candidate: Automaton, closed: bool = False) -> bool:
    """Whether ``Lm(candidate)`` (``L(candidate)`` with ``closed``) is normal with respect to
    ``Lm(plant)`` (``L(plant)``) and the projection onto the plant's observable events
    (libFAUDES's ``IsNormal``).

    ``candidate`` must be over the plant's alphabet; it need not lie inside the plant (the
    test is then ``K ∩ L = L ∩ P⁻¹(P(K ∩ L))``, as libFAUDES does).

    Examples
    --------
    >>> plant = Automaton(3, ["u", "a"], [False, True], [0, 1], [0, 1], [1, 2],
    ...                   [True, True, True], 0, observable=[False, True])
    >>> only_u = Automaton(2, ["u", "a"], [False, True], [0], [0], [1], [True, True], 0)
    >>> is_normal(plant, only_u)     # "u" looks like the empty string: both are in K
    True
    >>> just_empty = Automaton(1, ["u", "a"], [False, True], [], [], [], [True], 0)
    >>> is_normal(plant, just_empty)  # "u" is not in K but looks like "" which is
    False
    """
    if set(candidate.events) != set(plant.events):
        raise ModelError(f"the candidate's alphabet {sorted(candidate.events)} is not the "
                         f"plant's {sorted(plant.events)}")
    if closed:
        plant, candidate = _closed(plant), _closed(candidate)
    inside = product(plant, candidate)
    observed = project(inside, observable_events(plant))
    unobservable = [e for e in plant.events if e not in observed.events]
    lifted = observed.selfloop(unobservable, [bool(plant.controllable[plant.event_index(e)])
                                              for e in unobservable])
    return language_equal(product(plant, _flagged_as(lifted, plant)), inside)


def _flagged_as(automaton: Automaton, reference: Automaton) -> Automaton:
    """``automaton`` with each event's observable and forcible flags taken from
    ``reference``."""
    where = [reference.event_index(e) for e in automaton.events]
    return Automaton(automaton.n_states, automaton.events, automaton.controllable,
                     automaton.src, automaton.event, automaton.dst, automaton.marked,
                     automaton.init, presorted=True, check=False,
                     **reference.event_flags(np.array(where, dtype=np.int64)))


def _closed(automaton: Automaton) -> Automaton:
    """The automaton of ``L(automaton)``: its accessible states, all marked."""
    if automaton.n_states == 0:
        return automaton
    every = Automaton(automaton.n_states, automaton.events, automaton.controllable,
                      automaton.src, automaton.event, automaton.dst,
                      np.ones(automaton.n_states, dtype=bool), automaton.init,
                      **automaton.event_flags())
    return prefix_closure(every)
