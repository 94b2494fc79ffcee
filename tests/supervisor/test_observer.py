"""The observer property of natural projections: against libFAUDES's ``IsNaturalObserver``,
and against the definition, string by string."""

import itertools

import numpy as np
import pytest
from hypothesis import event, given, settings
from hypothesis import strategies as st

from supervisor import Automaton, ModelError, accessible
from supervisor.observer import is_observer, observer_violation
from tests.supervisor.peer import faudes, to_faudes
from tests.supervisor.strategies import automata

EVENTS = ("a", "b", "c", "u")


@st.composite
def automaton_and_high_events(draw, max_states: int = 5):
    automaton = draw(automata(max_states=max_states, events=EVENTS, min_events=2))
    high = draw(st.lists(st.sampled_from(automaton.events), unique=True))
    return automaton, high


def _runs(automaton: Automaton, starts: set[int], observed: tuple[str, ...], high) -> set[int]:
    """The states reached from ``starts`` by the strings whose projection is ``observed``
    (a plain simulation, one position at a time)."""
    def silent_closure(states):
        out, stack = set(states), list(states)
        while stack:
            q = stack.pop()
            for _, e, d in _moves(automaton, q):
                if e not in high and d not in out:
                    out.add(d)
                    stack.append(d)
        return out
    current = silent_closure(starts)
    for symbol in observed:
        current = silent_closure({d for q in current for _, e, d in _moves(automaton, q)
                                  if e == symbol})
    return current


def _moves(automaton: Automaton, q: int):
    for k in range(automaton.offsets[q], automaton.offsets[q + 1]):
        yield q, automaton.events[automaton.event[k]], int(automaton.dst[k])


def _run(automaton: Automaton, string) -> int | None:
    q = automaton.init
    for symbol in string:
        q = next((d for _, e, d in _moves(automaton, q) if e == symbol), None)
        if q is None:
            return None
    return q


def _breaks(automaton: Automaton, s, t, high, marked: np.ndarray) -> bool:
    """Whether ``(s, t)`` violates the observer definition (``marked``: the target states)."""
    end = _run(automaton, s)
    if end is None:
        return False
    observed = tuple(e for e in s if e in high)
    promised = any(marked[q] for q in _runs(automaton, {automaton.init}, observed + t, high))
    realised = any(marked[q] for q in _runs(automaton, {end}, t, high))
    return promised and not realised


def _marking(automaton: Automaton, language: str) -> np.ndarray:
    return automaton.marked if language == "marked" else np.ones(automaton.n_states, bool)


@settings(max_examples=300, deadline=None)
@given(automaton_and_high_events())
def test_natural_observer_agrees_with_libfaudes(case):
    automaton, high = case
    automaton = accessible(automaton)
    expected = bool(faudes.IsNaturalObserver(to_faudes(automaton), _peer_set(high)))
    event(f"observer: {expected}")
    assert is_observer(automaton, high, language="both") == expected


def _peer_set(names):
    out = faudes.EventSet()
    for e in names:
        out.Insert(e)
    return out


@settings(max_examples=300, deadline=None)
@given(automaton_and_high_events(), st.sampled_from(["marked", "generated"]))
def test_a_witness_breaks_the_definition(case, language):
    automaton, high = case
    found = observer_violation(automaton, high, language)
    event(f"violated: {found is not None}")
    if found is not None:
        s, t = found
        assert all(e in high for e in t)
        assert _breaks(automaton, s, t, set(high), _marking(automaton, language))


@settings(max_examples=120, deadline=None)
@given(automaton_and_high_events(max_states=3), st.sampled_from(["marked", "generated"]))
def test_every_short_violation_is_found(case, language):
    """Strings s and t of length at most 3: any violation among them means the projection is
    not an observer."""
    automaton, high = case
    marked = _marking(automaton, language)
    short = [w for n in range(4) for w in itertools.product(automaton.events, repeat=n)]
    brute = any(_breaks(automaton, s, t, set(high), marked)
                for s in short if _run(automaton, s) is not None
                for t in short if all(e in high for e in t))
    event(f"violated: {brute}")
    if brute:
        assert not is_observer(automaton, high, language)


def test_every_event_kept_is_an_observer_and_bad_input_is_named():
    automaton = Automaton.from_transitions([(0, "a", 1), (1, "b", 0), (0, "c", 2)], 0, [0])
    assert is_observer(automaton, automaton.events, "both")
    assert not is_observer(automaton, [], "marked")      # after c the empty string lies
    with pytest.raises(ModelError, match="'z'"):
        is_observer(automaton, ["z"])
    with pytest.raises(ModelError, match="language='closed'"):
        is_observer(automaton, ["a"], language="closed")
