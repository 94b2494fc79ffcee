"""Routes from the reverse hybrid planner, for pairs that block on the default routes.

Three fixed routes per positioner (:func:`models.automata.default_routes`) leave some pairs
without a complete coordination where a planner that moves freely finds one: each positioner
of the pair must weave around the other. :func:`planned_routes` runs the reverse hybrid
planner (:func:`models.hybrid.simulate`, ``direction="reverse"``) on the plane and turns the
path it found for each positioner (in the first round that brought every wanted one home)
into a route: the joint-space polyline of its recorded poses, simplified within
``tolerance_deg`` (Douglas–Peucker, shapely's ``simplify``). The supervisor then chooses it
or not, and orders it among the neighbours' moves itself: the route is a choice more, never
a constraint, and the supervisor's own collision tests decide whether it is safe.
"""

from __future__ import annotations

import numpy as np
import shapely

from models.automata import default_routes
from models.focal_plane import FocalPlane

__all__ = ["PLANNED_TOLERANCE_DEG", "PLANNER_ATTEMPTS", "planned_routes",
           "with_planned_routes"]

PLANNED_TOLERANCE_DEG = 1.0
"""How far (degrees, in joint space) a planned route may stray from the planner's path."""
PLANNER_ATTEMPTS = 6
"""Runs of the reverse planner (seeds ``seed … seed + 5``) tried until one brings every
wanted positioner to its target. The planner breaks ties among equal priorities by a seeded
order, and an order can leave a positioner short that another brings: on 19-positioner
planes, 3 of the 6 empty supervisors of 50 lacked a planned route only because the run with
seed 0 had left one of their positioners short."""


def planned_routes(focal_plane: FocalPlane, assignment,
                   tolerance_deg: float = PLANNED_TOLERANCE_DEG,
                   seed: int = 0, positioners=None,
                   attempts: int = PLANNER_ATTEMPTS,
                   runs: dict | None = None) -> dict[int, np.ndarray]:
    """Per positioner that the reverse planner brings to its target: its path from home to
    the target as waypoints ``(k, 2)``, first home and last the target exactly.

    The planner runs with seeds ``seed``, ``seed + 1``, … (at most ``attempts`` runs) until
    one brings every positioner of ``positioners`` (default: every assigned one) to its
    target; the routes are that run's, from its first round that brought them all (the
    planner plans backwards in rounds, and its later rounds plan around the positioners
    stuck in the earlier ones: when the wanted ones are not among them, those rounds are
    not waited for). When none does, each positioner's route comes from the first run that
    brought it (runs with different tie orders: the supervisor checks the routes against
    each other anyway). ``runs``: a dict kept across calls on the same plane, assignment
    and tolerance, so that each seed's run is made once (made again, further, for wanted
    positioners that a stopped run had not brought).

    Examples
    --------
    >>> from assignment.scenarios import fully_assigned
    >>> from models import hex_focal_plane
    >>> plane = hex_focal_plane(7)
    >>> _, a = fully_assigned(plane, seed=0)
    >>> routes = planned_routes(plane, a)
    >>> sorted(routes) == list(range(7)), routes[1][0].tolist() == plane.home_poses[1].tolist()
    (True, True)
    """
    if tolerance_deg <= 0:
        raise ValueError(f"tolerance_deg must be positive, got {tolerance_deg}")
    if attempts < 1:
        raise ValueError(f"attempts must be at least 1, got {attempts}")
    wanted = set((np.flatnonzero(assignment.target_of >= 0) if positioners is None
                  else np.asarray(positioners, dtype=np.int64)).tolist())
    runs = {} if runs is None else runs
    routes: dict[int, np.ndarray] = {}
    for attempt in range(seed, seed + attempts):
        found, converged, whole = runs.get(attempt, ({}, set(), False))
        if not (wanted <= converged or whole):
            found, converged, whole = runs[attempt] = _planned_run(
                focal_plane, assignment, tolerance_deg, attempt, wanted)
        if wanted <= converged:
            return found
        for i, route in found.items():
            routes.setdefault(i, route)
    return routes


class _Enough(Exception):
    """A round of the planner brought every wanted positioner home: its routes."""

    def __init__(self, routes: dict[int, np.ndarray], home: set[int]):
        super().__init__(f"{len(home)} positioners home")
        self.routes, self.home = routes, home


def _planned_run(focal_plane: FocalPlane, assignment, tolerance_deg: float, seed: int,
                 wanted: set[int]) -> tuple[dict[int, np.ndarray], set[int], bool]:
    """One run of the reverse planner, stopped after the first round that brings every
    ``wanted`` positioner home: the routes of the positioners it moved to their targets,
    the set of those it brought (moved or not), and whether the run went to its end (a
    stopped one may bring more positioners in its later rounds, the planning around the
    stuck ones being their business)."""
    # imported here: the planner places what it gives up with the coordination supervisor,
    # which imports this module
    from models.hybrid import simulate

    home = np.asarray(focal_plane.home_poses, dtype=float)

    def observe(number: int, brought: np.ndarray, poses) -> None:
        arrived = set(np.flatnonzero(brought).tolist())
        if wanted <= arrived:
            raise _Enough(_routes(poses, arrived, home, assignment, tolerance_deg), arrived)

    try:
        result = simulate(focal_plane, assignment, seed=seed, direction="reverse", record=True,
                          on_round=observe)
    except _Enough as enough:
        return enough.routes, enough.home, False
    assert result.trajectory is not None       # (record=True keeps it)
    converged = set(np.flatnonzero(result.converged).tolist())
    return _routes(result.trajectory, converged, home, assignment, tolerance_deg), converged, True


def _routes(poses: np.ndarray, positioners: set[int], home: np.ndarray, assignment,
            tolerance_deg: float) -> dict[int, np.ndarray]:
    """The route of each of ``positioners`` that moves in ``poses`` (frames in forward
    time, home to target): its polyline simplified within ``tolerance_deg``, its ends
    exactly home and the target."""
    routes = {}
    for i in sorted(positioners):
        path = np.asarray(poses[:, i, :], dtype=float)
        if np.abs(np.diff(path, axis=0)).max(initial=0.0) == 0.0:
            continue                                     # it never moved
        points = np.array(shapely.LineString(path).simplify(tolerance_deg).coords)
        points[0], points[-1] = home[i], assignment.poses[i]
        routes[i] = points
    return routes


def with_planned_routes(planned: dict[int, np.ndarray], positioners):
    """A ``routes`` function for :func:`~models.coordination.coordination_supervisor`: the
    default routes, and the planned route as one more for the given positioners."""
    chosen = {i: planned[i] for i in positioners if i in planned}

    def routes(i: int, home, target) -> list[np.ndarray]:
        own = default_routes(home, target)
        return own + [chosen[i]] if i in chosen else own

    return routes
