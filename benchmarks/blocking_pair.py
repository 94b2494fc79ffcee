"""Why a pair of a fully assigned plane blocks: its geometry, move by move.

For positioners ``i`` and ``j`` of ``hex_focal_plane(n)`` fully assigned with ``seed``
(``assignment.scenarios.fully_assigned``), on their routes as ``routes="planned"`` gives
them (the default routes, and the reverse planner's path where it brings the positioner):

- the clearance of their targets beyond the collision distance (``2 * safety_mm``);
- whether either can arrive last: reach its target, on its routes, clear of the other
  standing at its own target;
- whether either can go all the way while the other stands at home;
- the waypoints where one could wait while the other goes from home to its target, and then
  go on to its own target.

Run: ``python benchmarks/blocking_pair.py 19 24 1 6``. Used for the blocking pairs that
docs/coordination.md shows from geometry.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from assignment.scenarios import fully_assigned  # noqa: E402
from models import clearance, hex_focal_plane  # noqa: E402
from models.automata import PositionerAutomaton, positioner_automaton  # noqa: E402
from models.collisions import collision_mask  # noqa: E402
from models.planned_routes import planned_routes, with_planned_routes  # noqa: E402
from supervisor.reachability import reachable_mask  # noqa: E402


def reaches(p: PositionerAutomaton, start: int, goal: int, blocked: np.ndarray) -> bool:
    """Whether ``p`` goes from state ``start`` to ``goal`` through states not ``blocked``."""
    a, free = p.automaton, ~blocked
    if not (free[start] and free[goal]):
        return False
    keep = free[a.src] & free[a.dst]
    return bool(reachable_mask(a.n_states, a.src[keep], a.dst[keep], np.array([start]))[goal])


def waiting_places(mover, waiter, blocked_by) -> list[int]:
    """Waypoints of ``waiter`` it reaches with ``mover`` at home, where ``mover`` then goes
    from home to its target, and from which ``waiter`` then reaches its own target.
    ``blocked_by(automaton, state)``: the states of the other automaton that collide."""
    out = []
    for w in range(waiter.waypoints.shape[0]):
        if (reaches(waiter, waiter.home_state, w, blocked_by(mover, mover.home_state))
                and reaches(mover, mover.home_state, mover.target_state,
                            blocked_by(waiter, w))
                and reaches(waiter, w, waiter.target_state,
                            blocked_by(mover, mover.target_state))):
            out.append(w)
    return out


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    for name in ("n", "seed", "i", "j"):
        parser.add_argument(name, type=int)
    args = parser.parse_args(argv)
    plane = hex_focal_plane(args.n)
    _, a = fully_assigned(plane, seed=args.seed)
    i, j = args.i, args.j
    if (i, j) not in {tuple(p) for p in plane.neighbours.tolist()}:
        parser.error(f"positioners {i} and {j} are not neighbours")
    planned = planned_routes(plane, a, positioners=[i, j])
    routes = with_planned_routes(planned, [i, j])
    automata = {k: positioner_automaton(plane, k, a.poses[k], 15.0, "routes",
                                        routes=routes(k, plane.home_poses[k], a.poses[k]))
                for k in (i, j)}
    p, q = automata[i], automata[j]
    mask = collision_mask(p, q)
    gap = float(clearance(plane.spec, plane.centers[i], a.poses[i], plane.centers[j],
                          a.poses[j])) - 2 * plane.spec.safety_mm
    given = sorted(set(planned) & {i, j})
    print(f"targets {gap:.4f} mm clearer than the collision distance; planned routes for "
          f"{given} of {i}, {j}")

    def blocked_by(other: PositionerAutomaton, state: int) -> np.ndarray:
        return mask[:, state] if other is q else mask[state, :]

    for mover, other, m, o in ((q, p, j, i), (p, q, i, j)):
        last = reaches(mover, mover.home_state, mover.target_state,
                       blocked_by(other, other.target_state))
        alone = reaches(mover, mover.home_state, mover.target_state,
                        blocked_by(other, other.home_state))
        print(f"{m} arrives last ({o} at its target): {last}; {m} goes all the way with {o} "
              f"at home: {alone}")
        places = waiting_places(mover, other, blocked_by)
        print(f"waypoints where {o} can wait while {m} goes: {places} of "
              f"{other.waypoints.shape[0]}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
