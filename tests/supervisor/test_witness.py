"""Witnesses (:mod:`supervisor.witness`): every string the check accepts, and every string
the search finds, is accepted by the exact supervisor (ours and libFAUDES's); where the
supervisor is empty, the search finds nothing."""

import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from supervisor import Automaton, supcon, witness
from supervisor.budget import set_memory_budget
from supervisor.modular import synthesize
from supervisor.problem import SynthesisProblem
from supervisor.symbolic import TimeLimitError, cudd_available, symbolic_supcon
from supervisor.witness import STORED_ENTRY_BYTES, STORED_STATE_BYTES, find_witness, witness_failure
from tests.supervisor.peer import faudes, lift, to_faudes
from tests.supervisor.strategies import automata, plant_and_spec, renamed_copy

CASES = settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def two_phase(k: int, rng: np.random.Generator, waypoints: int, slips: float = 0.0
              ) -> Automaton:
    """A random plant component of private events, made like a positioner: waypoints
    ``0 .. waypoints - 1`` on a line, forward and back, and a few random shortcuts; a move
    starts with a controllable event (``go{k}_{j}``, the ``j``-th move of its waypoint)
    into a moving state that completes with the uncontrollable ``arr{k}``; with
    probability ``slips`` a moving state may also end elsewhere (``slip{k}``,
    uncontrollable: two enabled at once). Marked: the last waypoint."""
    edges = [(a, a + 1) for a in range(waypoints - 1)] + [(a + 1, a) for a in range(waypoints - 1)]
    edges += [tuple(int(x) for x in rng.integers(0, waypoints, 2)) for _ in range(waypoints)]
    triples, moving, out = [], waypoints, [0] * waypoints
    for a, b in dict.fromkeys(e for e in edges if e[0] != e[1]):
        triples += [(a, f"go{k}_{out[a]}", moving), (moving, f"arr{k}", b)]
        if rng.random() < slips:
            triples.append((moving, f"slip{k}", int(rng.integers(0, waypoints))))
        out[a] += 1
        moving += 1
    return Automaton.from_transitions(
        triples, 0, [waypoints - 1], controllable=[f"go{k}_{j}" for j in range(max(out))],
        uncontrollable=[f"arr{k}", f"slip{k}"], states=range(moving))


def plane(seed: int, n: int = 3, density: float = 0.15, slips: float = 0.0,
          spec: bool = False) -> SynthesisProblem:
    """Random two-phase components on a line, each excluded from its neighbour's states at
    random (never at the initial pair), and optionally a spec over the first one's events
    that forbids one of its controllable moves in a state."""
    rng = np.random.default_rng(seed)
    plants = [two_phase(k, rng, int(rng.integers(2, 5)), slips) for k in range(n)]
    exclusions = []
    for k in range(n - 1):
        table = rng.random((plants[k].n_states, plants[k + 1].n_states)) < density
        table[0, 0] = False
        exclusions.append((k, k + 1, table))
    specs = []
    if spec:
        first = plants[0]
        go = first.controllable_events
        specs.append(Automaton.from_transitions(
            [(0, e, 0) for e in go[1:]] + [(0, go[0], 1), (1, go[0], 1)]
            + [(1, e, 0) for e in go[1:]], 0, [0, 1], controllable=list(go)))
    return SynthesisProblem(tuple(plants), tuple(specs), tuple(exclusions))


def assert_sound(problem: SynthesisProblem) -> list[str] | None:
    """The witness found, if any, passes the check and is accepted by ``supcon``; none is
    found where ``supcon`` is empty."""
    exact = supcon(problem)
    found = find_witness(problem)
    if found is not None:
        assert witness_failure(problem, found) is None
        assert exact.accepts(found)
    if exact.n_states == 0:
        assert found is None
    return found


@CASES
@given(st.integers(0, 2 ** 32 - 1), st.integers(2, 4), st.sampled_from([0.1, 0.2, 0.35]),
       st.sampled_from([0.0, 0.3]), st.booleans())
@example(seed=0, n=3, density=0.2, slips=0.0, spec=True)
def test_a_witness_of_a_two_phase_plane_is_accepted_by_the_exact_supervisor(
        seed, n, density, slips, spec):
    assert_sound(plane(seed, n, density, slips, spec))


@CASES
@given(plant_and_spec(max_states=5), st.integers(0, 2 ** 32 - 1))
def test_a_witness_of_shared_events_is_accepted_by_the_exact_supervisor(case, seed):
    """Components that share events (the greedy search alone), with an exclusion."""
    plant, spec = case
    other = renamed_copy(plant)
    forbidden = np.random.default_rng(seed).random((plant.n_states, other.n_states)) < 0.2
    assert_sound(SynthesisProblem((plant, other), (spec,), ((0, 1, forbidden),)))


@CASES
@given(plant_and_spec(max_states=6), st.lists(st.integers(0, 99), max_size=12))
def test_every_string_the_check_accepts_is_in_the_supervisor(case, picks):
    """Random walks in the plant, checked: the check never passes a string the exact
    supervisor does not accept."""
    plant, spec = case
    problem = SynthesisProblem((plant,), (spec,))
    exact = supcon(problem)
    walk, state = [], plant.init
    for pick in picks:
        row = slice(plant.offsets[state], plant.offsets[state + 1])
        if row.start == row.stop:
            break
        x = row.start + pick % (row.stop - row.start)
        walk.append(plant.events[int(plant.event[x])])
        state = int(plant.dst[x])
        if witness_failure(problem, walk) is None:
            assert exact.accepts(walk)


@CASES
@given(plant_and_spec(max_states=6))
def test_a_witness_is_accepted_by_the_supervisor_of_libfaudes(case):
    plant, spec = case
    found = find_witness(SynthesisProblem((plant,), (spec,)))
    peer_plant = to_faudes(plant)
    theirs = faudes.System()
    faudes.SupCon(peer_plant, lift(to_faudes(spec), peer_plant), theirs)
    if theirs.Size() == 0:
        assert found is None
    if found is not None:
        state = theirs.InitState()
        for event in found:
            state = theirs.SuccessorState(state, theirs.EventIndex(event))
            assert state != 0              # (libFAUDES numbers states from 1)
        assert theirs.ExistsMarkedState(state)


def test_the_search_finds_a_witness_on_most_nonempty_planes():
    """Recall on 200 fixed random planes of four components: neither search is exhaustive,
    but together they find a witness wherever the supervisor is non-empty, bar a few."""
    nonempty, found = 0, 0
    for seed in range(200):
        problem = plane(seed, n=5, density=0.12)
        if supcon(problem).n_states:
            nonempty += 1
            found += find_witness(problem) is not None
    assert nonempty >= 50 and found >= 0.9 * nonempty


def test_the_check_names_the_fault():
    m = Automaton.from_transitions([(0, "go", 1), (1, "arr", 2), (1, "slip", 0)], 0, [2],
                                   controllable=["go"])
    n = Automaton.from_transitions([(0, "go2", 1), (1, "arr2", 0)], 0, [0],
                                   controllable=["go2"])
    both = np.zeros((3, 2), dtype=bool)
    both[2, 1] = True
    problem = SynthesisProblem((m, n), (), ((0, 1, both),))
    assert "uncontrollable ['slip']" in witness_failure(problem, ["go", "arr"])
    assert "not marked" in witness_failure(problem, [])
    assert "disabled by component 0" in witness_failure(problem, ["arr"])
    assert "not in the plant alphabet" in witness_failure(problem, ["fly"])
    single = SynthesisProblem((Automaton.from_transitions([(0, "go", 1), (1, "arr", 2)], 0, [2],
                                                          controllable=["go"]), n), (),
                              ((0, 1, both),))
    assert witness_failure(single, ["go", "arr"]) is None
    assert "excluded pair" in witness_failure(single, ["go", "arr", "go2"])
    # two uncontrollable events at once: no single string is controllable, though the
    # supervisor (which keeps both) is not empty
    assert find_witness(problem) is None and supcon(problem).n_states > 0


def test_a_part_over_its_limit_with_a_witness_is_nonempty():
    problem = plane(3, n=4, density=0.1)
    exact = supcon(problem)
    assert exact.n_states > 10
    limited = synthesize(problem, max_states=10)
    assert limited.status == "over_limit"
    sup = synthesize(problem, max_states=10, witness=True)
    assert sup.status == "nonempty" and sup.n_states == 0
    (part,) = sup.parts
    assert part.status == "nonempty" and part.error is not None
    assert exact.accepts(part.witness)


@pytest.mark.skipif(not cudd_available(), reason="dd.cudd is not installed")
def test_a_symbolic_synthesis_stops_at_its_time_limit():
    problem = plane(3, n=4, density=0.1)
    with pytest.raises(TimeLimitError, match="max_seconds=0"):
        symbolic_supcon(problem, max_seconds=0.0)
    assert symbolic_supcon(problem, max_seconds=60.0).n_states == supcon(problem).n_states
    # the witness search after it has no time either
    sup = synthesize(problem, engine="symbolic", max_seconds=0.0, witness=True)
    assert sup.status == "over_limit" and "max_seconds" in str(sup.parts[0].error)


def test_the_witness_search_stops_at_its_time_limit():
    problem = plane(3, n=4, density=0.1)
    assert find_witness(problem) is not None
    assert find_witness(problem, max_seconds=0.0) is None
    assert find_witness(problem, max_seconds=60.0) == find_witness(problem)


def _two_plants_sharing_an_event() -> SynthesisProblem:
    """Two plants that share an event: the greedy search alone applies."""
    def machine(own):
        return Automaton.from_transitions([(0, own, 1), (1, "sync", 2)], 0, [2],
                                          controllable=[own, "sync"])
    return SynthesisProblem((machine("a"), machine("b")))


def test_the_greedy_search_stays_within_the_memory_budget():
    """Two plants that share an event (the greedy search alone): with a budget of two
    stored states it stops and finds nothing."""
    problem = _two_plants_sharing_an_event()
    found = find_witness(problem)
    assert found is not None and witness_failure(problem, found) is None
    entry = STORED_STATE_BYTES * 2 + STORED_ENTRY_BYTES
    try:
        set_memory_budget(2 * entry)
        assert find_witness(problem) is None
        set_memory_budget(4 * entry)
        assert find_witness(problem) is not None
    finally:
        set_memory_budget(None)


def test_the_greedy_search_stores_at_most_its_own_cap(monkeypatch):
    """The same two plants: past WITNESS_STORED_STATES stored states (whatever the memory
    budget allows) the greedy search stops and finds nothing."""
    problem = _two_plants_sharing_an_event()
    monkeypatch.setattr(witness, "WITNESS_STORED_STATES", 2)
    assert find_witness(problem) is None
    monkeypatch.setattr(witness, "WITNESS_STORED_STATES", 4)
    assert find_witness(problem) is not None


@settings(max_examples=30, deadline=None)
@given(automata(max_states=4))
def test_a_plant_marked_at_its_start_needs_no_move(a):
    problem = SynthesisProblem((a,))
    found = find_witness(problem)
    if found == []:
        assert a.marked[a.init] and supcon(problem).n_states


def test_a_product_is_nonempty_unless_another_part_is_empty_or_unanswered():
    """Parts in order: a witnessed part leaves the product ``"nonempty"`` when the others
    are ok, and an empty part after it makes the product empty."""
    big = plane(3, n=4, density=0.1)
    small = two_phase(9, np.random.default_rng(0), 2)           # 4 states, its own part
    stuck = Automaton.from_transitions([(0, "go9_0", 1), (1, "arr9", 0)], 0, [], ["go9_0"],
                                       uncontrollable=["arr9"])
    for extra, status in ((small, "nonempty"), (stuck, "empty")):
        problem = SynthesisProblem(big.plants + (extra,), big.specs, big.exclusions)
        sup = synthesize(problem, max_states=small.n_states, witness=True)
        assert [p.status for p in sup.parts] == ["nonempty", status.replace("nonempty", "ok")]
        assert sup.status == status and sup.n_states == 0
