"""Witnesses: one event string that proves a supervisor non-empty without building it.

The supremal controllable sublanguage ``supcon(P, E)`` contains every controllable,
nonblocking sublanguage of the legal behaviour. A single string ``s`` is one when

- it runs in the plant and in every spec, visits no excluded state pair, and ends where
  every component is marked (so ``{s}`` is legal and nonblocking), and
- after each of its prefixes, the only uncontrollable event the plant enables is the next
  event of ``s``, and after the whole of ``s`` none (so ``{s}`` is controllable: the plant
  cannot leave it by an event no supervisor may disable).

Such a string is a *witness*: ``supcon(P, E) ⊇ {s}``, so the supervisor is non-empty and
accepts ``s``. Where the exact supervisor is out of reach (past a state or node limit), a
witness still answers whether one exists, and gives one behaviour of it; it says nothing
of the supervisor's size. :func:`find_witness` searches for one (components put in one at a
time, then greedily in the product); :func:`witness_failure` checks one, independently of
the search.
"""

from __future__ import annotations

import heapq
import itertools
import math
import time
from collections import defaultdict
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from supervisor.automaton import Automaton
from supervisor.budget import memory_budget
from supervisor.problem import SynthesisProblem
from supervisor.reachability import distance_to_marked, unwound

__all__ = ["STORED_ENTRY_BYTES", "STORED_STATE_BYTES", "WITNESS_EXPANSIONS", "WITNESS_RESTARTS",
           "WITNESS_STORED_STATES", "find_witness", "witness_failure"]

WITNESS_EXPANSIONS = 200_000
"""The default number of product states :func:`find_witness` expands before it gives up."""

WITNESS_RESTARTS = 3
"""Per plant component, the times the prioritized search of :func:`find_witness` may
restart with that component first."""

WITNESS_STORED_STATES = 1_000_000
"""The most product states the greedy search of :func:`find_witness` stores, below what the
memory budget allows: 1.2 GiB at 115 components. On components of 32–36 positioners past
their limit it found no witness with 4 M states stored; on one of 115 it grew to 9 GiB
without finding one, while the prioritized search found the witnesses of 5 of the 6
witnessed 37-positioner planes (the sixth was not checked; docs/coordination.md)."""

STORED_STATE_BYTES = 8
"""Bytes per component of a product state the greedy search stores (a tuple's slot)."""

STORED_ENTRY_BYTES = 320
"""Bytes per stored product state besides its components: the tuple, the dictionary
entry, the way back and the queue entry (measured with ``tracemalloc``)."""


_CLOCK_EVERY = 256
"""The greedy search looks at the clock every this many expansions."""


class _Clock:
    """The time limit of one witness search (``None``: none)."""

    def __init__(self, max_seconds: float | None):
        self.stop = None if max_seconds is None else time.perf_counter() + max_seconds

    def over(self) -> bool:
        return self.stop is not None and time.perf_counter() > self.stop


class _Product:
    """The components' moves, state by state, and the exclusions as sets, for stepping
    through the product one state at a time."""

    def __init__(self, problem: SynthesisProblem):
        self.components = problem.components
        self.n_plants = len(problem.plants)
        self.uncontrollable = frozenset(e for e, c in zip(problem.events,
                                                          problem.controllable.tolist())
                                        if not c)
        self.moves = [_moves(a) for a in self.components]
        owners: dict[str, list[int]] = {}
        for k, a in enumerate(self.components):
            for e in a.events:
                owners.setdefault(e, []).append(k)
        self.owners = owners
        # per plant k and exclusion partner l: the excluded pairs as a boolean table over
        # their states (the exclusions of one pair joined), and per state of k as a set
        self.tables: list[dict[int, np.ndarray]] = [{} for _ in problem.plants]
        for k, l, forbidden in problem.exclusions:
            table = np.asarray(forbidden, dtype=bool)
            for one, other, t in ((k, l, table), (l, k, table.T)):
                own = self.tables[one]
                own[other] = own[other] | t if other in own else t
        self.partners = [[(l, _rows(t)) for l, t in own.items()] for own in self.tables]

    def excluded(self, state: tuple, changed: Sequence[int]) -> bool:
        """Whether a plant component of ``changed`` is in an excluded pair in ``state``."""
        for k in changed:
            if k < self.n_plants:
                for l, rows in self.partners[k]:
                    if state[l] in rows[state[k]]:
                        return True
        return False

    def plant_enabled(self, state: tuple) -> list[str]:
        """The events every plant component that has them enables in ``state``."""
        enabled = []
        for k in range(self.n_plants):
            for e in self.moves[k][state[k]]:
                plant_owners = [c for c in self.owners[e] if c < self.n_plants]
                if plant_owners[0] == k and all(e in self.moves[c][state[c]]
                                                for c in plant_owners[1:]):
                    enabled.append(e)
        return enabled

    def successor(self, state: tuple, event: str) -> tuple | None:
        """The state after ``event`` in every component that has it (specs too), or None
        where one of them disables it or the new state is in an excluded pair."""
        nxt = list(state)
        owners = self.owners[event]
        for c in owners:
            d = self.moves[c][state[c]].get(event)
            if d is None:
                return None
            nxt[c] = d
        following = tuple(nxt)
        return None if self.excluded(following, owners) else following

    def marked(self, state: tuple) -> bool:
        return all(a.marked[q] for a, q in zip(self.components, state))

    def continuations(self, state: tuple) -> list[tuple[str, tuple]] | None:
        """The events a witness may take next from ``state``, with their states: every legal
        controllable one while the plant enables no uncontrollable event; the one it
        enables, if legal, else none; None when it enables two (no single string is then
        controllable)."""
        enabled = self.plant_enabled(state)
        forced = [e for e in enabled if e in self.uncontrollable]
        if len(forced) > 1:
            return None
        moves = []
        for e in forced or enabled:
            nxt = self.successor(state, e)
            if nxt is not None:
                moves.append((e, nxt))
        return moves

    def finished(self, state: tuple) -> bool:
        """Whether a witness may end in ``state``: all marked, no uncontrollable event
        enabled."""
        return self.marked(state) and not any(e in self.uncontrollable
                                              for e in self.plant_enabled(state))


def _moves(a: Automaton) -> list[dict[str, int]]:
    """Per state of ``a``, its moves as ``{event name: next state}``."""
    names = a.events
    rows: list[dict[str, int]] = [{} for _ in range(a.n_states)]
    for s, e, d in zip(a.src.tolist(), a.event.tolist(), a.dst.tolist()):
        rows[s][names[e]] = d
    return rows


def _rows(table: np.ndarray) -> list[frozenset]:
    """Per row of a boolean table, the set of its true columns."""
    return [frozenset(np.flatnonzero(row).tolist()) for row in table]


def find_witness(problem: SynthesisProblem, max_expansions: int | None = WITNESS_EXPANSIONS,
                 max_seconds: float | None = None) -> list[str] | None:
    """A witness of ``problem`` (see the module), or None when neither search finds one
    (None too when none exists: neither search is exhaustive, so None does not mean that
    the supervisor is empty). Both searches together stop after ``max_seconds``, and the
    greedy one before the states it stores pass :data:`WITNESS_STORED_STATES` or the memory
    budget (:func:`~supervisor.budget.memory_budget`, at :data:`STORED_STATE_BYTES` per
    component and :data:`STORED_ENTRY_BYTES` per state); a search stopped finds nothing.

    1. *Prioritized* (where every event belongs to one plant component, with the specs
       over its events alone): the components are put into the string one at a time, each
       one's moves inserted between the moves already there, found by a sweep over the
       string that keeps every state the newcomer can be in at each point (exact for that
       component, the others' string fixed); a component that cannot be put in goes to
       the front, and the string is built again, at most :data:`WITNESS_RESTARTS` times
       per component.
    2. *Greedy best-first* in the product: the state with the fewest transitions left to
       the plant components' marked states (each counted alone) first, the newest among
       equals, up to ``max_expansions`` expanded states.

    Examples
    --------
    A machine that must be started twice, and a spec that allows it:

    >>> m = Automaton.from_transitions([(0, "start", 1), (1, "done", 2), (2, "start", 3),
    ...                                 (3, "done", 4)], 0, [4], ["start"])
    >>> find_witness(SynthesisProblem([m]))
    ['start', 'done', 'start', 'done']
    """
    product = _Product(problem)
    init = tuple(int(a.init) for a in problem.components)
    if min(init) < 0 or product.excluded(init, range(product.n_plants)):
        return None
    attached = _attached(product)
    clock = _Clock(max_seconds)
    found = (_Prioritized(product, attached, clock).search() if attached is not None
             else None)
    if found is None and not clock.over():
        found = _greedy(product, problem, init, max_expansions, clock)
    return found


def _greedy(product: _Product, problem: SynthesisProblem, init: tuple,
            max_expansions: int | None, clock: _Clock) -> list[str] | None:
    distances = [distance_to_marked(a).tolist() for a in problem.plants]
    max_stored = min(WITNESS_STORED_STATES, memory_budget()
                     // (STORED_STATE_BYTES * len(init) + STORED_ENTRY_BYTES))

    def remaining(state: tuple) -> float:
        return sum(d[q] for d, q in zip(distances, state))

    came: dict[tuple, tuple] = {init: (None, None)}
    if product.finished(init):
        return []
    order = itertools.count()
    frontier = [(remaining(init), 0, init)]
    expansions = 0
    while frontier and (max_expansions is None or expansions < max_expansions):
        if len(came) > max_stored or (expansions % _CLOCK_EVERY == 0 and clock.over()):
            return None
        _, _, state = heapq.heappop(frontier)
        expansions += 1
        for event, nxt in product.continuations(state) or ():
            if nxt in came:
                continue
            came[nxt] = (state, event)
            if product.finished(nxt):
                return unwound(came, nxt)
            left = remaining(nxt)
            if left < math.inf:
                heapq.heappush(frontier, (left, -next(order), nxt))
    return None


@dataclass
class _Unit:
    """Plant components moved together (``members``), with the specs over their events
    alone, as one local automaton: its quiet states (no uncontrollable event enabled) and
    the states its macro moves pass. Per local state: the members' plant states (``plant``,
    one column per member) and whether a witness may end there (``final``); per quiet
    state its macro moves ``(events, states passed, end)``, a controllable event and the
    uncontrollable events it then forces."""

    members: tuple[int, ...]
    plant: np.ndarray
    final: list[bool]
    macros: list[list[tuple[list[str], list[int], int]]]


def _attached(product: _Product) -> list[list[int]] | None:
    """Per plant component, the specs over its events alone; None when an event belongs to
    two plant components or a spec has events of two (then units are not defined)."""
    n = product.n_plants
    if any(len([c for c in ks if c < n]) > 1 for ks in product.owners.values()):
        return None
    attached: list[list[int]] = [[] for _ in range(n)]
    for c in range(n, len(product.components)):
        plants = {k for e in product.components[c].events for k in product.owners[e] if k < n}
        if len(plants) > 1:
            return None
        if plants:
            attached[plants.pop()].append(c)
    return attached


class _UnitBuilder:
    """The local automaton of some plant components and their specs, built from their
    initial state by macro moves (at most ``limit`` local states)."""

    def __init__(self, product: _Product, members: tuple[int, ...], attached, limit: int):
        self.product = product
        self.members = members
        self.comps = list(members) + [c for k in members for c in attached[k]]
        self.position = {c: x for x, c in enumerate(self.comps)}
        self.inner = [(self.position[k], self.position[l], rows) for k in members
                      for l, rows in product.partners[k] if l in self.position and k < l]
        self.limit = limit
        self.index: dict[tuple, int] = {}
        self.states: list[tuple] = []

    def quiet(self, s: tuple) -> bool:
        moves, u = self.product.moves, self.product.uncontrollable
        return not any(e in u for x, k in enumerate(self.members) for e in moves[k][s[x]])

    def step(self, s: tuple, event: str) -> tuple | None:
        nxt = list(s)
        for c in self.product.owners[event]:
            d = self.product.moves[c][s[self.position[c]]].get(event)
            if d is None:
                return None
            nxt[self.position[c]] = d
        t = tuple(nxt)
        return None if any(t[b] in rows[t[a]] for a, b, rows in self.inner) else t

    def local(self, s: tuple) -> int:
        if s not in self.index:
            self.index[s] = len(self.states)
            self.states.append(s)
        return self.index[s]

    def macro(self, s: tuple, event: str) -> tuple[list[str], list[int], int] | None:
        """The macro move from quiet ``s`` that starts with controllable ``event``: the
        uncontrollable events then forced, until a quiet state; None where it is disabled,
        meets an excluded pair, or two uncontrollable events are enabled at once."""
        t = self.step(s, event)
        events, passed = [event], list[int]()
        while t is not None and not self.quiet(t):
            forced = [e for x, k in enumerate(self.members)
                      for e in self.product.moves[k][t[x]] if e in self.product.uncontrollable]
            if len(forced) != 1 or len(passed) > self.limit:
                return None
            passed.append(self.local(t))
            events.append(forced[0])
            t = self.step(t, forced[0])
        return None if t is None else (events, passed, self.local(t))

    def build(self) -> _Unit | None:
        start = tuple(int(self.product.components[c].init) for c in self.comps)
        if not self.quiet(start):
            return None
        self.local(start)
        macros: list[list] = []
        moves, u = self.product.moves, self.product.uncontrollable
        while len(macros) < len(self.states):
            s = self.states[len(macros)]
            out = []
            if self.quiet(s):
                for x, k in enumerate(self.members):
                    for e in moves[k][s[x]]:
                        m = None if e in u else self.macro(s, e)
                        if m is not None:
                            out.append(m)
            macros.append(out)
            if len(self.states) > self.limit:
                return None
        components = self.product.components
        final = [self.quiet(s) and all(components[c].marked[q] for c, q in zip(self.comps, s))
                 for s in self.states]
        plant = np.array([s[:len(self.members)] for s in self.states], dtype=np.int64)
        return _Unit(self.members, plant, final, macros)


_UNIT_STATES = 200_000
"""The most local states of a unit of plant components moved together."""


class _Prioritized:
    """The prioritized search of :func:`find_witness`."""

    def __init__(self, product: _Product, attached: list[list[int]], clock: _Clock):
        self.product = product
        self.clock = clock
        self.attached = attached
        self.units: dict[tuple[int, ...], _Unit | None] = {}
        self.at_home = True            # the groups not yet put in stand at home (or: absent)
        self.placed: list[tuple[int, ...]] = []
        self.tables = product.tables

    def unit(self, members: tuple[int, ...]) -> _Unit | None:
        if members not in self.units:
            self.units[members] = _UnitBuilder(self.product, members, self.attached,
                                               _UNIT_STATES).build()
        return self.units[members]

    def partner_tables(self, unit: _Unit, planned: set[int] | None) -> dict[int, np.ndarray]:
        """Per plant outside the unit that an exclusion joins to a member (of ``planned``
        alone if given): the boolean table over the unit's local states and that plant's
        states of the excluded pairs."""
        tables: dict[int, np.ndarray] = {}
        for x, k in enumerate(unit.members):
            for l, table in self.tables[k].items():
                if l not in unit.members and (planned is None or l in planned):
                    rows = table[unit.plant[:, x]]
                    tables[l] = tables[l] | rows if l in tables else rows
        return tables

    def search(self) -> list[str] | None:
        for at_home in (True, False):
            self.at_home = at_home
            found = self.prioritized()
            if found is not None or self.clock.over():
                return found
        return None

    def prioritized(self) -> list[str] | None:
        order: list[tuple[int, ...]] = [(k,) for k in range(self.product.n_plants)]
        restarts: dict[tuple, int] = defaultdict(int)
        while True:
            steps: list = []
            x, failed = 0, None
            self.placed = order[:0]
            while x < len(order):
                if self.clock.over():
                    return None
                inserted = self.insert(order[x], steps)
                if inserted is None:
                    inserted = self.merged(order, x, steps)
                if inserted is None:
                    failed = order[x]
                    break
                steps = inserted
                self.placed = order[:x + 1]
                x += 1
            if failed is None:
                return [e for _, events, _, _ in steps for e in events]
            if x == 0 or restarts[failed] >= WITNESS_RESTARTS:
                return None
            restarts[failed] += 1
            order.remove(failed)
            order.insert(0, failed)

    def merged(self, order: list, x: int, steps: list) -> list | None:
        """Put ``order[x]`` in together with one of the groups after it that an exclusion
        joins to it (they stand at home in ``steps``); the first that fits replaces both
        in ``order``."""
        group = order[x]
        near = {l for k in group for l in self.tables[k]}
        for other in order[x + 1:]:
            if self.clock.over():
                return None
            if near.isdisjoint(other):
                continue
            both = tuple(sorted(group + other))
            inserted = self.insert(both, steps)
            if inserted is not None:
                order[x] = both
                order.remove(other)
                return inserted
        return None

    def insert(self, members: tuple[int, ...], steps: list) -> list | None:
        """``steps`` with the unit's macro moves put in between, from its initial state to a
        final one, every state clear of the others' at that point; None where none exists.

        A sweep along the string: ``reach`` holds the local states the unit can be in at
        the current quiet point. At each point it is closed under the unit's macro moves
        clear of the others there (recomputed only after a partner moved); then the next
        step of the string keeps the states clear of those its mover passes."""
        unit = self.unit(members)
        if unit is None:
            return None
        partners = self.partner_tables(unit, None if self.at_home else
                                       {k for g in self.placed for k in g})
        where = self.plant_states(steps)
        size = len(unit.plant)
        clear = _clear(partners, where[0], size)
        if not clear[0]:
            return None
        reach = {0}
        parents: list[dict[int, tuple[int, int]]] = []
        for p in range(len(steps) + 1):
            if p and not partners.keys().isdisjoint(steps[p - 1][0]):
                clear = _clear(partners, where[p], size)
            parents.append(_close(unit, reach, clear))
            if p == len(steps):
                break
            reach = self.kept(reach, partners, steps[p])
            if not reach:
                return None
        ends = [i for i in reach if unit.final[i]]
        return _woven(members, steps, unit, parents, ends[0]) if ends else None

    def kept(self, reach: set[int], partners: dict[int, np.ndarray], step) -> set[int]:
        """The states of ``reach`` clear of every state the mover of ``step`` passes."""
        mover, _, passed, end = step
        unit = self.units[mover]
        assert unit is not None
        for x, l in enumerate(unit.members):
            if l in partners:
                met = unit.plant[passed + [end], x]
                table = partners[l]
                reach = {i for i in reach if not table[i, met].any()}
        return reach

    def plant_states(self, steps: list) -> np.ndarray:
        """Every plant's state at each quiet point of ``steps``: ``(points, plants)``."""
        here = np.array([int(a.init) for a in self.product.components[:self.product.n_plants]],
                        dtype=np.int64)
        points = [here.copy()]
        for mover, _, _, end in steps:
            unit = self.units[mover]
            assert unit is not None
            here[list(unit.members)] = unit.plant[end]
            points.append(here.copy())
        return np.array(points)


def _clear(partners: dict[int, np.ndarray], where: np.ndarray, size: int) -> list[bool]:
    """Which local states are clear of every partner's plant state in ``where``."""
    blocked = np.zeros(size, dtype=bool)
    for l, table in partners.items():
        blocked |= table[:, where[l]]
    return (~blocked).tolist()


def _close(unit: _Unit, reach: set[int], clear: list[bool]) -> dict[int, tuple[int, int]]:
    """Add to ``reach`` what its macro moves lead to through clear states; return the
    added states' (source, macro move index)."""
    added: dict[int, tuple[int, int]] = {}
    frontier = list(reach)
    while frontier:
        i = frontier.pop()
        for m, (_, passed, end) in enumerate(unit.macros[i]):
            if end not in reach and clear[end] and all(clear[j] for j in passed):
                reach.add(end)
                added[end] = (i, m)
                frontier.append(end)
    return added


def _woven(members: tuple[int, ...], steps: list, unit: _Unit, parents: list[dict],
           end: int) -> list:
    """``steps`` with the unit's moves that lead to local state ``end`` put in, traced back
    through the sweep's ``parents``."""
    mine: list[list] = [[] for _ in parents]
    state = end
    for p in range(len(parents) - 1, -1, -1):
        while state in parents[p]:
            source, m = parents[p][state]
            events, passed, _ = unit.macros[source][m]
            mine[p].append((members, events, passed, state))
            state = source
        mine[p].reverse()
    woven = []
    for p, moves in enumerate(mine):
        woven += moves
        if p < len(steps):
            woven.append(steps[p])
    return woven


def witness_failure(problem: SynthesisProblem, events: Sequence[str]) -> str | None:
    """Why ``events`` is not a witness of ``problem`` (the position and event at fault),
    or None when it is one (then every supervisor of ``problem`` accepts it)."""
    components = problem.components
    n_plants = len(problem.plants)
    uncontrollable = {e for e, c in zip(problem.events, problem.controllable.tolist()) if not c}
    tables = [a.table() for a in components]
    index = [{e: x for x, e in enumerate(a.events)} for a in components]
    state = [int(a.init) for a in components]
    if min(state) < 0:
        return "a component has no initial state"
    for position in range(len(events) + 1):
        where = f"after {position} events"
        bad = _excluded_pair(problem, state)
        if bad is not None:
            return f"{where}: plant components {bad[0]} and {bad[1]} are in an excluded pair"
        enabled = {e for e in uncontrollable
                   if all(e not in index[k] or tables[k][state[k], index[k][e]] >= 0
                          for k in range(n_plants))
                   and any(e in index[k] for k in range(n_plants))}
        following = events[position] if position < len(events) else None
        if enabled - {following}:
            return (f"{where}: the plant enables uncontrollable {sorted(enabled - {following})}"
                    " beside the next event")
        if following is None:
            break
        if following not in problem.events:
            return f"event {position} ({following!r}) is not in the plant alphabet"
        for k in range(len(components)):
            if following in index[k]:
                d = int(tables[k][state[k], index[k][following]])
                if d < 0:
                    return f"event {position} ({following!r}) is disabled by component {k}"
                state[k] = d
    unmarked = [k for k, a in enumerate(components) if not a.marked[state[k]]]
    if unmarked:
        return f"the string ends where components {unmarked} are not marked"
    return None


def _excluded_pair(problem: SynthesisProblem, state: list[int]) -> tuple[int, int] | None:
    for k, l, forbidden in problem.exclusions:
        if forbidden[state[k], state[l]]:
            return k, l
    return None
