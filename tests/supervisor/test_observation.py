"""Normality under partial observation, against libFAUDES's ``IsNormal`` on random plants,
candidates and observable event sets."""

import numpy as np
from hypothesis import event, given, settings
from hypothesis import strategies as st

from supervisor import Automaton, accessible, trim
from supervisor.observation import is_normal, observable_events
from tests.supervisor.peer import faudes, to_faudes
from tests.supervisor.strategies import automata

EVENTS = ("a", "b", "c")


def _with(a: Automaton, observable) -> Automaton:
    return Automaton(a.n_states, a.events, a.controllable, a.src, a.event, a.dst, a.marked,
                     a.init, observable=observable)


def _every_state_marked(a: Automaton) -> Automaton:
    return Automaton(a.n_states, a.events, a.controllable, a.src, a.event, a.dst,
                     [True] * a.n_states, a.init, **a.event_flags())


@st.composite
def plant_and_part(draw):
    """A plant with random observable events, and a candidate inside it: some of its
    transitions and some of its marked states."""
    plant = draw(automata(max_states=5, events=EVENTS, min_events=3))
    observed = draw(st.lists(st.booleans(), min_size=3, max_size=3))
    plant = _with(plant, [observed[EVENTS.index(e)] for e in plant.events])
    kept = draw(st.lists(st.booleans(), min_size=plant.n_transitions,
                         max_size=plant.n_transitions))
    marks = draw(st.lists(st.booleans(), min_size=plant.n_states, max_size=plant.n_states))
    keep = np.array(kept, dtype=bool)
    part = Automaton(plant.n_states, plant.events, plant.controllable, plant.src[keep],
                     plant.event[keep], plant.dst[keep], plant.marked & np.array(marks, bool),
                     plant.init)
    return plant, part


@settings(max_examples=150, deadline=None)
@given(plant_and_part(), st.booleans())
def test_is_normal_agrees_with_libfaudes(pair, closed):
    plant, candidate = pair
    original = pair
    if closed:
        plant = _every_state_marked(accessible(plant))
        candidate = _every_state_marked(accessible(candidate))
    inside = trim(candidate)
    if inside.n_states == 0:
        return
    alphabet = faudes.EventSet()
    for e in observable_events(plant):
        alphabet.Insert(e)
    expected = bool(faudes.IsNormal(to_faudes(plant), alphabet, to_faudes(inside)))
    event(f"normal: {expected}")
    assert is_normal(plant, inside) == expected
    assert is_normal(plant, candidate) == expected
    if closed:                                   # the closed-language option does the same
        assert is_normal(*original, closed=True) == expected


def test_everything_observable_makes_every_sublanguage_normal():
    plant = Automaton.from_transitions([(0, "a", 1), (1, "b", 0), (0, "c", 0)], 0, [0])
    part = Automaton.from_transitions([(0, "a", 1), (1, "b", 0)], 0, [0], events=list("abc"))
    assert is_normal(plant, part)
    hidden = _with(plant, [e != "c" for e in plant.events])     # c unobservable
    assert not is_normal(hidden, part)   # "c" is in L, looks like "", which is in K
