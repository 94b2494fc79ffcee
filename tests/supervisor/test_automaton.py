import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from supervisor import Automaton, ModelError, accessible, coaccessible, trim


def test_from_transitions_numbers_int_states_by_value_and_names_events_as_text():
    a = Automaton.from_transitions([(2, 1, 0), (0, 1, 2)], init=0, marked=[2], controllable=[1])
    assert a.n_states == 2 and a.state_labels == ("0", "2")
    assert a.events == ("1",) and a.controllable.tolist() == [True]
    assert list(a.transitions()) == [("0", "1", "2"), ("2", "1", "0")]


def test_string_states_are_numbered_from_init_in_order_of_appearance():
    a = Automaton.from_transitions([("b", "x", "c"), ("a", "x", "b")], init="a", marked=["c"],
                                   uncontrollable=["x"])
    assert a.state_labels == ("a", "b", "c")
    assert a.init == 0 and a.marked.tolist() == [False, False, True]
    assert a.uncontrollable_events == ("x",)


def test_transitions_are_sorted_by_source_then_event_with_csr_offsets():
    a = Automaton.from_transitions([(1, "b", 0), (0, "b", 1), (0, "a", 0)], 0, [0], ["a", "b"],
                                   events=["a", "b"])
    assert a.src.tolist() == [0, 0, 1] and a.event.tolist() == [0, 1, 1]
    assert a.offsets.tolist() == [0, 2, 3]


def test_nondeterminism_names_the_state_and_the_event():
    with pytest.raises(ModelError, match=r"state 'p' has two transitions on event 'go'"):
        Automaton.from_transitions([("p", "go", "q"), ("p", "go", "r")], "p", [], ["go"])


def test_a_repeated_identical_triple_is_one_transition():
    a = Automaton.from_transitions([(0, "a", 1), (0, "a", 1)], 0, [1], ["a"])
    assert a.n_transitions == 1


def test_unknown_states_are_named():
    with pytest.raises(ModelError, match=r"unknown state 9"):
        Automaton.from_transitions([(0, "a", 9)], 0, [0], ["a"], states=[0, 1])
    with pytest.raises(ModelError, match=r"marked state 'z'"):
        Automaton.from_transitions([("x", "a", "y")], "x", ["z"], ["a"])


def test_event_both_controllable_and_uncontrollable_is_an_error():
    with pytest.raises(ModelError, match="both controllable and uncontrollable"):
        Automaton.from_transitions([(0, "a", 1)], 0, [1], ["a"], uncontrollable=["a"])


def test_automaton_arrays_are_read_only():
    a = Automaton.from_transitions([(0, "a", 1)], 0, [1], ["a"])
    with pytest.raises(ValueError):
        a.src[0] = 1
    with pytest.raises(ValueError):
        a.marked[0] = True


def test_table_is_the_dense_transition_function():
    a = Automaton.from_transitions([(0, "a", 1), (1, "b", 0)], 0, [0], ["a"])
    assert a.table().tolist() == [[1, -1], [-1, 0]]


def test_selfloop_adds_one_transition_per_state_and_event():
    a = Automaton.from_transitions([(0, "a", 1), (1, "b", 0)], 0, [0], ["a"])
    lifted = a.selfloop(["c", "u"], [True, False])
    assert lifted.n_transitions == 2 + 2 * 2
    assert lifted.controllable_events == ("a", "c")


def test_restrict_drops_the_initial_state_to_empty():
    a = Automaton.from_transitions([(0, "a", 1)], 0, [1], ["a"])
    assert a.restrict(np.array([False, True])).n_states == 0


def test_reachability_restrictions():
    # 0 -a-> 1 (marked), 0 -b-> 2 (dead end), 3 -a-> 1 (unreachable)
    a = Automaton.from_transitions([(0, "a", 1), (0, "b", 2), (3, "a", 1)], 0, [1], ["a", "b"])
    assert accessible(a).n_states == 3
    assert coaccessible(a).n_states == 3
    t = trim(a)
    assert (t.n_states, t.n_transitions) == (2, 1)
    assert t.state_labels is None or t.state_labels == ("0", "1")


@settings(max_examples=100, deadline=None)
@given(st.integers(1, 6), st.integers(1, 3), st.data())
def test_transitions_come_out_in_source_event_order_however_they_come_in(n, k, data):
    from supervisor import automaton

    pairs = data.draw(st.lists(st.tuples(st.integers(0, n - 1), st.integers(0, k - 1)),
                               unique=True, max_size=n * k))
    dst = [data.draw(st.integers(0, n - 1)) for _ in pairs]
    triples = [(s, e, d) for (s, e), d in zip(pairs, dst)]
    slice_ = data.draw(st.sampled_from([1, 2, 1 << 22]))
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(automaton, "_SORT_CHECK_SLICE", slice_)   # the check's slice edges
        for order in (triples, sorted(triples), sorted(triples, reverse=True)):
            a = Automaton(n, [f"e{x}" for x in range(k)], [False] * k,
                          [t[0] for t in order], [t[1] for t in order],
                          [t[2] for t in order], [True] * n, 0)
            got = list(zip(a.src.tolist(), a.event.tolist(), a.dst.tolist()))
            assert got == sorted(triples)
