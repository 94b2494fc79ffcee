"""Partial observation: normality of a language with respect to a plant, and the supremal
normal (and controllable) sublanguages.

The plant's :attr:`~supervisor.automaton.Automaton.observable` flags define the natural
projection ``P`` onto its observable events. A sublanguage ``K`` of ``L`` is *normal* when
the observations alone decide membership: ``K = L ∩ P⁻¹(P(K))`` — every string of ``L`` that
looks like a string of ``K`` is one. Normal sublanguages are closed under union, so every
language ``E`` has a supremal normal sublanguage: ``E − P⁻¹(P(L − E))`` (Lin and Brandt),
which :func:`supnorm` computes with the language operations of the core.
"""

from __future__ import annotations

import numpy as np

from supervisor.automaton import Automaton
from supervisor.composition import product, sync
from supervisor.errors import ModelError
from supervisor.languages import complement, language_equal
from supervisor.projection import project
from supervisor.reachability import accessible, trim
from supervisor.synthesis import supcon

__all__ = ["is_normal", "observable_events", "supconnorm", "supnorm"]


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
    return accessible(automaton).every_state_marked()


def supnorm(plant: Automaton, spec: Automaton, closed: bool = False,
            max_states: int | None = None) -> Automaton:
    """The supremal sublanguage of ``E = Lm(plant) ∩ Lm(spec)`` that is normal with respect to
    ``Lm(plant)`` and the plant's observable events, as a trim automaton (TCT's ``supnorm``).

    It is ``E − P⁻¹(P(Lm(plant) − E))``: the strings of ``E`` that no string of the plant
    outside ``E`` looks like. :func:`is_normal` accepts the result.

    With ``closed``, languages are generated ones: the supremal *prefix-closed* sublanguage
    of ``L(plant) ∩ L(spec)`` that is normal with respect to ``L(plant)``,
    ``K − P⁻¹(P(L(plant) − K)) Σ*`` with ``K = L(plant) ∩ L(spec)``; every state of the
    result is marked (libFAUDES's ``SupNormClosed``).

    ``spec`` may use a part of the plant's alphabet; the plant's other events are
    self-looped in it, as in :func:`~supervisor.synthesis.supcon`. libFAUDES's ``SupNorm``
    reads the *generated* languages of its arguments: it equals ``supnorm`` of the two
    automata with every state marked (tested on random cases).

    Parameters
    ----------
    plant, spec : Automaton
    closed : bool
        Work on generated (prefix-closed) languages.
    max_states : int, optional
        Bound every intermediate automaton (:class:`StateLimitError`).

    Examples
    --------
    The plant does ``u`` (unobservable) or nothing, then ``a``. The spec forbids ``u a``;
    after ``a`` is seen, ``a`` and ``u a`` look the same, so ``a`` must go too:

    >>> plant = Automaton.from_transitions([(0, "u", 1), (0, "a", 2), (1, "a", 2)], 0,
    ...                                    [0, 1, 2], ["a"], unobservable=["u"])
    >>> spec = Automaton.from_transitions([(0, "u", 1), (0, "a", 2)], 0, [0, 1, 2], ["a"])
    >>> sup = supnorm(plant, spec)
    >>> sup.n_states, is_normal(plant, sup)      # ε and u stay, a goes
    (2, True)
    """
    inside = _inside(plant, spec, max_states, closed)
    if closed:
        plant = _closed(plant)
    outside = trim(product(plant, complement(inside), max_states=max_states))
    looks_outside = _lifted(project(outside, observable_events(plant), max_states=max_states),
                            plant, extended=closed)
    return trim(product(inside, complement(looks_outside), max_states=max_states))


def supconnorm(plant: Automaton, spec: Automaton,
               max_states: int | None = None) -> Automaton:
    """The supremal sublanguage ``K`` of ``Lm(plant) ∩ Lm(spec)`` that is controllable with
    respect to ``L(plant)`` and whose prefix closure is normal with respect to ``L(plant)``,
    as a trim (nonblocking) supervisor (TCT's ``supconnorm``).

    Controllable languages and languages with a normal closure are both closed under union,
    so the supremal one exists; it is the limit of alternating :func:`supnorm` (closed, on
    the prefixes) and :func:`~supervisor.synthesis.supcon`, which only shrink the language
    and stop on regular languages. A supervisor realising ``K`` needs to see only the
    observable events.

    libFAUDES's ``SupConNorm`` takes the plant as the prefix closure of ``Lm(plant)``: on a
    trim plant the two agree (tested on random cases); on a blocking plant libFAUDES ignores
    the uncontrollable moves into states that cannot be completed.

    Examples
    --------
    Machine 1 takes a part (``a``, controllable) and passes it on (``b``); the handover is not
    seen. The spec wants at most one part in the machine. The supervisor must decide on ``a``
    without seeing ``b``: it allows one part only.

    >>> plant = Automaton.from_transitions([(0, "a", 1), (1, "b", 0)], 0, [0], ["a"],
    ...                                    unobservable=["b"])
    >>> spec = Automaton.from_transitions([(0, "a", 1), (1, "b", 2)], 0, [0, 2], ["a"])
    >>> sup = supconnorm(plant, spec)
    >>> sup.n_states, sup.n_transitions
    (3, 2)
    """
    language = _inside(plant, spec, max_states, closed=False)
    while language.n_states:
        normal = supnorm(plant, language, closed=True, max_states=max_states)
        candidate = supcon(plant, trim(product(language, normal, max_states=max_states)),
                           max_states=max_states)
        if language_equal(candidate, language):
            return candidate
        language = candidate
    return language


def _inside(plant: Automaton, spec: Automaton, max_states: int | None,
            closed: bool) -> Automaton:
    """``Lm(plant) ∩ Lm(spec)`` over the plant's alphabet, trim (with ``closed``:
    ``L(plant) ∩ L(spec)``, every state marked)."""
    outside = [e for e in spec.events if e not in plant.events]
    if outside:
        raise ModelError(f"the spec uses events outside the plant alphabet: {outside}")
    both = _flagged_as(sync(plant, spec, max_states=max_states), plant)
    return _closed(both) if closed else trim(both)


def _lifted(observed: Automaton, plant: Automaton, extended: bool) -> Automaton:
    """``P⁻¹(Lm(observed))`` over the plant's alphabet (``P⁻¹(Lm(observed) Σo*)`` with
    ``extended``: a marked state then keeps every observation that follows)."""
    if extended and observed.n_states:
        stay = ~observed.marked[observed.src]
        done = np.flatnonzero(observed.marked).astype(np.int32)
        width = len(observed.events)
        observed = Automaton(
            observed.n_states, observed.events, observed.controllable,
            np.r_[observed.src[stay], np.repeat(done, width)],
            np.r_[observed.event[stay], np.tile(np.arange(width, dtype=np.int32), done.size)],
            np.r_[observed.dst[stay], np.repeat(done, width)], observed.marked, observed.init,
            **observed.event_flags())
    hidden = [e for e in plant.events if e not in observed.events]
    flags = [bool(plant.controllable[plant.event_index(e)]) for e in hidden]
    if observed.n_states == 0:
        return _flagged_as(observed.with_events(hidden, flags), plant)
    return _flagged_as(observed.selfloop(hidden, flags), plant)
