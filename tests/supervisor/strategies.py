"""Hypothesis strategies for random deterministic automata, and small helpers the core's
tests and benchmarks share.

Event names fix controllability across every generated automaton, so that plants and specs
drawn independently never disagree: ``a b c`` are controllable, ``u v w`` uncontrollable.
"""

from __future__ import annotations

import numpy as np
from hypothesis import strategies as st

from supervisor import Automaton, accessible, language_equal, sync

CONTROLLABLE = ("a", "b", "c")
UNCONTROLLABLE = ("u", "v", "w")
ALL_EVENTS = CONTROLLABLE + UNCONTROLLABLE


@st.composite
def automata(draw, max_states: int = 6, events=ALL_EVENTS, min_events: int = 1,
             density: float | None = None):
    """A random deterministic automaton over a random subset of ``events``."""
    alphabet = draw(st.lists(st.sampled_from(events), min_size=min_events,
                             max_size=len(events), unique=True))
    n = draw(st.integers(1, max_states))
    p = density if density is not None else draw(st.sampled_from([0.3, 0.5, 0.8]))
    triples = []
    for q in range(n):
        for e in alphabet:
            if draw(st.floats(0, 1)) < p:
                triples.append((q, e, draw(st.integers(0, n - 1))))
    marked = draw(st.lists(st.integers(0, n - 1), max_size=n, unique=True))
    return Automaton.from_transitions(
        triples, init=0, marked=marked,
        controllable=[e for e in alphabet if e in CONTROLLABLE], events=alphabet,
        states=range(n))


@st.composite
def plant_and_spec(draw, max_states: int = 6):
    """A plant and a spec whose alphabet lies inside the plant's."""
    plant = draw(automata(max_states=max_states, min_events=2))
    spec_events = draw(st.lists(st.sampled_from(plant.events), min_size=1, unique=True))
    spec = draw(automata(max_states=max_states, events=tuple(spec_events)))
    return plant, spec


def renamed_copy(automaton: Automaton, suffix: str = "2") -> Automaton:
    """The same automaton over fresh event names (``e + suffix``): a second component that
    interleaves with the first."""
    rename = {e: e + suffix for e in automaton.events}
    return Automaton.from_transitions(
        [(s, rename[e], d) for s, e, d in automaton.transitions()], automaton.init,
        np.flatnonzero(automaton.marked).tolist(),
        controllable=[rename[e] for e in automaton.controllable_events],
        events=[rename[e] for e in automaton.events], states=range(automaton.n_states))


def generated(a: Automaton) -> Automaton:
    """The automaton of ``L(a)`` as a marked language: accessible, every state marked."""
    return accessible(a).every_state_marked()


def home_marked(a: Automaton) -> Automaton:
    """``a`` with its initial state marked too, so that supervisors are rarely empty."""
    marked = a.marked.copy()
    marked[a.init] = True
    return Automaton(a.n_states, a.events, a.controllable, a.src, a.event, a.dst, marked,
                     a.init, presorted=True, check=False, **a.event_flags())


def control_equivalent(plant: Automaton, supervisor: Automaton, *controllers) -> bool:
    """Whether the plant with ``controllers`` has the closed loop of the plant with
    ``supervisor``, generated and marked."""
    ours, theirs = sync(plant, *controllers), sync(plant, supervisor)
    return (language_equal(ours, theirs)
            and language_equal(generated(ours), generated(theirs)))
