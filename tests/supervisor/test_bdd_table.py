"""A BDD's node arrays against CUDD itself: membership and exact counts of random functions."""

import itertools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

pytest.importorskip("dd.cudd")

from supervisor.bdd_table import NodeTable, count_assignments  # noqa: E402

NAMES = [f"v{i}" for i in range(7)]


@pytest.fixture(scope="module")
def bdd():
    import dd.cudd
    manager = dd.cudd.BDD()
    manager.declare(*NAMES)
    return manager


cubes = st.lists(st.dictionaries(st.sampled_from(NAMES), st.booleans(), min_size=1,
                                 max_size=4), max_size=6)


def _function(bdd, terms, negated):
    u = bdd.false
    for term in terms:
        u |= bdd.cube(term)
    return ~u if negated else u


@settings(max_examples=60, deadline=None)
@given(cubes, st.booleans())
def test_holds_equals_cudd_on_every_assignment(bdd, terms, negated):
    """Every assignment of the seven variables (rows in a shuffled order, duplicated),
    through the arrays and through ``let``: the same truth value; the count is their sum."""
    u = _function(bdd, terms, negated)
    table = NodeTable(bdd, u)
    rows = [dict(zip(NAMES, bits)) for bits in itertools.product([False, True], repeat=7)]
    rows = [rows[i] for i in np.random.default_rng(len(terms)).permutation(len(rows))] * 2
    values = np.array([[row[v] for v in table.support] for row in rows], dtype=bool)
    expected = [bdd.let(row, u) == bdd.true for row in rows]
    assert table.holds(values).tolist() == expected
    assert count_assignments(bdd, u, NAMES) == sum(expected) // 2


def test_constants_have_no_support_and_hold_or_not(bdd):
    for u, truth in ((bdd.true, True), (bdd.false, False)):
        table = NodeTable(bdd, u)
        assert table.support == []
        assert table.holds(np.zeros((3, 0), dtype=bool)).tolist() == [truth] * 3


def test_values_of_the_wrong_width_are_refused(bdd):
    table = NodeTable(bdd, bdd.var("v0") & bdd.var("v3"))
    with pytest.raises(ValueError, match=r"values must be \(m, 2\)"):
        table.holds(np.zeros((4, 3), dtype=bool))
