"""The synthesis problem (one validation for every engine) and the supervisor protocol
that the explicit, symbolic and product supervisors answer alike."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from supervisor import Automaton, ModelError, supcon
from supervisor.modular import ProductSupervisor, synthesize
from supervisor.problem import Supervisor, SynthesisProblem
from tests.supervisor.strategies import automata, plant_and_spec, renamed_copy


def _strings(a: Automaton, draw, count: int = 12) -> list[list[str]]:
    """Event strings over the automaton's alphabet (most of them leave its language)."""
    return [draw(st.lists(st.sampled_from(a.events), max_size=5)) for _ in range(count)]


def _by_walking(a: Automaton, string: list[str]) -> tuple[bool, bool]:
    """Generated and accepted, by an independent walk over the transition arrays."""
    if a.n_states == 0:
        return False, False
    delta = {(int(s), a.events[int(e)]): int(d) for s, e, d in zip(a.src, a.event, a.dst)}
    state = a.init
    for e in string:
        if (state, e) not in delta:
            return False, False
        state = delta[(state, e)]
    return True, bool(a.marked[state])


@settings(max_examples=150, deadline=None)
@given(plant_and_spec(max_states=5), st.data())
def test_every_engine_answers_membership_like_the_explicit_supervisor(case, data):
    plant, spec = case
    explicit = supcon(plant, spec)
    others: list[Supervisor] = [explicit, synthesize(plant, spec)]
    try:
        from supervisor.symbolic import symbolic_supcon
        others.append(symbolic_supcon(plant, spec))
    except ImportError:
        pass
    for string in _strings(plant, data.draw):
        generated, accepted = _by_walking(explicit, string)
        for sup in others:
            assert isinstance(sup, Supervisor)
            assert sup.generates(string) == generated, (sup, string)
            assert sup.accepts(string) == accepted, (sup, string)
    for sup in others:
        assert (sup.n_states, sup.n_transitions) == (explicit.n_states, explicit.n_transitions)
        if explicit.n_states:
            string = sup.shortest_accepted_string()
            assert explicit.accepts(string)
            assert len(string) == len(explicit.shortest_accepted_string())
        assert sup.to_explicit().n_states == explicit.n_states


@settings(max_examples=100, deadline=None)
@given(st.lists(automata(max_states=3, min_events=1), min_size=1, max_size=4))
def test_independent_parts_split_exactly_where_nothing_couples(parts):
    plants = [renamed_copy(p, str(k // 2)) for k, p in enumerate(parts)]  # pairs may share
    problem = SynthesisProblem(plants)
    split = problem.independent_parts()
    assert sorted(k for p, _ in split for k in p) == list(range(len(plants)))
    for x, (a, _) in enumerate(split):
        for b, _ in split[x + 1:]:
            assert not {e for k in a for e in plants[k].events} & \
                {e for k in b for e in plants[k].events}
    # within a part, the shared-event graph is connected
    for members, _ in split:
        reached, frontier = {members[0]}, [members[0]]
        while frontier:
            k = frontier.pop()
            for l in members:
                if l not in reached and set(plants[k].events) & set(plants[l].events):
                    reached.add(l)
                    frontier.append(l)
        assert reached == set(members)


def test_exclusions_and_specs_couple_parts():
    m = [Automaton.from_transitions([(0, f"s{k}", 1), (1, f"f{k}", 0)], 0, [0], [f"s{k}"])
         for k in range(4)]
    assert SynthesisProblem(m).independent_parts() == [([k], []) for k in range(4)]
    table = np.zeros((2, 2), bool)
    coupled = SynthesisProblem(m, exclusions=[(1, 3, table)])
    assert coupled.independent_parts() == [([0], []), ([1, 3], []), ([2], [])]
    buffer = Automaton.from_transitions([(0, "f0", 1), (1, "s2", 0)], 0, [0], ["s2"])
    silent = Automaton.from_transitions([], 0, [0])
    with_specs = SynthesisProblem(m, [silent, buffer])
    assert with_specs.independent_parts() == [([0, 2], [0, 1]), ([1], []), ([3], [])]
    part = coupled.part([1, 3], [])
    assert part.exclusions[0][:2] == (0, 1) and part.plant_states == 4


def test_a_problem_is_checked_once_and_given_as_it_is():
    m = Automaton.from_transitions([(0, "a", 1), (1, "b", 0)], 0, [0], ["a"])
    problem = SynthesisProblem.of(m)
    assert SynthesisProblem.of(problem) is problem
    assert supcon(problem).n_states == supcon(m, []).n_states == 2
    with pytest.raises(ModelError, match="already holds its specs"):
        SynthesisProblem.of(problem, [m])
    with pytest.raises(ModelError, match="at least one automaton"):
        SynthesisProblem([])
    stray = Automaton.from_transitions([(0, "z", 0)], 0, [0], name="Z")
    with pytest.raises(ModelError, match=r"Z uses events outside the plant alphabet: \['z'\]"):
        SynthesisProblem(m, [stray])
    with pytest.raises(TypeError, match="got str"):
        SynthesisProblem.of("plant.gen")
    table = np.zeros((2, 2), bool)
    checked = SynthesisProblem([m, renamed_copy(m)], exclusions=[(0, 1, table)])
    assert not checked.exclusions[0][2].flags.writeable and table.flags.writeable


def test_a_product_supervisor_stops_at_the_first_part_without_a_supervisor():
    blocked = Automaton.from_transitions([(0, "a", 1)], 0, [1], ["a"])
    never = Automaton.from_transitions([], 0, [], events=["a"], controllable=["a"])
    free = Automaton.from_transitions([(0, "b", 0)], 0, [0], ["b"])
    later = Automaton.from_transitions([(0, "c", 0)], 0, [0], ["c"])
    sup = synthesize([blocked, free, later], [never])
    assert isinstance(sup, ProductSupervisor)
    assert sup.status == "empty" and len(sup.parts) == 1 and sup.n_states == 0
    assert not sup.accepts([]) and sup.to_explicit().n_states == 0
    with pytest.raises(ValueError, match="empty"):
        sup.shortest_accepted_string()
    limited = synthesize([free, later], max_states=0)
    assert limited.status == "over_limit" and limited.error is not None
    with pytest.raises(type(limited.error)):
        limited.to_explicit()
