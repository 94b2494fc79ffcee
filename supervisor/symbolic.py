"""Symbolic supervisor synthesis on binary decision diagrams (CUDD through ``dd.cudd``).

The same problem as :func:`~supervisor.synthesis.supcon` — plant components, spec components,
state-pair exclusions — solved on sets of states instead of lists of them:

- every component's states are binary-encoded; its bits are contiguous in the variable order,
  current and next copy of each bit interleaved, components in the order given (``order``);
- one transition relation per group of events that touch the same components (the
  conjunction over the components that share the event, the others unchanged);
- the fixpoints of supervisory control: the reachable set; the bad states (an uncontrollable
  event enabled by the plant components and disabled by a spec component, or leading into an
  excluded pair); the largest set closed under uncontrollable successors from which a marked
  state is reachable inside the set; restricted to what is reachable from the initial state.

Counts are exact Python integers (the satisfying assignments are counted over the BDD by
this module, not by CUDD's floating-point count).
"""

from __future__ import annotations

import heapq
import math
import time
import warnings
from collections import defaultdict
from collections.abc import Callable, Sequence
from contextlib import contextmanager
from functools import cached_property
from typing import Any, NamedTuple

import numpy as np

from supervisor.automaton import Automaton
from supervisor.bdd_table import NodeTable, count_assignments
from supervisor.budget import format_size, memory_budget
from supervisor.composition import union_alphabet
from supervisor.cudd_clock import cudd_clock
from supervisor.errors import StateLimitError
from supervisor.ordering import shared_event_order, state_codes
from supervisor.problem import Exclusion, SynthesisProblem
from supervisor.reachability import distance_to_marked, unwound

__all__ = ["NodeLimitError", "SymbolicSupervisor", "TimeLimitError", "count_assignments",
           "cudd_available", "shared_event_order",
           "require_cudd", "symbolic_reachable", "symbolic_supcon"]

_INSTALL = ("symbolic synthesis needs the CUDD bindings of the dd package: "
            "pip install dd (the wheels include dd.cudd)")


class NodeLimitError(StateLimitError):
    """The BDDs grew past ``max_nodes`` or the memory budget (the message says where).

    A :class:`~supervisor.errors.StateLimitError` whose ``unit`` is ``"BDD nodes"``.
    """

    def __init__(self, reached: int, max_nodes: int, where: str, reason: str = ""):
        super().__init__("symbolic supcon", reached, max_nodes, reason=reason,
                         unit="BDD nodes")
        self.where = where
        self.args = (f"symbolic supcon: the BDDs reached {reached:,} nodes "
                     f"({self.limit_text('max_nodes')}) while {where}",)


class TimeLimitError(StateLimitError):
    """The symbolic synthesis ran past ``max_seconds`` (the message says where).

    A :class:`~supervisor.errors.StateLimitError` whose ``reached`` and ``max_states`` are
    the BDD nodes held when it stopped. ``in_operation``: CUDD's own time limit stopped a
    BDD operation (:mod:`supervisor.cudd_clock`); otherwise the limit was found between
    two operations."""

    def __init__(self, seconds: float, max_seconds: float, nodes: int, where: str,
                 in_operation: bool = False):
        super().__init__("symbolic supcon", nodes, nodes, unit="BDD nodes")
        self.seconds = seconds
        self.max_seconds = max_seconds
        self.where = where
        self.in_operation = in_operation
        inside = " inside a BDD operation" if in_operation else ""
        self.args = (f"symbolic supcon: stopped{inside} after {seconds:.1f} s "
                     f"(max_seconds={max_seconds:g}) at {nodes:,} BDD nodes while {where}",)


def cudd_available() -> bool:
    """Whether ``dd.cudd`` (the CUDD extension of ``dd``) can be imported."""
    try:
        import dd.cudd  # noqa: F401
    except ImportError:
        return False
    return True


def require_cudd():
    """The ``dd.cudd`` module; ImportError with the install command when it is missing."""
    try:
        import dd.cudd
    except ImportError:
        raise ImportError(_INSTALL) from None
    return dd.cudd


def _bits(n_states: int) -> int:
    return max(1, (n_states - 1).bit_length())


def _from_minterms(bdd, minterms: np.ndarray, names: Sequence[str]):
    """The BDD of a set of minterms over ``names`` (in level order; ``names[0]`` is the most
    significant bit of a minterm), built bottom-up one level at a time."""
    minterms = np.unique(np.asarray(minterms, dtype=np.int64))
    if minterms.size == 0:
        return bdd.false
    nodes = [bdd.false, bdd.true]
    keys, ids = minterms, np.ones(minterms.size, dtype=np.int64)  # node 1: true
    for name in reversed(names):
        parent, bit = keys >> 1, keys & 1
        unique_parent, first = np.unique(parent, return_index=True)
        slot = np.searchsorted(unique_parent, parent)
        low = np.zeros(unique_parent.size, dtype=np.int64)
        high = np.zeros(unique_parent.size, dtype=np.int64)
        low[slot[bit == 0]] = ids[bit == 0]
        high[slot[bit == 1]] = ids[bit == 1]
        pairs, inverse = np.unique(np.stack([low, high], axis=1), axis=0, return_inverse=True)
        var = bdd.var(name)
        made = []
        for lo, hi in pairs.tolist():  # ite, not find_or_add: CUDD wants regular then-edges
            made.append(nodes[lo] if lo == hi else bdd.ite(var, nodes[hi], nodes[lo]))
        nodes = [bdd.false, bdd.true] + made
        keys, ids = unique_parent, inverse.reshape(-1) + 2
    return nodes[int(ids[0])]


class _Encoding:
    """Variables of the components in a BDD manager: current ``x`` and next ``y`` bits."""

    def __init__(self, bdd, components: list[Automaton], order: list[int],
                 codes: list[np.ndarray] | None = None):
        self.bdd = bdd
        self.bits = [_bits(a.n_states) for a in components]
        # each state's binary code (:func:`~supervisor.ordering.state_codes`), and back
        self.code = codes if codes is not None else [np.arange(a.n_states)
                                                     for a in components]
        self.state_of = [np.argsort(c) for c in self.code]
        self.x = [[f"x{k}_{b}" for b in range(self.bits[k])] for k in range(len(components))]
        self.y = [[f"y{k}_{b}" for b in range(self.bits[k])] for k in range(len(components))]
        self.z = [[f"z{k}_{b}" for b in range(self.bits[k])] for k in range(len(components))]
        names = []
        for k in order:
            for xb, yb, zb in zip(self.x[k], self.y[k], self.z[k]):
                names += [xb, yb, zb]   # z: the middle state when relations are composed
        bdd.declare(*names)
        self.level_of = {name: bdd.level_of_var(name) for name in names}

    def renaming(self, components, source: str, target: str) -> dict:
        """Variable renaming of the given components' bits, from one copy to another
        (``"x"``, ``"y"`` or ``"z"``)."""
        first, second = getattr(self, source), getattr(self, target)
        return {a: b for k in components for a, b in zip(first[k], second[k])}

    def states(self, k: int, mask: np.ndarray):
        """The BDD of the states of component ``k`` where ``mask`` is true."""
        return _from_minterms(self.bdd, self.code[k][np.flatnonzero(mask)], self.x[k])

    def assignment(self, state) -> dict:
        """The current bits of a tuple of component states (``{k: s}`` or a sequence)."""
        pairs = state.items() if isinstance(state, dict) else enumerate(state)
        codes = ((k, int(self.code[k][s])) for k, s in pairs)
        return {name: bool((c >> (self.bits[k] - 1 - b)) & 1)
                for k, c in codes for b, name in enumerate(self.x[k])}

    def decode(self, assignment: dict) -> tuple[int, ...]:
        """The tuple of component states of an assignment to the current bits."""
        return tuple(int(self.state_of[k][sum(int(assignment[name]) << (self.bits[k] - 1 - b)
                                              for b, name in enumerate(self.x[k]))])
                     for k in range(len(self.x)))

    def state(self, k: int, s: int):
        """The BDD of component ``k`` in state ``s``."""
        return self.bdd.cube(self.assignment({k: s}))

    def relation(self, k: int, src: np.ndarray, dst: np.ndarray):
        """The BDD over (x_k, y_k) of the pairs ``src → dst``, bits interleaved."""
        b = self.bits[k]
        src, dst = self.code[k][src], self.code[k][dst]
        index = np.zeros(src.size, dtype=np.int64)
        for i in range(b):
            index |= ((src.astype(np.int64) >> (b - 1 - i)) & 1) << (2 * b - 1 - 2 * i)
            index |= ((dst.astype(np.int64) >> (b - 1 - i)) & 1) << (2 * b - 2 - 2 * i)
        names = [n for pair in zip(self.x[k], self.y[k]) for n in pair]
        return _from_minterms(self.bdd, index, names)

    def pair_states(self, k: int, l: int, forbidden: np.ndarray):
        """The BDD over (x_k, x_l) of the state pairs where ``forbidden`` is true."""
        first, second = (k, l) if self.level_of[self.x[k][0]] < self.level_of[self.x[l][0]] \
            else (l, k)
        s, t = np.nonzero(forbidden)
        s, t = self.code[k][s], self.code[l][t]
        if first != k:
            s, t = t, s
        index = (s.astype(np.int64) << self.bits[second]) | t.astype(np.int64)
        return _from_minterms(self.bdd, index, self.x[first] + self.x[second])


class _Group:
    """Events that touch the same components: their relation, for images and preimages."""

    def __init__(self, components, relation, uncontrollable_relation, events):
        self.components = components
        self.relation = relation
        self.uncontrollable = uncontrollable_relation
        self.events = events


class _Visit(NamedTuple):
    """One visit of a group in the search that grew the reachable set, kept for the
    retraced string: the group (its index), the relation it stepped through, the set
    after the visit and whether that relation is closed (one step per visit)."""

    group: int
    relation: Any
    reached: Any
    closed: bool


class _Problem:
    """What a symbolic synthesis worked on: encoding, components, relations."""

    def __init__(self, enc, components, events, controllable):
        self.enc = enc
        self.bdd = enc.bdd
        self.components = components
        self.events = events
        self.controllable = controllable
        self.alphabets = [{e: i for i, e in enumerate(a.events)} for a in components]
        self.owners: dict[str, list[int]] = {}
        self.per_event: dict[str, object] = {}
        self.groups: list[_Group] = []
        self.closed: list = []          # the groups' relations, closed transitively
        self.init = enc.bdd.true
        self.marked = enc.bdd.true
        self.current = [n for k in range(len(components)) for n in enc.x[k]]


_SEARCH_EXPANSIONS = 5_000
"""States the A* search of :meth:`SymbolicSupervisor.shortest_accepted_string` expands
before it hands over to the breadth-first layers of BDDs (about a millisecond each on a
7-positioner route plane: a walk straight to the targets takes a few hundred; a plane
where a route must be backed out of needed more than 30,000)."""


class SymbolicSupervisor:
    """A supervisor as a BDD over the components' states (see :func:`symbolic_supcon`).

    Attributes
    ----------
    n_states, n_transitions : int
        Exact sizes (Python integers; the transitions are counted on first use).
    n_nodes : int
        Nodes of the supervisor's BDD.
    components : list of Automaton
        The plant components, then the spec components: a state is a tuple with one state
        index per component (``state in supervisor`` tests membership).
    events : tuple of str
    seconds : float
        Wall time of the synthesis.
    unreached : tuple of int
        For an empty supervisor: the plant components none of whose marked states any
        reachable state holds (those that can never finish, whatever the others do); empty
        when each can finish on its own but not all together, or when the supervisor is not
        empty.
    """

    def __init__(self, problem: _Problem, set_, seconds: float, history=None,
                 unreached: tuple[int, ...] = ()):
        self._problem = problem
        self._set = set_
        self._history = history
        self.unreached = unreached
        self.components = problem.components
        self.events = problem.events
        self.seconds = seconds
        bdd = problem.bdd
        self.n_states = count_assignments(bdd, set_, problem.current)
        self.n_nodes = 0 if set_ == bdd.false else set_.dag_size

    def __repr__(self) -> str:
        return (f"SymbolicSupervisor(n_states={self.n_states}, "
                f"n_transitions={self.n_transitions}, n_nodes={self.n_nodes})")

    @cached_property
    def n_transitions(self) -> int:
        """The exact number of transitions, counted on first use (at 37 positioners, 16 %
        of a synthesis went to counting them); running out of memory there is a
        :class:`NodeLimitError`, as in the synthesis."""
        bdd = self._problem.bdd
        with _out_of_memory_as_node_limit(memory_budget(), lambda: _live_nodes(bdd),
                                          lambda: "counting the transitions"):
            return self._count_transitions()

    def _count_transitions(self) -> int:
        """Transitions inside the set, group by group. Where the group's events belong to one
        component and no two of its transitions join the same pair of states, a transition
        is a pair (state, next state) of the group's relation: one count per group (over
        the current bits and the component's next bits), not one per event."""
        if self.n_states == 0:
            return 0
        p = self._problem
        bdd, enc = p.bdd, p.enc
        total = 0
        for g in p.groups:
            ks = g.components
            after = bdd.let(enc.renaming(ks, "x", "y"), self._set)
            names = p.current + [n for k in ks for n in enc.y[k]]
            if len(ks) == 1 and _distinct_moves(p.components[ks[0]],
                                                [p.alphabets[ks[0]][e] for e in g.events]):
                total += count_assignments(bdd, self._set & g.relation & after, names)
                continue
            for name in g.events:
                total += count_assignments(bdd, self._set & p.per_event[name] & after, names)
        return total

    def __contains__(self, state) -> bool:
        """Whether the component-state tuple ``state`` is a state of the supervisor."""
        state = tuple(int(s) for s in state)
        if len(state) != len(self.components):
            raise ValueError(f"a state has {len(self.components)} components, got {len(state)}")
        if any(not 0 <= s < a.n_states for s, a in zip(state, self.components)):
            return False
        return bool(self._members([state])[0])

    def states(self, max_states: int | None = None) -> list[tuple[int, ...]]:
        """Every state as a tuple of component states, sorted; :class:`StateLimitError`
        past ``max_states``."""
        if max_states is not None and self.n_states > max_states:
            raise StateLimitError("to_explicit", self.n_states, max_states)
        p = self._problem
        return sorted(self._problem.enc.decode(a) for a in p.bdd.pick_iter(self._set,
                                                                care_vars=p.current))

    def _successor(self, state: tuple, event: str):
        nxt = list(state)
        p = self._problem
        for k in p.owners[event]:
            a = self.components[k]
            row = slice(a.offsets[state[k]], a.offsets[state[k] + 1])
            hit = np.flatnonzero(a.event[row] == p.alphabets[k][event])
            if hit.size == 0:
                return None
            nxt[k] = int(a.dst[row][hit[0]])
        return tuple(nxt)

    def _run(self, events: Sequence[str]) -> tuple | None:
        """The state an event string leads to inside the supervisor, or None."""
        if self.n_states == 0:
            return None
        owners = self._problem.owners
        state: tuple | None = tuple(int(a.init) for a in self.components)
        for name in events:
            if state is None or not self._member(state) or name not in owners:
                return None
            state = self._successor(state, name)
        return state if state is not None and self._member(state) else None

    def generates(self, events: Sequence[str]) -> bool:
        """Whether the event string is in the supervisor's generated (closed) language."""
        return self._run(events) is not None

    def accepts(self, events: Sequence[str]) -> bool:
        """Whether the event string is in the supervisor's marked language.

        >>> m = Automaton.from_transitions([(0, "a", 1), (1, "b", 0)], 0, [0], ["a"])
        >>> sup = symbolic_supcon(m, [])
        >>> sup.accepts(["a", "b"]), sup.accepts(["a"]), sup.generates(["a"])
        (True, False, True)
        """
        state = self._run(events)
        return state is not None and all(bool(a.marked[x])
                                         for a, x in zip(self.components, state))

    def to_explicit(self, max_states: int | None = 1_000_000) -> Automaton:
        """The supervisor as an explicit :class:`Automaton` (states numbered in sorted tuple
        order); :class:`StateLimitError` past ``max_states``."""
        p = self._problem
        controllable = [e for e, c in zip(p.events, p.controllable) if c]
        if self.n_states == 0:
            return Automaton.empty(p.events, p.controllable)
        states = self.states(max_states)
        index = {s: i for i, s in enumerate(states)}
        transitions = []
        for s in states:
            for event in p.events:
                t = self._successor(s, event)
                if t is not None and t in index:
                    transitions.append((index[s], event, index[t]))
        init = tuple(a.init for a in self.components)
        marked = [index[s] for s in states
                  if all(a.marked[x] for a, x in zip(self.components, s))]
        return Automaton.from_transitions(transitions, index[init], marked,
                                          controllable=controllable, events=p.events,
                                          states=range(len(states)), name="supervisor")

    def shortest_accepted_string(self, max_expansions: int | None = _SEARCH_EXPANSIONS
                                 ) -> list[str]:
        """A shortest event string from the initial state to a marked state.

        First an A* search over the supervisor's states one by one (membership in the BDD),
        guided by each component's own distance to its marked states: their sum, divided
        by the most components an event moves, is a consistent lower bound, so the first
        marked state taken from the queue ends a shortest string (ties go deeper first,
        which walks straight to the targets where nothing is in the way). Past
        ``max_expansions`` states, breadth-first layers of BDDs forward, then one state
        traced back per layer (also shortest; it costs a search over whole sets per event
        of the string)."""
        if self.n_states == 0:
            raise ValueError("an empty supervisor accepts nothing")
        found = self._searched_string(max_expansions)
        return found if found is not None else self._layered_string()

    def _searched_string(self, max_expansions: int | None) -> list[str] | None:
        p = self._problem
        distance = [distance_to_marked(a) for a in self.components]
        share = max((len(ks) for ks in p.owners.values()), default=1)
        member: dict[tuple, bool] = {}

        def inside(states: list[tuple]) -> None:     # (tested in one batch)
            new = list({s: None for s in states if s not in member})
            if new:
                member.update(zip(new, self._members(new).tolist()))

        def bound(state: tuple) -> float:
            return math.ceil(sum(d[x] for d, x in zip(distance, state)) / share)

        start = tuple(int(a.init) for a in self.components)

        def lag(state: tuple, nxt: tuple) -> float:
            """How far the components that moved have come: among equal strings, the one
            that moves the laggard goes first (the components take turns, which lets a
            timed plan run them at once)."""
            return max(distance[k][start[k]] - distance[k][nxt[k]]
                       for k in range(len(state)) if state[k] != nxt[k])

        came: dict[tuple, tuple] = {start: (None, None)}
        best = {start: 0}
        queue = [(bound(start), 0, 0.0, 0, start)]
        expansions = 0
        while queue:
            _, depth, _, _, state = heapq.heappop(queue)
            depth = -depth
            if depth > best[state]:
                continue
            if bound(state) == 0 and all(a.marked[x] for a, x in zip(self.components, state)):
                return unwound(came, state)
            expansions += 1
            if max_expansions is not None and expansions > max_expansions:
                return None
            steps = [(event, nxt) for event, nxt in self._steps(state)
                     if depth + 1 < best.get(nxt, math.inf)]
            inside([nxt for _, nxt in steps])
            for event, nxt in steps:
                if depth + 1 < best.get(nxt, math.inf) and member[nxt]:
                    h = bound(nxt)
                    if h == math.inf:
                        continue
                    best[nxt], came[nxt] = depth + 1, (state, event)
                    heapq.heappush(queue, (depth + 1 + h, -(depth + 1),
                                           lag(state, nxt), len(came), nxt))
        raise ValueError("no marked state is reachable")

    @cached_property
    def _moves(self) -> list[list[list[tuple[str, int]]]]:
        """Per component and state, its outgoing (event name, next state) pairs."""
        return [_moves_by_state(a) for a in self.components]

    def _steps(self, state: tuple):
        """The events enabled in ``state`` by every component that has them, with the next
        state."""
        p = self._problem
        shared = set()
        for k, x in enumerate(state):
            for event, destination in self._moves[k][x]:
                owners = p.owners[event]
                if len(owners) == 1:
                    yield event, state[:k] + (destination,) + state[k + 1:]
                elif event not in shared:
                    shared.add(event)
                    nxt = self._successor(state, event)
                    if nxt is not None:
                        yield event, nxt

    def accepted_string(self, max_expansions: int | None = _SEARCH_EXPANSIONS) -> list[str]:
        """An event string from the initial state to a marked state: the shortest where the
        A* search of :meth:`shortest_accepted_string` finds it within ``max_expansions``,
        else one found fast, by whole moves of one event group at a time.

        Backward from the marked states, each group's transitively closed relation adds
        the states that reach what is covered by that group's moves alone, until the initial
        state is covered; forward from it, each such macro step is then unrolled by a
        breadth-first search over the group's own moves, the other components still, every
        state in the supervisor. Where no such unrolling exists (a supervisor that is not
        the whole reachable part: the closed moves may pass outside it), the shortest
        string by breadth-first layers of BDDs."""
        if self.n_states == 0:
            raise ValueError("an empty supervisor accepts nothing")
        found = self._searched_string(max_expansions)
        if found is None and self._history is not None:
            found = self._retraced_string()
        return found if found is not None else self._macro_string()

    def _retraced_string(self) -> list[str] | None:
        """Where the supervisor is the reachable set: back from a marked state through the
        search that found it. Each step of the search added the states one move (or one
        closed move) of a group leads to from the set before; a state first added at step
        ``t`` has a source in the set before step ``t``, found by one preimage of that state
        alone, and the closed moves are unrolled by :meth:`_walk` (their intermediate
        states are reachable: in the supervisor). None if an unrolling fails."""
        p = self._problem
        bdd, enc = p.bdd, p.enc
        sets = [p.init] + [visit.reached for visit in self._history]
        state = self._pick(p.marked & self._set)
        t = self._first_holding(sets, state)
        steps = []
        while t > 0:
            visit = self._history[t - 1]
            group = p.groups[visit.group]
            cube = bdd.cube(enc.assignment(state))
            sources = self._visit_sources(group, visit.relation, visit.closed, cube,
                                          sets[t - 1], sets[t])
            if sources is None:
                return None
            state = self._pick(sources)
            steps.append((state, group, cube))
            t = self._first_holding(sets[:t], state)
        events: list[str] = []
        for source, group, cube in reversed(steps):
            walked = self._walk(source, group, cube)
            if walked is None:
                return None
            events += walked[1]
        return events

    def _visit_sources(self, group: _Group, relation, closed: bool, target, before, after):
        """The states of ``before`` from which the group's moves of one visit lead to the
        states ``target`` (of ``after``, the set the visit left): one preimage through a
        closed relation, else preimages back through ``after`` until one meets ``before``
        (at most as many as the group has local states). None if none does."""
        p = self._problem
        bdd, enc = p.bdd, p.enc
        back = target
        while True:
            earlier = _preimage(bdd, enc, group.components, relation, back)
            sources = earlier & before
            if sources != bdd.false:
                return sources
            wider = back | (earlier & after)
            if closed or wider == back:
                return None
            back = wider

    def _pick(self, u) -> tuple:
        """One state of the (non-empty) BDD ``u``."""
        p = self._problem
        return p.enc.decode(next(p.bdd.pick_iter(u, care_vars=p.current)))

    def _first_holding(self, sets: list, state: tuple) -> int:
        """The first of the growing ``sets`` that holds ``state`` (the last one must)."""
        low, high = 0, len(sets) - 1
        while low < high:
            middle = (low + high) // 2
            if self._member(state, sets[middle]):
                high = middle
            else:
                low = middle + 1
        return low

    def _macro_string(self) -> list[str]:
        p = self._problem
        bdd, enc = p.bdd, p.enc
        covered = [p.marked & self._set]
        owner = []
        visits = list(zip(p.groups, p.closed))
        while (p.init & covered[-1]) == bdd.false:
            before = covered[-1]
            for g, closed in visits:
                new = _preimage(bdd, enc, g.components, closed, covered[-1]) & self._set
                if (new & ~covered[-1]) != bdd.false:
                    covered.append(covered[-1] | new)
                    owner.append(g)
                    if (p.init & new) != bdd.false:
                        break
            if covered[-1] == before:
                raise ValueError("no marked state is reachable")
            visits.reverse()          # (as in the synthesis: there and back)
        state = tuple(int(a.init) for a in self.components)
        events: list[str] = []
        for t in range(len(owner) - 1, -1, -1):
            if not self._member(state, covered[t]):
                walked = self._walk(state, owner[t], covered[t])
                if walked is None:
                    return self._layered_string()
                state, steps = walked
                events += steps
        return events

    def _walk(self, state: tuple, group: _Group, goal):
        """The fewest moves of ``group`` from ``state`` into ``goal`` (a BDD), through states
        of the supervisor: ``(end state, events)``, or None."""
        names = set(group.events)
        came: dict[tuple, tuple] = {state: (None, None)}
        layer = [state]
        while layer:
            following = []
            for here in layer:
                for event, nxt in self._steps(here):
                    if event not in names or nxt in came or not self._member(nxt):
                        continue
                    came[nxt] = (here, event)
                    if self._member(nxt, goal):
                        return nxt, unwound(came, nxt)
                    following.append(nxt)
            layer = following
        return None

    def _member(self, state: tuple, within=None) -> bool:
        """Whether ``state`` is in the supervisor (or in the BDD ``within``)."""
        if within is None:
            return bool(self._members([state])[0])
        bdd = self._problem.bdd
        return bdd.let(self._problem.enc.assignment(state), within) == bdd.true

    @cached_property
    def _membership(self) -> tuple[NodeTable, np.ndarray, np.ndarray]:
        """The supervisor's nodes as arrays, and per variable of its support the component
        whose bit it is and that bit's shift in the component's state code."""
        enc = self._problem.enc
        table = NodeTable(self._problem.bdd, self._set)
        bit_of = {name: (k, enc.bits[k] - 1 - b)
                  for k, names in enumerate(enc.x) for b, name in enumerate(names)}
        component = np.array([bit_of[v][0] for v in table.support], dtype=np.int64)
        shift = np.array([bit_of[v][1] for v in table.support], dtype=np.int64)
        return table, component, shift

    def _members(self, states: Sequence[tuple]) -> np.ndarray:
        """Whether each of the component-state tuples ``states`` (in range) is in the
        supervisor: their bits through :meth:`NodeTable.holds`, all at once."""
        table, component, shift = self._membership
        enc = self._problem.enc
        tuples = np.asarray(states, dtype=np.int64).reshape(len(states), len(self.components))
        codes = np.column_stack([enc.code[k][tuples[:, k]] for k in range(tuples.shape[1])])
        return table.holds((codes[:, component] >> shift) & 1)

    def _layered_string(self) -> list[str]:
        p = self._problem
        bdd, enc = p.bdd, p.enc
        layers = [p.init]
        seen = p.init
        while (layers[-1] & p.marked) == bdd.false:
            frontier = bdd.false
            for g in p.groups:
                frontier |= _image(bdd, enc, g.components, g.relation, layers[-1])
            frontier &= self._set & ~seen
            if frontier == bdd.false:
                raise ValueError("no marked state is reachable")
            layers.append(frontier)
            seen |= frontier
        goal = self._pick(layers[-1] & p.marked)
        events: list[str] = []
        for layer in reversed(layers[:-1]):
            cube = bdd.cube(self._problem.enc.assignment(goal))
            for event in p.events:
                sources = _preimage(bdd, enc, p.owners[event], p.per_event[event], cube) & layer
                if sources != bdd.false:
                    goal = self._pick(sources)
                    events.append(event)
                    break
        events.reverse()
        return events


def _moves_by_state(a: Automaton) -> list[list[tuple[str, int]]]:
    """Per state, its outgoing (event name, next state) pairs."""
    names = a.events
    return [[(names[e], int(d)) for e, d in zip(a.event[a.offsets[x]:a.offsets[x + 1]].tolist(),
                                                a.dst[a.offsets[x]:a.offsets[x + 1]].tolist())]
            for x in range(a.n_states)]


def _distinct_moves(a: Automaton, events: list[int]) -> bool:
    """Whether no two transitions of ``a`` on ``events`` join the same pair of states."""
    chosen = np.isin(a.event, events)
    pairs = a.src[chosen].astype(np.int64) * a.n_states + a.dst[chosen]
    return np.unique(pairs).size == pairs.size


def _image(bdd, enc, components, relation, u):
    from dd.cudd import and_exists
    qvars = [n for k in components for n in enc.x[k]]
    return bdd.let(enc.renaming(components, "y", "x"), and_exists(u, relation, qvars))


def _preimage(bdd, enc, components, relation, u):
    from dd.cudd import and_exists
    qvars = [n for k in components for n in enc.y[k]]
    return and_exists(relation, bdd.let(enc.renaming(components, "x", "y"), u), qvars)


def symbolic_supcon(plant: Automaton | Sequence[Automaton] | SynthesisProblem,
                    spec: Automaton | Sequence[Automaton] = (),
                    order: Sequence[int] | None = None, reorder: bool = False,
                    exclusions: Sequence[Exclusion] = (),
                    max_nodes: int | None = None,
                    reversible: bool = False,
                    max_seconds: float | None = None) -> SymbolicSupervisor:
    """The supremal controllable nonblocking supervisor, computed on BDDs.

    The same inputs and the same result as :func:`~supervisor.synthesis.supcon` (whose
    states are the reachable, controllable, coreachable ones), without listing the states:
    sizes of 10^40 and more are routine when the components interact locally.

    Parameters
    ----------
    plant, spec : Automaton or list of Automaton
        ``spec`` may be an empty list. Or ``plant`` a
        :class:`~supervisor.problem.SynthesisProblem` (checked as ``supcon`` checks it).
    order : sequence of int, optional
        The order of the components (plant components first, numbered ``0..``, then the spec
        components) in the variable order; each component's bits are contiguous. Default:
        :func:`shared_event_order`, components that share events close together. For
        components that interact along a graph (positioners on a focal plane), a
        breadth-first order of that graph keeps the BDDs small; the order matters more than
        anything else (see docs/symbolic.md).
    reorder : bool
        Let CUDD reorder variables dynamically (sifting) while it works.
    exclusions : sequence of (k, l, forbidden)
        State-pair specifications over plant components, as in ``supcon``.
    max_nodes : int, optional
        Stop with :class:`NodeLimitError` once the BDD manager holds more nodes. Whatever it
        is, CUDD's memory is capped at the memory budget (:mod:`supervisor.budget`), and
        meeting the cap stops the run with the same error.
    reversible : bool
        The caller's promise, for a problem without spec components, that (a) every state
        reachable without entering an excluded pair can return to the initial state the
        same way, and (b) no uncontrollable move from such a state enters an excluded pair.
        Then nothing reachable is bad (b) or blocking when a marked state is reachable (a:
        back to the initial state, then on to that marked state), so the supervisor is the
        reachable set, or empty when it holds no marked state: found without the
        controllable and nonblocking fixpoint (its backward searches cost as much as the
        forward one, or more). A false promise gives a wrong supervisor.
    max_seconds : float, optional
        Stop with :class:`TimeLimitError` once the synthesis has run this long: checked
        between BDD operations, and inside one by CUDD's own time limit
        (:mod:`supervisor.cudd_clock`; where that cannot be set, one long operation may
        overrun the limit).

    Returns
    -------
    SymbolicSupervisor

    Raises
    ------
    ImportError
        When ``dd.cudd`` is missing (the message says how to install it).

    Examples
    --------
    >>> m1 = Automaton.from_transitions([(0, 1, 1), (1, 2, 0)], 0, [0], controllable=[1])
    >>> m2 = Automaton.from_transitions([(0, 3, 1), (1, 4, 0)], 0, [0], controllable=[3])
    >>> buffer = Automaton.from_transitions([(0, 2, 1), (1, 3, 0)], 0, [0], controllable=[3])
    >>> sup = symbolic_supcon([m1, m2], buffer)
    >>> sup.n_states, sup.n_transitions
    (6, 8)
    """
    problem = SynthesisProblem.of(plant, spec, exclusions)
    if reversible and problem.specs:
        raise ValueError("reversible=True is a promise about the plant and its exclusions: "
                         "it takes no spec components")
    return _within_budget(problem, order, reorder, max_nodes,
                          "reversible" if reversible else "supcon", max_seconds)


def symbolic_reachable(plant: Automaton | Sequence[Automaton],
                       order: Sequence[int] | None = None,
                       exclusions: Sequence[Exclusion] = (),
                       max_nodes: int | None = None) -> SymbolicSupervisor:
    """The reachable part of a product whose excluded state pairs are removed, on BDDs.

    The states of the synchronous product of ``plant`` reachable from the initial state
    without entering a pair of ``exclusions`` (the accessible part of the product restricted
    to the allowed pairs), and the transitions among them. It is the first step of
    :func:`symbolic_supcon`, returned as a :class:`SymbolicSupervisor` with the same
    counts, membership test and shortest accepted string. Where the caller knows that no
    reachable state is bad or blocking, it is the supervisor itself, found in half the
    time or less: a plant whose every move can be undone, whose uncontrollable moves never
    enter an excluded pair, with a marked state among these states
    (:mod:`models.coordination` proves and checks this for positioners).

    Parameters are those of :func:`symbolic_supcon`, without specs.

    Examples
    --------
    >>> m = Automaton.from_transitions([(0, "a", 1), (1, "b", 0)], 0, [0], controllable=["a"])
    >>> n = Automaton.from_transitions([(0, "c", 1), (1, "d", 0)], 0, [0], controllable=["c"])
    >>> both_busy = np.array([[False, False], [False, True]])
    >>> reach = symbolic_reachable([m, n], exclusions=[(0, 1, both_busy)])
    >>> reach.n_states, reach.n_transitions
    (3, 4)
    """
    return _within_budget(SynthesisProblem.of(plant, [], exclusions), order, False, max_nodes,
                          "reachable")


def _within_budget(problem: SynthesisProblem, order, reorder, max_nodes, goal,
                   max_seconds=None):
    """:func:`_synthesize` under the memory budget: running out of it (CUDD's cap, or
    Python's memory) is a :class:`NodeLimitError` that says where, never a MemoryError.
    ``goal``: ``"supcon"``, ``"reachable"`` or ``"reversible"`` (the reachable set is the
    supervisor when it holds a marked state)."""
    memory = memory_budget()
    progress: dict = {"where": "encoding the components", "nodes": 0}
    try:
        with (_out_of_memory_as_node_limit(memory, lambda: _nodes(progress),
                                           lambda: progress["where"]),
              _stopped_by_clock_as_time_limit(progress, max_seconds)):
            return _synthesize(problem, order, reorder, max_nodes, memory, progress, goal,
                               max_seconds)
    except StateLimitError as error:
        progress.clear()
        raise error.detached() from None   # (its frames hold the BDDs)
    finally:
        if progress.get("clock") is not None:
            progress["clock"].clear()       # the supervisor's own operations run unlimited


@contextmanager
def _stopped_by_clock_as_time_limit(progress: dict, max_seconds: float | None):
    """An operation that CUDD stopped at its time limit (``progress["clock"]``, set from
    ``max_seconds``; dd reports the NULL result as it reports running out of memory) as a
    :class:`TimeLimitError` saying where."""
    try:
        yield
    except (ValueError, RuntimeError) as error:
        clock = progress.get("clock")
        if clock is None or max_seconds is None or not _null_result(error) \
                or not clock.expired():
            raise
        seconds = time.perf_counter() - progress["started"]
        raise TimeLimitError(seconds, max_seconds, _nodes(progress), progress["where"],
                             in_operation=True) from None


@contextmanager
def _out_of_memory_as_node_limit(memory: int, nodes: Callable[[], int],
                                 where: Callable[[], str]):
    """Running out of ``memory`` inside (CUDD's cap, which dd reports as a NULL result —
    a ``ValueError`` from some operations, a ``RuntimeError`` from others, such as the
    renaming's "compose failed" — or Python's MemoryError) as a :class:`NodeLimitError`
    saying where, with ``nodes()`` the nodes then."""
    try:
        yield
    except (MemoryError, ValueError, RuntimeError) as error:
        if not isinstance(error, MemoryError) and not _null_result(error):
            raise
        raise NodeLimitError(nodes(), memory // _NODE_BYTES, where(),
                             reason=f"memory budget {format_size(memory)}") from None


_NULL_RESULTS = {
    ValueError: ("NULL",),
    RuntimeError: ("compose failed", "cofactor failed", "variable swap failed",
                   "out of memory"),
}
"""How dd 0.6 words a CUDD operation that returned NULL (its memory cap reached), by the
exception it raises."""


def _null_result(error: Exception) -> bool:
    """Whether ``error`` is dd's word for a NULL result (not, say, a limit of ours: a
    :class:`StateLimitError` is a ``RuntimeError`` too)."""
    return type(error) in _NULL_RESULTS and any(message in str(error)
                                                 for message in _NULL_RESULTS[type(error)])


def _nodes(progress: dict) -> int:
    """The nodes the manager holds now (the last count when it cannot say)."""
    try:
        return _live_nodes(progress["bdd"])
    except Exception:  # noqa: BLE001 - a manager that ran out of memory may not answer
        return int(progress["nodes"])


def _live_nodes(bdd) -> int:
    """The manager's live nodes, from CUDD's counters (``len(bdd)`` gives the same number by
    a pass that took 0.14 s at 740,000 nodes, against 8 ms; at 19 positioners that pass was
    18 % of a synthesis)."""
    with warnings.catch_warnings():     # dd warns, each call, that a key's unit changed
        warnings.simplefilter("ignore", UserWarning)
        return int(bdd.statistics(exact_node_count=True)["n_nodes"])


_NODE_BYTES = 40
"""CUDD's bytes per node (a 32-byte node and its share of the unique table)."""

_CLOSE_FROM_GROUPS = 12
_CLOSE_UP_TO_BITS = 10
_CLOSURE_GROWTH = 8
_CLOSURE_FLOOR = 4096
"""A group's relation is closed transitively when the problem has at least
``_CLOSE_FROM_GROUPS`` groups (with fewer, the searches take few rounds and the closures
cost more than they save), its components hold at most ``_CLOSE_UP_TO_BITS`` state bits
(a positioner has 8 or fewer), and the closure is given up past ``_CLOSURE_GROWTH`` times
the relation's nodes (at least ``_CLOSURE_FLOOR``): the closure of a group over many bits,
such as one monolithic plant, relates most pairs of its states and costs more than every
search it saves (docs/symbolic.md)."""


def _split_pairs(pairs: list[tuple[Any, bool]]) -> tuple[list[Any], list[bool]]:
    return [p[0] for p in pairs], [p[1] for p in pairs]


_CHECK_INTERVAL_S = 0.25
"""Count the nodes at least this often while the BDDs grow (a count is a pass over them)."""


def _synthesize(source: SynthesisProblem, order, reorder, max_nodes, memory,
                progress, goal="supcon", max_seconds=None) -> SymbolicSupervisor:
    started = time.perf_counter()
    cudd = require_cudd()
    plants, exclusions = list(source.plants), source.exclusions
    components = plants + list(source.specs)
    n_plants = len(plants)
    events, controllable = union_alphabet(components)
    order = (shared_event_order(components, exclusions) if order is None
             else [int(k) for k in order])
    if sorted(order) != list(range(len(components))):
        raise ValueError(f"order must list each of the {len(components)} components once, "
                         f"got {order}")
    bdd = cudd.BDD()
    bdd.configure(reordering=False, max_memory=memory)
    progress["bdd"], progress["started"] = bdd, started
    clock = progress["clock"] = None if max_seconds is None else cudd_clock(bdd)
    if clock is not None:
        clock.limit(max_seconds)
    enc = _Encoding(bdd, components, order, state_codes(components, exclusions))

    calls = [0]
    last = [time.perf_counter()]

    def check(where: str):
        # counting the manager's nodes costs a pass over its tables: every 16th step, or
        # when a step took long (the big BDD operations)
        calls[0] += 1
        progress["where"] = where
        now = time.perf_counter()
        if max_seconds is not None:
            if now - started > max_seconds:
                raise TimeLimitError(now - started, max_seconds, _live_nodes(bdd), where)
            if clock is not None:     # CUDD stops an operation that runs past what is left
                clock.limit(max_seconds - (now - started))
        if calls[0] % 16 and now - last[0] < _CHECK_INTERVAL_S:
            return
        last[0] = now
        nodes = progress["nodes"] = _live_nodes(bdd)
        if max_nodes is not None and nodes > max_nodes:
            raise NodeLimitError(nodes, max_nodes, where)

    problem = _Problem(enc, components, events, tuple(controllable.tolist()))
    if any(a.n_states == 0 for a in components):
        return SymbolicSupervisor(problem, bdd.false, time.perf_counter() - started)
    for k, a in enumerate(components):   # (the relations only hold valid codes)
        problem.init &= enc.state(k, a.init)
        problem.marked &= enc.states(k, a.marked)
    init, marked = problem.init, problem.marked
    # per event: the components that have it, and the relation of each
    owners: dict[str, list[int]] = defaultdict(list)
    relation_of: dict[tuple[int, str], object] = {}
    for k, a in enumerate(components):
        for e_index, name in enumerate(a.events):
            owners[name].append(k)
            chosen = a.event == e_index
            relation_of[(k, name)] = enc.relation(k, a.src[chosen], a.dst[chosen])
    check("encoding the components")
    progress["where"] = "building the relations"
    for name, ks in owners.items():
        r = bdd.true
        for k in ks:
            r &= relation_of[(k, name)]
        problem.per_event[name] = r
    problem.owners = dict(owners)
    # bad: an uncontrollable event the plant enables and a spec component disables; kept as
    # a list of local conditions (their union can be far larger than the set it removes)
    bad = []
    for name, c in zip(events, controllable.tolist()):
        plant_ks = [k for k in owners[name] if k < n_plants]
        spec_ks = [k for k in owners[name] if k >= n_plants]
        if c or not plant_ks or not spec_ks:
            continue
        enabled_plant, enabled_spec = bdd.true, bdd.true
        for k in plant_ks:
            enabled_plant &= bdd.exist(enc.y[k], relation_of[(k, name)])
        for k in spec_ks:
            enabled_spec &= bdd.exist(enc.y[k], relation_of[(k, name)])
        bad.append(enabled_plant & ~enabled_spec)
    del relation_of
    pairs = [(k, l, enc.pair_states(k, l, np.asarray(forbidden, dtype=bool)))
             for k, l, forbidden in exclusions]
    init_excluded = any((init & pair) != bdd.false for _, _, pair in pairs)
    # one relation per group of events with the same components; the exclusions that touch
    # a group restrict its relation (no move into an excluded pair), so that the searches
    # need no global constraint
    grouped: dict[tuple, list[str]] = defaultdict(list)
    for name in events:
        grouped[tuple(owners[name])].append(name)
    flag = dict(zip(events, controllable.tolist()))
    for shared, names in grouped.items():
        relation, uncontrollable = bdd.false, bdd.false
        for name in names:
            relation |= problem.per_event[name]
            if not flag[name]:
                uncontrollable |= problem.per_event[name]
        rename = enc.renaming(shared, "x", "y")
        into, inside = bdd.false, bdd.false
        for k, l, pair in pairs:
            if k in shared or l in shared:
                inside |= pair
                into |= bdd.let(rename, pair)
        if into != bdd.false:
            # an uncontrollable move into an excluded pair makes its source bad
            bad.append(cudd.and_exists(uncontrollable, into, [n for k in shared for n in enc.y[k]]))
            # no move into an excluded pair, nor out of one: no search meets such a state
            # (the initial state is in none, and no move enters one), and without those
            # sources the relations and their closures are about 20 % smaller and close
            # 30 % faster (docs/symbolic.md)
            clear = ~(into | inside)
            relation &= clear
            uncontrollable &= clear
        problem.groups.append(_Group(list(shared), relation, uncontrollable, names))
    # groups in variable order: the sets met while saturating group after group then grow
    # along the order, which keeps their BDDs small
    problem.groups.sort(key=lambda g: min(enc.level_of[enc.x[k][0]] for k in g.components))
    groups = problem.groups
    check("building the relations")
    if reorder:
        bdd.configure(reordering=True)

    def transitive(g, relation):
        """The transitive closure of a group's relation (the neighbours it depends on held
        fixed), by repeated squaring through the middle copy ``z`` of the group's bits, and
        whether it was closed: a closure that outgrows ``_CLOSURE_GROWTH`` times the
        relation (a group over many bits, such as one monolithic plant) is stopped, and
        the searches step through its last squaring below that size."""
        if relation == bdd.false:
            return relation, True
        if (len(groups) < _CLOSE_FROM_GROUPS
                or sum(len(enc.x[k]) for k in g.components) > _CLOSE_UP_TO_BITS):
            return relation, False
        x_to_z = enc.renaming(g.components, "x", "z")
        y_to_z = enc.renaming(g.components, "y", "z")
        middle = [n for k in g.components for n in enc.z[k]]
        limit = _CLOSURE_GROWTH * max(relation.dag_size, _CLOSURE_FLOOR)
        closed = relation
        while True:
            longer = closed | cudd.and_exists(bdd.let(y_to_z, closed), bdd.let(x_to_z, closed),
                                              middle)
            check("closing a relation")
            if longer == closed:
                return closed, True
            if longer.dag_size > limit:
                return closed, False     # its last squaring: moves of up to 2^k steps
            closed = longer

    # which groups a group's moves can enable or disable: those that read or move its
    # components, or move a component it reads (the others' moves commute with its own)
    of_var = {n: k for k in range(len(components)) for copy in (enc.x, enc.y, enc.z)
              for n in copy[k]}
    supports = [bdd.support(g.relation) for g in groups]
    moves = [set(g.components) for g in groups]
    reads = [{of_var[n] for n in support} | moved for support, moved in zip(supports, moves)]
    dependents = [{j for j in range(len(groups)) if reads[j] & moves[i] or reads[i] & moves[j]}
                  for i in range(len(groups))]
    # the top of each group's relation in the order: the deepest groups are saturated first
    top = [min((enc.level_of[n] for n in support), default=0) for support in supports]

    def saturate(start, step, relations, within=None, closed=None, history=None):
        """Everything reached from ``start`` by ``step`` (image or preimage) through the
        groups' relations, inside ``within`` if given: each group is saturated in turn (its
        local fixpoint before the next group) until every group has been saturated since
        the last change of a group it depends on. ``closed``: per group, whether its
        relation is closed transitively, so that one step reaches its local fixpoint; it is
        given only where steps of groups that do not read each other's components commute
        (unrestricted, or inside a set closed under every move), and then the search goes
        as saturation does, deepest first: the next group is always the deepest (by the
        top of its relation in the order) of those to saturate, and a group that added
        states puts back only its dependents. The sets met then stay saturated below the
        group that works, which keeps their BDDs small (37-positioner components 0.32–1.0×
        the time of the sweeps below, docs/symbolic.md); with fewer groups than
        ``_CLOSE_FROM_GROUPS`` its extra images cost more than they save, and the search
        sweeps as elsewhere. Elsewhere rounds go through the groups in variable order and
        back again, and an addition puts back every group.
        ``history``: after each visit that added states, its group, relation, the set so
        far and whether the relation is closed — one entry per visit, not per step: the
        sets after each of the 100-odd single steps of one group of a 110-positioner
        component held 20 M nodes where the search itself needed 2 M (docs/symbolic.md)."""
        reached = start if within is None else start & within
        one_step = closed if closed is not None else [False] * len(groups)
        visits = [(x, g, relation, jumps) for x, (g, relation, jumps)
                  in enumerate(zip(groups, relations, one_step)) if relation != bdd.false]

        def visit(x, g, relation, jumps) -> bool:
            nonlocal reached
            added = False
            frontier = reached
            while True:
                frontier = step(bdd, enc, g.components, relation, frontier) & ~reached
                if within is not None:
                    frontier &= within
                if frontier == bdd.false:
                    break
                reached |= frontier
                added = True
                check("searching the state space")
                if jumps:
                    break
            if added and history is not None:   # one entry per visit, not per step
                history.append(_Visit(x, relation, reached, jumps))
            return added

        since: set[int] = set()   # the groups saturated since the last change they depend on
        if closed is not None and len(groups) >= _CLOSE_FROM_GROUPS:
            deepest = sorted(visits, key=lambda v: -top[v[0]])
            while (chosen := next((v for v in deepest if v[0] not in since), None)):
                if visit(*chosen):
                    since -= dependents[chosen[0]]
                since.add(chosen[0])
            return reached
        while len(since) < len(visits):
            for chosen in visits:
                if chosen[0] in since:
                    continue
                since = {chosen[0]} if visit(*chosen) else since | {chosen[0]}
                if len(since) == len(visits):
                    break
            visits.reverse()
        return reached

    every = [g.relation for g in groups]
    uncontrollable = [g.uncontrollable for g in groups]
    closed_every, every_closed = _split_pairs([transitive(g, r) for g, r in zip(groups, every)])
    problem.closed = closed_every

    def forward_closed(states) -> bool:
        return all((_image(bdd, enc, g.components, g.relation, states) & ~states) == bdd.false
                   for g in groups if g.relation != bdd.false)

    def backward(target, within, uncontrollable_only=False, closed=None):
        """Backward reachability inside ``within``. When ``within`` is closed under every
        move, a path from a state of ``within`` never leaves it, so the closed relations may
        jump over intermediate states: their steps, cut back to ``within`` each time (which
        keeps the sets small), find the same states."""
        if closed if closed is not None else forward_closed(within):
            if uncontrollable_only:
                return saturate(target, _preimage, closed_uncontrollable, within,
                                closed=uncontrollable_closed)
            return saturate(target, _preimage, closed_every, within, closed=every_closed)
        relations = uncontrollable if uncontrollable_only else every
        return saturate(target, _preimage, relations, within)

    if init_excluded:
        return SymbolicSupervisor(problem, bdd.false, time.perf_counter() - started)
    history: list[_Visit] = []       # how the search grew the reachable set: the plan's guide
    reach = saturate(init, _image, closed_every, closed=every_closed,  # valid, never excluded
                     history=history)
    if goal == "reversible" and (reach & marked) == bdd.false:
        return SymbolicSupervisor(problem, bdd.false, time.perf_counter() - started,
                                  unreached=_unreached(problem, reach, n_plants))
    if goal != "supcon":
        return SymbolicSupervisor(problem, reach, time.perf_counter() - started, history)
    closed_uncontrollable, uncontrollable_closed = _split_pairs(
        [transitive(g, r) for g, r in zip(groups, uncontrollable)])
    good = reach
    for condition in bad:
        good &= ~condition
        check("removing the bad states")
    while True:
        check("the controllable and nonblocking fixpoint")
        removed = reach & ~good   # and what reaches it through uncontrollable transitions
        lost = backward(removed, reach, uncontrollable_only=True, closed=True)
        next_good = good & ~lost
        next_good = backward(marked & next_good, next_good,
                             closed=True if next_good == reach else None)
        if next_good == good:
            break
        good = next_good
    if (init & good) == bdd.false:
        return SymbolicSupervisor(problem, bdd.false, time.perf_counter() - started,
                                  unreached=_unreached(problem, reach, n_plants))
    if good == reach:
        return SymbolicSupervisor(problem, reach, time.perf_counter() - started, history)
    sup = saturate(init, _image, every, good)
    return SymbolicSupervisor(problem, sup, time.perf_counter() - started)


def _unreached(problem: _Problem, reach, n_plants: int) -> tuple[int, ...]:
    """The plants none of whose marked states a state of ``reach`` holds."""
    enc, false = problem.enc, problem.bdd.false
    return tuple(k for k in range(n_plants)
                 if (reach & enc.states(k, problem.components[k].marked)) == false)
