"""Modular control: the nonconflict check, and local modular synthesis (de Queiroz and Cury).

Supervisors computed one specification at a time are each controllable and nonblocking; their
conjunction is controllable too, but may block: two supervisors can wait for each other.
They are *nonconflicting* when the product of their (trim) languages is nonblocking,
``closure(Lm1) ∩ closure(Lm2) = closure(Lm1 ∩ Lm2)``. Local modular synthesis computes each
supervisor on its *local plant*, the plant components that share an event with the spec;
when the plant components are asynchronous (no shared events) and the local supervisors are
nonconflicting, their conjunction is the monolithic supervisor's language.

:func:`synthesize` is the exact special case, and the one synthesis entry point of the core:
where the plant splits into parts that share no event and no constraint
(:meth:`~supervisor.problem.SynthesisProblem.independent_parts`), each part gets its own
supervisor, on the engine chosen per part, and the whole supervisor is their product, kept as
a :class:`ProductSupervisor` with exact product counts.
"""

from __future__ import annotations

import math
import time
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

from supervisor.automaton import Automaton
from supervisor.composition import sync
from supervisor.errors import ModelError, StateLimitError
from supervisor.ordering import component_order
from supervisor.problem import Exclusion, SynthesisProblem
from supervisor.reachability import trim
from supervisor.symbolic import cudd_available, require_cudd, symbolic_supcon
from supervisor.synthesis import is_nonblocking, supcon
from supervisor.witness import find_witness

__all__ = ["AUTO_SYMBOLIC_ABOVE", "ENGINES", "LocalModular", "Part", "ProductSupervisor",
           "available_engine", "is_nonconflicting", "local_modular_supcon", "synthesize"]

ENGINES = ("explicit", "symbolic", "auto")
_UNANSWERED = ("empty", "over_limit")
"""The part statuses that stop :func:`synthesize`: the product is empty or unknown."""
AUTO_SYMBOLIC_ABOVE = 10 ** 6
"""``engine="auto"``: parts whose plant product has more states go symbolic."""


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


@dataclass
class Part:
    """One independent part of a synthesis problem and its supervisor.

    Attributes
    ----------
    plants, specs : tuple of int
        Its plant and spec components (indices into the problem's).
    plant_states : int
        States of its plant product (exact).
    status : str
        ``"ok"``, ``"empty"`` (no nonblocking controllable behaviour), ``"over_limit"``
        (``error`` says which limit) or ``"nonempty"``: over the limit, but a witness
        (:mod:`supervisor.witness`) proves the supervisor non-empty; its size is unknown.
    engine : str
        ``"explicit"`` or ``"symbolic"``.
    seconds : float
    supervisor : Automaton or SymbolicSupervisor or None
        None when over the limit.
    error : StateLimitError or None
    witness : list of str or None
        ``"nonempty"``: an event string of the part that every supervisor of it accepts.
    """

    plants: tuple[int, ...]
    specs: tuple[int, ...]
    plant_states: int
    status: str
    engine: str
    seconds: float
    supervisor: Any = field(default=None, repr=False)
    error: StateLimitError | None = field(default=None, repr=False)
    witness: list[str] | None = field(default=None, repr=False)

    @property
    def n_states(self) -> int:
        return 0 if self.supervisor is None else self.supervisor.n_states

    @property
    def n_transitions(self) -> int:
        return 0 if self.supervisor is None else self.supervisor.n_transitions

    @property
    def n_nodes(self) -> int:
        """BDD nodes of a symbolic part's supervisor (0 for an explicit one)."""
        return getattr(self.supervisor, "n_nodes", 0)

    @property
    def unreached(self) -> tuple[int, ...]:
        """An empty symbolic part's plants (problem indices) that reach no marked state in
        any reachable state (:attr:`SymbolicSupervisor.unreached`); () otherwise."""
        return tuple(self.plants[k] for k in getattr(self.supervisor, "unreached", ()))


@dataclass
class ProductSupervisor:
    """The supervisor of a problem as the product of its independent parts' supervisors
    (see :func:`synthesize`); it answers the :class:`~supervisor.problem.Supervisor`
    protocol.

    Attributes
    ----------
    problem : SynthesisProblem
    parts : list of Part
        In order of their first plant component, up to the first part that is
        ``"empty"`` or ``"over_limit"`` (the others are not synthesized: the product is
        empty or unknown anyway).
    status : str
        ``"ok"`` when every part is; else the status of the first part that is
        ``"empty"`` or ``"over_limit"``; else ``"nonempty"`` (a part past its limit has a
        witness: the product is non-empty, its size unknown).
    n_states, n_transitions : int
        Exact sizes of the product, ``Π S_c`` and ``Σ_c T_c · Π_{d≠c} S_d`` (0 unless ok).
    """

    problem: SynthesisProblem = field(repr=False)
    parts: list[Part]

    @property
    def status(self) -> str:
        statuses = [p.status for p in self.parts]
        return next((s for s in statuses if s in _UNANSWERED),
                    "nonempty" if "nonempty" in statuses else "ok")

    @property
    def error(self) -> StateLimitError | None:
        """The limit a part met (``status == "over_limit"``), else None."""
        return next((p.error for p in self.parts if p.error is not None), None)

    @property
    def n_states(self) -> int:
        if self.status != "ok":
            return 0
        return math.prod(p.n_states for p in self.parts)

    @property
    def n_transitions(self) -> int:
        states = self.n_states
        return sum(p.n_transitions * (states // p.n_states) for p in self.parts) if states else 0

    @property
    def n_nodes(self) -> int:
        return sum(p.n_nodes for p in self.parts)

    def _projections(self, events: Sequence[str]) -> list[list[str]] | None:
        """The string cut into each part's events (None: an event of no part)."""
        part_of = {}
        for x, p in enumerate(self.parts):
            for k in p.plants:
                for e in self.problem.plants[k].events:
                    part_of[e] = x
        cut: list[list[str]] = [[] for _ in self.parts]
        for e in events:
            if e not in part_of:
                return None
            cut[part_of[e]].append(e)
        return cut

    def accepts(self, events: Sequence[str]) -> bool:
        """Whether the event string is in the marked language: each part accepts its own
        events of it (the parts share none)."""
        cut = self._projections(events) if self.status == "ok" else None
        return cut is not None and all(p.supervisor.accepts(c) for p, c in zip(self.parts, cut))

    def generates(self, events: Sequence[str]) -> bool:
        """Whether the event string is in the generated (closed) language."""
        cut = self._projections(events) if self.status == "ok" else None
        return cut is not None and all(p.supervisor.generates(c)
                                       for p, c in zip(self.parts, cut))

    def shortest_accepted_string(self) -> list[str]:
        """A shortest accepted string: the parts' shortest strings one after the other."""
        if self.status != "ok":
            raise ValueError(f"no accepted string: the supervisor is {self.status}")
        return [e for p in self.parts for e in p.supervisor.shortest_accepted_string()]

    def to_explicit(self, max_states: int | None = 1_000_000) -> Automaton:
        """The product as one explicit automaton (:class:`StateLimitError` past
        ``max_states``); the empty automaton over the plant alphabet unless ok."""
        if self.status != "ok":
            if self.status == "over_limit":
                raise self.error  # type: ignore[misc]
            return Automaton.empty(self.problem.events, self.problem.controllable)
        if max_states is not None and self.n_states > max_states:
            raise StateLimitError("to_explicit", self.n_states, max_states)
        explicit = [p.supervisor.to_explicit(max_states) for p in self.parts]
        return explicit[0] if len(explicit) == 1 else sync(explicit, max_states=max_states)


def synthesize(plant: Automaton | Sequence[Automaton] | SynthesisProblem,
               spec: Automaton | Sequence[Automaton] = (),
               exclusions: Sequence[Exclusion] = (), *, engine: str = "explicit",
               order: str | Callable[[SynthesisProblem], Sequence[int]] = "shared",
               max_states: int | None = None, max_nodes: int | None = None,
               max_seconds: float | None = None,
               reversible: Callable[[tuple[int, ...], SynthesisProblem], bool] | None = None,
               witness: bool = False) -> ProductSupervisor:
    """The supervisor of a problem, part by independent part, on the engine of choice.

    Parameters
    ----------
    plant, spec, exclusions
        As for :func:`~supervisor.synthesis.supcon` (or ``plant`` a
        :class:`~supervisor.problem.SynthesisProblem`).
    engine : {"explicit", "symbolic", "auto"}
        :func:`~supervisor.synthesis.supcon`, :func:`~supervisor.symbolic.symbolic_supcon`,
        or per part: symbolic when its plant product passes :data:`AUTO_SYMBOLIC_ABOVE`
        states (explicit, with a warning, when ``dd.cudd`` is missing).
    order : str or callable
        The symbolic engine's variable order of each part: a name of
        :data:`~supervisor.ordering.ORDERS`, or a function of the part's problem.
    max_states, max_nodes : int, optional
        Each part's limit on the explicit engine (states) and on the symbolic one (BDD
        nodes): past it the part is ``"over_limit"``, never a MemoryError.
    max_seconds : float, optional
        Each symbolic part's wall-time limit (:func:`~supervisor.symbolic.symbolic_supcon`):
        past it the part is ``"over_limit"``.
    reversible : callable, optional
        ``reversible(plant indices, part's problem)``: the caller's promise, for a part
        without specs, that
        :func:`~supervisor.symbolic.symbolic_supcon`'s ``reversible`` holds (symbolic
        parts only).
    witness : bool
        For a part past its limit, search for a witness
        (:func:`~supervisor.witness.find_witness`): found, the part is ``"nonempty"`` and
        keeps it in ``Part.witness``. The search has ``max_seconds`` of its own, and stays
        within the memory budget.

    Returns
    -------
    ProductSupervisor

    Examples
    --------
    Two copies of Wonham's small factory that share nothing: two parts of 6 states, a
    product of 36, found without building it.

    >>> def factory(k):
    ...     m1 = Automaton.from_transitions([(0, f"a{k}", 1), (1, f"b{k}", 0)], 0, [0],
    ...                                     [f"a{k}"])
    ...     m2 = Automaton.from_transitions([(0, f"c{k}", 1), (1, f"d{k}", 0)], 0, [0],
    ...                                     [f"c{k}"])
    ...     buffer = Automaton.from_transitions([(0, f"b{k}", 1), (1, f"c{k}", 0)], 0, [0],
    ...                                         [f"c{k}"])
    ...     return [m1, m2], buffer
    >>> (p0, s0), (p1, s1) = factory(0), factory(1)
    >>> sup = synthesize(p0 + p1, [s0, s1])
    >>> [(part.plants, part.specs, part.n_states) for part in sup.parts]
    [((0, 1), (0,), 6), ((2, 3), (1,), 6)]
    >>> sup.n_states, sup.n_transitions, sup.to_explicit().n_transitions
    (36, 96, 96)
    >>> sup.accepts(["a1", "a0", "b0", "b1"]), sup.accepts(["a0"])
    (False, False)
    >>> sup.accepts(["a1", "a0", "b0", "c0", "d0", "b1", "c1", "d1"])
    True
    """
    engine = available_engine(engine, stacklevel=3)
    problem = SynthesisProblem.of(plant, spec, exclusions)
    parts: list[Part] = []
    for plants, specs in problem.independent_parts():
        part = _synthesize_part(problem, tuple(plants), tuple(specs), engine, order,
                                (max_states, max_nodes, max_seconds), reversible, witness)
        parts.append(part)
        if part.status in _UNANSWERED:
            break
    return ProductSupervisor(problem, parts)


def available_engine(engine: str, stacklevel: int = 2) -> str:
    """``engine`` checked: ``"symbolic"`` without ``dd.cudd`` raises the ImportError that
    says how to install it; ``"auto"`` without it warns and becomes ``"explicit"``."""
    if engine not in ENGINES:
        raise ValueError(f"engine must be one of {', '.join(ENGINES)}, got {engine!r}")
    if engine == "symbolic":
        require_cudd()
    if engine == "auto" and not cudd_available():
        warnings.warn("dd.cudd is not installed: engine='auto' uses the explicit engine "
                      "(pip install dd)", RuntimeWarning, stacklevel=stacklevel)
        return "explicit"
    return engine


def _witnessed(local: SynthesisProblem, part: Part, max_seconds: float | None) -> Part:
    """``part`` (over its limit; ``local`` its problem) as ``"nonempty"`` where a witness
    of it is found within ``max_seconds``."""
    started = time.perf_counter()
    found = find_witness(local, max_seconds=max_seconds)
    if found is None:
        return part
    return replace(part, status="nonempty", witness=found,
                   seconds=part.seconds + time.perf_counter() - started)


def _synthesize_part(problem: SynthesisProblem, plants: tuple[int, ...],
                     specs: tuple[int, ...], engine: str, order, limits,
                     reversible, witness: bool) -> Part:
    max_states, max_nodes, max_seconds = limits
    started = time.perf_counter()
    local = problem.part(plants, specs) if len(plants) < len(problem.plants) else problem
    size = local.plant_states
    use = engine if engine != "auto" else (
        "symbolic" if size > AUTO_SYMBOLIC_ABOVE else "explicit")
    try:
        if use == "symbolic":
            chosen = (order(local) if callable(order) else
                      component_order(local.plants, local.specs, local.exclusions, order))
            sup: Any = symbolic_supcon(local, order=chosen, max_nodes=max_nodes,
                                       max_seconds=max_seconds,
                                       reversible=bool(not specs and reversible is not None
                                                       and reversible(plants, local)))
        else:
            sup = supcon(local, max_states=max_states)
    except StateLimitError as error:
        over = Part(plants, specs, size, "over_limit", use, time.perf_counter() - started,
                    error=error.detached())
        return _witnessed(local, over, max_seconds) if witness else over
    status = "ok" if sup.n_states else "empty"
    return Part(plants, specs, size, status, use, time.perf_counter() - started, sup)
