"""The exact collision-aware assignment: every assigned target observable at once.

Among all sets of reachable (positioner, target, parity) options in which no positioner and
no target is used twice and no two final poses collide — free positioners parked at home
count as obstacles — :func:`optimal` finds one of largest total priority; among those, of most
targets; among those, of least ferrule travel from home (the order of ``matching``); the last
tie-breaker is the parity :func:`~assignment.result.default_parity` prefers. Each independent
component of the option-conflict graph is solved on its own as a 0–1 packing
(:mod:`assignment.packing`), within a time limit per component.
"""

from __future__ import annotations

import time

import numpy as np

from assignment.conflicts import (
    Options,
    check_parities,
    conflict_structure,
    reachable_options,
)
from assignment.packing import Packing, check_solver, solve
from assignment.result import Assignment
from models.focal_plane import FocalPlane, Reachability
from models.geometry import reachable
from models.targets import Targets

__all__ = ["DEFAULT_SOLVER", "DEFAULT_TIME_LIMIT_S", "best_options", "optimal"]

DEFAULT_SOLVER = "highs"
"""The backend of :func:`optimal`, chosen by measurement (docs/assignment.md)."""

DEFAULT_TIME_LIMIT_S = 10.0
"""Seconds per component and stage before the best solution found is taken."""

TRAVEL_UNIT_MM = 1e-3
"""Resolution of the travel objective: travel is compared in whole micrometres."""


def optimal(focal_plane: FocalPlane, targets: Targets, *, seed=None,
            reachability: Reachability | None = None, solver: str = DEFAULT_SOLVER,
            time_limit_s: float = DEFAULT_TIME_LIMIT_S,
            parities: str = "home_side") -> Assignment:
    """The assignment of largest total priority whose final poses do not collide.

    Parameters
    ----------
    focal_plane, targets
    seed
        Accepted for a uniform signature; the result does not depend on it.
    reachability : Reachability, optional
        A precomputed :meth:`FocalPlane.reachability` table of this plane and field.
    solver : {"highs", "cpsat"}
        HiGHS (``scipy.optimize.milp``, the default: faster here, docs/assignment.md) or
        OR-Tools CP-SAT (needs ``pip install ortools``, the extra ``fibersct[cpsat]``).
    time_limit_s : float
        Per component and stage. When it is hit the best solution found is kept and the
        proven gap is recorded; this never raises.
    parities : {"home_side", "any"}
        Which elbow signs a final pose may take (see
        :func:`~assignment.feasibility.resolve_final_collisions`).

    Returns
    -------
    Assignment
        ``method="optimal"``; ``options`` record the solver, the time limit, ``components``,
        ``components_proven`` (solved to a proven optimum), ``priority`` and
        ``priority_bound`` (a proven upper bound of the total priority any clear assignment
        reaches) and ``gap`` (their relative difference; 0 when every component is proven).

    Examples
    --------
    Two neighbours and two targets 1 mm apart between them: only one can be observed, and the
    higher priority wins.

    >>> plane = FocalPlane([[0.0, 0.0], [25.0, 0.0]])
    >>> field = Targets([[12.5, 10.0], [13.5, 10.0]], priority=[1, 2])
    >>> a = optimal(plane, field)
    >>> a.pairs, a.options["gap"]
    ([(1, 1)], 0.0)
    """
    if len(targets) == 0:
        raise ValueError("optimal: the target field is empty; there is nothing to assign")
    check_parities(parities)
    table = reachability if reachability is not None else focal_plane.reachability(targets)
    _check_table(focal_plane, targets, table)
    options = reachable_options(focal_plane, targets, table, parities)
    chosen, record = best_options(focal_plane, targets, options, solver=solver,
                                  time_limit_s=time_limit_s)
    record.update(parities=parities)
    return Assignment.from_pairs(focal_plane, targets,
                                 zip(options.positioner[chosen], options.target[chosen]),
                                 parity=options.sign[chosen], method="optimal",
                                 options=record)


def _check_table(focal_plane: FocalPlane, targets: Targets, table: Reachability) -> None:
    if (table.n_positioners, table.n_targets) != (focal_plane.n_positioners, len(targets)):
        raise ValueError(f"optimal: the reachability table is of {table.n_positioners} "
                         f"positioners and {table.n_targets} targets, the problem of "
                         f"{focal_plane.n_positioners} and {len(targets)}")
    if table.n_pairs:
        flags = reachable(focal_plane.spec, focal_plane.centers[table.positioner],
                          targets.xy[table.target])
        for k in np.flatnonzero(flags == 0)[:1].tolist():
            p, t = int(table.positioner[k]), int(table.target[k])
            raise ValueError(f"optimal: the reachability table lists pair ({p}, {t}), "
                             f"but target {t} is not reachable by positioner {p}")


def best_options(focal_plane: FocalPlane, targets: Targets, options: Options, *,
                 solver: str = DEFAULT_SOLVER, time_limit_s: float = DEFAULT_TIME_LIMIT_S
                 ) -> tuple[np.ndarray, dict]:
    """The indices of the best clear subset of ``options``, and a record of the solve.

    The objective is lexicographic: total target priority, then the number of options, then
    the travel (whole micrometres), then the preferred parity. Per component with N
    positioners, one option weighs ``priority · (N + 1) + 1``: a whole component's count is
    below one priority unit, so one integer objective orders the first two goals exactly; the
    travel is a second stage among the maximizers.
    """
    check_solver(solver, time_limit_s)      # also when no component reaches the solver
    started = time.perf_counter()
    _, components = conflict_structure(focal_plane, options)
    setup = time.perf_counter() - started
    priority = targets.priority[options.target].astype(np.int64)
    cost = 2 * np.round(options.travel_mm / TRAVEL_UNIT_MM).astype(np.int64) \
        + (~options.preferred).astype(np.int64)
    chosen, proven, got, bound, slowest = [], 0, 0, 0, 0.0
    for component in components:
        index = component.options
        if index.size == 1:                       # nothing competes with a lone option
            chosen.append(index)
            proven += 1
            got += int(priority[index[0]])
            bound += int(priority[index[0]])
            continue
        units = np.unique(options.positioner[index]).size + 1
        solution = solve(_local_problem(component, priority * units + 1, cost),
                         solver=solver, time_limit_s=time_limit_s)
        chosen.append(index[solution.x > 0])
        proven += solution.optimal
        got += solution.value // units
        bound += solution.bound // units
        slowest = max(slowest, solution.seconds)
    chosen_index = np.sort(np.concatenate(chosen)) if chosen else np.zeros(0, np.int64)
    record = dict(solver=solver, time_limit_s=float(time_limit_s),
                  components=len(components), components_proven=int(proven),
                  priority=int(got), priority_bound=int(bound),
                  gap=(bound - got) / bound if bound else 0.0,
                  setup_seconds=round(setup, 6), slowest_component_seconds=round(slowest, 6))
    return chosen_index, record


def _local_problem(component, weight: np.ndarray, cost: np.ndarray) -> Packing:
    """The component's packing problem, its options renumbered 0..k-1."""
    index = component.options
    local = {int(g): i for i, g in enumerate(index.tolist())}

    def renumber(values: np.ndarray) -> np.ndarray:
        return np.fromiter((local[int(v)] for v in values.tolist()), dtype=np.int64,
                           count=values.size)

    return Packing(weight=weight[index], cost=cost[index],
                   cliques=[renumber(c) for c in component.cliques],
                   implications=[(local[a], renumber(b)) for a, b in component.implications])
