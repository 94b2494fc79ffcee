"""Normality under partial observation, against libFAUDES's ``IsNormal`` on random plants,
candidates and observable event sets."""

import numpy as np
import pytest
from hypothesis import event, given, settings
from hypothesis import strategies as st

from supervisor import (
    Automaton,
    ModelError,
    accessible,
    is_controllable,
    language_equal,
    language_included,
    prefix_closure,
    supcon,
    sync,
    trim,
)
from supervisor.observation import is_normal, observable_events, supconnorm, supnorm
from tests.supervisor.peer import faudes, from_faudes, lift, to_faudes
from tests.supervisor.strategies import automata

EVENTS = ("a", "b", "c")


def _with(a: Automaton, observable) -> Automaton:
    return Automaton(a.n_states, a.events, a.controllable, a.src, a.event, a.dst, a.marked,
                     a.init, observable=observable)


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
        plant = accessible(plant).every_state_marked()
        candidate = accessible(candidate).every_state_marked()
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


# -- supremal normal and controllable-normal sublanguages ----------------------------------

OBS_EVENTS = ("a", "b", "u", "v")      # a b controllable, u v not (tests.supervisor.strategies)


@st.composite
def observed_plant_and_spec(draw, trim_plant: bool = False):
    """A plant over all of ``OBS_EVENTS`` with random observable events, and a spec over a
    part of its alphabet."""
    plant = draw(automata(max_states=5, events=OBS_EVENTS, min_events=4))
    seen = draw(st.lists(st.booleans(), min_size=4, max_size=4))
    plant = _with(plant, [seen[OBS_EVENTS.index(e)] for e in plant.events])
    if trim_plant:
        plant = trim(plant)
    spec = draw(automata(max_states=4, events=OBS_EVENTS, min_events=1))
    return plant, spec


def _peer_set(names):
    out = faudes.EventSet()
    for e in names:
        out.Insert(e)
    return out


def _peer_result(function, *args):
    result = faudes.Generator()
    function(*args, result)
    return from_faudes(faudes.System(result))


def _same_languages(a: Automaton, b: Automaton) -> bool:
    return language_equal(a, b) and language_equal(prefix_closure(a), prefix_closure(b))


def _lifted_spec(plant: Automaton, spec: Automaton) -> Automaton:
    """The spec over the plant's alphabet, inside the plant (what libFAUDES wants)."""
    return sync(plant, spec)


@settings(max_examples=200, deadline=None)
@given(observed_plant_and_spec())
def test_closed_supnorm_agrees_with_libfaudes(case):
    plant, spec = case
    expected = _peer_result(faudes.SupNormClosed, to_faudes(plant),
                            _peer_set(observable_events(plant)),
                            to_faudes(_lifted_spec(plant, spec)))
    ours = supnorm(plant, spec, closed=True)
    event(f"states: {min(ours.n_states, 3)}")
    assert _same_languages(ours, expected)
    assert bool(ours.marked.all())
    if ours.n_states:
        assert is_normal(plant, ours, closed=True)


@settings(max_examples=200, deadline=None)
@given(observed_plant_and_spec())
def test_libfaudes_supnorm_is_ours_on_generated_languages(case):
    """libFAUDES's SupNorm reads the generated languages of both arguments (docs)."""
    plant, spec = case
    inside = _lifted_spec(plant, spec)
    expected = _peer_result(faudes.SupNorm, to_faudes(plant),
                            _peer_set(observable_events(plant)), to_faudes(inside))
    assert _same_languages(supnorm(plant.every_state_marked(), inside.every_state_marked()),
                           expected)


@st.composite
def plant_spec_and_part(draw):
    """A plant, a spec, and a random part of ``Lm(plant) ∩ Lm(spec)``: some of its
    transitions and marked states."""
    plant, spec = draw(observed_plant_and_spec())
    inside = sync(plant, spec)
    keep = np.array(draw(st.lists(st.booleans(), min_size=inside.n_transitions,
                                  max_size=inside.n_transitions)), dtype=bool)
    marks = np.array(draw(st.lists(st.booleans(), min_size=inside.n_states,
                                   max_size=inside.n_states)), dtype=bool)
    part = Automaton(inside.n_states, inside.events, inside.controllable, inside.src[keep],
                     inside.event[keep], inside.dst[keep], inside.marked & marks, inside.init,
                     **inside.event_flags())
    return plant, spec, part


@settings(max_examples=200, deadline=None)
@given(plant_spec_and_part())
def test_supnorm_is_the_largest_normal_sublanguage(case):
    """The result is normal and inside the spec, and holds every normal part of it."""
    plant, spec, part = case
    sup = supnorm(plant, spec)
    assert language_included(sup, sync(plant, spec))
    assert sup.n_states == 0 or is_normal(plant, sup)
    normal = trim(part).n_states > 0 and is_normal(plant, trim(part))
    event(f"part normal: {normal}")
    if normal:
        assert language_included(part, sup)


@settings(max_examples=200, deadline=None)
@given(observed_plant_and_spec(trim_plant=True))
def test_supconnorm_agrees_with_libfaudes_on_trim_plants(case):
    plant, spec = case
    if plant.n_states == 0:
        return
    expected = _peer_result(faudes.SupConNorm, to_faudes(plant),
                            _peer_set(plant.controllable_events),
                            _peer_set(observable_events(plant)),
                            lift(to_faudes(spec), to_faudes(plant)))
    ours = supconnorm(plant, spec)
    event(f"states: {min(ours.n_states, 3)}")
    assert _same_languages(ours, expected)


@settings(max_examples=150, deadline=None)
@given(observed_plant_and_spec())
def test_supconnorm_is_controllable_normal_and_inside_supcon(case):
    plant, spec = case
    sup = supconnorm(plant, spec)
    full = supcon(plant, spec)
    assert language_included(sup, full)
    if sup.n_states:
        assert is_controllable(plant, sup) and is_normal(plant, sup, closed=True)
    if plant.observable.all():                       # nothing hidden: supcon itself
        assert _same_languages(sup, full)


def test_supnorm_refuses_a_spec_outside_the_plant_alphabet():
    plant = Automaton.from_transitions([(0, "a", 0)], 0, [0], ["a"])
    spec = Automaton.from_transitions([(0, "z", 0)], 0, [0], ["z"])
    with pytest.raises(ModelError, match="'z'"):
        supnorm(plant, spec)
