"""Modular control: the nonconflict check, and local modular synthesis (de Queiroz and Cury).

Supervisors computed one specification at a time are each controllable and nonblocking; their
conjunction is controllable too, but may block: two supervisors can wait for each other.
They are *nonconflicting* when the product of their (trim) languages is nonblocking,
``closure(Lm1) ∩ closure(Lm2) = closure(Lm1 ∩ Lm2)``. Local modular synthesis computes each
supervisor on its *local plant*, the plant components that share an event with the spec;
when the plant components are asynchronous (no shared events) and the local supervisors are
nonconflicting, their conjunction is the monolithic supervisor's language.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from supervisor.automaton import Automaton
from supervisor.composition import sync
from supervisor.errors import ModelError
from supervisor.reachability import trim
from supervisor.synthesis import is_nonblocking, supcon

__all__ = ["LocalModular", "is_nonconflicting", "local_modular_supcon"]


def is_nonconflicting(automata: Sequence[Automaton], max_states: int | None = None) -> bool:
    """Whether the marked languages of ``automata`` are nonconflicting: their synchronous
    product (of the trim automata) is nonblocking (libFAUDES's ``IsNonblocking`` of a
    generator vector).

    Examples
    --------
    Two specs agree to start (``go``) but each wants its own way to finish; each alone can
    finish, together they deadlock after ``go``:

    >>> left = Automaton.from_transitions([(0, "go", 1), (1, "left", 2)], 0, [2],
    ...                                   events=["go", "left", "right"])
    >>> right = Automaton.from_transitions([(0, "go", 1), (1, "right", 2)], 0, [2],
    ...                                    events=["go", "left", "right"])
    >>> is_nonconflicting([left, right]), is_nonconflicting([left, left])
    (False, True)
    """
    parts = list(automata)
    if not parts:
        raise ModelError("is_nonconflicting needs at least one automaton")
    trimmed = [trim(a) for a in parts]
    if any(a.n_states == 0 for a in trimmed):
        return True                    # the empty language conflicts with nothing
    product = sync(trimmed, max_states=max_states) if len(trimmed) > 1 else trimmed[0]
    return is_nonblocking(product)


@dataclass(frozen=True)
class LocalModular:
    """The result of :func:`local_modular_supcon`.

    Attributes
    ----------
    supervisors : list of Automaton
        One per spec, computed on its local plant.
    local_plants : list of tuple of int
        For each spec, the indices of the plant components that share an event with it.
    nonconflicting : bool
        Whether the supervisors, with the plant components that no spec touches, are
        nonconflicting; only then is their conjunction with the plant nonblocking.
    """

    supervisors: list[Automaton]
    local_plants: list[tuple[int, ...]]
    nonconflicting: bool


def local_modular_supcon(plants: Sequence[Automaton], specs: Sequence[Automaton],
                         max_states: int | None = None) -> LocalModular:
    """One supervisor per spec on its local plant, and the nonconflict check of all of them.

    The nonconflict check takes the supervisors with the plant components that no spec
    touches, as they are (one of them may block on its own). With asynchronous plant
    components (no event shared between two of them) and a nonconflicting result,
    ``sync(*supervisors)`` with the plant has the same marked and generated language as the
    monolithic ``supcon(plants, specs)``. The syntheses build only the local products; the
    check builds the product of the supervisors, which may be as large as the monolithic
    closed loop (libFAUDES checks compositionally; we do not yet).

    Examples
    --------
    Wonham's small factory with a second buffer spec on the same pair of machines:

    >>> m1 = Automaton.from_transitions([(0, "a1", 1), (1, "b1", 0)], 0, [0], ["a1"])
    >>> m2 = Automaton.from_transitions([(0, "a2", 1), (1, "b2", 0)], 0, [0], ["a2"])
    >>> m3 = Automaton.from_transitions([(0, "a3", 1), (1, "b3", 0)], 0, [0], ["a3"])
    >>> b12 = Automaton.from_transitions([(0, "b1", 1), (1, "a2", 0)], 0, [0], ["a2"])
    >>> b23 = Automaton.from_transitions([(0, "b2", 1), (1, "a3", 0)], 0, [0], ["a3"])
    >>> result = local_modular_supcon([m1, m2, m3], [b12, b23])
    >>> result.local_plants, [s.n_states for s in result.supervisors], result.nonconflicting
    ([(0, 1), (1, 2)], [6, 6], True)
    """
    plants, specs = list(plants), list(specs)
    if not plants or not specs:
        raise ModelError("local modular synthesis needs plant components and specs")
    locals_: list[tuple[int, ...]] = []
    supervisors: list[Automaton] = []
    for k, spec in enumerate(specs):
        local = tuple(i for i, p in enumerate(plants) if set(p.events) & set(spec.events))
        if not local:
            label = spec.name or f"spec {k}"
            raise ModelError(f"{label} shares no event with any plant component")
        locals_.append(local)
        supervisors.append(supcon([plants[i] for i in local], spec, max_states=max_states))
    touched = {i for local in locals_ for i in local}
    free = [p for i, p in enumerate(plants) if i not in touched]
    parts = supervisors + free
    together = sync(parts, max_states=max_states) if len(parts) > 1 else parts[0]
    return LocalModular(supervisors, locals_, is_nonblocking(together))
