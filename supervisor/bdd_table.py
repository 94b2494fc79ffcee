"""A BDD as arrays: its nodes written out by CUDD, to count its satisfying assignments exactly
and to test many assignments at once.

CUDD writes the nodes in its DDDMP text format: per node (ids from 1, children first, node 1
the constant true) its variable's position in the support and its then and else children,
a negative child complemented. The arrays serve two passes that CUDD has no exact or
batched form of: :func:`count_assignments` (CUDD's own count is a float) and
:meth:`NodeTable.holds` (a membership test per assignment through ``let`` costs a Python
dictionary and a cube per state: at 37 positioners that was 65 % of a plan's A* search).
"""

from __future__ import annotations

import io
import os
import tempfile
from collections.abc import Sequence
from functools import cached_property

import numpy as np

__all__ = ["NodeTable", "count_assignments"]

_TRUE = 1
"""The id of the constant node (true; false is its complement, ``-1``)."""


class NodeTable:
    """The nodes of a BDD ``u`` of the manager ``bdd`` as arrays.

    Attributes
    ----------
    support : list of str
        The variables ``u`` depends on; :meth:`holds` takes their values in this order.
    variable, high, low : ndarray of int64
        Per node id ``1 …`` (index ``id - 1``): its variable's position in ``support``, its
        then and else children (negative: complemented). Node 1 is the constant.
    root : int
        The root's id (negative: complemented).
    """

    def __init__(self, bdd, u):
        if u == bdd.true or u == bdd.false:
            self.support: list[str] = []
            empty = np.zeros(1, dtype=np.int64)
            self.variable, self.high, self.low = empty, empty, empty
            self.root = _TRUE if u == bdd.true else -_TRUE
            return
        self.support, self.variable, self.high, self.low, self.root = _written(bdd, u)

    def holds(self, values: np.ndarray) -> np.ndarray:
        """Whether ``u`` holds for each row of ``values``, an ``(m, len(support))`` array
        of 0/1 (or bool) values of the support's variables: every row walks down from the
        root at once, one node per step (a row at the constant stays there)."""
        values = np.asarray(values, dtype=bool)
        if values.ndim != 2 or values.shape[1] != len(self.support):
            raise ValueError(f"values must be (m, {len(self.support)}), got {values.shape}")
        rows = np.arange(values.shape[0])
        node = np.full(rows.size, abs(self.root), dtype=np.int64)
        negated = np.full(rows.size, self.root < 0)
        variable, high, low = self._walked
        for _ in range(len(self.support)):      # (no path is longer than the support)
            if not (node != _TRUE).any():
                break
            child = np.where(values[rows, variable[node]], high[node], low[node])
            negated ^= child < 0
            node = np.abs(child)
        return ~negated

    @cached_property
    def _walked(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The arrays indexed by node id, the constant's children itself (a walk that
        reached it stays) and its variable the first."""
        variable = np.concatenate([[0, 0], self.variable[1:]])
        high = np.concatenate([[_TRUE, _TRUE], self.high[1:]])
        low = np.concatenate([[_TRUE, _TRUE], self.low[1:]])
        return variable, high, low


def count_assignments(bdd, u, names: Sequence[str]) -> int:
    """The exact number of assignments to ``names`` that satisfy ``u`` (whose support must lie
    within ``names``), as a Python integer: the counts are computed level by level from the
    bottom of :class:`NodeTable`'s arrays, on Python integers."""
    levels = sorted(bdd.level_of_var(n) for n in names)
    total = len(levels)
    if u == bdd.true:
        return 1 << total
    if u == bdd.false:
        return 0
    table = NodeTable(bdd, u)
    position = {level: x for x, level in enumerate(levels)}
    at_support = np.array([position[bdd.level_of_var(v)] for v in table.support],
                          dtype=np.int64)
    where = np.concatenate([[total], at_support[table.variable[1:]]])   # node 1: the constant
    count = np.empty(where.size + 1, dtype=object)
    count[1] = 1
    full = np.array([1 << (total - q) for q in range(total + 1)], dtype=object)

    def value(child, above):   # what a child edge contributes to nodes at ``above``
        node = np.abs(child)
        at = where[node - 1]
        got = np.where(child < 0, full[at] - count[node], count[node])
        return got << (at - above - 1)

    by_position = np.argsort(-where[1:], kind="stable") + 2     # node ids, deepest first
    bounds = np.flatnonzero(np.diff(where[by_position - 1])) + 1
    for ids in np.split(by_position, bounds):
        above = where[ids[0] - 1]
        count[ids] = value(table.high[ids - 1], above) + value(table.low[ids - 1], above)
    root = table.root
    node = abs(root)
    at = int(where[node - 1])
    return int(full[at] - count[node] if root < 0 else count[node]) << at


def _written(bdd, u) -> tuple[list[str], np.ndarray, np.ndarray, np.ndarray, int]:
    """CUDD's DDDMP text of ``u``, parsed: the support's names, the three node arrays and
    the root. (The numbers are parsed by ``numpy.loadtxt``: converting the words one by one
    took half of a count.)"""
    with tempfile.TemporaryDirectory() as folder:
        path = os.path.join(folder, "u.dddmp")
        bdd.dump(path, [u], filetype="dddmp")     # (dd writes one root per DDDMP file)
        with open(path) as stream:
            text = stream.read()
    header, _, body = text.partition("\n.nodes\n")
    fields = dict(line.split(maxsplit=1) for line in header.splitlines() if " " in line)
    root = int(fields[".rootids"].split()[0])
    support = fields[".suppvarnames"].split()
    table = np.loadtxt(io.StringIO(body.rsplit(".end", 1)[0]), dtype=np.int64,
                       usecols=(0, 2, 3, 4), ndmin=2)
    if not np.array_equal(table[:, 0], np.arange(1, table.shape[0] + 1)):
        raise RuntimeError("unexpected node numbering in CUDD's DDDMP output")
    return support, table[:, 1], table[:, 2], table[:, 3], root
