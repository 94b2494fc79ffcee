"""Supervisor reduction and localization: control equivalence on random problems, sizes
against libFAUDES's SupReduce, and the textbook small factory."""

import numpy as np
import pytest
from hypothesis import event, given, settings
from hypothesis import strategies as st

from supervisor import Automaton, ModelError, supcon, sync, trim
from supervisor.reduction import localize, supreduce
from tests.supervisor.peer import faudes, from_faudes, lift, to_faudes
from tests.supervisor.strategies import (
    automata,
    control_equivalent,
    home_marked,
    plant_and_spec,
    renamed_copy,
)


@st.composite
def problems(draw):
    plant, spec = draw(plant_and_spec())
    return home_marked(plant), home_marked(spec)


@settings(max_examples=200, deadline=None)
@given(problems())
def test_reduced_supervisors_are_control_equivalent_and_no_larger(case):
    plant, spec = case
    sup = supcon(plant, spec)
    reduced = supreduce(plant, sup)
    event(f"reduced below the supervisor: {reduced.n_states < sup.n_states}")
    assert reduced.n_states <= sup.n_states
    assert control_equivalent(plant, sup, reduced)


@settings(max_examples=100, deadline=None)
@given(plant_and_spec())
def test_reduction_of_any_supervisor_keeps_its_closed_loop(case):
    """Not only supcon results: any automaton over the plant's events, even a blocking one."""
    plant, other = case
    reduced = supreduce(plant, other)
    assert control_equivalent(plant, other, reduced)


@settings(max_examples=100, deadline=None)
@given(problems())
def test_sizes_against_libfaudes_supreduce(case):
    plant, spec = case
    sup = supcon(plant, spec)
    if sup.n_states == 0:
        return
    peer = from_faudes(faudes.SupReduce(to_faudes(plant), lift(to_faudes(sup),
                                                               to_faudes(plant))))
    ours = supreduce(plant, sup)
    assert control_equivalent(plant, sup, ours)
    if not control_equivalent(plant, sup, peer):   # libFAUDES drops the marking at times
        event("libFAUDES's result is not control equivalent")
        return
    # both are greedy, neither is minimal: the sizes are compared, not asserted (one random
    # problem gave 6 states here against libFAUDES's 3)
    event(f"ours - libFAUDES: {np.sign(ours.n_states - peer.n_states)}")
    assert ours.n_states <= sup.n_states


@st.composite
def components_and_spec(draw):
    """Two or three asynchronous components (renamed copies of random automata) and a spec
    over their events."""
    count = draw(st.integers(2, 3))
    parts = [home_marked(renamed_copy(draw(automata(max_states=3, min_events=2)), str(k)))
             for k in range(count)]
    events = sorted({e for p in parts for e in p.events})
    chosen = draw(st.lists(st.sampled_from(events), min_size=1, max_size=4, unique=True))
    spec = draw(automata(max_states=3, events=tuple(chosen), min_events=1))
    flags = {e: e[0] in "abc" for e in chosen}
    spec = Automaton(spec.n_states, spec.events, [flags[e] for e in spec.events], spec.src,
                     spec.event, spec.dst, spec.marked, spec.init)
    return parts, home_marked(spec)


@settings(max_examples=150, deadline=None)
@given(components_and_spec(), st.sampled_from(["each", "first"]))
def test_local_controllers_together_are_control_equivalent(case, marking):
    parts, spec = case
    plant = sync(parts)
    sup = supcon(plant, spec)
    local = localize(parts, sup, marking=marking)
    assert len(local) == len(parts)
    for part, controller in zip(parts, local):
        assert set(part.controllable_events) <= set(controller.events)
        assert controller.n_states <= max(sup.n_states, 1)
    event(f"supervisor empty: {sup.n_states == 0}")
    if sup.n_states:
        assert control_equivalent(plant, sup, *local)
        assert control_equivalent(plant, sup, supreduce(parts, sup))   # plant as components
    else:
        assert trim(sync(plant, *local)).n_states == 0


def test_small_factory_localizes_to_two_buffer_watchers():
    m1 = Automaton.from_transitions([(0, "a1", 1), (1, "b1", 0)], 0, [0], ["a1"])
    m2 = Automaton.from_transitions([(0, "a2", 1), (1, "b2", 0)], 0, [0], ["a2"])
    buffer = Automaton.from_transitions([(0, "b1", 1), (1, "a2", 0)], 0, [0], ["a2"])
    sup = supcon(sync(m1, m2), buffer)
    first, second = localize([m1, m2], sup)
    assert "b2" not in first.events and "a1" not in second.events   # neither sees the other's
    assert control_equivalent(sync(m1, m2), sup, first, second)


def test_a_supervisor_outside_the_plant_alphabet_is_named():
    plant = Automaton.from_transitions([(0, "a", 0)], 0, [0], ["a"])
    with pytest.raises(ModelError, match="'z'"):
        supreduce(plant, Automaton.from_transitions([(0, "z", 0)], 0, [0]))
    with pytest.raises(ModelError, match="at least one"):
        localize([], plant)
    with pytest.raises(ModelError, match="marking='all'"):
        localize([plant], plant, marking="all")
