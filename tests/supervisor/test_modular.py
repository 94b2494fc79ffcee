"""Modular control: the nonconflict check against libFAUDES, and local modular synthesis
against the monolithic supervisor."""

import pytest
from hypothesis import event, given, settings
from hypothesis import strategies as st

from supervisor import Automaton, ModelError, language_equal, supcon, sync, trim
from supervisor.modular import is_nonconflicting, local_modular_supcon, synthesize
from tests.supervisor.peer import faudes, to_faudes
from tests.supervisor.strategies import automata, generated, home_marked, renamed_copy


@settings(max_examples=250, deadline=None)
@given(st.lists(automata(max_states=4, events=("a", "b", "u"), min_events=2), min_size=2,
                max_size=3))
def test_nonconflict_agrees_with_libfaudes(parts):
    parts = [trim(p) if trim(p).n_states else home_marked(p) for p in parts]
    vector = faudes.GeneratorVector()
    for part in parts:
        vector.Append(to_faudes(trim(part)))
    if any(trim(p).n_states == 0 for p in parts):
        return                      # libFAUDES and we both call the empty language harmless
    expected = bool(faudes.IsNonblocking(vector))
    event(f"nonconflicting: {expected}")
    assert is_nonconflicting(parts) == expected


@st.composite
def asynchronous_problem(draw):
    """Two or three components over disjoint alphabets and one or two specs, each over the
    events of one or two of them."""
    count = draw(st.integers(2, 3))
    plants = [home_marked(renamed_copy(draw(automata(max_states=3, min_events=2)), str(k)))
              for k in range(count)]
    specs = []
    for _ in range(draw(st.integers(1, 2))):
        pair = draw(st.lists(st.integers(0, count - 1), min_size=1, max_size=2, unique=True))
        events = tuple(sorted({e for k in pair for e in plants[k].events}))
        spec = draw(automata(max_states=3, events=events, min_events=1))
        flags = [e[0] in "abc" for e in spec.events]
        specs.append(home_marked(Automaton(spec.n_states, spec.events, flags, spec.src,
                                            spec.event, spec.dst, spec.marked, spec.init)))
    return plants, specs


@settings(max_examples=200, deadline=None)
@given(asynchronous_problem())
def test_nonconflicting_local_supervisors_give_the_monolithic_supervisor(problem):
    plants, specs = problem
    result = local_modular_supcon(plants, specs)
    for spec, local in zip(specs, result.local_plants):
        assert all(set(plants[i].events) & set(spec.events) for i in local)
    event(f"nonconflicting: {result.nonconflicting}")
    if not result.nonconflicting:
        return
    together = sync(plants + result.supervisors)
    monolithic = supcon(plants, specs)
    assert language_equal(together, monolithic)
    assert language_equal(generated(trim(together)), generated(monolithic))


@settings(max_examples=150, deadline=None)
@given(asynchronous_problem(), st.sampled_from(["explicit", "symbolic", "auto"]))
def test_synthesis_part_by_part_is_the_monolithic_supervisor(problem, engine):
    if engine != "explicit":
        pytest.importorskip("dd.cudd")
    plants, specs = problem
    whole = synthesize(plants, specs, engine=engine)
    monolithic = supcon(plants, specs)
    event(f"parts: {len(whole.parts)}, status: {whole.status}")
    assert (whole.n_states, whole.n_transitions) == (monolithic.n_states,
                                                     monolithic.n_transitions)
    assert whole.status == ("ok" if monolithic.n_states else "empty")
    if whole.status == "ok":
        assert len(whole.parts) == len(whole.problem.independent_parts())
        explicit = whole.to_explicit()
        assert language_equal(explicit, monolithic)
        assert language_equal(generated(explicit), generated(monolithic))


def test_bad_problems_are_named():
    m = Automaton.from_transitions([(0, "a", 0)], 0, [0], ["a"])
    stray = Automaton.from_transitions([(0, "z", 0)], 0, [0], name="Z")
    with pytest.raises(ModelError, match="Z shares no event"):
        local_modular_supcon([m], [stray])
    with pytest.raises(ModelError, match="at least one"):
        is_nonconflicting([])
