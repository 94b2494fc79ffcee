"""The coordination supervisor of an assigned focal plane, its schedule, and its replay.

The supervisor is ``supcon(positioner automata, collision specs)`` computed per connected
component of the conflict graph (assigned positioners; an edge where a pair specification
forbids something). The pair specifications enter as state-pair exclusions, equal to the
:func:`~models.collisions.collision_spec` automata but cheaper to compose. Components share
no event and no constraint, so the whole plane's supervisor is their product: its state count
is the product of theirs and its transition count ``Σ_c T_c · Π_{d≠c} S_d`` (exact Python integers).
"""

from __future__ import annotations

import math
import time
from collections import defaultdict
from dataclasses import dataclass, field
from typing import Any

import networkx as nx
import numpy as np

from models.automata import PositionerAutomaton, positioner_automaton, sweep_samples
from models.collisions import collision_masks, obstacle_mask, obstacle_spec
from models.focal_plane import FocalPlane
from models.geometry import clearance
from models.planned_routes import planned_routes, with_planned_routes
from models.plans import Plan, timed_plan
from models.sweep import SWEEP_TOLERANCE_MM, step_displacement_mm
from supervisor import Automaton, supcon, supreduce
from supervisor.modular import ENGINES, Part, available_engine, synthesize
from supervisor.ordering import ORDERS
from supervisor.problem import SynthesisProblem
from supervisor.reachability import shortest_accepted_string

__all__ = ["BlockingGroup", "ComponentResult", "CoordinationResult", "ENGINES",
           "NEIGHBOURHOOD_CHECK_FROM", "ReplayReport", "SUPERVISED", "Schedule",
           "coordination_supervisor",
           "replay"]


@dataclass
class ComponentResult:
    """One connected component of the conflict graph and its supervisor."""

    positioners: tuple[int, ...]
    plant_states: int
    states: int
    _transitions: Any = field(repr=False)  # an int, or the core's part that counts them
    seconds: float
    status: str                      # "ok", "empty", "over_limit" or "nonempty"
    reason: str = ""
    supervisor: Any = field(default=None, repr=False)  # Automaton or SymbolicSupervisor
    engine: str = "explicit"
    nodes: int = 0                   # BDD nodes of a symbolic supervisor
    unreached: tuple[int, ...] = ()  # empty and symbolic: positioners that never arrive
    witness: list[str] | None = field(default=None, repr=False)  # "nonempty": one string

    @property
    def transitions(self) -> int:
        """The supervisor's transitions (a symbolic one counts them on first use)."""
        return _counted(self._transitions)


def _counted(transitions) -> int:
    return transitions if isinstance(transitions, int) else int(transitions.n_transitions)


@dataclass(frozen=True)
class BlockingGroup:
    """A positioner and its conflicting neighbours whose own supervisor is empty (the
    neighbourhood check): the plane has no complete coordination either."""

    positioners: tuple[int, ...]
    unreached: tuple[int, ...] = ()  # those that reach their target in no reachable state


@dataclass
class Schedule:
    """A complete coordination: event names in order, with the automata that give them a
    meaning (``replay`` executes it in continuous geometry)."""

    events: list[str]
    automata: dict[int, PositionerAutomaton] = field(repr=False)

    def __iter__(self):
        return iter(self.events)

    def __len__(self) -> int:
        return len(self.events)


SUPERVISED = ("ok", "nonempty")
"""The statuses of a supervisor that exists: counted exactly, or past a limit with a
complete coordination found (its size unknown); :meth:`CoordinationResult.schedule` and
:meth:`~CoordinationResult.plan` answer for both."""

REDUCE_UP_TO = 5_000
"""Largest component supervisor :meth:`CoordinationResult.reduced_states` reduces (a
3,072-state supervisor reduces in 0.1 s, a 12,529-state one in 33 s)."""


@dataclass
class CoordinationResult:
    """The coordination supervisor of a focal plane (see :func:`coordination_supervisor`).

    Attributes
    ----------
    status : str
        ``"ok"``; ``"empty"`` when no complete coordination exists (``reason`` says why);
        ``"over_limit"`` when a component passed a limit (``reason`` names it);
        ``"nonempty"`` when one passed a limit but a complete coordination of it was found
        and checked (:mod:`supervisor.witness`): the supervisor is not empty, its size is
        unknown, and ``schedule`` and ``plan`` follow that coordination.
    states, transitions : int
        Exact sizes of the whole plane's supervisor (0 unless ``status == "ok"``).
    components : list of ComponentResult
    largest_component : int
        Supervisor states of the largest component.
    modular_states : int
        Sum of the components' supervisor states.
    seconds : dict
        Wall time of ``geometry`` (automata and their regions), ``specs`` (collision tests
        and spec automata) and ``synthesis``.
    conflict_pairs : list of (i, j)
        The neighbour pairs with a collision constraint.
    collision_masks : dict
        Their collision masks, ``{(i, j): (n_i, n_j) bool}`` over the automata's states.
    blocking_pairs : list of (i, j)
        The pairs whose own supervisor is empty (the pair check), when that empties the plane.
    blocking_groups : list of BlockingGroup
        The neighbourhoods whose own supervisor is empty (the neighbourhood check, after the
        pair check found no blocking pair), when that empties the plane.
    """

    status: str
    reason: str
    states: int
    _transitions: Any = field(repr=False)  # an int, or the core's result that counts them
    components: list[ComponentResult]
    automata: dict[int, PositionerAutomaton] = field(repr=False)
    seconds: dict = field(default_factory=dict)
    conflict_pairs: list = field(default_factory=list, repr=False)
    collision_masks: dict = field(default_factory=dict, repr=False)
    blocking_pairs: list = field(default_factory=list)
    blocking_groups: list = field(default_factory=list)
    _clear_groups: set = field(default_factory=set, repr=False, compare=False)
    _clear_pairs: set = field(default_factory=set, repr=False, compare=False)
    _schedule: Schedule | None = field(default=None, repr=False, compare=False)

    @property
    def transitions(self) -> int:
        """The supervisor's transitions (a symbolic one counts them on first use)."""
        return _counted(self._transitions)

    @property
    def largest_component(self) -> int:
        return max((c.states for c in self.components), default=0)

    @property
    def modular_states(self) -> int:
        return sum(c.states for c in self.components)

    def reduced_states(self, up_to: int = REDUCE_UP_TO) -> int | None:
        """Sum of the components' reduced supervisors (:func:`~supervisor.reduction.supreduce`
        with the component's positioners as the plant): the states a controller needs, beside
        the states the supervisor has. ``None`` unless the status is ``"ok"`` and every
        component is explicit with at most ``up_to`` states (the greedy reduction costs
        about the square of the states)."""
        if self.status != "ok" or any(c.engine != "explicit" or c.states > up_to
                                      for c in self.components):
            return None
        return sum(supreduce([self.automata[i].automaton for i in c.positioners],
                             c.supervisor).n_states for c in self.components)

    def schedule(self) -> Schedule:
        """An event string from home to all-at-target (component after component): the
        shortest (breadth-first on an explicit component; by A* on a symbolic one where it
        finds it in 5,000 expansions, else whole moves of one positioner at a time,
        :meth:`~supervisor.symbolic.SymbolicSupervisor.accepted_string`); a ``"nonempty"``
        component's witness.

        Raises ValueError when the status is neither ``"ok"`` nor ``"nonempty"``.
        """
        if self.status not in SUPERVISED:
            raise ValueError(f"no schedule: the supervisor is {self.status} ({self.reason})")
        if self._schedule is None:
            events: list[str] = []
            for component in self.components:
                sup = component.supervisor
                if component.witness is not None:
                    events += component.witness
                elif component.engine == "symbolic":
                    events += sup.accepted_string()
                else:
                    events += shortest_accepted_string(sup)
            self._schedule = Schedule(events, self.automata)
        return self._schedule

    def plan(self) -> Plan:
        """The schedule as a concurrent timed plan (:func:`~models.plans.timed_plan`): every
        move starts as soon as each neighbour has left the states, earlier in the schedule,
        that collide with it, at the spec's joint speeds; ``duration_s`` against
        ``lower_bound_s``, the longest solo move. Raises ValueError when the status is
        neither ``"ok"`` nor ``"nonempty"``."""
        return timed_plan(self.schedule().events, self.automata, self.conflict_pairs,
                          self.collision_masks)


def coordination_supervisor(focal_plane: FocalPlane, assignment, resolution_deg: float = 15.0,
                            model: str = "path", max_states: int | None = 10_000_000,
                            engine: str = "explicit", max_nodes: int | None = 20_000_000,
                            order: str = "width", pair_check: bool = True,
                            routes=None, still_poses=None,
                            neighbourhood_check: bool = True,
                            max_seconds: float | None = None,
                            witness: bool = True) -> CoordinationResult:
    """Synthesize the coordination supervisor of an assigned focal plane.

    Parameters
    ----------
    focal_plane : FocalPlane
    assignment : Assignment
        Its final ``poses`` are the targets; free positioners stay home as static obstacles.
    resolution_deg : float
        Waypoint resolution of the positioner automata (degrees).
    model : {"path", "grid", "routes"}
        The positioner automata (:mod:`models.automata`): one joint-space line per
        positioner, the joint grid, or several routes to choose from.
    routes : dict, callable or "planned", optional
        ``model="routes"``: the routes of each positioner, ``{i: [waypoint sequences]}`` or a
        function ``(i, home_pose, target_pose) -> [waypoint sequences]``; positioners
        missing from a dict get :func:`~models.automata.default_routes`. ``"planned"``: the
        default routes, and where a pair blocks on them, the reverse hybrid planner's path
        as one route more for one positioner of the pair where that alone frees it, else
        for both (and for who never arrives in a neighbourhood or a component without a
        complete coordination, with their conflicting neighbours;
        :mod:`models.planned_routes`, the planner runs only then, free positioners at
        home), synthesized again, and again while new such positioners show.
    still_poses : array_like, optional
        One pose per positioner of the plane: where the unassigned ones stand still (default
        home). A plan for a few positioners while the others wait at their targets.
    max_states : int, optional
        Per component: past it the component is "over_limit" (never a MemoryError); the
        explicit engine's limit.
    engine : {"explicit", "symbolic", "auto"}
        The core's :func:`~supervisor.modular.synthesize`, which splits the plane into the
        conflict graph's components: ``explicit``, :func:`~supervisor.synthesis.supcon`;
        ``symbolic``, :func:`~supervisor.symbolic.symbolic_supcon` on BDDs, positioners in
        ``order``; ``auto``, symbolic for components whose plant product passes
        :data:`~supervisor.modular.AUTO_SYMBOLIC_ABOVE` states (explicit, with a warning,
        when ``dd.cudd`` is missing). The result has the same fields either way; each
        component records its ``engine``.
    max_nodes : int, optional
        The symbolic engine's limit (BDD nodes); past it the component is "over_limit".
    max_seconds : float, optional
        The symbolic engine's wall-time limit per component; past it the component is
        "over_limit".
    witness : bool
        For a component past a limit, search for one complete coordination
        (:func:`~supervisor.witness.find_witness`, positioners put in one at a time between
        the moves of those already placed): found and checked, the component is
        "nonempty" (docs/coordination.md). The search has ``max_seconds`` of its own.
    pair_check : bool
        First synthesize the supervisor of every conflicting pair alone (explicitly, a few
        hundred states each): if one is empty, so is the whole plane's (the plane's
        supervisor, projected onto the pair, would be a controllable nonblocking behaviour of
        the pair; docs/coordination.md), and the result is "empty" naming the pair, without
        the component's synthesis.
    neighbourhood_check : bool
        Then, in conflict components of at least :data:`NEIGHBOURHOOD_CHECK_FROM`
        positioners, synthesize each positioner with its conflicting neighbours alone (the
        same argument: an empty neighbourhood empties the plane); the result is "empty"
        naming them (``blocking_groups``) and who of them never arrives.
    order : {"width", "rcm", "bfs", "index", "shared"}
        The symbolic engine's order of the positioners (:mod:`supervisor.ordering`, each
        obstacle spec right after its positioner): the order whose prefixes leave the
        fewest distinct constraints on the positioners after them, from the collision
        masks (the default, 5–30× faster than the others on route planes in
        docs/symbolic.md), reverse Cuthill–McKee of the conflict graph, breadth-first in
        it, by index (the hexagonal spiral), or the core's default (``"shared"``, a
        reversed depth-first walk).

    Examples
    --------
    >>> from models.focal_plane import FocalPlane
    >>> from models.targets import Targets
    >>> from assignment import Assignment
    >>> plane = FocalPlane([[0.0, 0.0], [25.0, 0.0]])
    >>> field = Targets([[10.0, -4.0], [10.0, 8.0]])       # both reach into the gap
    >>> a = Assignment.from_pairs(plane, field, [(0, 0), (1, 1)])
    >>> result = coordination_supervisor(plane, a, resolution_deg=30)
    >>> result.status, result.components[0].plant_states, result.states, result.transitions
    ('ok', 208, 127, 300)
    >>> replay(plane, result.schedule()).collisions
    []
    >>> plan = result.plan()                  # concurrent, timed at the joint speeds
    >>> plan.duration_s <= plan.sequential_s and plan.lower_bound_s <= plan.duration_s
    True
    """
    if isinstance(routes, str):
        return _with_planned_routes(focal_plane, assignment, routes, still_poses,
                                    dict(resolution_deg=resolution_deg, model=model,
                                         max_states=max_states, engine=engine,
                                         max_nodes=max_nodes, order=order,
                                         pair_check=pair_check,
                                         neighbourhood_check=neighbourhood_check,
                                         max_seconds=max_seconds, witness=witness))
    return _coordination(focal_plane, assignment, routes, still_poses,
                         dict(resolution_deg=resolution_deg, model=model,
                              max_states=max_states, engine=engine, max_nodes=max_nodes,
                              order=order, pair_check=pair_check,
                              neighbourhood_check=neighbourhood_check,
                              max_seconds=max_seconds, witness=witness))


def _coordination(focal_plane: FocalPlane, assignment, routes, still_poses, options: dict,
                  previous: CoordinationResult | None = None) -> CoordinationResult:
    """:func:`coordination_supervisor` with explicit routes. ``previous``: a result on the
    same plane and assignment whose automata (and the masks of pairs of them) are reused
    where a positioner's automaton comes out the same."""
    engine = available_engine(options["engine"], stacklevel=4)
    order = options["order"]
    if order not in ORDERS:
        raise ValueError(f"order must be one of {', '.join(ORDERS)}, got {order!r}")
    started = time.perf_counter()
    assigned = np.flatnonzero(assignment.target_of >= 0).tolist()

    def build(i: int) -> PositionerAutomaton:
        a = _positioner(focal_plane, assignment, i, routes, options)
        old = None if previous is None else previous.automata.get(i)
        if old is not None and _same_geometry(a, old):
            return old
        _ = a.region_capsules  # build (and cache) the geometry here: timings split cleanly
        return a

    automata = {i: build(i) for i in assigned}
    geometry_done = time.perf_counter()
    is_assigned = assignment.target_of >= 0
    reasons, obstacle_specs, pair_masks = _specifications(focal_plane, automata, is_assigned,
                                                          still_poses, previous)
    specs_done = time.perf_counter()

    blocking: list[tuple[int, int]] = []
    clear_pairs: set[tuple[int, int]] = set()
    if not reasons and options["pair_check"]:
        blocking, clear_pairs = _blocking_pairs(automata, pair_masks, obstacle_specs,
                                                previous)
        reasons += [f"positioners {i} and {j} block each other (their pair has no complete "
                    "coordination)" for i, j in blocking]
    groups: list[BlockingGroup] = []
    clear: set[tuple[int, ...]] = set()
    if not reasons and options["neighbourhood_check"]:
        groups, clear = _blocking_neighbourhoods(automata, pair_masks, obstacle_specs, engine,
                                                 order, options, previous)
        reasons += [_group_reason(g) for g in groups]
    components: list[ComponentResult] = []
    states, transitions = 0, 0   # (transitions: an int, or the core's result, counted later)
    status, reason = "ok", ""
    if reasons:
        status, reason = "empty", "; ".join(reasons)
    elif not assigned:
        states = 1                                  # nothing moves: the one-state supervisor
    else:
        sup = _synthesis(assigned, automata, pair_masks, obstacle_specs, engine, order,
                         options)
        components = [_component(part, assigned) for part in sup.parts]
        status, reason = sup.status, next((_failure(c) for c in components
                                           if c.status != "ok"), "")
        states, transitions = sup.n_states, sup
    done = time.perf_counter()
    return CoordinationResult(status, reason, states, transitions, components, automata,
                              dict(geometry=geometry_done - started,
                                   specs=specs_done - geometry_done,
                                   synthesis=done - specs_done),
                              conflict_pairs=sorted(pair_masks), collision_masks=pair_masks,
                              blocking_pairs=blocking, blocking_groups=groups,
                              _clear_groups=clear, _clear_pairs=clear_pairs)


def _positioner(focal_plane: FocalPlane, assignment, i: int, routes, options: dict
                ) -> PositionerAutomaton:
    """Positioner ``i``'s automaton to its target, on its routes of ``routes``."""
    target = assignment.poses[i]
    return positioner_automaton(focal_plane, i, target, options["resolution_deg"],
                                options["model"],
                                routes=_routes_of(routes, i, focal_plane, target))


def _same_geometry(a: PositionerAutomaton, b: PositionerAutomaton) -> bool:
    """Whether two automata of one positioner have the same states, moves and geometry."""
    return (a.model == b.model and a.step_mm == b.step_mm
            and np.array_equal(a.waypoints, b.waypoints)
            and np.array_equal(a.segments, b.segments)
            and np.array_equal(a.state_region, b.state_region)
            and a.automaton.events == b.automaton.events
            and np.array_equal(a.automaton.src, b.automaton.src)
            and np.array_equal(a.automaton.event, b.automaton.event)
            and np.array_equal(a.automaton.dst, b.automaton.dst))


def _specifications(focal_plane: FocalPlane, automata: dict[int, PositionerAutomaton],
                    is_assigned: np.ndarray, still_poses,
                    previous: CoordinationResult | None = None):
    """The obstacle specs (static neighbours) and pair masks (assigned neighbours) of the
    positioners' automata, with the reasons the plane is empty before any synthesis (a
    target or home pose in collision). A pair whose two automata are ``previous``'s keeps
    its mask (every neighbour pair was measured there: one without a mask is clear)."""
    reasons: list[str] = []
    obstacle_specs: dict[int, Automaton] = {}
    pair_masks: dict[tuple[int, int], np.ndarray] = {}
    for i in sorted(automata):
        a = automata[i]
        static = [j for j in focal_plane.neighbours_of(i).tolist() if not is_assigned[j]]
        if not static:
            continue
        blocked = obstacle_mask(focal_plane, a, static, still_poses)
        if blocked[a.target_state]:
            hit = [j for j in static if obstacle_mask(focal_plane, a, [j],
                                                      still_poses)[a.target_state]]
            reasons.append(f"target pose of positioner {i} collides with static neighbour "
                           f"{hit[0]} ({'at home' if still_poses is None else 'standing'})")
        if blocked[a.home_state]:
            reasons.append(f"home pose of positioner {i} collides with a static neighbour")
        if blocked.any():
            obstacle_specs[i] = obstacle_spec(focal_plane, i, a, static, still_poses)
    for (i, j), mask in _pair_masks(focal_plane, automata, previous).items():
        if not mask.any():
            continue
        if mask[automata[i].target_state, automata[j].target_state]:
            reasons.append(f"target poses of positioners {i} and {j} collide")
        pair_masks[(i, j)] = mask
    return reasons, obstacle_specs, pair_masks


def _pair_masks(focal_plane: FocalPlane, automata: dict[int, PositionerAutomaton],
                previous: CoordinationResult | None) -> dict[tuple[int, int], np.ndarray]:
    """The collision mask of every neighbour pair of ``automata``, in the plane's order:
    ``previous``'s where both automata are its own (a pair it kept no mask of is clear, and
    left out), the others measured together (:func:`~models.collisions.collision_masks`)."""
    wanted = [(i, j) for i, j in focal_plane.neighbours.tolist()
              if i in automata and j in automata]       # (the assigned ones, or some)
    old = {} if previous is None else previous.collision_masks

    def reused(pair: tuple[int, int]) -> bool:
        return previous is not None and all(automata[k] is previous.automata.get(k)
                                            for k in pair)

    measured = [pair for pair in wanted if not reused(pair)]
    masks = dict(zip(measured, collision_masks([(automata[i], automata[j])
                                                for i, j in measured])))
    return {pair: masks[pair] if pair in masks else old[pair] for pair in wanted
            if pair in masks or pair in old}


def _synthesis(assigned: list[int], automata, pair_masks, obstacle_specs, engine: str,
               order: str, options: dict):
    """One call into the core: the positioners as plant components, the pair
    specifications as state-pair exclusions (TCT's mutex: the composition then encodes the
    positioners only, not the pairs), the obstacle specs as spec components; the core
    splits it into the conflict graph's components."""
    position = {i: x for x, i in enumerate(assigned)}
    with_spec = [i for i in assigned if i in obstacle_specs]
    problem = SynthesisProblem(tuple(automata[i].automaton for i in assigned),
                               tuple(obstacle_specs[i] for i in with_spec),
                               tuple((position[i], position[j], mask)
                                     for (i, j), mask in pair_masks.items()))

    def reversible(plants: tuple[int, ...], part: SynthesisProblem) -> bool:
        return _undoable([automata[assigned[k]] for k in plants], part.exclusions)

    return synthesize(problem, engine=engine, order=order, max_states=options["max_states"],
                      max_nodes=options["max_nodes"], max_seconds=options["max_seconds"],
                      reversible=reversible, witness=options["witness"])


def _failure(component: ComponentResult) -> str:
    group = list(component.positioners)
    if component.status == "empty":
        return f"no complete coordination of positioners {group}"
    if component.status == "nonempty":
        return (f"component of positioners {group}: {component.reason}; a complete "
                "coordination of it was found (the supervisor is not empty, its size is "
                "unknown)")
    return f"component of positioners {group}: {component.reason}"


def _component(part: Part, assigned: list[int]) -> ComponentResult:
    """A part of the core's result, in positioners."""
    positioners = tuple(assigned[k] for k in part.plants)
    reason = {"ok": "", "empty": "no complete coordination"}.get(part.status, str(part.error))
    return ComponentResult(positioners, part.plant_states, part.n_states, part,
                           part.seconds, part.status, reason, part.supervisor, part.engine,
                           part.n_nodes, tuple(assigned[k] for k in part.unreached),
                           part.witness)


def _with_planned_routes(focal_plane, assignment, routes: str, still_poses,
                         options: dict) -> CoordinationResult:
    """``routes="planned"``: the default routes first; where pairs block on them (or a
    neighbourhood or a component has no complete coordination), the planner's path as a
    route more for their positioners (:func:`_fewest_planned`, :func:`_blocked_positioners`),
    and the synthesis again — again while it finds such positioners without a planned route
    (a pass stopped by a blocking pair never synthesized the components, whose own blocking
    sets show only in the next). A pass plans only its new positioners, and a route once
    given stays: a pair that a route freed stays freed (a run made again up to a later
    round could have given the same positioner another path)."""
    if routes != "planned":
        raise ValueError(f"routes must be a dict, a function or 'planned', got {routes!r}")
    if options["model"] != "routes":
        raise ValueError(f"routes='planned' needs model='routes', got "
                         f"model={options['model']!r}")
    if still_poses is not None:
        raise ValueError("routes='planned' plans with the free positioners at home: "
                         "still_poses cannot be given")
    result = _coordination(focal_plane, assignment, None, None, options)
    given: set[int] = set()          # the positioners with a planned route
    kept: dict[int, np.ndarray] = {}   # their routes: once given, a route stays
    runs: dict = {}                  # the planner's runs, by seed: each made once
    while new := _blocked_positioners(result, given) - given:
        planned = {**planned_routes(focal_plane, assignment, positioners=sorted(new),
                                    runs=runs), **kept}
        given |= _fewest_planned(focal_plane, assignment, result, planned, new, given,
                                 options)
        kept = {i: planned[i] for i in given if i in planned}
        result = _coordination(focal_plane, assignment, with_planned_routes(kept, given),
                               None, options, previous=result)
    return result


def _fewest_planned(focal_plane, assignment, result: CoordinationResult, planned: dict,
                    new: set[int], given: set[int], options: dict) -> set[int]:
    """Of the ``new`` positioners wanted, those to give their planned route: of a blocking
    pair of two new ones, one alone where its route alone frees the pair (each route more
    grows the component's state space), else both; every other one. Each pair is freed by
    its own choice, and routes added elsewhere never take that away."""
    paired = {i for pair in result.blocking_pairs for i in pair if set(pair) <= new}
    chosen = new - paired
    for pair in result.blocking_pairs:
        if not set(pair) <= new:
            continue
        alone = [i for i in pair if i in planned and not _pair_blocks(
            focal_plane, assignment, pair, with_planned_routes(planned, given | {i}), options)]
        chosen |= set(alone[:1]) or set(pair)
    return chosen


def _pair_blocks(focal_plane, assignment, pair: tuple[int, int], routes, options: dict
                 ) -> bool:
    """Whether the pair, with these routes, has no complete coordination alone (the pair
    check of one pair)."""
    automata = {k: _positioner(focal_plane, assignment, k, routes, options) for k in pair}
    reasons, specs, masks = _specifications(focal_plane, automata,
                                            assignment.target_of >= 0, None)
    return bool(reasons) or bool(_blocking_pairs(automata, masks, specs)[0])


def _blocked_positioners(result: CoordinationResult, members: set[int]) -> set[int]:
    """The positioners of the blocking pairs; of a blocking neighbourhood or a component
    without a complete coordination, those that never arrive (``unreached``) and their
    conflicting neighbours, or all its positioners once these have planned routes (or
    when nobody in particular is stuck)."""
    wanted = {i for pair in result.blocking_pairs for i in pair}
    near: dict[int, set[int]] = defaultdict(set)
    for i, j in result.conflict_pairs:
        near[i].add(j)
        near[j].add(i)
    stuck = [(g.positioners, g.unreached) for g in result.blocking_groups]
    stuck += [(c.positioners, c.unreached) for c in result.components if c.status == "empty"]
    for group, unreached in stuck:
        suspects = set(unreached).union(*(near[i] for i in unreached)) & set(group)
        wanted |= suspects if not suspects <= members else set(group)
    return wanted


def _routes_of(routes, i: int, focal_plane: FocalPlane, target):
    """The routes given for positioner ``i`` (None: the model's default)."""
    if routes is None:
        return None
    if callable(routes):
        return routes(i, np.array(focal_plane.home_poses[i]), np.asarray(target, dtype=float))
    return routes.get(i)


def _blocking_pairs(automata, pair_masks, obstacle_specs,
                    previous: CoordinationResult | None = None
                    ) -> tuple[list[tuple[int, int]], set[tuple[int, int]]]:
    """The conflicting pairs whose own supervisor is empty (a necessary condition of a
    complete coordination of the plane: every pair must have one), and the clear ones. A
    pair that ``previous`` found clear with the same automata is clear (its mask and
    obstacle specs are the same too)."""
    blocking, clear = [], set()
    for (i, j), mask in pair_masks.items():
        if previous is not None and (i, j) in previous._clear_pairs and all(
                automata[k] is previous.automata.get(k) for k in (i, j)):
            clear.add((i, j))
            continue
        specs = [obstacle_specs[k] for k in (i, j) if k in obstacle_specs]
        sup = supcon([automata[i].automaton, automata[j].automaton], specs,
                     exclusions=[(0, 1, mask)])
        if sup.n_states == 0:
            blocking.append((i, j))
        else:
            clear.add((i, j))
    return blocking, clear


NEIGHBOURHOOD_CHECK_FROM = 12
"""The neighbourhood check runs in conflict components of at least this many positioners
(in smaller ones, the component's own synthesis costs about what its neighbourhoods'
do)."""


def _blocking_neighbourhoods(automata, pair_masks, obstacle_specs, engine: str, order: str,
                             options: dict, previous: CoordinationResult | None
                             ) -> tuple[list[BlockingGroup], set[tuple[int, ...]]]:
    """Each positioner of a large conflict component with its conflicting neighbours,
    synthesized alone, the largest first: the blocking ones, and the clear ones. A
    neighbourhood inside a clear one is clear (the larger one's supervisor, projected, is
    a supervisor of it), and so is one that ``previous`` found clear with the same
    automata. The explicit engine skips those past ``max_states``."""
    graph = nx.Graph(list(pair_masks))
    large = [part for part in nx.connected_components(graph)
             if len(part) >= NEIGHBOURHOOD_CHECK_FROM]
    stars = sorted({tuple(sorted({i, *graph[i]})) for part in large for i in part},
                   key=lambda star: (-len(star), star))
    clear = set() if previous is None else {
        star for star in previous._clear_groups
        if all(automata.get(k) is previous.automata.get(k) for k in star)}
    blocking = []
    max_states = options["max_states"]
    for star in stars:
        members = set(star)
        if len(star) < 3 or any(members <= set(c) for c in clear):
            continue
        if engine == "explicit" and max_states is not None and math.prod(
                automata[k].automaton.n_states for k in star) > max_states:
            continue
        masks = {p: m for p, m in pair_masks.items() if set(p) <= members}
        sup = _synthesis(list(star), automata, masks, obstacle_specs, engine, order,
                         dict(options, witness=False))
        if sup.status == "ok":
            clear.add(star)
        elif sup.status == "empty":
            blocking.append(BlockingGroup(star, tuple(sorted(
                i for part in sup.parts for i in _component(part, list(star)).unreached))))
    return blocking, clear


def _group_reason(group: BlockingGroup) -> str:
    stuck = ", ".join(map(str, group.unreached))
    never = f" ({stuck} never {'arrives' if len(group.unreached) == 1 else 'arrive'})"
    return (f"positioners {list(group.positioners)} have no complete coordination among "
            f"themselves{never if group.unreached else ''}")


def _undoable(automata: list[PositionerAutomaton], exclusions) -> bool:
    """Whether the positioners' moves can all be undone and no arrival enters a collision,
    so that the supervisor of their component is its reachable part (when it holds the
    targets): :func:`~supervisor.symbolic.symbolic_supcon`'s ``reversible`` promise.

    (a) Every move has a twin over the same region (:attr:`PositionerAutomaton.twin`),
    excluding the same states of every neighbour. Then from a reachable state the
    positioners can first arrive where they move to, and then replay the path that led
    there backwards, each move by its twin: every state of that replay excludes what a
    state of the path excluded, so it is allowed, and it ends at home. (b) A moving state
    excludes at least what its end excludes: an arrival (the only uncontrollable event)
    never enters an excluded pair, and (a)'s arrivals are allowed.
    """
    twins = [a.twin for a in automata]
    if any(t is None for t in twins):
        return False
    for k, l, forbidden in exclusions:
        for side, mask in ((k, forbidden), (l, forbidden.T)):
            a, twin = automata[side], twins[side]
            moving = np.flatnonzero(twin >= 0)
            ends = a.move_of_state[moving, 1]
            if not (np.array_equal(mask[moving], mask[twin[moving]])
                    and not (mask[ends] & ~mask[moving]).any()):
                return False
    return True


@dataclass
class ReplayReport:
    """What :func:`replay` saw: the smallest arm clearance (mm), every pair that came closer
    than ``2 * safety_mm`` (as ``(event index, i, j, clearance)``; index -1 is the start), and
    whether every positioner ended at its target."""

    min_clearance_mm: float
    collisions: list[tuple[int, int, int, float]]
    at_target: bool
    n_events: int


def replay(focal_plane: FocalPlane, schedule: Schedule, step_mm: float = 0.05) -> ReplayReport:
    """Execute a schedule in continuous geometry and measure clearances.

    Positioners run their automata; between two events every moving positioner may be
    anywhere on its segment, so a moving positioner is checked at every sample of its sweep
    (``step_mm`` apart at most, for any arm point) against every sample of each neighbour
    (moving or at a waypoint; unassigned neighbours at home). Clearances are exact
    (:func:`models.geometry.clearance`), independent of the regions the specifications used.
    Between samples a pair's clearance is at least the sampled minimum less half of each
    sample step; where that bound is more than ``SWEEP_TOLERANCE_MM`` below the collision
    distance while the samples clear it, the pair is sampled again eight times finer, up to
    three times, and a bound that still falls short counts as a collision.
    """
    spec = focal_plane.spec
    automata = schedule.automata
    state = {i: a.home_state for i, a in automata.items()}
    owner = {}
    for i, a in automata.items():
        for event in a.automaton.events:
            owner[event] = i
    home = focal_plane.home_poses

    def samples_of(i: int, step: float) -> np.ndarray:
        if i not in automata:
            return home[i][None, :]
        a = automata[i]
        move = a.move_of_state[state[i]]
        if move[0] < 0:
            return a.waypoints[a.state_region[state[i]]][None, :]
        return sweep_samples(spec, a.waypoints[move[0]], a.waypoints[move[1]], step)

    def spacing(samples: np.ndarray) -> float:
        """The most any arm point moves between consecutive samples."""
        if samples.shape[0] < 2:
            return 0.0
        return float(step_displacement_mm(spec, samples[0], samples[1]))

    d_c = 2 * spec.safety_mm

    def check(i: int, j: int) -> float:
        step = step_mm
        for _ in range(4):
            si, sj = samples_of(i, step), samples_of(j, step)
            gap = float(np.min(clearance(spec, focal_plane.centers[i], si[:, None, :],
                                         focal_plane.centers[j], sj[None, :, :])))
            bound = gap - (spacing(si) + spacing(sj)) / 2
            if gap < d_c or bound >= d_c - SWEEP_TOLERANCE_MM:
                return gap
            step /= 8
        return bound

    minimum, collisions = math.inf, []
    for i, j in focal_plane.neighbours.tolist():
        if i in automata or j in automata:
            gap = check(i, j)
            minimum = min(minimum, gap)
            if gap < d_c:
                collisions.append((-1, i, j, gap))
    for k, event in enumerate(schedule.events):
        if event not in owner:
            raise ValueError(f"event {k} {event!r} belongs to no positioner of the schedule")
        i = owner[event]
        automaton = automata[i].automaton
        e = automaton.event_index(event)
        row = slice(automaton.offsets[state[i]], automaton.offsets[state[i] + 1])
        found = np.flatnonzero(automaton.event[row] == e)
        if found.size == 0:
            raise ValueError(f"event {k} {event!r} is not possible for positioner {i} in "
                             f"state {state[i]}")
        state[i] = int(automaton.dst[row][found[0]])
        for j in focal_plane.neighbours_of(i).tolist():
            gap = check(i, j)
            minimum = min(minimum, gap)
            if gap < d_c:
                collisions.append((k, min(i, j), max(i, j), gap))
    at_target = all(state[i] == a.target_state for i, a in automata.items())
    return ReplayReport(minimum, collisions, at_target, len(schedule.events))
