import json

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from supervisor import (
    Automaton,
    ModelError,
    StateLimitError,
    from_json,
    language_equal,
    minimize,
    project,
    read_gen,
    supcon,
    sync,
    to_dot,
    to_json,
)
from supervisor.budget import (
    ENVIRONMENT_VARIABLE,
    STATE_BYTES,
    available_memory,
    format_size,
    memory_budget,
    parse_size,
    set_memory_budget,
)


def _counter(n: int, event: str) -> Automaton:
    """A cycle of n states on one controllable event."""
    return Automaton.from_transitions([(q, event, (q + 1) % n) for q in range(n)], 0, [0],
                                      [event])


def test_sync_past_max_states_says_how_many_and_which_operation():
    parts = [_counter(10, f"e{k}") for k in range(4)]  # 10^4 reachable states
    with pytest.raises(StateLimitError, match=r"^sync stopped at [\d,]+ states "
                                              r"\(max_states=500\)") as caught:
        sync(*parts, max_states=500)
    assert caught.value.operation == "sync" and caught.value.reached > 500


def test_supcon_past_max_states_raises_state_limit_error():
    parts = [_counter(10, f"e{k}") for k in range(4)]
    spec = _counter(3, "e0")
    with pytest.raises(StateLimitError, match="^supcon stopped"):
        supcon(parts, spec, max_states=100)


def test_project_past_max_states_raises_state_limit_error():
    """Hiding t in (a|b)* t a (a|b)^k gives the classic 2^k-state subset construction."""
    k = 8
    triples = [(0, "a", 0), (0, "b", 0), (0, "t", 1), (1, "a", 2)]
    triples += [(q, e, q + 1) for q in range(2, k + 2) for e in ("a", "b")]
    a = Automaton.from_transitions(triples, 0, [k + 2], ["a", "b", "t"])
    with pytest.raises(StateLimitError, match="^project stopped"):
        project(a, ["a", "b"], max_states=50)


def test_composition_far_beyond_int64_codes_stays_exact():
    """70 three-state components passing one token along shared events: the code space 3^70
    needs two int64 words, while only the 72 token positions are reachable."""
    relay = [Automaton.from_transitions([(0, f"e{k}", 1), (1, f"e{k + 1}", 2)], 0, [2],
                                        [f"e{k}", f"e{k + 1}"]) for k in range(70)]
    chain = sync(*relay)
    assert chain.product_states.coder.n_words == 2
    assert (chain.n_states, chain.n_transitions) == (72, 71)
    tuples = chain.state_tuples()
    assert len({tuple(row) for row in tuples.tolist()}) == 72
    assert chain.marked.sum() == 1 and tuples[chain.marked][0].tolist() == [2] * 70


def test_spec_event_outside_the_plant_is_a_model_error():
    plant = _counter(2, "a")
    spec = Automaton.from_transitions([(0, "a", 0), (0, "z", 0)], 0, [0], ["a", "z"],
                                      name="E")
    with pytest.raises(ModelError, match=r"E uses events outside the plant alphabet: \['z'\]"):
        supcon(plant, spec)


def test_conflicting_controllability_is_a_model_error():
    a = Automaton.from_transitions([(0, "x", 0)], 0, [0], ["x"], name="A")
    b = Automaton.from_transitions([(0, "x", 0)], 0, [0], [], name="B")
    with pytest.raises(ModelError, match=r"'x' is controllable in component 0 \(A\)"):
        sync(a, b)


def test_json_round_trip_keeps_everything():
    a = Automaton.from_transitions([("p", "a", "q"), ("q", "u", "p")], "p", ["q"], ["a"],
                                   name="m")
    b = from_json(to_json(a))
    assert b.state_labels == a.state_labels and b.name == "m"
    assert b.controllable_events == ("a",) and language_equal(a, b)
    assert json.loads(to_json(a))["format"] == "fibersct.automaton/1"


def test_from_json_names_a_missing_key():
    document = json.loads(to_json(_counter(2, "a")))
    del document["init"]
    with pytest.raises(ModelError, match="lacks the key 'init'"):
        from_json(document)


def test_to_dot_dashes_uncontrollable_events_and_doubles_marked_states():
    a = Automaton.from_transitions([(0, "go", 1), (1, "done", 0)], 0, [0], ["go"])
    dot = to_dot(a)
    assert 's0 -> s1 [label="go"];' in dot
    assert 's1 -> s0 [label="done", style=dashed];' in dot
    assert "s0 [shape=doublecircle" in dot and "s1 [shape=circle" in dot


def test_empty_supervisor_is_an_automaton_without_states():
    plant = Automaton.from_transitions([(0, "a", 1), (1, "u", 2)], 0, [2], ["a"])
    spec = Automaton.from_transitions([(0, "a", 1)], 0, [2], ["a"], uncontrollable=["u"],
                                      states=[0, 1, 2])
    sup = supcon(plant, spec)
    assert sup.n_states == 0 and sup.init == -1
    assert minimize(sup).n_states == 0


# -- the memory budget ----------------------------------------------------------------------

@pytest.fixture
def budget():
    """Set a memory budget for one test; the default again afterwards."""
    yield set_memory_budget
    set_memory_budget(None)


def _counters(k: int, size: int = 10) -> list[Automaton]:
    return [Automaton.from_transitions([(q, f"e{j}", (q + 1) % size) for q in range(size)], 0,
                                       [0], [f"e{j}"]) for j in range(k)]


def test_the_memory_budget_stops_a_composition_without_max_states(budget):
    budget("1M")
    with pytest.raises(StateLimitError, match=r"sync stopped at .* \(memory budget 1 MiB") as e:
        sync(*_counters(6))    # 10^6 states: about 1 GB by the estimate
    assert e.value.reason == "memory budget 1 MiB"
    assert e.value.max_states == 2**20 // STATE_BYTES     # what the budget holds
    assert e.value.reached < 10**4                        # it stopped long before 10^6


def test_the_same_budget_stops_at_the_same_state(budget):
    budget(5 * 2**20)
    reached = set()
    for _ in range(2):
        with pytest.raises(StateLimitError) as e:
            supcon(_counters(6), [])
        reached.add(e.value.reached)
    assert len(reached) == 1


def test_max_states_below_the_budget_is_the_limit_met(budget):
    budget("1G")
    with pytest.raises(StateLimitError, match=r"max_states=500\)") as e:
        sync(*_counters(4), max_states=500)
    assert e.value.reason == ""


def test_the_budget_comes_from_the_environment(monkeypatch):
    monkeypatch.setenv(ENVIRONMENT_VARIABLE, "3G")
    assert memory_budget() == 3 * 2**30
    monkeypatch.setenv(ENVIRONMENT_VARIABLE, "plenty")
    with pytest.raises(ValueError, match="FIBERSCT_MAX_MEMORY='plenty'"):
        memory_budget()
    monkeypatch.delenv(ENVIRONMENT_VARIABLE)
    assert 0 < memory_budget() <= available_memory()


@given(st.integers(1, 2**50))
def test_sizes_read_back_from_their_text(nbytes):
    assert parse_size(str(nbytes)) == nbytes
    text = format_size(nbytes)           # three significant digits
    assert abs(parse_size(text.replace(" ", "").replace("iB", "")) - nbytes) <= nbytes / 100


@pytest.mark.parametrize("text", ["", "lots", "-1G", "0", "1X", "G", "nan"])
def test_bad_sizes_are_refused(text):
    with pytest.raises(ValueError, match="memory size"):
        parse_size(text)


def test_a_huge_range_in_a_gen_file_stops_at_the_budget(budget, tmp_path):
    path = tmp_path / "huge.gen"
    path.write_text("<Generator>\n<Alphabet> a </Alphabet>\n<States>\n<Consecutive> 1 "
                    "100000000000 </Consecutive>\n</States>\n<TransRel> </TransRel>\n"
                    "<InitStates> 1 </InitStates>\n<MarkedStates> </MarkedStates>\n"
                    "</Generator>\n")
    with pytest.raises(StateLimitError, match="read_gen stopped at 100,000,000,000 states"):
        read_gen(path)


def test_the_symbolic_engine_stops_at_the_memory_budget(budget):
    pytest.importorskip("dd.cudd")
    from supervisor.symbolic import NodeLimitError, symbolic_supcon

    n = 16   # a chain of buffers in an order that makes the BDDs grow (1.9 s to the stop)
    machines = [Automaton.from_transitions([("I", f"a{i}", "W"), ("W", f"a{i + 1}", "I")],
                                           "I", ["I"], [f"a{i}", f"a{i + 1}"])
                for i in range(n)]
    buffers = [Automaton.from_transitions(
        [("0", f"a{i + 1}", "1"), ("1", f"a{i + 1}", "2"), ("1", f"a{i + 2}", "0"),
         ("2", f"a{i + 2}", "1")], "0", ["0"], [f"a{i + 1}", f"a{i + 2}"])
        for i in range(n - 1)]
    order = [*range(0, n, 2), *range(1, n, 2), *range(2 * n - 2, n - 1, -1)]
    budget("24M")
    with pytest.raises(NodeLimitError, match=r"memory budget 24 MiB.* while ") as e:
        symbolic_supcon(machines, buffers, order=order)
    assert isinstance(e.value, StateLimitError) and e.value.unit == "BDD nodes"
    assert e.value.reached > 10_000


@pytest.mark.parametrize("exclusions, message", [
    ([(0, 0, np.zeros((2, 2), bool))], "two distinct plant components"),
    ([(0, 5, np.zeros((2, 2), bool))], "two distinct plant components"),
    ([(0, 1, np.zeros((3, 2), bool))], r"forbidden has shape \(3, 2\), expected \(2, 2\)"),
    ([(0, 1)], "is not a \\(k, l, forbidden\\) triple"),
    ([(0, 1, np.zeros((2, 2), int))], "forbidden must be a boolean table, got dtype int"),
    ([("0", 1, np.zeros((2, 2), bool))], "component indices must be integers"),
])
def test_both_engines_refuse_the_same_malformed_exclusions(exclusions, message):
    pytest.importorskip("dd.cudd")
    from supervisor.symbolic import symbolic_supcon

    plants = [Automaton.from_transitions([(0, f"s{k}", 1), (1, f"f{k}", 0)], 0, [0], [f"s{k}"])
              for k in range(2)]
    from supervisor.modular import synthesize

    for engine in (supcon, symbolic_supcon, synthesize):
        with pytest.raises(ModelError, match=message):
            engine(plants, [], exclusions=exclusions)


def test_a_memory_error_inside_a_budget_becomes_its_state_limit_error():
    from supervisor.budget import StateBudget

    with pytest.raises(StateLimitError, match=r"sync stopped at 42 states \(memory budget"):
        with StateBudget("sync", memory=2**30) as budget:
            budget.check(42)
            raise MemoryError
