"""Event attributes beside controllability: observable and forcible, kept on a round trip
through libFAUDES files (differentially: the peer writes, we read, and back) and through the
operations."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from supervisor import (
    Automaton,
    from_json,
    minimize,
    project,
    read_gen,
    supcon,
    sync,
    to_json,
    trim,
    write_gen,
)
from tests.supervisor.peer import faudes
from tests.supervisor.strategies import automata


@st.composite
def flagged(draw):
    """A random automaton with random observable and forcible flags."""
    a = draw(automata(max_states=5))
    k = len(a.events)
    observable = draw(st.lists(st.booleans(), min_size=k, max_size=k))
    forcible = draw(st.lists(st.booleans(), min_size=k, max_size=k))
    return Automaton(a.n_states, a.events, a.controllable, a.src, a.event, a.dst, a.marked,
                     a.init, observable=observable, forcible=forcible)


def _peer_flags(system, events):
    return ([bool(system.Controllable(e)) for e in events],
            [bool(system.Observable(e)) for e in events],
            [bool(system.Forcible(e)) for e in events])


@settings(max_examples=40, deadline=None)
@given(flagged())
def test_the_peer_reads_the_flags_we_write_and_we_read_the_ones_it_writes(tmp_path_factory, a):
    directory = tmp_path_factory.mktemp("flags")
    write_gen(a, directory / "ours.gen")
    peer = faudes.System(str(directory / "ours.gen"))
    assert _peer_flags(peer, a.events) == (a.controllable.tolist(), a.observable.tolist(),
                                           a.forcible.tolist())
    peer.Write(str(directory / "peer.gen"))           # libFAUDES's own flag tokens
    back = read_gen(directory / "peer.gen")
    order = [back.events.index(e) for e in a.events]
    assert back.controllable[order].tolist() == a.controllable.tolist()
    assert back.observable[order].tolist() == a.observable.tolist()
    assert back.forcible[order].tolist() == a.forcible.tolist()


def test_a_file_written_by_libfaudes_keeps_its_attributes(tmp_path):
    system = faudes.System()
    for e in "abcd":
        system.InsEvent(e)
    system.SetControllable("a")
    system.ClrObservable("b")
    system.SetForcible("c")
    system.SetControllable("d")
    system.ClrObservable("d")
    system.InsInitState("s")
    system.SetMarkedState("s")
    system.Write(str(tmp_path / "flags.gen"))
    text = (tmp_path / "flags.gen").read_text()
    assert "+Co+" in text and "+o+" in text and "+F+" in text
    a = read_gen(tmp_path / "flags.gen")
    assert dict(zip(a.events, zip(a.controllable.tolist(), a.observable.tolist(),
                                  a.forcible.tolist()))) == {
        "a": (True, True, False), "b": (False, False, False), "c": (False, True, True),
        "d": (True, False, False)}


@settings(max_examples=40, deadline=None)
@given(flagged())
def test_operations_and_json_keep_the_flags(a):
    def flags(b):
        return {e: (bool(o), bool(f)) for e, o, f in zip(b.events, b.observable, b.forcible)}

    expected = flags(a)
    for result in (minimize(a), trim(a), from_json(to_json(a)), sync(a), a.renamed("x")):
        assert flags(result) == expected
    kept = a.events[: max(1, len(a.events) // 2)]
    assert flags(project(a, kept)) == {e: expected[e] for e in kept}


def test_composition_takes_each_event_s_attributes_from_the_components_that_set_them():
    """Unobservable or forcible where any component says so: a plain automaton (the
    defaults) leaves the plant's attributes as they are, as libFAUDES's Generator does."""
    a = Automaton.from_transitions([(0, "a", 1), (1, "b", 0)], 0, [0], ["a"])
    b = Automaton.from_transitions([(0, "b", 1), (1, "c", 0)], 0, [0])
    a = Automaton(a.n_states, a.events, a.controllable, a.src, a.event, a.dst, a.marked,
                  a.init, observable=[True, False])          # b unobservable
    b2 = Automaton(b.n_states, b.events, b.controllable, b.src, b.event, b.dst, b.marked,
                   b.init, forcible=[False, True])
    product = sync(a, b2)
    assert dict(zip(product.events, product.observable.tolist())) == {"a": True, "b": False,
                                                                      "c": True}
    assert dict(zip(product.events, product.forcible.tolist())) == {"a": False, "b": False,
                                                                    "c": True}
    assert np.array_equal(supcon(a, a).observable, a.observable)
    assert sync(a, b).observable.tolist() == [True, False, True]   # b plain: a's flag
