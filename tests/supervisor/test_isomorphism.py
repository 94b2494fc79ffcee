"""Isomorphism of deterministic automata, against networkx's graph isomorphism."""

import networkx as nx
import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from supervisor import Automaton, accessible, isomorphic, isomorphism_map
from tests.supervisor.strategies import automata


def _graph(a: Automaton) -> nx.MultiDiGraph:
    a = accessible(a)
    g = nx.MultiDiGraph()
    for s in range(a.n_states):
        g.add_node(s, marked=bool(a.marked[s]), init=s == a.init)
    for s, e, d in zip(a.src.tolist(), a.event.tolist(), a.dst.tolist()):
        g.add_edge(s, d, label=a.events[e])
    return g


def _networkx_says(a: Automaton, b: Automaton) -> bool:
    if set(a.events) != set(b.events) or set(a.controllable_events) != set(
            b.controllable_events):
        return False

    def edges_match(x, y):
        return sorted(v["label"] for v in x.values()) == sorted(v["label"] for v in y.values())

    return nx.is_isomorphic(_graph(a), _graph(b), node_match=lambda x, y: x == y,
                            edge_match=edges_match)


def _renamed(a: Automaton, permutation: np.ndarray) -> Automaton:
    rows = [(int(permutation[s]), a.events[e], int(permutation[d]))
            for s, e, d in zip(a.src.tolist(), a.event.tolist(), a.dst.tolist())]
    return Automaton.from_transitions(rows, int(permutation[a.init]),
                                      [int(permutation[k]) for k in np.flatnonzero(a.marked)],
                                      a.controllable_events, events=a.events[::-1],
                                      states=[int(x) for x in np.argsort(permutation)])


@settings(max_examples=150, deadline=None)
@given(automata(max_states=6), st.randoms(use_true_random=False))
def test_a_renamed_copy_is_isomorphic_and_the_map_is_recovered(a, rng):
    a = accessible(a)
    if not a.n_states:
        return
    permutation = np.array(rng.sample(range(a.n_states), a.n_states))
    b = _renamed(a, permutation)
    m = isomorphism_map(a, b)
    assert m is not None
    labels = [b.state_labels[k] for k in m] if b.state_labels else m.tolist()
    assert [int(x) for x in labels] == permutation.tolist()


@settings(max_examples=200, deadline=None)
@given(automata(max_states=5), automata(max_states=5))
def test_isomorphic_agrees_with_networkx(a, b):
    assert isomorphic(a, b) == _networkx_says(a, b)
    assert isomorphic(a, a)


@settings(max_examples=100, deadline=None)
@given(automata(max_states=6))
def test_a_flipped_marking_breaks_it_unless_networkx_finds_another_map(a):
    a = accessible(a)
    if not a.n_states:
        return
    marked = a.marked.copy()
    marked[-1] = ~marked[-1]
    b = Automaton(a.n_states, a.events, a.controllable, a.src, a.event, a.dst, marked, a.init)
    assert isomorphic(a, b) == _networkx_says(a, b)
