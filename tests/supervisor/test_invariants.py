"""Invariants of the core, by hypothesis: properties any correct implementation has."""

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from supervisor import (
    Automaton,
    accessible,
    is_controllable,
    is_nonblocking,
    language_equal,
    language_included,
    minimize,
    product,
    supcon,
    sync,
    trim,
)
from supervisor.composition import PLANT, SPEC, compose
from supervisor.reachability import coaccessible_mask
from supervisor.synthesis import controllable_nonblocking_states
from tests.supervisor.strategies import automata, plant_and_spec, renamed_copy

EXAMPLES = settings(max_examples=120, deadline=None,
                    suppress_health_check=[HealthCheck.too_slow])


@EXAMPLES
@given(plant_and_spec())
def test_supcon_is_controllable_nonblocking_and_inside_the_spec(case):
    plant, spec = case
    sup = supcon(plant, spec)
    assert is_controllable(plant, sup)
    assert is_nonblocking(sup)
    assert language_included(sup, product(plant, spec.selfloop(
        [e for e in plant.events if e not in spec.events],
        [plant.controllable[plant.event_index(e)] for e in plant.events if e not in spec.events])))


@EXAMPLES
@given(plant_and_spec())
def test_supcon_is_the_largest_such_set(case):
    """Adding back any one removed state of the composition breaks controllability or
    nonblocking: no removed state could have been kept."""
    plant, spec = case
    composition = compose([plant, spec], [PLANT, SPEC], expand_bad=False)
    a, bad = composition.automaton, composition.bad
    good = controllable_nonblocking_states(a, bad)
    u_edge = ~a.controllable[a.event]
    for q in np.flatnonzero(~good & ~bad):
        trial = good.copy()
        trial[q] = True
        # q must either have an uncontrollable exit outside trial or be unable to reach a
        # marked state inside trial
        leaves = np.any(u_edge & (a.src == q) & ~trial[a.dst])
        sub = a.restrict(trial) if trial[a.init] else None
        if sub is not None:
            index = np.cumsum(trial) - 1
            stuck = not coaccessible_mask(sub)[index[q]]
        else:
            stuck = True
        assert leaves or stuck


@EXAMPLES
@given(automata(max_states=4), automata(max_states=4))
def test_sync_is_commutative(a, b):
    assert language_equal(sync(a, b), sync(b, a))


@EXAMPLES
@given(automata(max_states=3), automata(max_states=3), automata(max_states=3))
def test_sync_is_associative(a, b, c):
    left = sync(sync(a, b), c)
    right = sync(a, sync(b, c))
    flat = sync(a, b, c)
    assert language_equal(left, right) and language_equal(left, flat)
    assert left.n_states == flat.n_states  # same reachable product, however grouped


@EXAMPLES
@given(automata(max_states=8))
def test_minimize_is_idempotent_and_keeps_the_language(a):
    once = minimize(a)
    twice = minimize(once)
    assert language_equal(once, a)
    assert (twice.n_states, twice.n_transitions) == (once.n_states, once.n_transitions)
    assert np.array_equal(twice.src, once.src) and np.array_equal(twice.dst, once.dst)
    assert once.n_states <= accessible(a).n_states


@EXAMPLES
@given(automata(max_states=8))
def test_trim_is_nonblocking_and_keeps_the_marked_language(a):
    t = trim(a)
    assert is_nonblocking(t)
    assert language_equal(t, a)


@EXAMPLES
@given(automata(max_states=5), automata(max_states=5))
def test_product_is_the_intersection_of_marked_languages(a, b):
    p = product(a, b)
    assert language_included(p, a) and language_included(p, b)


def test_minimize_merges_the_two_copies_of_a_cycle():
    """a* as a two-state cycle minimizes to one state."""
    two = Automaton.from_transitions([(0, "a", 1), (1, "a", 0)], 0, [0, 1], ["a"])
    assert minimize(two).n_states == 1


def test_minimize_keeps_blocking_states_apart_from_missing_transitions():
    """A dead end (closed behaviour) differs from no transition at all."""
    a = Automaton.from_transitions([(0, "a", 1), (0, "b", 2), (2, "a", 3)], 0, [3], ["a", "b"])
    m = minimize(a)
    assert m.n_states == 4  # 1 is a dead end, 3 is marked: nothing merges


# -- state-pair exclusions (TCT's mutex) ---------------------------------------------------

@settings(max_examples=120, deadline=None)
@given(plant_and_spec(), st.integers(0, 2 ** 32 - 1))
def test_exclusions_equal_the_mutex_spec_automaton(case, seed):
    """supcon(plants, specs, exclusions) equals supcon with the exclusion written out as a spec
    automaton: the two plants' product without the forbidden pairs, every state marked."""
    from supervisor import language_equal, sync

    plant, spec = case
    rng = np.random.default_rng(seed)
    other = renamed_copy(plant)   # a second plant over fresh events: the pair interleaves
    forbidden = rng.random((plant.n_states, other.n_states)) < 0.2
    pair = sync(plant, other)
    t = pair.state_tuples()
    kept = pair.restrict(~forbidden[t[:, 0], t[:, 1]])
    mutex = Automaton(kept.n_states, kept.events, kept.controllable, kept.src, kept.event,
                      kept.dst, np.ones(kept.n_states, bool), kept.init, presorted=True,
                      check=False) if kept.n_states else kept
    fast = supcon([plant, other], [spec], exclusions=[(0, 1, forbidden)])
    slow = supcon([plant, other], [spec, mutex]) if mutex.n_states else \
        Automaton.empty(fast.events, fast.controllable)
    assert (fast.n_states, fast.n_transitions) == (slow.n_states, slow.n_transitions)
    if fast.n_states:
        assert language_equal(fast, slow)


@settings(max_examples=60, deadline=None)
@given(plant_and_spec())
def test_supcon_without_spec_is_supcon_of_the_plant_with_itself(case):
    """No spec: the supremal controllable nonblocking sublanguage of Lm(plant) itself (not the
    trim plant: an uncontrollable event into a blocking state must be avoided earlier)."""
    plant, _ = case
    sup = supcon(plant, [])
    expected = supcon(plant, plant)
    assert (sup.n_states, sup.n_transitions) == (expected.n_states, expected.n_transitions)
    if sup.n_states:
        assert language_equal(sup, expected)


def test_reachability_on_a_long_chain_goes_past_the_array_levels():
    """A chain deeper than the levels searched with array operations is finished by csgraph."""
    from supervisor.reachability import _LEVELS_IN_NUMPY, reachable_mask
    n = 3 * _LEVELS_IN_NUMPY
    heads, tails = np.arange(n - 1), np.arange(1, n)
    assert reachable_mask(n, heads, tails, [0]).all()
    assert reachable_mask(n, tails, heads, [n - 1]).all()
    half = reachable_mask(n, heads, tails, [n // 2])
    assert not half[: n // 2].any() and half[n // 2:].all()
