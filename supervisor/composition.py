"""Synchronous and strict products, built breadth-first from the initial state.

A composition is explored one frontier (all newly found states) at a time. The states of the
frontier are mixed-radix codes; for each global event the dense transition tables of the
participating components are looked up for the whole frontier at once, and the successor
codes are found or numbered by a vectorized hash index. Only reachable states are built.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from supervisor.automaton import Automaton
from supervisor.budget import StateBudget
from supervisor.encoding import ProductStates, StateCoder, code_index
from supervisor.errors import ModelError

__all__ = ["sync", "product", "compose", "Composition", "union_alphabet", "union_flags"]

PLANT, SPEC = "plant", "spec"


def union_alphabet(components: Sequence[Automaton]) -> tuple[tuple[str, ...], np.ndarray]:
    """The ordered union of the alphabets and the controllability of each event.

    Raises ``ModelError`` when two components disagree on an event's controllability.
    """
    names: dict[str, bool] = {}
    owner: dict[str, int] = {}
    for k, a in enumerate(components):
        for e, c in zip(a.events, a.controllable.tolist()):
            if e in names:
                if names[e] != c:
                    raise ModelError(
                        f"event {e!r} is {'controllable' if names[e] else 'uncontrollable'} in "
                        f"component {owner[e]} ({components[owner[e]].name or 'unnamed'}) but "
                        f"{'controllable' if c else 'uncontrollable'} in component {k} "
                        f"({a.name or 'unnamed'})")
            else:
                names[e] = c
                owner[e] = k
    return tuple(names), np.array(list(names.values()), dtype=bool)


def union_flags(components: Sequence[Automaton], events: Sequence[str]) -> dict[str, Any]:
    """The observable and forcible flags of ``events`` in a composition, as keyword arguments
    of :class:`Automaton`: an event is unobservable, or forcible, when any component that has
    it says so. A plain automaton (every event observable, none forcible, the defaults) thus
    leaves a plant's attributes as they are, as a libFAUDES Generator does beside a System.
    """
    where = {e: i for i, e in enumerate(events)}
    observable = np.ones(len(events), dtype=bool)
    forcible = np.zeros(len(events), dtype=bool)
    for a in components:
        index = np.array([where.get(e, -1) for e in a.events], dtype=np.int64)
        inside = index >= 0
        observable[index[inside]] &= a.observable[inside]
        forcible[index[inside]] |= a.forcible[inside]
    return dict(observable=observable, forcible=forcible)


@dataclass(frozen=True)
class Composition:
    """The reachable part of a composition, with the bad states found while building it.

    Attributes
    ----------
    automaton : Automaton
        The composed automaton (its ``product_states`` give the component states).
    bad : numpy.ndarray
        Boolean mask: states where an uncontrollable event is enabled by every plant component
        that has it and disabled by a specification component. Bad states are not expanded
        when the composition was built with ``expand_bad=False``.
    """

    automaton: Automaton
    bad: np.ndarray


_FRONTIER_SLICE = 1 << 17  # states expanded at once (their successors are the big temporaries)


def _as_list(automata) -> list[Automaton]:
    if len(automata) == 1 and not isinstance(automata[0], Automaton):
        automata = tuple(automata[0])
    automata = list(automata)
    if not automata:
        raise ModelError("a composition needs at least one automaton")
    for a in automata:
        if not isinstance(a, Automaton):
            raise TypeError(f"expected an Automaton, got {type(a).__name__}")
    return automata


def compose(
    components: Sequence[Automaton],
    roles: Sequence[str] | None = None,
    *,
    strict: bool = False,
    max_states: int | None = None,
    expand_bad: bool = True,
    operation: str = "sync",
    exclusions: Sequence[tuple[int, int, np.ndarray]] = (),
) -> Composition:
    """Build the reachable composition of ``components``.

    Parameters
    ----------
    components : sequence of Automaton
    roles : sequence of {"plant", "spec"}, optional
        The role of each component. With roles, a state is *bad* when an uncontrollable event
        is enabled by all plant components that have it and disabled by some spec component.
    strict : bool
        ``False``: synchronous product (shared events synchronize, private ones interleave).
        ``True``: strict product (an event occurs only where every component enables it).
    max_states : int, optional
        Stop with :class:`StateLimitError` once more states than this have been reached.
        Whatever it is, the run also stops with that error at the memory budget
        (:mod:`supervisor.budget`).
    expand_bad : bool
        Whether to explore the successors of bad states.
    operation : str
        The name used in a ``StateLimitError``.
    exclusions : sequence of (k, l, forbidden)
        State-pair specifications (TCT's ``mutex``): ``forbidden[s, t]`` true means component
        ``k`` in state ``s`` and component ``l`` in state ``t`` may not coexist. Such states
        are never created; an event leading into one is disabled, like a spec component
        disabling it (so with ``roles``, an uncontrollable plant event leading into one makes
        its source bad). The encoding holds only the components, not the pairs.
    """
    with StateBudget(operation, max_states) as budget:
        return _compose(components, roles, strict, budget, expand_bad, exclusions)


def _compose(
    components: Sequence[Automaton],
    roles: Sequence[str] | None,
    strict: bool,
    budget: StateBudget,
    expand_bad: bool,
    exclusions: Sequence[tuple[int, int, np.ndarray]],
) -> Composition:
    components = list(components)
    roles = [PLANT] * len(components) if roles is None else list(roles)
    events, controllable = union_alphabet(components)
    if strict:
        shared = set(components[0].events).intersection(*(a.events for a in components[1:]))
        keep = [i for i, e in enumerate(events) if e in shared]
        events, controllable = tuple(events[i] for i in keep), controllable[keep]
    flags = union_flags(components, events)
    name = "||".join(a.name for a in components) if any(a.name for a in components) else ""
    if any(a.n_states == 0 for a in components):
        return Composition(Automaton.empty(events, controllable, **flags).renamed(name),
                           np.zeros(0, bool))

    K = len(components)
    exclusions = [(int(k), int(l), np.asarray(f, dtype=bool)) for k, l, f in exclusions]
    for k, l, forbidden in exclusions:
        if not (0 <= k < K and 0 <= l < K and k != l):
            raise ModelError(f"exclusion between components {k} and {l}: not two distinct "
                             f"components of {K}")
        if forbidden.shape != (components[k].n_states, components[l].n_states):
            raise ModelError(f"exclusion between components {k} and {l}: forbidden has shape "
                             f"{forbidden.shape}, expected "
                             f"{(components[k].n_states, components[l].n_states)}")
    if any(f[components[k].init, components[l].init] for k, l, f in exclusions):
        return Composition(Automaton.empty(events, controllable, **flags).renamed(name),
                           np.zeros(0, bool))
    coder = StateCoder(tuple(a.n_states for a in components))
    local = [{e: i for i, e in enumerate(a.events)} for a in components]
    # per component and local event: where it is enabled, and the change of the code word
    enabled_at, code_step, destination = [], [], []
    for k, a in enumerate(components):
        columns = a.table().T
        destination.append(np.ascontiguousarray(columns))
        enabled_at.append(np.ascontiguousarray(columns >= 0))
        own = np.arange(a.n_states, dtype=np.int64)
        code_step.append((columns.astype(np.int64) - own) * coder.multiplier[k])
    plan = []  # per event: (global index, [(k, local index)] for plant, same for spec)
    touched = []  # per event: the exclusions whose components the event moves
    for g, e in enumerate(events):
        plant_part = [(k, local[k][e]) for k in range(K) if e in local[k] and roles[k] == PLANT]
        spec_part = [(k, local[k][e]) for k in range(K) if e in local[k] and roles[k] == SPEC]
        plan.append((g, plant_part, spec_part, not controllable[g] and bool(plant_part)))
        moved = {k: i for k, i in plant_part + spec_part}
        touched.append([(k, moved.get(k), l, moved.get(l), f) for k, l, f in exclusions
                        if k in moved or l in moved])

    def excluded(g, states, rows):
        """Rows (of the frontier) whose successor by event g is an excluded state pair."""
        out = np.zeros(rows.size, dtype=bool)
        for k, i, l, j, forbidden in touched[g]:
            sk = states[k][rows] if i is None else destination[k][i][states[k][rows]]
            sl = states[l][rows] if j is None else destination[l][j][states[l][rows]]
            out |= forbidden[sk, sl]
        return out
    marked = [a.marked for a in components]

    has_spec = SPEC in roles or bool(exclusions)
    index = code_index(coder)
    init_codes = coder.encode(np.array([[a.init for a in components]]))
    index.lookup_or_insert(init_codes)
    pending = np.zeros(1, dtype=np.int64)  # the breadth-first level being expanded
    upcoming: list[np.ndarray] = []         # the states found for the next level
    src_chunks, event_chunks, dst_chunks, bad_chunks = [], [], [], []
    n_transitions = 0

    while pending.size or upcoming:
        if not pending.size:
            pending, upcoming = np.concatenate(upcoming), []
        # expand a level a slice at a time: the candidate successors of a slice are the
        # largest temporaries, so a slice bounds the memory whatever the width of the level
        frontier, pending = pending[:_FRONTIER_SLICE], pending[_FRONTIER_SLICE:]
        codes = index.codes[frontier]
        states = [coder.component(codes, k) for k in range(K)]
        if has_spec:
            bad = np.zeros(frontier.size, dtype=bool)
            for g, plant_part, spec_part, uncontrollable in plan:
                if uncontrollable and (spec_part or touched[g]):
                    plant_on = _enabled(enabled_at, states, plant_part, frontier.size)
                    spec_on = _enabled(enabled_at, states, spec_part, frontier.size)
                    if touched[g]:
                        rows = np.flatnonzero(plant_on & spec_on)
                        spec_on[rows[excluded(g, states, rows)]] = False
                    bad |= plant_on & ~spec_on
            if bad.any():
                bad_chunks.append(frontier[bad])
                if not expand_bad:
                    good = ~bad
                    frontier, codes = frontier[good], codes[good]
                    states = [s[good] for s in states]
        new_rows, new_event, new_codes = [], [], []
        for g, plant_part, spec_part, uncontrollable in plan:
            part = plant_part + spec_part
            if not part:
                continue
            (k0, i0), rest = part[0], part[1:]
            on = enabled_at[k0][i0][states[k0]]
            for k, i in rest:
                on &= enabled_at[k][i][states[k]]
            rows = np.flatnonzero(on)
            # an uncontrollable plant event into an excluded pair made its source bad above, so
            # with bad states dropped from the frontier there is nothing left to exclude
            already_checked = uncontrollable and has_spec and not expand_bad
            if touched[g] and rows.size and not already_checked:
                rows = rows[~excluded(g, states, rows)]
            if rows.size == 0:
                continue
            successor = codes[rows]
            for k, i in part:
                successor[:, coder.word_of[k]] += code_step[k][i][states[k][rows]]
            new_rows.append(rows)
            new_event.append(np.full(rows.size, g, dtype=np.int32))
            new_codes.append(successor)
        if not new_rows:
            continue
        ids, fresh = index.lookup_or_insert(np.concatenate(new_codes))
        del new_codes, codes, states
        n_transitions += ids.size
        budget.check(len(index), n_transitions)
        # order the level by (source, event): the chunks are event-major, each sorted by
        # source with every source at most once, so a counting placement suffices
        rows = np.concatenate(new_rows)
        count = np.bincount(rows, minlength=frontier.size)
        slot = np.cumsum(count) - count
        place = np.empty(rows.size, dtype=np.int64)
        at = 0
        for chunk in new_rows:
            place[at:at + chunk.size] = slot[chunk]
            slot[chunk] += 1
            at += chunk.size
        level_src = np.empty(rows.size, dtype=np.int32)
        level_event = np.empty(rows.size, dtype=np.int32)
        level_dst = np.empty(rows.size, dtype=np.int32)
        level_src[place] = frontier[rows]
        level_event[place] = np.concatenate(new_event)
        level_dst[place] = ids
        src_chunks.append(level_src)
        event_chunks.append(level_event)
        dst_chunks.append(level_dst)
        if fresh.size:
            upcoming.append(fresh)

    all_codes = index.codes.copy()
    del index  # the hash table and the store's spare capacity are no longer needed
    n = all_codes.shape[0]
    is_marked = np.ones(n, dtype=bool)
    for k in range(K):
        is_marked &= marked[k][coder.component(all_codes, k)]
    bad_mask = np.zeros(n, dtype=bool)
    if bad_chunks:
        bad_mask[np.concatenate(bad_chunks)] = True

    def cat(chunks):  # one array at a time, freeing its chunks: peak +4 bytes per transition
        out = np.concatenate(chunks) if chunks else np.empty(0, np.int32)
        chunks.clear()
        return out

    src, event, dst = cat(src_chunks), cat(event_chunks), cat(dst_chunks)
    automaton = Automaton(
        n, events, controllable, src, event, dst, is_marked, 0,
        product_states=ProductStates(coder, all_codes), name=name, presorted=True, check=False,
        **flags)
    return Composition(automaton, bad_mask)


def _enabled(enabled_at, states, part, size) -> np.ndarray:
    on = np.ones(size, dtype=bool)
    for k, i in part:
        on &= enabled_at[k][i][states[k]]
    return on


def sync(*automata: Automaton | Iterable[Automaton], max_states: int | None = None) -> Automaton:
    """Synchronous (parallel) product: shared events synchronize, private ones interleave.

    Only the states reachable from the initial state are built. A state is marked when every
    component state is marked. The result's ``product_states`` record the component states.

    Parameters
    ----------
    *automata : Automaton
        Two or more automata (or one iterable of them).
    max_states : int, optional
        Raise :class:`StateLimitError` once more states are reached.

    Examples
    --------
    >>> m1 = Automaton.from_transitions([(0, 1, 1), (1, 2, 0)], init=0, marked=[0],
    ...                                 controllable=[1])
    >>> m2 = Automaton.from_transitions([(0, 3, 1), (1, 4, 0)], init=0, marked=[0],
    ...                                 controllable=[3])
    >>> plant = sync(m1, m2)
    >>> plant.n_states, plant.n_transitions
    (4, 8)
    """
    return compose(_as_list(automata), max_states=max_states, operation="sync").automaton


def product(*automata: Automaton | Iterable[Automaton], max_states: int | None = None) -> Automaton:
    """Strict product: an event occurs only where every automaton enables it.

    The alphabet of the result is the intersection of the alphabets; its marked language is
    the intersection of the marked languages.

    Examples
    --------
    >>> a = Automaton.from_transitions([(0, "a", 1), (1, "b", 0)], init=0, marked=[1],
    ...                                controllable=["a"])
    >>> b = Automaton.from_transitions([(0, "a", 0)], init=0, marked=[0], controllable=["a"])
    >>> product(a, b).n_states
    2
    """
    return compose(_as_list(automata), strict=True, max_states=max_states,
                   operation="product").automaton
