"""CUDD's own time limit (supervisor.cudd_clock) and the synthesis it bounds."""
import numpy as np
import pytest

from supervisor.automaton import Automaton
from supervisor.symbolic import TimeLimitError, cudd_available, symbolic_supcon

pytestmark = pytest.mark.skipif(not cudd_available(), reason="dd.cudd not installed")

LONG_XOR_BITS = 20
"""An inner product over GF(2) of 20 bit pairs, its x bits all above its y bits: about
2·10^6 nodes and 3 s to build without a limit."""


def _manager():
    import dd.cudd
    bdd = dd.cudd.BDD()
    bdd.configure(reordering=False)
    bdd.declare(*[f"x{i}" for i in range(LONG_XOR_BITS)],
                *[f"y{i}" for i in range(LONG_XOR_BITS)])
    return bdd


def _inner_product(bdd):
    u = bdd.false
    for i in range(LONG_XOR_BITS):
        u = bdd.apply("xor", u, bdd.var(f"x{i}") & bdd.var(f"y{(7 * i) % LONG_XOR_BITS}"))
    return u


def test_the_clock_stops_an_operation_and_the_manager_works_after_it_is_cleared():
    from supervisor.cudd_clock import cudd_clock
    bdd = _manager()
    clock = cudd_clock(bdd)
    assert clock is not None and not clock.limited()
    clock.limit(0.05)
    assert clock.limited()
    with pytest.raises((ValueError, RuntimeError)):
        _inner_product(bdd)
    assert clock.expired()
    clock.clear()
    assert not clock.limited() and not clock.expired()
    both = bdd.var("x0") & bdd.var("y3")
    assert bdd.count(both, nvars=2 * LONG_XOR_BITS) == 2 ** (2 * LONG_XOR_BITS - 2)


def test_no_clock_for_a_manager_of_another_layout():
    import dd.autoref
    import dd.cudd

    from supervisor.cudd_clock import cudd_clock

    class Subclass(dd.cudd.BDD):     # a Python subclass adds fields: another layout
        pass

    assert cudd_clock(dd.autoref.BDD()) is None
    assert cudd_clock(Subclass()) is None


def test_no_clock_from_a_dd_release_of_unknown_layout(monkeypatch):
    import dd
    import dd.cudd

    from supervisor.cudd_clock import cudd_clock
    assert cudd_clock(dd.cudd.BDD()) is not None
    monkeypatch.setattr(dd, "__version__", "0.7.0")
    assert cudd_clock(dd.cudd.BDD()) is None


def _random_components(n_states: int, seed: int) -> list[Automaton]:
    """Three components of random moves, each state with one move per event."""
    rng = np.random.default_rng(seed)
    components = []
    for tag in "abc":
        src = np.repeat(np.arange(n_states), 4)
        event = np.tile(np.arange(4), n_states)
        dst = rng.integers(0, n_states, 4 * n_states)
        components.append(Automaton.from_transitions(
            [(int(s), f"{tag}{int(e)}", int(d)) for s, e, d in zip(src, event, dst)],
            0, [0], controllable=[f"{tag}{e}" for e in range(4)]))
    return components


def test_cudd_stops_a_long_operation_inside_the_synthesis():
    # the relation of component 0 restricted by a random pair exclusion is one operation
    # of about 14 s here; the encoding before it takes 0.2 s
    components = _random_components(300, seed=0)
    rng = np.random.default_rng(1)
    forbidden = rng.random((300, 300)) < 0.3
    with pytest.raises(TimeLimitError, match="inside a BDD operation") as caught:
        symbolic_supcon(components, exclusions=[(0, 1, forbidden), (1, 2, forbidden)],
                        max_seconds=1.0)
    assert caught.value.in_operation
    assert caught.value.where == "building the relations"


def test_the_supervisor_keeps_no_time_limit():
    from supervisor.cudd_clock import cudd_clock
    m1 = Automaton.from_transitions([(0, 1, 1), (1, 2, 0)], 0, [0], controllable=[1])
    m2 = Automaton.from_transitions([(0, 3, 1), (1, 4, 0)], 0, [0], controllable=[3])
    sup = symbolic_supcon([m1, m2], max_seconds=60.0)
    clock = cudd_clock(sup._problem.bdd)
    assert clock is not None and not clock.limited()
    assert sup.n_states == 4 and sup.n_transitions == 8
