"""Subset construction (supervisor.determinize) and the regular operations built on it."""

import numpy as np
import pytest
from hypothesis import given, settings

from supervisor import (
    Automaton,
    ModelError,
    StateLimitError,
    concatenation,
    determinize,
    kleene_star,
    language_equal,
    language_included,
    union,
)
from tests.supervisor.strategies import automata


def _rows(a: Automaton):
    return [(s, a.events[e], d) for s, e, d in zip(a.src.tolist(), a.event.tolist(),
                                                   a.dst.tolist())]


@settings(max_examples=100, deadline=None)
@given(automata(max_states=6))
def test_a_deterministic_input_comes_back_with_its_languages(a):
    if not a.n_states:
        return
    d = determinize(_rows(a), a.init, np.flatnonzero(a.marked).tolist(), events=a.events,
                    controllable=a.controllable_events)
    assert d.n_states <= a.n_states and language_equal(d, a)
    assert d.controllable_events == a.controllable_events


@settings(max_examples=100, deadline=None)
@given(automata(max_states=4), automata(max_states=4))
def test_the_operations_relate_as_languages_do(a, b):
    if any(e in b.events and a.controllable[i] != b.controllable[b.events.index(e)]
           for i, e in enumerate(a.events)):
        with pytest.raises(ModelError, match="controllable in one automaton"):
            union(a, b)
        return
    ab = concatenation(a, b)
    assert language_included(ab, concatenation(kleene_star(a), kleene_star(b)))
    assert language_equal(union(a, b), union(b, a))
    star = kleene_star(a)
    assert language_equal(kleene_star(star), star)
    assert language_included(concatenation(star, star), star)


def test_several_initial_states_and_silent_moves():
    nfa = [("p", "a", "q"), ("r", "b", "q"), ("q", None, "s")]
    d = determinize(nfa, init={"p", "r"}, marked=["s"])
    assert d.n_states == 2 and sorted(d.events) == ["a", "b"]
    assert d.marked.tolist() == [False, True]


@pytest.mark.parametrize("args, message", [
    (([(0, "a")], 0, []), r"must be \(state, event, state\)"),
    (([(0, "a", 1)], 0, [], ["b"]), r"event 'a' of a transition is not in the alphabet"),
    (([(0, "a", 1)], 0, [], None, ["z"]), r"controllable event 'z' is not in the alphabet"),
])
def test_bad_input_names_what_is_wrong(args, message):
    with pytest.raises(ModelError, match=message):
        determinize(*args)


def test_the_construction_stops_at_its_limit():
    # the classic blow-up: "the n-th letter from the end is a" needs 2^n subsets
    n = 8
    nfa = [(0, "a", 0), (0, "b", 0), (0, "a", 1)]
    nfa += [(k, e, k + 1) for k in range(1, n) for e in "ab"]
    assert determinize(nfa, 0, [n]).n_states == 2 ** n
    with pytest.raises(StateLimitError):
        determinize(nfa, 0, [n], max_states=100)


@settings(max_examples=150, deadline=None)
@given(automata(max_states=6), automata(max_states=6))
def test_the_array_construction_finds_the_same_subsets_as_the_set_one(a, b):
    """``table_subsets`` (arrays, a level at a time) against ``subsets`` (one Python set per
    subset): the same number of states and transitions on concatenations and stars."""
    from supervisor.budget import StateBudget
    from supervisor.determinization import subsets, table_subsets, tables
    from supervisor.languages import _alphabet, _shifted, _table_over

    if not (a.n_states and b.n_states):
        return
    try:
        names, flags = _alphabet(a, b)
    except ModelError:
        return
    table = np.vstack([_table_over(a, names), _shifted(_table_over(b, names), a.n_states)])
    silent_src = np.flatnonzero(a.marked)
    silent_dst = np.full(silent_src.size, a.n_states + b.init)
    marked = np.concatenate([np.zeros(a.n_states, bool), b.marked])
    row, col = np.nonzero(table >= 0)
    moves, _ = tables(table.shape[0], row, col, table[row, col])
    silent = {}
    for s, d in zip(silent_src.tolist(), silent_dst.tolist()):
        silent.setdefault(s, []).append(d)
    with StateBudget("test", None) as budget:
        fast = table_subsets(table, [a.init], silent_src, silent_dst, marked, names, flags,
                             budget)
        slow = subsets([a.init], moves, silent, marked, names, flags, budget)
    assert (fast.n_states, fast.n_transitions) == (slow.n_states, slow.n_transitions)
    assert language_equal(fast, slow)
