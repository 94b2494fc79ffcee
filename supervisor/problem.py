"""A synthesis problem, and what every supervisor answers.

:class:`SynthesisProblem` is the one input of both synthesis engines
(:func:`~supervisor.synthesis.supcon` and :func:`~supervisor.symbolic.symbolic_supcon`) and
of :func:`~supervisor.modular.synthesize`: plant components, spec components and state-pair
exclusions, checked once, here. The engines accept the same three pieces as arguments and
build the problem first, so a malformed input fails the same way, with the same message,
whichever engine gets it.

:class:`Supervisor` is what their results have in common: exact sizes, membership of an
event string, a shortest accepted string, and the explicit automaton.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

import numpy as np

from supervisor.automaton import Automaton
from supervisor.composition import union_alphabet
from supervisor.errors import ModelError

__all__ = ["Exclusion", "SynthesisProblem", "Supervisor"]

Exclusion = tuple[int, int, np.ndarray]
"""``(k, l, forbidden)``: plant ``k`` in state ``s`` together with plant ``l`` in state ``t``
is forbidden where ``forbidden[s, t]`` (TCT's ``mutex``)."""


@dataclass(frozen=True, eq=False)
class SynthesisProblem:
    """Plants, specs and exclusions of one supervisor synthesis, validated.

    Parameters
    ----------
    plants : sequence of Automaton
        At least one plant component; their synchronous product is the plant.
    specs : sequence of Automaton
        Spec components (possibly none), each over events of the plant alphabet; plant
        events a spec does not have are self-looped in it.
    exclusions : sequence of (k, l, forbidden)
        State-pair specifications over two distinct plant components, ``forbidden`` a
        boolean table of shape ``(plants[k].n_states, plants[l].n_states)``.

    Attributes
    ----------
    events : tuple of str
        The plant alphabet, in order of first appearance.
    controllable : numpy.ndarray
        Controllability of each of ``events``.

    Raises
    ------
    ModelError
        Naming the spec and its foreign events, the event whose controllability two
        components disagree on, or the exclusion at fault.

    Examples
    --------
    >>> m = Automaton.from_transitions([(0, "a", 1), (1, "b", 0)], 0, [0], ["a"])
    >>> n = Automaton.from_transitions([(0, "c", 1), (1, "d", 0)], 0, [0], ["c"])
    >>> both_busy = np.array([[False, False], [False, True]])
    >>> problem = SynthesisProblem([m, n], exclusions=[(0, 1, both_busy)])
    >>> problem.events, problem.n_components
    (('a', 'b', 'c', 'd'), 2)
    >>> SynthesisProblem([m, n], exclusions=[(0, 0, both_busy)])
    Traceback (most recent call last):
    ...
    supervisor.errors.ModelError: exclusion (0, 0): two distinct plant components (0..1)
    """

    plants: tuple[Automaton, ...]
    specs: tuple[Automaton, ...] = ()
    exclusions: tuple[Exclusion, ...] = ()
    events: tuple[str, ...] = field(init=False)
    controllable: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        plants = _components(self.plants, "plant", required=True)
        specs = _components(self.specs, "spec", required=False)
        events, controllable = union_alphabet(plants)
        known = set(events)
        for k, s in enumerate(specs):
            outside = [e for e in s.events if e not in known]
            if outside:
                label = s.name or f"spec component {k}"
                raise ModelError(f"{label} uses events outside the plant alphabet: {outside}")
        union_alphabet(plants + specs)  # the same event must have the same controllability
        object.__setattr__(self, "plants", tuple(plants))
        object.__setattr__(self, "specs", tuple(specs))
        object.__setattr__(self, "exclusions", _exclusions(self.exclusions, plants))
        object.__setattr__(self, "events", events)
        object.__setattr__(self, "controllable", controllable)

    @classmethod
    def of(cls, plant, spec=(), exclusions=()) -> SynthesisProblem:
        """The problem of ``supcon(plant, spec, exclusions=...)``: ``plant`` and ``spec`` an
        automaton or a list of them; a problem given as ``plant`` is returned as it is (then
        ``spec`` and ``exclusions`` must be empty)."""
        if isinstance(plant, SynthesisProblem):
            if _given(spec) or len(exclusions):
                raise ModelError("a SynthesisProblem already holds its specs and exclusions")
            return plant
        return cls(tuple(_as_list(plant)), tuple(_as_list(spec)), tuple(exclusions))

    @property
    def components(self) -> tuple[Automaton, ...]:
        """Plant components, then spec components (the order of ``order`` arguments)."""
        return self.plants + self.specs

    @property
    def n_components(self) -> int:
        return len(self.plants) + len(self.specs)

    @property
    def plant_states(self) -> int:
        """States of the plant product before anything is removed (an exact integer)."""
        return math.prod(a.n_states for a in self.plants)

    def part(self, plants: Sequence[int], specs: Sequence[int]) -> SynthesisProblem:
        """The problem over some plant and spec components (indices into ``plants`` and
        ``specs``), with the exclusions among those plants renumbered."""
        position = {k: x for x, k in enumerate(plants)}
        exclusions = tuple((position[k], position[l], forbidden)
                           for k, l, forbidden in self.exclusions
                           if k in position and l in position)
        return SynthesisProblem(tuple(self.plants[k] for k in plants),
                                tuple(self.specs[k] for k in specs), exclusions)

    def independent_parts(self) -> list[tuple[list[int], list[int]]]:
        """The problem split where nothing couples it: ``(plant indices, spec indices)`` per
        part, parts in order of their first plant. Two plant components are coupled when
        they share an event or an exclusion, or a spec has events of both. The supervisor
        of the whole is the product of the parts' supervisors (empty when one is), since
        the parts share no event and no constraint. A spec without events goes to the first
        part (it constrains only the marking of the initial state)."""
        n = len(self.plants)
        parent = list(range(n))

        def root(k: int) -> int:
            while parent[k] != k:
                parent[k] = parent[parent[k]]
                k = parent[k]
            return k

        def join(k: int, l: int) -> None:
            a, b = root(k), root(l)
            if a != b:
                parent[max(a, b)] = min(a, b)

        owner: dict[str, int] = {}
        for k, a in enumerate(self.plants):
            for e in a.events:
                join(owner.setdefault(e, k), k)
        for k, l, _ in self.exclusions:
            join(k, l)
        for s in self.specs:
            for e in s.events:
                join(owner[s.events[0]], owner[e])
        groups: dict[int, tuple[list[int], list[int]]] = {}
        for k in range(n):
            groups.setdefault(root(k), ([], []))[0].append(k)
        first = root(0)
        for x, s in enumerate(self.specs):
            groups[root(owner[s.events[0]]) if s.events else first][1].append(x)
        return [groups[r] for r in sorted(groups)]


@runtime_checkable
class Supervisor(Protocol):
    """What a supervisor of either engine answers (an explicit :class:`Automaton`, a
    :class:`~supervisor.symbolic.SymbolicSupervisor`, a
    :class:`~supervisor.modular.ProductSupervisor`)."""

    @property
    def n_states(self) -> int: ...

    @property
    def n_transitions(self) -> int: ...

    def accepts(self, events: Sequence[str]) -> bool:
        """Whether the event string is in the marked language."""
        ...

    def generates(self, events: Sequence[str]) -> bool:
        """Whether the event string is in the closed (generated) language."""
        ...

    def shortest_accepted_string(self) -> list[str]:
        """A shortest event string from the initial state to a marked state."""
        ...

    def to_explicit(self, max_states: int | None = ...) -> Automaton:
        """The supervisor as an explicit automaton."""
        ...


def _given(spec) -> bool:
    return isinstance(spec, Automaton) or len(list(spec)) > 0


def _as_list(model) -> list:
    if isinstance(model, Automaton):
        return [model]
    if isinstance(model, str | bytes) or not hasattr(model, "__iter__"):
        raise TypeError(f"expected an Automaton or a list of them, got {type(model).__name__}")
    return list(model)


def _components(parts, what: str, required: bool) -> list[Automaton]:
    parts = _as_list(parts)
    if required and not parts:
        raise ModelError(f"the {what} needs at least one automaton")
    for p in parts:
        if not isinstance(p, Automaton):
            raise TypeError(f"the {what} must be an Automaton or a list of them, "
                            f"got {type(p).__name__}")
    return parts


def _exclusions(exclusions, plants: list[Automaton]) -> tuple[Exclusion, ...]:
    """Each exclusion checked (two distinct plant components, a table of their state pairs)
    and its table made a read-only boolean array."""
    checked = []
    for item in exclusions:
        try:
            k, l, forbidden = item
        except (TypeError, ValueError):
            raise ModelError(f"exclusion {item!r} is not a (k, l, forbidden) triple") from None
        if not (isinstance(k, int | np.integer) and isinstance(l, int | np.integer)):
            raise ModelError(f"exclusion ({k!r}, {l!r}): component indices must be integers")
        k, l = int(k), int(l)
        if not (0 <= k < len(plants) and 0 <= l < len(plants)) or k == l:
            raise ModelError(f"exclusion ({k}, {l}): two distinct plant components "
                             f"(0..{len(plants) - 1})")
        shape = np.shape(forbidden)
        expected = (plants[k].n_states, plants[l].n_states)
        if shape != expected:
            raise ModelError(f"exclusion ({k}, {l}): forbidden has shape {shape}, expected "
                             f"{expected} (the states of plants {k} and {l})")
        table = np.asarray(forbidden)
        if table.dtype != bool:
            raise ModelError(f"exclusion ({k}, {l}): forbidden must be a boolean table, got "
                             f"dtype {table.dtype}")
        if table.flags.writeable:
            table = table.view()
            table.flags.writeable = False
        checked.append((k, l, table))
    return tuple(checked)
