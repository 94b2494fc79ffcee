"""The symbolic engine against the explicit one: same counts, same language, on every case
the explicit engine can do."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from supervisor import Automaton, StateLimitError, accessible, language_equal, supcon, sync

pytest.importorskip("dd.cudd")

from supervisor.symbolic import (  # noqa: E402
    NodeLimitError,
    shared_event_order,
    symbolic_reachable,
    symbolic_supcon,
)
from tests.supervisor.live_bdds import live_bdds, without_garbage_collection  # noqa: E402
from tests.supervisor.strategies import automata, plant_and_spec, renamed_copy  # noqa: E402
from tests.supervisor.wonham import agv_system, small_factory, transfer_line  # noqa: E402


def assert_same(symbolic, explicit):
    assert (symbolic.n_states, symbolic.n_transitions) == (explicit.n_states,
                                                          explicit.n_transitions)
    if explicit.n_states:
        assert language_equal(symbolic.to_explicit(), explicit)
        # a shortest accepted string, accepted by the explicit supervisor: the A* search's
        # and the breadth-first layers' (no expansion allowed) have the same length
        searched = symbolic.shortest_accepted_string()
        layered = symbolic.shortest_accepted_string(max_expansions=0)
        assert len(searched) == len(layered)
        # and the string of whole group moves (or its fallback), accepted too
        for word in (searched, layered, symbolic.accepted_string(max_expansions=0)):
            state = explicit.init
            for event in word:
                row = slice(explicit.offsets[state], explicit.offsets[state + 1])
                hit = np.flatnonzero(explicit.event[row] == explicit.event_index(event))
                assert hit.size, f"{event} not enabled"
                state = int(explicit.dst[row][hit[0]])
            assert explicit.marked[state]


def test_small_factory_and_transfer_line_match_tct():
    m1, m2, buffer = small_factory()
    assert_same(symbolic_supcon([m1, m2], buffer), supcon([m1, m2], buffer))
    plants, specs = transfer_line()
    sup = symbolic_supcon(list(plants), list(specs))
    assert (sup.n_states, sup.n_transitions) == (60, 155)   # TCT's SUP
    assert_same(sup, supcon(list(plants), list(specs)))
    # every component order gives the same supervisor
    assert_same(symbolic_supcon(list(plants), list(specs), order=[4, 2, 0, 3, 1]),
                supcon(list(plants), list(specs)))


@settings(max_examples=150, deadline=None)
@given(plant_and_spec())
def test_symbolic_equals_explicit_on_random_automata(case):
    plant, spec = case
    assert_same(symbolic_supcon(plant, spec), supcon(plant, spec))


@settings(max_examples=80, deadline=None)
@given(plant_and_spec(), st.sampled_from(["always", "never", "given up", "partly"]),
       st.integers(1, 3))
def test_relations_closed_or_left_unclosed_give_the_same_supervisor(case, how, copies):
    """The searches jump through a group's closed relation where it is taken (here on
    every problem, however few its groups), and step through its own relation where its
    closure is not taken (too many bits) or given up at once (it grew too big), or
    through its last squaring below the limit: the same supervisor every way."""
    from supervisor import symbolic

    plant, spec = case
    plants = [plant] + [renamed_copy(plant, f"c{k}") for k in range(1, copies)]
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(symbolic, "_CLOSE_FROM_GROUPS", 0)
        if how == "never":
            patch.setattr(symbolic, "_CLOSE_UP_TO_BITS", 0)
        elif how == "given up":
            patch.setattr(symbolic, "_CLOSURE_GROWTH", 0)
        elif how == "partly":
            patch.setattr(symbolic, "_CLOSURE_FLOOR", 0)
            patch.setattr(symbolic, "_CLOSURE_GROWTH", 2)
        assert_same(symbolic_supcon(plants, spec), supcon(plants, spec))


def test_one_monolithic_plant_and_spec_equal_their_components():
    """The issue's AGV symptom: a plant given as one automaton of thousands of states (here
    Wonham's machines, 7 of them, 2,187 states) ran past 300 s while its closure was built."""
    from benchmarks.bench_core import machines_family

    machines, buffers = machines_family(7)
    plant, spec = sync(machines), sync(buffers)
    monolithic = symbolic_supcon(plant, spec)
    assert monolithic.n_states == symbolic_supcon(machines, buffers).n_states == 12_288
    assert monolithic.n_transitions == supcon(plant, spec).n_transitions


def test_the_agv_system_as_one_plant_and_one_spec():
    """The issue's symptom itself: five AGVs given as one 3,072-state plant and their zones
    as one 81-state spec (43 s with every group's closure taken, against 0.9 s now), the
    same supervisor as from the component lists and as the explicit engine's."""
    vehicles, zones = agv_system()
    plant, spec = sync(vehicles), sync(zones)
    assert (plant.n_states, spec.n_states) == (3_072, 81)
    monolithic = symbolic_supcon(plant, spec)
    explicit = supcon(list(vehicles), list(zones))
    assert explicit.n_states == 2_484
    assert_same(monolithic, explicit)
    assert_same(symbolic_supcon(list(vehicles), list(zones)), explicit)


@settings(max_examples=80, deadline=None)
@given(st.lists(automata(max_states=4, min_events=1), min_size=2, max_size=3),
       automata(max_states=4), st.booleans())
def test_symbolic_equals_explicit_on_products(plants, spec, reorder):
    events = {e for p in plants for e in p.events}
    keep = [e for e in spec.events if e in events]
    if not keep:
        return
    spec = Automaton.from_transitions(
        [(s, e, d) for s, e, d in spec.transitions() if e in keep], spec.init,
        np.flatnonzero(spec.marked).tolist(),
        controllable=[e for e in spec.controllable_events if e in keep], events=keep,
        states=range(spec.n_states))
    explicit = supcon(plants, spec)
    assert_same(symbolic_supcon(plants, spec, reorder=reorder), explicit)


@settings(max_examples=80, deadline=None)
@given(plant_and_spec(), st.integers(0, 2 ** 32 - 1))
def test_symbolic_exclusions_equal_explicit_exclusions(case, seed):
    plant, spec = case
    other = renamed_copy(plant)
    forbidden = np.random.default_rng(seed).random((plant.n_states, other.n_states)) < 0.25
    for specs in ([spec], []):
        explicit = supcon([plant, other], specs, exclusions=[(0, 1, forbidden)])
        assert_same(symbolic_supcon([plant, other], specs, exclusions=[(0, 1, forbidden)],
                                    order=[1, 0, 2][:2 + len(specs)]), explicit)


def _reachable_without(plants, forbidden) -> Automaton:
    """The explicit model of :func:`symbolic_reachable`: the product of two components,
    its excluded pairs removed, then what the initial state still reaches."""
    product = sync(plants)
    pairs = product.state_tuples()
    return accessible(product.restrict(~forbidden[pairs[:, 0], pairs[:, 1]]))


@settings(max_examples=80, deadline=None)
@given(plant_and_spec(), st.integers(0, 2 ** 32 - 1), st.booleans())
def test_reachable_part_equals_the_explicit_product_without_the_excluded_pairs(case, seed,
                                                                              swap):
    plant, _ = case
    other = renamed_copy(plant)
    forbidden = np.random.default_rng(seed).random((plant.n_states, other.n_states)) < 0.3
    reach = symbolic_reachable([plant, other], order=[1, 0] if swap else None,
                               exclusions=[(0, 1, forbidden)])
    explicit = _reachable_without([plant, other], forbidden)
    assert (reach.n_states, reach.n_transitions) == (explicit.n_states,
                                                    explicit.n_transitions)
    if explicit.n_states:    # (none when the initial pair is excluded)
        assert set(reach.states()) == {tuple(t) for t in explicit.state_tuples().tolist()}


def _never_marked(plants, forbidden) -> tuple[int, ...]:
    """The explicit model of ``unreached``: the components never in a marked state in the
    reachable product without the excluded pairs."""
    reach = _reachable_without(plants, forbidden)
    if reach.n_states == 0:
        return tuple(range(len(plants)))
    tuples = reach.state_tuples()
    return tuple(k for k, a in enumerate(plants) if not a.marked[tuples[:, k]].any())


@settings(max_examples=80, deadline=None)
@given(plant_and_spec(), st.integers(0, 2 ** 32 - 1), st.booleans())
def test_an_empty_supervisor_names_the_plants_that_never_reach_a_marked_state(case, seed,
                                                                             undo):
    plant = _undoable(case[0]) if undo else case[0]
    other = renamed_copy(plant)
    forbidden = np.random.default_rng(seed).random((plant.n_states, other.n_states)) < 0.4
    if undo:
        forbidden = _closed_under_uncontrollable(forbidden, plant, other)
    sup = symbolic_supcon([plant, other], [], exclusions=[(0, 1, forbidden)],
                          reversible=undo)
    if sup.n_states:
        assert sup.unreached == ()
    elif not forbidden[plant.init, other.init]:
        assert sup.unreached == _never_marked([plant, other], forbidden)


def _undoable(automaton: Automaton) -> Automaton:
    """The automaton with each transition ``s -e-> d`` undone by ``d -e~k-> s`` (``k`` its
    number), the undoing events controllable: every reachable state can return to the
    initial one."""
    triples = list(automaton.transitions())
    undo = [(d, f"{e}~{k}", s) for k, (s, e, d) in enumerate(triples)]
    return Automaton.from_transitions(
        triples + undo, automaton.init, np.flatnonzero(automaton.marked).tolist(),
        controllable=list(automaton.controllable_events) + [e for _, e, _ in undo],
        events=list(automaton.events) + [e for _, e, _ in undo],
        states=range(automaton.n_states))


def _closed_under_uncontrollable(forbidden, first, second) -> np.ndarray:
    """``forbidden`` grown until no uncontrollable move of either component leads from an
    allowed pair into a forbidden one (the promise (b) of ``reversible``)."""
    forbidden = forbidden.copy()
    moves = [(s, d, axis) for axis, a in enumerate((first, second))
             for s, e, d in a.transitions() if not a.controllable[a.event_index(e)]]
    changed = True
    while changed:
        before = forbidden.sum()
        for s, d, axis in moves:
            if axis == 0:
                forbidden[s, :] |= forbidden[d, :]
            else:
                forbidden[:, s] |= forbidden[:, d]
        changed = forbidden.sum() != before
    return forbidden


@settings(max_examples=50, deadline=None)
@given(plant_and_spec(), st.integers(0, 2 ** 32 - 1), st.booleans())
def test_a_reversible_plant_gets_the_supervisor_of_the_full_fixpoint(case, seed, close):
    from supervisor import symbolic

    plant = _undoable(case[0])
    other = renamed_copy(plant)
    forbidden = np.random.default_rng(seed).random((plant.n_states, other.n_states)) < 0.3
    forbidden = _closed_under_uncontrollable(forbidden, plant, other)
    full = supcon([plant, other], [], exclusions=[(0, 1, forbidden)])
    for reversible in (True, False):
        with pytest.MonkeyPatch.context() as patch:
            if close:          # (closures are taken from _CLOSE_FROM_GROUPS groups)
                patch.setattr(symbolic, "_CLOSE_FROM_GROUPS", 0)
            fast = symbolic_supcon([plant, other], [], exclusions=[(0, 1, forbidden)],
                                   reversible=reversible)
        assert_same(fast, full)


def test_reversible_takes_no_spec():
    m1, m2, buffer = small_factory()
    with pytest.raises(ValueError, match="no spec components"):
        symbolic_supcon([m1, m2], buffer, reversible=True)


def test_membership_and_states():
    m1, m2, buffer = small_factory()
    sup = symbolic_supcon([m1, m2], buffer)
    explicit = supcon([m1, m2], buffer)
    tuples = {tuple(t) for t in explicit.state_tuples().tolist()}
    assert set(sup.states()) == tuples
    for state in [(a, b, c) for a in range(2) for b in range(2) for c in range(2)]:
        assert (state in sup) == (state in tuples)
    assert (5, 0, 0) not in sup


@given(plant_and_spec(), st.integers(0, 2 ** 32 - 1))
def test_membership_of_every_product_state_equals_the_explicit_supervisor(case, seed):
    """``state in sup`` (the supervisor's node arrays walked for each state) against the
    explicit supervisor's states, over every tuple of the product with an exclusion."""
    plant, spec = case
    other = renamed_copy(plant)
    forbidden = np.random.default_rng(seed).random((plant.n_states, other.n_states)) < 0.25
    sup = symbolic_supcon([plant, other], [spec], exclusions=[(0, 1, forbidden)])
    explicit = supcon([plant, other], [spec], exclusions=[(0, 1, forbidden)])
    tuples = ({tuple(t) for t in explicit.state_tuples().tolist()} if explicit.n_states
              else set())
    every = [(a, b, c) for a in range(plant.n_states) for b in range(other.n_states)
             for c in range(spec.n_states)]
    assert [state in sup for state in every] == [state in tuples for state in every]


def test_empty_supervisor():
    # the uncontrollable event leads to a blocking state: nothing survives
    plant = Automaton.from_transitions([(0, "u", 1)], 0, [0], controllable=[])
    sup = symbolic_supcon(plant, plant)
    assert (sup.n_states, sup.n_transitions, sup.n_nodes) == (0, 0, 0)
    assert sup.to_explicit().n_states == 0
    with pytest.raises(ValueError, match="empty"):
        sup.shortest_accepted_string()


def test_exact_counts_past_floating_point():
    # 40 independent three-state cycles: 3^40 states, past a double's exact integers
    machines = [Automaton.from_transitions([(0, f"a{k}", 1), (1, f"b{k}", 2), (2, f"c{k}", 0)],
                                           0, [0, 1, 2], controllable=[f"a{k}", f"b{k}"])
                for k in range(40)]
    sup = symbolic_supcon(machines, [])
    assert sup.n_states == 3 ** 40 and sup.n_transitions == 40 * 3 ** 40
    assert 40 < sup.n_nodes < 200   # each machine's "not code 3" is a node or two


def test_count_assignments_agrees_with_cudd_on_small_functions():
    import dd.cudd

    from supervisor.bdd_table import count_assignments
    bdd = dd.cudd.BDD()
    names = [f"v{i}" for i in range(8)]
    bdd.declare(*names)
    rng = np.random.default_rng(0)
    for _ in range(30):
        u = bdd.false
        for _ in range(5):
            cube = {n: bool(rng.integers(2)) for n in rng.choice(names, 3, replace=False)}
            u |= bdd.cube(cube)
        if rng.integers(2):
            u = ~u
        assert count_assignments(bdd, u, names) == round(bdd.count(u, nvars=8))


def test_node_limit_stops_with_a_message():
    machines = [Automaton.from_transitions([(0, f"a{k}", 1), (1, f"b{k}", 0)], 0, [0],
                                           controllable=[f"a{k}"]) for k in range(12)]
    with pytest.raises(NodeLimitError, match="max_nodes=10"):
        symbolic_supcon(machines, [], max_nodes=10)


@pytest.mark.parametrize("limit", [dict(max_nodes=10), dict(max_seconds=0.0)])
def test_a_stopped_synthesis_holds_no_bdd(limit):
    """The error of a stopped synthesis keeps none of its BDDs alive through its frames
    (tests/supervisor/live_bdds.py says why it matters)."""
    machines = [Automaton.from_transitions([(0, f"a{k}", 1), (1, f"b{k}", 0)], 0, [0],
                                           controllable=[f"a{k}"]) for k in range(12)]
    with without_garbage_collection():
        before = live_bdds()
        with pytest.raises(StateLimitError) as stopped:
            symbolic_supcon(machines, [], **limit)
        assert stopped.value.__traceback__ is not None     # (the error and its frames, alive)
        assert live_bdds() == before


def test_bad_order_is_named():
    m1, m2, buffer = small_factory()
    with pytest.raises(ValueError, match="order"):
        symbolic_supcon([m1, m2], buffer, order=[0, 0, 1])


# -- the default variable order ------------------------------------------------------------

def _ring(n):
    philosophers = [Automaton.from_transitions([(0, f"tl{i}", 1), (1, f"tr{i}", 2),
                                                (2, f"rel{i}", 0)], 0, [0]) for i in range(n)]
    forks = [Automaton.from_transitions([(0, f"tl{j}", 1), (1, f"rel{j}", 0),
                                         (0, f"tr{(j - 1) % n}", 2), (2, f"rel{(j - 1) % n}", 0)],
                                        0, [0]) for j in range(n)]
    return philosophers + forks


def _chain(n):
    machines = [Automaton.from_transitions([(0, f"s{k}", 1), (1, f"f{k}", 0)], 0, [0])
                for k in range(n)]
    buffers = [Automaton.from_transitions([(0, f"f{k}", 1), (1, f"s{k + 1}", 0)], 0, [0])
               for k in range(n - 1)]
    return machines + buffers


@pytest.mark.parametrize("components", [_ring(6), _chain(7)], ids=["ring", "chain"])
def test_the_default_order_walks_the_shared_event_graph(components):
    """Each component next to one it shares an event with: buffers between their machines,
    forks between their philosophers."""
    order = shared_event_order(components)
    assert sorted(order) == list(range(len(components)))
    for a, b in zip(order, order[1:]):
        assert set(components[a].events) & set(components[b].events)


def test_the_default_order_follows_exclusions_and_keeps_strangers_apart():
    free = [Automaton.from_transitions([(0, f"e{k}", 0)], 0, [0]) for k in range(4)]
    assert shared_event_order(free) == [0, 1, 2, 3]
    order = shared_event_order(free, [(0, 3, None)])
    assert abs(order.index(0) - order.index(3)) == 1


def test_transitions_are_counted_on_first_use_and_out_of_memory_is_a_node_limit(monkeypatch):
    m1, m2, buffer = small_factory()
    sup = symbolic_supcon([m1, m2], buffer)
    assert "n_transitions" not in vars(sup)            # not counted by the synthesis
    assert sup.n_transitions == supcon([m1, m2], buffer).n_transitions
    again = symbolic_supcon([m1, m2], buffer)

    def exhausted():
        raise MemoryError

    monkeypatch.setattr(again, "_count_transitions", exhausted)
    with pytest.raises(NodeLimitError, match="while counting the transitions"):
        _ = again.n_transitions


def test_the_search_keeps_one_set_per_visit_and_retraces_a_visit_of_many_steps():
    """A group whose relation is not closed steps one move at a time; the search keeps the
    set after each visit, not after each step, and the string retraced through a visit of
    20 steps is accepted."""
    n = 20
    chain = Automaton.from_transitions([(i, f"a{i}", i + 1) for i in range(n)], 0, [n],
                                       controllable=[f"a{i}" for i in range(n)])
    toggle = Automaton.from_transitions([(0, "b", 1)], 0, [1], controllable=["b"])
    sup = symbolic_supcon([chain, toggle], [])
    assert sup.n_states == (n + 1) * 2
    assert len(sup._history) == 2                   # one visit of each group
    word = sup._retraced_string()
    assert word is not None and sup.accepts(word) and len(word) == n + 1


def test_a_closure_past_its_limit_keeps_its_last_squaring():
    """A chain of 64 states through scrambled codes. Its closure given up at once (growth
    0: the bare relation), stopped at twice or three times its relation (the last squaring
    below the limit, moves of up to 2^k steps), or taken whole: the larger the limit, the
    fewer images; the same supervisor, and a retraced string that is accepted, every way."""
    from supervisor import symbolic

    n = 64
    codes = np.random.default_rng(1).permutation(n)
    chain = Automaton.from_transitions(
        [(int(codes[i]), f"a{i}", int(codes[i + 1])) for i in range(n - 1)], int(codes[0]),
        [int(codes[-1])], controllable=[f"a{i}" for i in range(n - 1)])
    toggle = Automaton.from_transitions([(0, "b", 1)], 0, [1], controllable=["b"])
    images = {}
    for growth in (0, 2, 3, 100):
        with pytest.MonkeyPatch.context() as patch:
            patch.setattr(symbolic, "_CLOSE_FROM_GROUPS", 0)
            patch.setattr(symbolic, "_CLOSURE_FLOOR", 0)
            patch.setattr(symbolic, "_CLOSURE_GROWTH", growth)
            calls = []
            image = symbolic._image
            patch.setattr(symbolic, "_image", lambda *a: calls.append(1) or image(*a))
            sup = symbolic_supcon([chain, toggle], [])
            assert sup.n_states == 2 * n
            word = sup._retraced_string()
            assert word is not None and sup.accepts(word) and len(word) == n
            images[growth] = len(calls)
    assert images[0] > images[2] > images[3] > images[100]


def _chains(n: int) -> list[Automaton]:
    """``n`` three-state chains that share no event."""
    return [Automaton.from_transitions([(0, f"a{k}", 1), (1, f"b{k}", 2)], 0, [2],
                                       controllable=[f"a{k}", f"b{k}"]) for k in range(n)]


def test_groups_that_do_not_read_each_other_are_saturated_once_deepest_first():
    """Twelve chains that share nothing: the search saturates each group once, the deepest
    first, and stepping one does not put the others back (the rounds of sweeps took one
    confirming image of every other group after the last addition: 23 images)."""
    from supervisor import symbolic

    n = 12
    chains = _chains(n)
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(symbolic, "_CLOSE_FROM_GROUPS", 0)
        calls = []
        image = symbolic._image
        patch.setattr(symbolic, "_image", lambda *a: calls.append(1) or image(*a))
        sup = symbolic_supcon(chains, [])
    assert sup.n_states == 3 ** n
    assert len(calls) == n                      # one closed step of each group
    assert [visit.group for visit in sup._history] == list(range(n))[::-1]


@pytest.mark.parametrize("error, limit", [
    (RuntimeError("compose failed"), True),           # dd's let past CUDD's memory cap
    (RuntimeError("CUDD appears to have run out of memory."), True),
    (ValueError("NULL result"), True),
    (MemoryError(), True),
    (RuntimeError("some other failure"), False),
    (ValueError("a bad argument"), False),
])
def test_cudd_out_of_memory_in_any_words_is_a_node_limit(error, limit):
    from supervisor.symbolic import _out_of_memory_as_node_limit

    def fail():
        with _out_of_memory_as_node_limit(1 << 24, lambda: 7, lambda: "renaming"):
            raise error

    if limit:
        with pytest.raises(NodeLimitError, match="memory budget 16 MiB"):
            fail()
    else:
        with pytest.raises(type(error), match=str(error)):
            fail()


def test_our_own_limit_inside_the_memory_guard_passes_through():
    from supervisor.symbolic import _out_of_memory_as_node_limit

    with pytest.raises(NodeLimitError, match="max_nodes=10"):
        with _out_of_memory_as_node_limit(1 << 24, lambda: 7, lambda: "renaming"):
            raise NodeLimitError(61, 10, "closing a relation")


def test_below_the_closing_threshold_the_search_sweeps_in_variable_order():
    """Fewer groups than ``_CLOSE_FROM_GROUPS``: no closures, and the search sweeps from the
    top of the order down (deepest first cost more images than it saved there: the slowest
    random cases took 1.5-1.8x as long)."""
    from supervisor import symbolic

    n = symbolic._CLOSE_FROM_GROUPS - 1
    chains = _chains(n)
    sup = symbolic_supcon(chains, [])
    assert sup.n_states == 3 ** n
    assert [visit.group for visit in sup._history] == list(range(n))
