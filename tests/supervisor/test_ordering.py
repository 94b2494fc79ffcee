"""Variable orders of the symbolic engine: graph walks over the components."""

import networkx as nx
from hypothesis import given, settings
from hypothesis import strategies as st

from supervisor import Automaton
from supervisor.ordering import (
    ORDERS,
    breadth_first_graph_order,
    component_order,
    plant_order,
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
