"""Supervisor reduction (Su and Wonham) and localization (Cai and Wonham).

A supervisor computed by :func:`~supervisor.synthesis.supcon` remembers the plant's state as
well as the spec's; the *control* it exerts depends on far less. Reduction merges states of
the closed loop that never need different decisions:

- the *control data* of a closed-loop state ``x``: ``E(x)``, the events it enables; ``D(x)``,
  the events the plant allows there and the supervisor disables; ``M(x)``, whether it is
  marked, and ``T(x)``, whether the plant is marked there;
- two states are *control consistent* when neither enables what the other disables, and
  they do not disagree on marking where the plant marks both;
- a *control congruence* is a partition into cells of pairwise consistent states whose
  successors under each event fall in one cell. Its quotient is a supervisor with the same
  closed loop: ``L(plant) ∩ L(R) = L(S)`` and ``Lm(plant) ∩ Lm(R) = Lm(S)`` — *control
  equivalent*.

Finding the smallest congruence is NP-hard; :func:`supreduce` merges greedily, state pairs in
order, each merge followed through the successors and undone when it meets an inconsistency
(Su and Wonham's algorithm). :func:`localize` runs the same reduction once per plant
component, consistent only for that component's controllable events: one local controller
per agent, which together are control equivalent to the supervisor.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from supervisor.automaton import Automaton
from supervisor.composition import sync
from supervisor.errors import ModelError
from supervisor.minimization import refine
from supervisor.reachability import accessible

__all__ = ["LOCALIZE_MARKING", "localize", "supreduce"]


def supreduce(plant: Automaton | Sequence[Automaton], supervisor: Automaton,
              max_states: int | None = None) -> Automaton:
    """A small supervisor control equivalent to ``supervisor`` for ``plant`` (TCT's
    ``supreduce``, libFAUDES's ``SupReduce``).

    Parameters
    ----------
    plant : Automaton or list of Automaton
        The plant, or its components: their product is never built, only the closed loop
        (as large as the supervisor).
    supervisor : Automaton
        Any supervisor over (a part of) the plant's alphabet; usually
        ``supcon(plant, spec)``.
    max_states : int, optional
        Bound the closed loop built first (:class:`StateLimitError`).

    Returns
    -------
    Automaton
        ``R`` with ``sync(plant, R)`` equal to ``sync(plant, supervisor)`` in both languages.
        Its states are cells of closed-loop states (``state_labels`` name their smallest
        member).

    Examples
    --------
    Wonham's small factory: two machines and a one-slot buffer between them. The supervisor
    keeps 6 states of plant and buffer; the control needs only whether the buffer is full:

    >>> from supervisor import supcon
    >>> m1 = Automaton.from_transitions([(0, "a1", 1), (1, "b1", 0)], 0, [0], ["a1"])
    >>> m2 = Automaton.from_transitions([(0, "a2", 1), (1, "b2", 0)], 0, [0], ["a2"])
    >>> buffer = Automaton.from_transitions([(0, "b1", 1), (1, "a2", 0)], 0, [0], ["a2"])
    >>> plant = sync(m1, m2)
    >>> sup = supcon(plant, buffer)
    >>> sup.n_states, supreduce(plant, sup).n_states
    (6, 2)
    """
    plants = [plant] if isinstance(plant, Automaton) else list(plant)
    loop, allowed, plant_marked = _closed_loop(plants, supervisor, max_states)
    if loop.n_states == 0:
        return loop
    decided = np.ones(len(loop.events), dtype=bool)
    return _quotient(loop, _reduced_cells(loop, allowed, plant_marked, decided), loop.events)


LOCALIZE_MARKING = ("each", "first")
"""Who carries the marking in :func:`localize`: every controller (Cai and Wonham), or the
first only."""


def localize(components: Sequence[Automaton], supervisor: Automaton,
             max_states: int | None = None, marking: str = "each") -> list[Automaton]:
    """One local controller per plant component, together control equivalent to
    ``supervisor`` (Cai and Wonham's supervisor localization).

    Controller ``k`` is a reduction consistent only for the controllable events of component
    ``k``: it decides those and nothing else. Its alphabet is those events and the events
    that change its state; every other event leaves it where it is (it does not observe them).
    Plant ``sync(components)`` with every controller equals plant with the supervisor, in both
    languages.

    With ``marking="each"`` (Cai and Wonham) every controller also keeps the supervisor's
    marking apart, so each must tell marked from unmarked closed-loop states: in a chain of
    machines every controller then tracks every buffer. With ``marking="first"`` only the
    first controller does and the others mark every state: the marked closed loop is the
    same (a controller's cell never holds a marked and an unmarked state where the plant is
    marked), and the other controllers shrink to what their own decisions need.

    Examples
    --------
    In the small factory, machine 1 only needs to know whether the buffer is empty, and its
    controller sees ``b1`` (it fills the buffer) and ``a2`` (it empties it):

    >>> from supervisor import supcon
    >>> m1 = Automaton.from_transitions([(0, "a1", 1), (1, "b1", 0)], 0, [0], ["a1"])
    >>> m2 = Automaton.from_transitions([(0, "a2", 1), (1, "b2", 0)], 0, [0], ["a2"])
    >>> buffer = Automaton.from_transitions([(0, "b1", 1), (1, "a2", 0)], 0, [0], ["a2"])
    >>> local = localize([m1, m2], supcon(sync(m1, m2), buffer))
    >>> [(c.n_states, c.events) for c in local]
    [(2, ('a1', 'b1', 'a2')), (2, ('b1', 'a2'))]
    """
    components = list(components)
    if not components:
        raise ModelError("localize needs at least one plant component")
    if marking not in LOCALIZE_MARKING:
        raise ModelError(f"marking={marking!r}: expected one of {LOCALIZE_MARKING}")
    loop, allowed, plant_marked = _closed_loop(components, supervisor, max_states)
    controllers = []
    for k, component in enumerate(components):
        own = np.array([loop.controllable[i] and e in component.events
                        for i, e in enumerate(loop.events)], dtype=bool)
        if loop.n_states == 0:
            controllers.append(loop.renamed(f"LOC{k}"))
            continue
        keeps_marking = marking == "each" or k == 0
        watched = plant_marked if keeps_marking else np.zeros_like(plant_marked)
        controller = _quotient(loop, _reduced_cells(loop, allowed, watched, own), loop.events)
        if not keeps_marking:
            controller = controller.every_state_marked()
        controllers.append(_observing(controller, own).renamed(f"LOC{k}"))
    return controllers


def _closed_loop(plants: list[Automaton], supervisor: Automaton, max_states):
    """The closed loop, and per closed-loop state the events the plant allows (a table over
    the loop's events) and whether the plant is marked there."""
    known = {e for p in plants for e in p.events}
    outside = [e for e in supervisor.events if e not in known]
    if outside:
        raise ModelError(f"the supervisor uses events outside the plant alphabet: {outside}")
    loop = accessible(sync([*plants, supervisor], max_states=max_states))
    allowed = np.ones((loop.n_states, len(loop.events)), dtype=bool)
    plant_marked = np.ones(loop.n_states, dtype=bool)
    if loop.n_states == 0:
        return loop, allowed, plant_marked
    at = loop.state_tuples()
    for k, part in enumerate(plants):
        has = np.isin(np.array(loop.events), np.array(part.events))
        allowed &= (part.table(loop.events)[at[:, k]] >= 0) | ~has
        plant_marked &= part.marked[at[:, k]]
    return loop, allowed, plant_marked


def _reduced_cells(loop: Automaton, allowed: np.ndarray, plant_marked: np.ndarray,
                   decided: np.ndarray) -> np.ndarray:
    """The cell of every closed-loop state. States with equal control data and equivalent
    successors are merged first, by partition refinement (exact and fast); the greedy
    merges then run on those blocks, each block one state with its members' data."""
    rows = _control_rows(loop, allowed, plant_marked, decided)
    _, first = np.unique(np.packbits(rows, axis=1), axis=0, return_inverse=True)
    blocks = _in_state_order(refine(loop, first.reshape(-1).astype(np.int64)))
    quotient = _quotient(loop, blocks, loop.events)
    _, member = np.unique(blocks, return_index=True)     # the first state of each block
    return _congruence(quotient, *_control_data(rows[member]))[blocks]


def _in_state_order(blocks: np.ndarray) -> np.ndarray:
    """The same partition, blocks numbered in the order of their first states (the greedy
    merges keep the closed loop's breadth-first order, which they do best in)."""
    _, first, inverse = np.unique(blocks, return_index=True, return_inverse=True)
    rank = np.empty(first.size, dtype=np.int64)
    rank[np.argsort(first, kind="stable")] = np.arange(first.size)
    return rank[inverse.reshape(-1)]


def _control_rows(loop: Automaton, allowed: np.ndarray, plant_marked: np.ndarray,
                  decided: np.ndarray) -> np.ndarray:
    """Per closed-loop state, the boolean row: enabled events, disabled events (only the
    events ``decided``), marked, unmarked where the plant is marked."""
    table = loop.table()
    return np.concatenate([(table >= 0) & decided, allowed & (table < 0) & decided,
                           (loop.marked & plant_marked)[:, None],
                           (~loop.marked & plant_marked)[:, None]], axis=1)


def _control_data(rows: np.ndarray):
    """The control data of :func:`_control_rows` as enabled and disabled bit sets and the two
    marking flags."""
    m = (rows.shape[1] - 2) // 2
    return _bits(rows[:, :m]), _bits(rows[:, m:2 * m]), rows[:, -2], rows[:, -1]


def _bits(rows: np.ndarray) -> list[int]:
    """Each boolean row as an integer bit set (bit ``k`` for column ``k``)."""
    packed = np.packbits(rows, axis=1, bitorder="little")
    return [int.from_bytes(row, "little") for row in map(bytes, packed)]


def _congruence(loop: Automaton, enabled, disabled, marked, unmarked) -> np.ndarray:
    """The cell of every closed-loop state: greedy merges of consistent states, each
    followed through the successors and undone on an inconsistency."""
    cells = _Cells(loop, enabled, disabled, marked, unmarked)
    firsts = list(range(loop.n_states))      # the first state of every cell, in order
    k = 0
    while k < len(firsts):
        i = firsts[k]
        for j in firsts[k + 1:]:
            if cells.cell[j] == j and cells.cell[i] != j:
                cells.try_merge(i, j)
        firsts = firsts[:k + 1] + [j for j in firsts[k + 1:] if cells.cell[j] == j]
        k += 1
    return np.array(cells.cell, dtype=np.int64)


class _Cells:
    """A partition of the closed loop's states with each cell's control data and successors,
    merged with an undo log."""

    def __init__(self, loop: Automaton, enabled, disabled, marked, unmarked):
        n = loop.n_states
        self.cell = list(range(n))
        self.members = [[x] for x in range(n)]
        self.enabled, self.disabled = list(enabled), list(disabled)
        self.marked, self.unmarked = marked.tolist(), unmarked.tolist()
        # cells known not to merge: a failed merge stays failed as cells grow (their data
        # and their successors' only grow), so a chain that meets such a pair stops at once
        self.apart: list[set[int]] = [set() for _ in range(n)]
        offsets = loop.offsets.tolist()
        event, dst = loop.event.tolist(), loop.dst.tolist()
        self.successor = [dict(zip(event[offsets[x]:offsets[x + 1]],
                                   dst[offsets[x]:offsets[x + 1]])) for x in range(n)]

    def _clash(self, a: int, b: int) -> bool:
        return bool(b in self.apart[a]
                    or (self.enabled[a] & self.disabled[b]) or (self.enabled[b] & self.disabled[a])
                    or (self.marked[a] and self.unmarked[b])
                    or (self.marked[b] and self.unmarked[a]))

    def try_merge(self, x: int, y: int) -> bool:
        log: list[tuple] = []
        pending = [(x, y)]
        while pending:
            p, q = pending.pop()
            a, b = self.cell[p], self.cell[q]
            if a == b:
                continue
            if self._clash(a, b):
                self._undo(log)
                first, second = self.cell[x], self.cell[y]
                self.apart[first].add(second)
                self.apart[second].add(first)
                return False
            if a > b:
                a, b = b, a                 # the cell keeps its smallest member's number
            inherited = self.apart[b] - self.apart[a]
            log.append((a, b, len(self.members[a]), self.enabled[a], self.disabled[a],
                        self.marked[a], self.unmarked[a], dict(self.successor[a]), inherited))
            self.apart[a] |= inherited
            for other in inherited:
                self.apart[other].add(a)
            for m in self.members[b]:
                self.cell[m] = a
            self.members[a].extend(self.members[b])
            self.enabled[a] |= self.enabled[b]
            self.disabled[a] |= self.disabled[b]
            self.marked[a] = self.marked[a] or self.marked[b]
            self.unmarked[a] = self.unmarked[a] or self.unmarked[b]
            for e, t in self.successor[b].items():
                if e in self.successor[a]:
                    pending.append((self.successor[a][e], t))
                else:
                    self.successor[a][e] = t
        return True

    def _undo(self, log: list[tuple]) -> None:
        for a, b, size, enabled, disabled, marked, unmarked, successor, inherited in reversed(
                log):
            self.apart[a] -= inherited
            for other in inherited:
                self.apart[other].discard(a)
            for m in self.members[a][size:]:
                self.cell[m] = b
            del self.members[a][size:]
            self.enabled[a], self.disabled[a] = enabled, disabled
            self.marked[a], self.unmarked[a] = marked, unmarked
            self.successor[a] = successor


def _quotient(loop: Automaton, cells: np.ndarray, events) -> Automaton:
    """The automaton of the cells: a transition where a member has one."""
    firsts, number = np.unique(cells, return_inverse=True)
    triples = np.unique(np.stack([number[loop.src], loop.event, number[loop.dst]], axis=1),
                        axis=0)
    marked = np.zeros(firsts.size, dtype=bool)
    np.logical_or.at(marked, number, loop.marked)
    return Automaton(firsts.size, events, loop.controllable, triples[:, 0], triples[:, 1],
                     triples[:, 2], marked, int(number[loop.init]),
                     state_labels=[f"x{f}" for f in firsts.tolist()], **loop.event_flags())


def _observing(controller: Automaton, own: np.ndarray) -> Automaton:
    """``controller`` over its own controllable events and the events that change its state:
    the others only self-loop, so it need not see them."""
    moves = controller.src != controller.dst
    keep = own.copy()
    keep[np.unique(controller.event[moves])] = True
    kept = np.flatnonzero(keep)
    new = np.full(len(controller.events), -1, dtype=np.int64)
    new[kept] = np.arange(kept.size)
    edge = keep[controller.event]
    return Automaton(controller.n_states, tuple(controller.events[i] for i in kept),
                     controller.controllable[kept], controller.src[edge],
                     new[controller.event[edge]], controller.dst[edge], controller.marked,
                     controller.init, state_labels=controller.state_labels,
                     **controller.event_flags(kept))
