"""The in-memory bridge to libFAUDES: round trips, and the message without the package."""

import sys

import pytest
from hypothesis import given, settings

from supervisor import Automaton, isomorphic
from supervisor.libfaudes import from_faudes, to_faudes
from tests.supervisor.peer import faudes
from tests.supervisor.strategies import automata


@settings(max_examples=80, deadline=None)
@given(automata(max_states=5))
def test_an_automaton_comes_back_from_libfaudes_as_it_went(a):
    system = to_faudes(a)
    assert (system.Size(), system.TransRelSize()) == (a.n_states, a.n_transitions)
    back = from_faudes(system)
    assert set(back.events) == set(a.events)            # (libFAUDES orders its alphabet)
    assert set(back.controllable_events) == set(a.controllable_events)
    assert isomorphic(back, a)


def test_the_empty_automaton_crosses_both_ways():
    empty = Automaton.empty(["a", "u"], [True, False])
    back = from_faudes(to_faudes(empty))
    assert back.n_states == 0 and back.controllable_events == ("a",)
    assert faudes.System().Size() == 0


def test_without_faudes_the_error_says_how_to_install_it(monkeypatch):
    monkeypatch.setitem(sys.modules, "faudes", None)
    with pytest.raises(ImportError, match="pip install faudes"):
        to_faudes(Automaton.empty(["a"], [True]))
