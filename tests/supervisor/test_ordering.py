"""Variable orders of the symbolic engine: graph walks over the components."""

import itertools

import networkx as nx
import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from supervisor import Automaton
from supervisor.ordering import (
    ORDERS,
    breadth_first_graph_order,
    component_order,
    order_cost,
    plant_order,
    state_codes,
    width_order,
)


def test_breadth_first_starts_at_a_least_connected_node():
    # a path 3 - 1 - 0 - 2 and an isolated 4 (degree 0: first)
    assert breadth_first_graph_order([0, 1, 2, 3, 4], [(0, 1), (1, 3), (0, 2)]) == \
        [4, 2, 0, 1, 3]
    # a hexagon ring 0..5 with a centre 6: neighbours in conflict stay within two layers
    ring = [(k, (k + 1) % 6) for k in range(6)] + [(k, 6) for k in range(6)]
    assert breadth_first_graph_order(range(7), ring)[:4] == [0, 1, 5, 6]
    assert breadth_first_graph_order([5], []) == [5]


def _machine(k: int, extra=()) -> Automaton:
    return Automaton.from_transitions([(0, f"s{k}", 1), (1, f"f{k}", 0)]
                                      + [(0, e, 0) for e in extra], 0, [0])


@settings(max_examples=100, deadline=None)
@given(st.integers(1, 7), st.data())
def test_every_order_lists_each_component_once_specs_after_their_last_plant(n, data):
    plants = [_machine(k) for k in range(n)]
    edges = data.draw(st.lists(st.tuples(st.integers(0, n - 1), st.integers(0, n - 1))
                               .filter(lambda e: e[0] != e[1]), max_size=2 * n))
    exclusions = [(k, l, None) for k, l in edges]
    watched = data.draw(st.lists(st.lists(st.integers(0, n - 1), min_size=1, max_size=2),
                                 max_size=3))
    specs = [Automaton.from_transitions([(0, f"f{k}", 0) for k in ks], 0, [0])
             for ks in watched]
    for method in ORDERS:
        order = component_order(plants, specs, exclusions, method)
        assert sorted(order) == list(range(n + len(specs)))
        if method == "shared":
            continue
        for x, ks in enumerate(watched):
            at = order.index(n + x)
            assert max(order.index(k) for k in ks) < at
            # nothing but specs between its last plant and the spec
            last = max(order.index(k) for k in ks)
            assert all(c >= n for c in order[last + 1:at])


def test_rcm_is_networkx_reverse_cuthill_mckee_of_the_plant_graph():
    plants = [_machine(k) for k in range(6)]
    edges = [(0, 3), (3, 5), (5, 1), (1, 4), (4, 2)]            # a path, shuffled labels
    graph = nx.Graph()
    graph.add_nodes_from(range(6))
    graph.add_edges_from(edges)
    expected = list(nx.utils.reverse_cuthill_mckee_ordering(graph))
    assert plant_order(plants, (), [(k, l, None) for k, l in edges], "rcm") == expected
    # shared events couple plants as exclusions do
    coupled = [_machine(0, ["x"]), _machine(1), _machine(2, ["x"])]
    assert plant_order(coupled, method="bfs") == [1, 0, 2]


def _plants_with_exclusions(data, n: int, max_states: int = 5):
    sizes = data.draw(st.lists(st.integers(1, max_states), min_size=n, max_size=n))
    plants = [Automaton.from_transitions([(s, f"m{k}_{s}", s + 1) for s in range(m - 1)],
                                         0, [m - 1]) for k, m in enumerate(sizes)]
    edges = data.draw(st.sets(st.tuples(st.integers(0, n - 1), st.integers(0, n - 1))
                              .filter(lambda e: e[0] < e[1]), max_size=2 * n))
    seed = data.draw(st.integers(0, 2**31))
    rng = np.random.default_rng(seed)
    return plants, [(k, l, rng.random((sizes[k], sizes[l])) < 0.4) for k, l in sorted(edges)]


@settings(max_examples=60, deadline=None)
@given(st.integers(1, 5), st.data())   # (the brute force of 6 components: 720 orders)
def test_width_order_finds_the_cheapest_order_of_small_problems(n, data):
    plants, exclusions = _plants_with_exclusions(data, n)
    order = width_order(plants, exclusions=exclusions)
    assert sorted(order) == list(range(n))
    best = min(order_cost(plants, exclusions, p) for p in itertools.permutations(range(n)))
    assert np.isclose(order_cost(plants, exclusions, order), best)


def test_width_order_cuts_a_chain_along_it():
    # a chain 0 - 2 - 4 - 1 - 3 of components whose states all differ to their partners
    chain = [0, 2, 4, 1, 3]
    plants = [Automaton.from_transitions([(s, f"m{k}_{s}", s + 1) for s in range(3)], 0, [3])
              for k in range(5)]
    exclusions = [(k, l, np.eye(4, dtype=bool)) for k, l in zip(chain, chain[1:])]
    order = width_order(plants, exclusions=exclusions)
    assert order in (chain, chain[::-1])
    assert order_cost(plants, exclusions, order) < order_cost(plants, exclusions, range(5))


@settings(max_examples=100, deadline=None)
@given(st.integers(2, 4), st.data())
def test_state_codes_put_states_with_equal_rows_next_to_each_other(n, data):
    plants, exclusions = _plants_with_exclusions(data, n, max_states=8)
    codes = state_codes(plants, exclusions)
    for k, (a, code) in enumerate(zip(plants, codes)):
        assert sorted(code.tolist()) == list(range(a.n_states))
        mine = [f if i == k else f.T for i, j, f in exclusions if k in (i, j)]
        if not mine:
            assert code.tolist() == list(range(a.n_states))
            continue
        rows = np.concatenate(mine, axis=1)
        by_code = rows[np.argsort(code)]            # the rows in code order
        keys = [tuple(r) for r in by_code.tolist()]
        assert keys == sorted(keys)                 # lexicographic, so equal rows are a run
